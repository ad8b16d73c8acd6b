// libFuzzer target: the measured-data CSV reader.
#include "fuzz/fuzz_input.h"
#include "common/input_error.h"
#include "observe/measured_csv.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = cofsweep::fuzz::write_input(data, size, ".csv");
  try {
    cofsweep::observe::read_measured_csv(path);
  } catch (const cofsweep::InputError&) {
  }
  return 0;
}
