// The yield locus of one preshear level as shear testers evaluate it (Schulze, Powders
// and Bulk Solids, 2nd ed. 2021, ch. 3; ASTM D6773), with the conventions that
// reproduce the Anton Paar RheoCompass "Yield locus function" (docs/measured-data.md).
// Pure functions on stresses: no I/O, usable on measured and simulated samples alike.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "measured/stress_point.h"

namespace cofsweep::measured {
struct MeasuredData;
}

namespace cofsweep::observe {

// The reading type and the interval conventions are the measured data's.
using measured::failure_point;
using measured::kSteadyPreshearSamples;
using measured::steady_preshear_point;
using measured::StressPoint;

// One preshear level. Empty optionals are undefined values (JSON null).
struct YieldLocus {
  std::optional<StressPoint> preshear;        // (sigma_pre, tau_pre); none without a preshear
  std::vector<StressPoint> points;            // shear-to-failure points (sigma_S, tau_y), in the given order
  std::optional<double> phi_lin_deg;          // slope angle of the linearized yield locus
  std::optional<double> cohesion_pa;          // its intercept c, >= 0
  std::optional<double> tensile_strength_pa;  // sigma_t = -c / tan(phi_lin), <= 0 as the instrument reports it
  std::optional<double> sigma_c_pa;           // unconfined yield strength
  std::optional<double> sigma_1_pa;           // major principal stress at steady state flow
  std::optional<double> ff_c;                 // sigma_1 / sigma_c; none when c = 0 (free flowing)
  std::optional<double> phi_e_deg;            // effective angle of internal friction
  std::optional<double> phi_sf_deg;           // atan(tau_pre / sigma_pre)
  bool intercept_clamped = false;             // the fit's intercept was negative and is reported as 0
  bool circle_at_preshear_sigma = false;      // no circle through the preshear point: the fallback applies
};

// The evaluation of one level from its preshear point (if any) and its shear-to-failure
// points (fewer than two distinct normal stresses: no locus).
YieldLocus evaluate_yield_locus(const std::optional<StressPoint>& preshear, const std::vector<StressPoint>& points);

// One level from its raw samples: the preshear point is the mean of the intervals'
// steady points (the instrument's one preshear point for several preshear intervals of a
// level), each shear-to-failure interval gives one point. Empty intervals are ignored.
YieldLocus yield_locus_from_intervals(const std::vector<std::vector<StressPoint>>& preshear_intervals,
                                      const std::vector<std::vector<StressPoint>>& shear_intervals,
                                      std::size_t steady_samples = kSteadyPreshearSamples);

struct LevelLocus {
  std::string test;  // the measured file's test id
  YieldLocus locus;
};

// Every test of a measured file is one level, in file order: its `preshear` runs are the
// preshear intervals, its `shear` runs (and runs without a phase) the shear-to-failure
// intervals.
std::vector<LevelLocus> yield_loci(const measured::MeasuredData& data,
                                   std::size_t steady_samples = kSteadyPreshearSamples);

}  // namespace cofsweep::observe
