// libFuzzer target: the STL reader, and welding what it read into a mesh (as a case does).
#include <stdexcept>

#include "dem/mesh.h"
#include "fuzz/fuzz_input.h"
#include "common/input_error.h"
#include "config/stl.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = cofsweep::fuzz::write_input(data, size, ".stl");
  try {
    const auto soup = cofsweep::config::read_stl(path);
    const cofsweep::dem::TriangleMesh mesh("fuzz", soup, 1e-9);
    (void)mesh.boundary_edge_count();
  } catch (const cofsweep::InputError&) {
  } catch (const std::invalid_argument&) {  // degenerate triangles after welding
  }
  return 0;
}
