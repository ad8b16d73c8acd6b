// libFuzzer target: the measured-data CSV reader.
#include "common/input_error.h"
#include "fuzz/fuzz_input.h"
#include "measured/measured_csv.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = cofsweep::fuzz::write_input(data, size, ".csv");
  try {
    cofsweep::measured::read_measured_csv(path);
  } catch (const cofsweep::InputError&) {
  }
  return 0;
}
