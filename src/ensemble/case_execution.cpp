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

bool all_finite(const shear::PhaseSeries& s) {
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

// For the master benchmark: a result of realistic size made up at once (no DEM).
shear::CaseResult synthetic_result(const shear::CaseParameters& p) {
  shear::CaseResult r;
  const std::size_t samples = static_cast<std::size_t>(p.shear_displacement_m / p.sample_interval_m) + 1;
  for (auto [series, n] : {std::pair{&r.settle, samples}, std::pair{&r.consolidation, samples}, std::pair{&r.shear, samples}}) {
    for (std::size_t k = 0; k < n; ++k) {
      const double x = static_cast<double>(k);
      series->time_s.push_back(1e-4 * x);
      series->displacement_m.push_back(p.sample_interval_m * x);
      series->shear_force_n.push_back(0.1 + 1e-3 * x);
      series->shear_stress_pa.push_back(1000 + x);
      series->contact_area_m2.push_back(7.8e-5);
      series->normal_force_n.push_back(0.157);
      series->normal_stress_pa.push_back(p.sigma_pre_pa);
      series->lid_position_m.push_back(0.005);
      series->kinetic_energy_j.push_back(1e-7);
      series->particle_count.push_back(1000);
    }
  }
  r.n_particles = 1000;
  r.steps = 1;
  r.tau_steady_pa = 1000;
  r.sigma_steady_pa = p.sigma_pre_pa;
  return r;
}

CaseOutcome execute_case(std::uint64_t index, const std::string& case_id, const shear::CaseParameters& params) {
  CaseOutcome out;
  out.index = index;
  if (std::getenv("COFSWEEP_SYNTHETIC_RESULTS")) {
    out.result = synthetic_result(params);
    out.ok = true;
    return out;
  }
  shear::CaseParameters p = params;
  const std::string fault = injected_fault(case_id);
  if (fault == "hang") p.wall_time_limit_s = 1e-3;  // overruns at once, through the real limit check
  try {
    if (fault == "throw") throw std::runtime_error("injected fault: an exception inside the case");
    out.result = shear::run_shear_test(p, [](const shear::Progress&) {
      if (interrupt_flag().load()) throw CaseInterrupted();
    });
    if (fault == "nan") out.result.shear.shear_stress_pa.back() = std::nan("");
    if (!all_finite(out.result.settle) || !all_finite(out.result.consolidation) || !all_finite(out.result.shear)) {
      throw shear::CaseFailure("non-finite values in the result series: the case diverged; lower numerics.time_step_s");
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
