// `cofsweep-test-hooks`: the cofsweep command line with the test hooks switched on from
// the environment, for the MPI, kill and throughput tests. The production binary has no
// such switches; this one is built with the tests only.
//
//   COFSWEEP_INJECT_FAULT="<case_id>:<throw|nan|hang>,..."  those cases fail that way: an
//       exception inside the case, series that turn NaN, an overrun of the wall-time limit
//       (through the real limit check)
//   COFSWEEP_SYNTHETIC_RESULTS=1   every case returns a made-up result of its size at once
//   COFSWEEP_INJECT_KILL_IN_COMMIT=N   the master SIGKILLs itself in the middle of its N-th
//       commit that writes a case, after the writes into the spare, before HDF5 has
//       flushed and closed it (the spare is then torn on disk)
#include <csignal>
#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "app/cli.h"
#include "support/synthetic_result.h"

namespace {

using cofsweep::ensemble::CaseOutcome;

// "kind" if COFSWEEP_INJECT_FAULT names this case.
std::string injected_fault(const std::string& case_id) {
  const char* spec = std::getenv("COFSWEEP_INJECT_FAULT");
  if (!spec) return {};
  const std::string s(spec);
  std::size_t start = 0;
  while (start < s.size()) {
    const std::size_t end = std::min(s.find(',', start), s.size());
    const std::string item = s.substr(start, end - start);
    const std::size_t colon = item.find(':');
    if (colon != std::string::npos && item.substr(0, colon) == case_id) return item.substr(colon + 1);
    start = end + 1;
  }
  return {};
}

CaseOutcome execute_with_faults(std::uint64_t index, const std::string& case_id,
                                const cofsweep::shear::CaseParameters& params) {
  if (std::getenv("COFSWEEP_SYNTHETIC_RESULTS")) {
    CaseOutcome out;
    out.index = index;
    out.result = cofsweep::test::synthetic_result(params);
    out.ok = true;
    return out;
  }
  const std::string fault = injected_fault(case_id);
  cofsweep::shear::CaseParameters p = params;
  if (fault == "throw") {
    CaseOutcome out;
    out.index = index;
    out.message = "injected fault: an exception inside the case";
    return out;
  }
  if (fault == "hang") p.wall_time_limit_s = 1e-3;  // overruns at once, through the real limit check
  CaseOutcome out = cofsweep::ensemble::execute_case(index, case_id, p);
  if (fault == "nan" && out.ok) {
    out.result.shear.shear_stress_pa.back() = std::nan("");
    try {  // the worker's own check of the series
      cofsweep::ensemble::check_result_finite(out.result);
    } catch (const std::exception& e) {
      out.ok = false;
      out.message = e.what();
    }
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  cofsweep::app::RunHooks hooks;
  hooks.execute = execute_with_faults;
  if (const char* n = std::getenv("COFSWEEP_INJECT_KILL_IN_COMMIT")) {
    const std::size_t kill_at = std::strtoul(n, nullptr, 10);
    hooks.commit_written = [kill_at](std::size_t commit) {
      if (commit == kill_at) std::raise(SIGKILL);
    };
  }
  return cofsweep::app::run_cli(argc, argv, hooks);
}
