// Observables of a shear curve (simulated or measured): the steady window, the steady
// and peak values, tau/sigma. One definition each, used by the shear protocol's result
// scalars, the summary, the plots and the validation.
#pragma once

#include <cstddef>
#include <span>
#include <vector>

namespace cofsweep::observe {

// The samples of one shear phase, in displacement order. Series that a source does not
// have are empty (a measured curve has no forces).
struct ShearCurve {
  std::span<const double> displacement_m;
  std::span<const double> shear_stress_pa;   // tau
  std::span<const double> normal_stress_pa;  // sigma
  std::span<const double> shear_force_n;
  std::span<const double> normal_force_n;
  std::span<const double> lid_position_m;
};

// The steady window is the second half of the displacement: its first sample is the
// first at or past half the last displacement.
std::size_t steady_window_start(std::span<const double> displacement_m);

struct SteadyState {
  double tau_peak_pa = 0;         // largest tau of the whole curve
  double tau_steady_pa = 0;       // mean tau over the steady window
  double sigma_steady_pa = 0;     // mean sigma over the steady window
  double force_ratio_steady = 0;  // mean shear force / mean normal force over the window (no area correction)
  double lid_rise_m = 0;          // lid position at the end - at the start
};
SteadyState steady_state(const ShearCurve& curve);

// Is the steady window steady? A line fitted (least squares) over the window to the
// per-sample force ratio F_s/F_n and to the lid position; their changes across the
// window: the ratio's relative to its mean, the lid's in particle diameters. Steady when
// both stay within the thresholds (docs/physics.md section 5.3 says why these).
struct SteadyCheck {
  double force_ratio_drift = 0;  // (fitted change across the window) / mean ratio
  double lid_drift_dp = 0;       // fitted lid rise across the window / d_p
  bool peak_at_end = false;      // the largest tau lies in the last 5 % of the displacement
  bool steady = false;
};
inline constexpr double kSteadyRatioDrift = 0.05;  // |force_ratio_drift| below this ...
inline constexpr double kSteadyLidDriftDp = 0.1;   // ... and |lid_drift_dp| below this: steady
SteadyCheck check_steady(const ShearCurve& curve, double particle_diameter_m);

// The inertial number I = gamma_dot d / sqrt(sigma / rho) (GDR MiDi 2004): below ~1e-3
// the flow is quasi-static, as in a lab tester; the DEM shears far faster.
double inertial_number(double shear_rate_1_s, double particle_diameter_m, double normal_stress_pa,
                       double density_kg_m3);

// The slope of the least-squares line through (x, y); 0 for fewer than two points.
double fitted_slope(std::span<const double> x, std::span<const double> y);

// tau / sigma; NaN where sigma is 0 (no load: no ratio).
double stress_ratio(double tau_pa, double sigma_pa);
std::vector<double> stress_ratios(std::span<const double> tau_pa, std::span<const double> sigma_pa);

// sum(numerator) / sum(denominator) over the samples with lo <= x < hi (a window mean of
// a ratio, weighted as the forces are); NaN if the window is empty.
double window_ratio(std::span<const double> x, std::span<const double> numerator, std::span<const double> denominator,
                    double lo, double hi);

}  // namespace cofsweep::observe
