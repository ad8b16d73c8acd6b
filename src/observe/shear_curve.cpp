#include "observe/shear_curve.h"

#include <algorithm>
#include <cmath>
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

double fitted_slope(std::span<const double> x, std::span<const double> y) {
  const std::size_t n = std::min(x.size(), y.size());
  if (n < 2) return 0.0;
  double mx = 0, my = 0;
  for (std::size_t k = 0; k < n; ++k) mx += x[k], my += y[k];
  mx /= static_cast<double>(n);
  my /= static_cast<double>(n);
  double sxy = 0, sxx = 0;
  for (std::size_t k = 0; k < n; ++k) {
    sxy += (x[k] - mx) * (y[k] - my);
    sxx += (x[k] - mx) * (x[k] - mx);
  }
  return sxx > 0 ? sxy / sxx : 0.0;
}

double fitted_slope_error(std::span<const double> x, std::span<const double> y) {
  const std::size_t n = std::min(x.size(), y.size());
  if (n < 4) return std::numeric_limits<double>::quiet_NaN();
  const double b = fitted_slope(x, y);
  double mx = 0, my = 0;
  for (std::size_t k = 0; k < n; ++k) mx += x[k], my += y[k];
  mx /= static_cast<double>(n);
  my /= static_cast<double>(n);
  double sxx = 0, ss = 0, lag = 0, previous = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double dx = x[k] - mx;
    const double residual = y[k] - my - b * dx;
    sxx += dx * dx;
    ss += residual * residual;
    if (k > 0) lag += residual * previous;
    previous = residual;
  }
  if (sxx <= 0) return std::numeric_limits<double>::quiet_NaN();
  const double rho = ss > 0 ? std::clamp(lag / ss, 0.0, kMaxDriftAutocorrelation) : 0.0;
  return std::sqrt(ss / static_cast<double>(n - 2) / sxx * (1 + rho) / (1 - rho));
}

SteadyCheck check_steady(const ShearCurve& c, double particle_diameter_m) {
  SteadyCheck s;
  const std::size_t from = steady_window_start(c.displacement_m);
  const std::size_t n = c.displacement_m.size();
  if (n < from + 2) return s;
  const auto x = c.displacement_m.subspan(from);
  const double width = x.back() - x.front();
  std::vector<double> ratio;
  for (std::size_t k = from; k < n; ++k) ratio.push_back(stress_ratio(c.shear_force_n[k], c.normal_force_n[k]));
  double mean_ratio = 0;
  for (double r : ratio) mean_ratio += r;
  mean_ratio /= static_cast<double>(ratio.size());
  s.force_ratio_drift = mean_ratio != 0 ? fitted_slope(x, ratio) * width / mean_ratio : 0.0;
  s.force_ratio_drift_se = mean_ratio != 0 ? fitted_slope_error(x, ratio) * width / std::abs(mean_ratio)
                                           : std::numeric_limits<double>::quiet_NaN();
  if (!c.lid_position_m.empty())
    s.lid_drift_dp = fitted_slope(x, c.lid_position_m.subspan(from)) * width / particle_diameter_m;
  if (!c.shear_stress_pa.empty()) {
    const auto peak = std::max_element(c.shear_stress_pa.begin(), c.shear_stress_pa.end()) - c.shear_stress_pa.begin();
    s.peak_at_end = c.displacement_m[static_cast<std::size_t>(peak)] >= 0.95 * c.displacement_m.back();
  }
  // An unknown error (a window of three samples) counts as none: the drift itself decides.
  const double se = std::isfinite(s.force_ratio_drift_se) ? s.force_ratio_drift_se : 0.0;
  s.steady = std::abs(s.force_ratio_drift) < kSteadyRatioDrift + kSteadyDriftZ * se &&
             std::abs(s.lid_drift_dp) < kSteadyLidDriftDp;
  return s;
}

double inertial_number(double shear_rate_1_s, double particle_diameter_m, double normal_stress_pa,
                       double density_kg_m3) {
  return shear_rate_1_s * particle_diameter_m / std::sqrt(normal_stress_pa / density_kg_m3);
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
