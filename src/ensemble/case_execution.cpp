#include "ensemble/case_execution.h"

#include <csignal>
#include <cmath>
#include <cstdlib>
#include <stdexcept>

namespace cofsweep::ensemble {

namespace {

class CaseInterrupted : public std::runtime_error {
 public:
  CaseInterrupted() : std::runtime_error("interrupted") {}
};

extern "C" void on_interrupt(int) { interrupt_flag().store(true); }

bool all_finite(const dem::PhaseSeries& s) {
  for (const auto* v : {&s.time_s, &s.displacement_m, &s.shear_force_n, &s.shear_stress_pa, &s.normal_force_n,
                        &s.normal_stress_pa, &s.lid_position_m, &s.kinetic_energy_j}) {
    for (double x : *v)
      if (!std::isfinite(x)) return false;
  }
  return true;
}

// "case_id:kind" from the environment, if it names this case.
std::string injected_fault(const std::string& case_id) {
  const char* spec = std::getenv("COFSWEEP_INJECT_FAULT");
  if (!spec) return {};
  const std::string s(spec);
  std::size_t start = 0;
  while (start < s.size()) {  // comma-separated list
    const std::size_t end = std::min(s.find(',', start), s.size());
    const std::string item = s.substr(start, end - start);
    const std::size_t colon = item.find(':');
    if (colon != std::string::npos && item.substr(0, colon) == case_id) return item.substr(colon + 1);
    start = end + 1;
  }
  return {};
}

}  // namespace

std::atomic<bool>& interrupt_flag() {
  static std::atomic<bool> flag{false};
  return flag;
}

void install_interrupt_handlers() {
  std::signal(SIGTERM, on_interrupt);
  std::signal(SIGINT, on_interrupt);
}

CaseOutcome execute_case(std::uint64_t index, const std::string& case_id, const dem::CaseParameters& params) {
  CaseOutcome out;
  out.index = index;
  dem::CaseParameters p = params;
  const std::string fault = injected_fault(case_id);
  if (fault == "hang") p.wall_time_limit_s = 1e-3;  // overruns at once, through the real limit check
  try {
    if (fault == "throw") throw std::runtime_error("injected fault: an exception inside the case");
    out.result = dem::run_shear_test(p, [](const dem::Progress&) {
      if (interrupt_flag().load()) throw CaseInterrupted();
    });
    if (fault == "nan") out.result.shear.shear_stress_pa.back() = std::nan("");
    if (!all_finite(out.result.settle) || !all_finite(out.result.consolidation) || !all_finite(out.result.shear)) {
      throw dem::CaseFailure("non-finite values in the result series: the case diverged; lower numerics.time_step_s");
    }
    out.ok = true;
  } catch (const CaseInterrupted&) {
    out.interrupted = true;
    out.message = "interrupted";
  } catch (const std::exception& e) {
    out.message = e.what();
  }
  return out;
}

}  // namespace cofsweep::ensemble
