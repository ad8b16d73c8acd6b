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
// window: the ratio's relative to its mean, the lid's in particle diameters. The ratio's
// fluctuation (stick-slip) is slow: neighbouring samples are correlated, and in a small
// cell one window holds only a few independent stretches, so its fitted change is known
// only to within a standard error. That error is the least-squares one corrected for the
// residuals' lag-1 autocorrelation rho (an AR(1) process: variance times (1+rho)/(1-rho)).
// A case is not steady when its ratio is shown to drift by more than kSteadyRatioDrift
// (|drift| >= kSteadyRatioDrift + kSteadyDriftZ * se, one-sided 95 %) or its lid moves by
// kSteadyLidDriftDp or more (docs/physics.md section 5.3 says why these).
struct SteadyCheck {
  double force_ratio_drift = 0;     // (fitted change across the window) / mean ratio
  double force_ratio_drift_se = 0;  // its standard error (AR(1)-corrected; NaN if unknown)
  double lid_drift_dp = 0;          // fitted lid rise across the window / d_p
  bool peak_at_end = false;         // the largest tau lies in the last 5 % of the displacement
  bool steady = false;
};
inline constexpr double kSteadyRatioDrift = 0.05;         // a drift shown to exceed this ...
inline constexpr double kSteadyDriftZ = 1.645;            // ... at one-sided 95 % (this many se above it) ...
inline constexpr double kSteadyLidDriftDp = 0.1;          // ... or a lid drift this large: not steady
inline constexpr double kMaxDriftAutocorrelation = 0.99;  // rho is capped here (a window of one slow swing)
SteadyCheck check_steady(const ShearCurve& curve, double particle_diameter_m);

// The inertial number I = gamma_dot d / sqrt(sigma / rho) (GDR MiDi 2004): below ~1e-3
// the flow is quasi-static, as in a lab tester; the DEM shears far faster.
double inertial_number(double shear_rate_1_s, double particle_diameter_m, double normal_stress_pa,
                       double density_kg_m3);

// The slope of the least-squares line through (x, y); 0 for fewer than two points.
double fitted_slope(std::span<const double> x, std::span<const double> y);

// That slope's standard error when the residuals are an AR(1) process: the least-squares
// error times sqrt((1 + rho) / (1 - rho)), rho the residuals' lag-1 autocorrelation
// (clamped to [0, kMaxDriftAutocorrelation]). NaN for fewer than four points. For a
// short window of a slow fluctuation it is low (the sample rho is biased low): by ~16 %
// on the DEM's 30 d_p cell, by ~1.8x for pure AR(1) noise of rho 0.9 over 75 samples. The
// steady check is then stricter than its nominal 95 %, not more lenient. (The textbook
// bias correction of rho, + (1 + 3 rho) / n, overshoots on the DEM's windows: their
// error then comes out 14 % high; docs/physics.md section 5.3.)
double fitted_slope_error(std::span<const double> x, std::span<const double> y);

// tau / sigma; NaN where sigma is 0 (no load: no ratio).
double stress_ratio(double tau_pa, double sigma_pa);
std::vector<double> stress_ratios(std::span<const double> tau_pa, std::span<const double> sigma_pa);

// sum(numerator) / sum(denominator) over the samples with lo <= x < hi (a window mean of
// a ratio, weighted as the forces are); NaN if the window is empty.
double window_ratio(std::span<const double> x, std::span<const double> numerator, std::span<const double> denominator,
                    double lo, double hi);

}  // namespace cofsweep::observe
