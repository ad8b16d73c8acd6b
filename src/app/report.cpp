#include "app/report.h"

#include "observe/shear_curve.h"

#include <cstdio>
#include <iostream>
#include <sys/resource.h>
#include <unistd.h>

namespace cofsweep::app {

void ProgressPrinter::update(const shear::Progress& p) {
  if (quiet_) return;
  const auto now = std::chrono::steady_clock::now();
  if (printed_ && now - last_ < std::chrono::seconds(2)) return;
  last_ = now;
  printed_ = true;
  char line[200];
  std::snprintf(line, sizeof line, "%s: %-11s %5.1f %%  t = %.4f s  sigma = %7.1f Pa  tau = %7.1f Pa", label_.c_str(),
                p.phase, 100.0 * std::min(1.0, p.phase_fraction), p.time_s, p.sigma_pa, p.tau_pa);
  std::cerr << line << (isatty(2) ? "\r" : "\n") << std::flush;
}

void ProgressPrinter::finish() {
  if (!quiet_ && printed_ && isatty(2)) std::cerr << "\n";
}

void print_case_report(std::ostream& out, const std::string& case_id, const shear::CaseResult& r) {
  char buf[400];
  std::snprintf(buf, sizeof buf,
                "case %s: %llu particles, %llu steps (dt %.3g s = %.2f of the Rayleigh time), %.1f s wall\n"
                "  tau_peak %.1f Pa  tau_steady %.1f Pa  sigma_steady %.1f Pa  tau/sigma %.4f  force ratio %.4f\n"
                "  lid force jitter %.2f %% of the set point (largest step-to-step change, steady half)\n"
                "  speed: settle %.1f  consolidate %.1f  shear %.1f ns per particle-step\n",
                case_id.c_str(), static_cast<unsigned long long>(r.n_particles),
                static_cast<unsigned long long>(r.steps), r.time_step_s, r.time_step_s / r.rayleigh_time_s, r.wall_s,
                r.tau_peak_pa, r.tau_steady_pa, r.sigma_steady_pa,
                observe::stress_ratio(r.tau_steady_pa, r.sigma_steady_pa), r.force_ratio_steady,
                100.0 * r.lid_force_jitter,
                r.settle_timing.ns_per_particle_step(), r.consolidation_timing.ns_per_particle_step(),
                r.shear_timing.ns_per_particle_step());
  out << buf;
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  const double peak_mb = static_cast<double>(usage.ru_maxrss) / 1024.0;  // KiB on Linux
  std::snprintf(buf, sizeof buf, "  memory: peak RSS %.1f MB (%.0f bytes per particle)\n", peak_mb,
                r.n_particles ? peak_mb * 1048576.0 / static_cast<double>(r.n_particles) : 0.0);
  out << buf;
  std::snprintf(buf, sizeof buf,
                "  steady state: %s (force ratio drift %+.1f +- %.1f %%, lid drift %+.2f d_p across the second half; "
                "not steady where the drift is shown beyond %.0f %% or the lid moves %.2f d_p)%s\n"
                "  inertial number %.2g (shear band %.0f d_p; quasi-static below ~1e-3)\n",
                r.steady ? "yes" : "NO", 100.0 * r.force_ratio_drift, 100.0 * r.force_ratio_drift_se, r.lid_drift_dp,
                100.0 * observe::kSteadyRatioDrift, observe::kSteadyLidDriftDp,
                r.peak_at_end ? "; the peak is at the end of the shear" : "", r.inertial_number,
                shear::kShearBandWidthDp);
  out << buf;
  for (const auto& y : r.yield_points) {
    std::snprintf(buf, sizeof buf, "  shear to failure at %.0f Pa: tau_y %.1f Pa at sigma %.1f Pa (F_s/F_n %.4f)%s\n",
                  y.sigma_set_pa, y.tau_pa, y.sigma_pa, y.force_ratio, y.peak_passed ? "" : ", peak not passed");
    out << buf;
  }
  if (!r.settled) out << "  note: the bed did not reach the settle energy criterion within settle.max_time_s\n";
}

}  // namespace cofsweep::app
