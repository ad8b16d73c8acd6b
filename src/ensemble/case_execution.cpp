#include "ensemble/case_execution.h"

#include <csignal>
#include <cmath>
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

struct CaseSnapshots {
  store::SnapshotOptions options;
  std::string folder;
};

CaseSnapshots& case_snapshots() {
  static CaseSnapshots settings;
  return settings;
}

}  // namespace

void set_case_snapshots(const store::SnapshotOptions& options, const std::string& folder) {
  case_snapshots() = {options, folder};
}

std::atomic<bool>& interrupt_flag() {
  static std::atomic<bool> flag{false};
  return flag;
}

void install_interrupt_handlers() {
  std::signal(SIGTERM, on_interrupt);
  std::signal(SIGINT, on_interrupt);
}

void check_result_finite(const shear::CaseResult& r) {
  if (!all_finite(r.settle) || !all_finite(r.consolidation) || !all_finite(r.shear)) {
    throw shear::CaseFailure("non-finite values in the result series: the case diverged; lower numerics.time_step_s");
  }
}

CaseOutcome execute_case(std::uint64_t index, const std::string& case_id, const shear::CaseParameters& p) {
  CaseOutcome out;
  out.index = index;
  try {
    const auto interruptible = [](const shear::Progress&) {
      if (interrupt_flag().load()) throw CaseInterrupted();
    };
    const CaseSnapshots& snapshots = case_snapshots();
    if (snapshots.options.enabled) {
      store::SnapshotWriter writer(snapshots.folder, case_id);
      out.result = shear::run_shear_test(p, interruptible, writer.phase_hook(),
                                         writer.shear_watch(snapshots.options.every_m));
    } else {
      out.result = shear::run_shear_test(p, interruptible);
    }
    check_result_finite(out.result);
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
