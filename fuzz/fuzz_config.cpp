// libFuzzer target: case and sweep configs (TOML). Any outcome but a result or an
// InputError (a crash, a sanitizer report, another exception) is a finding.
#include <cstring>

#include "fuzz/fuzz_input.h"
#include "config/case_config.h"
#include "common/input_error.h"
#include "config/sweep_config.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = cofsweep::fuzz::write_input(data, size, ".toml");
  const bool sweep = memmem(data, size, "[sweep", 6) != nullptr;
  try {
    if (sweep) {
      const auto spec = cofsweep::config::load_sweep_config(path, {});
      if (cofsweep::config::expand_cases(spec).size() > 100000) return 0;
    } else {
      cofsweep::config::load_case_config(path, {});
    }
  } catch (const cofsweep::InputError&) {
  }
  return 0;
}
