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

// tau / sigma; NaN where sigma is 0 (no load: no ratio).
double stress_ratio(double tau_pa, double sigma_pa);
std::vector<double> stress_ratios(std::span<const double> tau_pa, std::span<const double> sigma_pa);

// sum(numerator) / sum(denominator) over the samples with lo <= x < hi (a window mean of
// a ratio, weighted as the forces are); NaN if the window is empty.
double window_ratio(std::span<const double> x, std::span<const double> numerator, std::span<const double> denominator,
                    double lo, double hi);

}  // namespace cofsweep::observe
