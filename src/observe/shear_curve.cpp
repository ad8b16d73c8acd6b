#include "observe/shear_curve.h"

#include <algorithm>
#include <limits>

namespace cofsweep::observe {

namespace {
double mean_from(std::span<const double> v, std::size_t from) {
  double sum = 0;
  for (std::size_t k = from; k < v.size(); ++k) sum += v[k];
  return v.size() > from ? sum / static_cast<double>(v.size() - from) : 0.0;
}
}  // namespace

std::size_t steady_window_start(std::span<const double> displacement_m) {
  if (displacement_m.empty()) return 0;
  const double half = 0.5 * displacement_m.back();
  std::size_t from = 0;
  while (from < displacement_m.size() && displacement_m[from] < half) ++from;
  return from;
}

SteadyState steady_state(const ShearCurve& c) {
  SteadyState s;
  const std::size_t from = steady_window_start(c.displacement_m);
  if (!c.shear_stress_pa.empty()) s.tau_peak_pa = *std::max_element(c.shear_stress_pa.begin(), c.shear_stress_pa.end());
  s.tau_steady_pa = mean_from(c.shear_stress_pa, from);
  s.sigma_steady_pa = mean_from(c.normal_stress_pa, from);
  const double f_normal = mean_from(c.normal_force_n, from);
  s.force_ratio_steady = f_normal != 0 ? mean_from(c.shear_force_n, from) / f_normal : 0.0;
  if (!c.lid_position_m.empty()) s.lid_rise_m = c.lid_position_m.back() - c.lid_position_m.front();
  return s;
}

double stress_ratio(double tau_pa, double sigma_pa) {
  return sigma_pa != 0 ? tau_pa / sigma_pa : std::numeric_limits<double>::quiet_NaN();
}

std::vector<double> stress_ratios(std::span<const double> tau_pa, std::span<const double> sigma_pa) {
  std::vector<double> r(std::min(tau_pa.size(), sigma_pa.size()));
  for (std::size_t k = 0; k < r.size(); ++k) r[k] = stress_ratio(tau_pa[k], sigma_pa[k]);
  return r;
}

double window_ratio(std::span<const double> x, std::span<const double> numerator, std::span<const double> denominator,
                    double lo, double hi) {
  double a = 0, b = 0;
  bool any = false;
  for (std::size_t k = 0; k < x.size(); ++k) {
    if (x[k] < lo || x[k] >= hi) continue;
    a += numerator[k];
    b += denominator[k];
    any = true;
  }
  return any ? a / b : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace cofsweep::observe
