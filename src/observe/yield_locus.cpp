#include "observe/yield_locus.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "measured/measured_csv.h"

namespace cofsweep::observe {

using measured::MeasuredData;
using measured::MeasuredSample;
using measured::MeasuredTest;
namespace {

constexpr double kDegPerRad = 180.0 / std::numbers::pi;

struct Line {
  double slope = 0.0;      // tan(phi_lin)
  double intercept = 0.0;  // c
};

// Ordinary least squares of tau on sigma (the instrument's "Regression type: Linear").
std::optional<Line> least_squares(const std::vector<StressPoint>& points) {
  if (points.size() < 2) return std::nullopt;
  double mean_sigma = 0.0, mean_tau = 0.0;
  for (const StressPoint& p : points) {
    mean_sigma += p.sigma_pa;
    mean_tau += p.tau_pa;
  }
  const double n = static_cast<double>(points.size());
  mean_sigma /= n;
  mean_tau /= n;
  double sxx = 0.0, sxy = 0.0;
  for (const StressPoint& p : points) {
    sxx += (p.sigma_pa - mean_sigma) * (p.sigma_pa - mean_sigma);
    sxy += (p.sigma_pa - mean_sigma) * (p.tau_pa - mean_tau);
  }
  if (!(sxx > 0.0)) return std::nullopt;  // all at one normal stress: no slope
  const double slope = sxy / sxx;
  return Line{slope, mean_tau - slope * mean_sigma};
}

struct MohrCircle {
  double centre_pa = 0.0;
  double radius_pa = 0.0;
  bool at_preshear_sigma = false;
};

// The Mohr circle of steady state flow: through the preshear point and tangent to the
// locus tau = c + sigma tan(phi) (Schulze 2021, ch. 3). Its centre p on the sigma
// axis is at distance R = c cos(phi) + p sin(phi) from the locus, so
//   (sigma_pre - p)^2 + tau_pre^2 = (c cos(phi) + p sin(phi))^2,
// a quadratic in p with two roots: the smaller circle is the one the instrument takes.
// A preshear point above the locus has no such circle; then the circle tangent to the
// locus at sigma = sigma_pre, as the instrument reports it.
MohrCircle steady_flow_circle(const StressPoint& pre, double phi_rad, double c_pa) {
  const double s = std::sin(phi_rad), k = std::cos(phi_rad);
  const double tau_locus_pa = c_pa + pre.sigma_pa * std::tan(phi_rad);
  if (pre.tau_pa <= tau_locus_pa) {
    // k^2 p^2 - b p + q = 0 with b = 2 sigma_pre + 2 c s k and q = sigma_pre^2 + tau_pre^2 - c^2 k^2.
    const double b = 2.0 * pre.sigma_pa + 2.0 * c_pa * s * k;
    const double q = pre.sigma_pa * pre.sigma_pa + pre.tau_pa * pre.tau_pa - c_pa * c_pa * k * k;
    const double discriminant = std::max(0.0, b * b - 4.0 * k * k * q);  // >= 0 below the locus; guard rounding
    // The smaller root, written so that it does not cancel when q is small.
    const double centre_pa = 2.0 * q / (b + std::sqrt(discriminant));
    return {centre_pa, c_pa * k + centre_pa * s, false};
  }
  // The normal to the locus at (sigma_pre, tau_locus) meets the sigma axis at the centre.
  return {pre.sigma_pa + tau_locus_pa * std::tan(phi_rad), tau_locus_pa / k, true};
}

}  // namespace

YieldLocus evaluate_yield_locus(const std::optional<StressPoint>& preshear, const std::vector<StressPoint>& points) {
  YieldLocus locus;
  locus.preshear = preshear;
  locus.points = points;
  if (preshear && preshear->sigma_pa > 0.0) {
    locus.phi_sf_deg = std::atan(preshear->tau_pa / preshear->sigma_pa) * kDegPerRad;
  }
  const std::optional<Line> fit = least_squares(points);
  if (!fit) return locus;
  const double phi_rad = std::atan(fit->slope);
  locus.phi_lin_deg = phi_rad * kDegPerRad;
  // A negative intercept is no cohesion: c = 0 with the fitted slope kept.
  locus.intercept_clamped = fit->intercept < 0.0;
  const double c_pa = std::max(0.0, fit->intercept);
  locus.cohesion_pa = c_pa;
  if (!(fit->slope > 0.0)) return locus;  // a flat or falling locus has no Mohr construction
  // sigma_t = -c / tan(phi_lin) (0, not -0, without cohesion).
  locus.tensile_strength_pa = c_pa > 0.0 ? -c_pa / fit->slope : 0.0;
  // Mohr circle through the origin tangent to the locus (Schulze 2021, ch. 3).
  locus.sigma_c_pa = 2.0 * c_pa * (1.0 + std::sin(phi_rad)) / std::cos(phi_rad);
  if (!preshear || !(preshear->sigma_pa > 0.0)) return locus;

  const MohrCircle circle = steady_flow_circle(*preshear, phi_rad, c_pa);
  locus.circle_at_preshear_sigma = circle.at_preshear_sigma;
  locus.sigma_1_pa = circle.centre_pa + circle.radius_pa;
  // phi_e: the line through the origin tangent to the circle, sin(phi_e) = R / p (Schulze
  // 2021, ch. 3); it needs sigma_2 = p - R >= 0, otherwise the instrument gives none.
  if (circle.centre_pa - circle.radius_pa >= 0.0 && circle.centre_pa > 0.0) {
    locus.phi_e_deg = std::asin(circle.radius_pa / circle.centre_pa) * kDegPerRad;
  }
  if (c_pa > 0.0) locus.ff_c = *locus.sigma_1_pa / *locus.sigma_c_pa;
  return locus;
}

YieldLocus yield_locus_from_intervals(const std::vector<std::vector<StressPoint>>& preshear_intervals,
                                      const std::vector<std::vector<StressPoint>>& shear_intervals,
                                      std::size_t steady_samples) {
  std::optional<StressPoint> preshear;
  std::size_t count = 0;
  StressPoint sum;
  for (const auto& interval : preshear_intervals) {
    if (interval.empty()) continue;
    const StressPoint steady = steady_preshear_point(interval, steady_samples);
    sum.sigma_pa += steady.sigma_pa;
    sum.tau_pa += steady.tau_pa;
    ++count;
  }
  if (count > 0) {
    preshear = StressPoint{sum.sigma_pa / static_cast<double>(count), sum.tau_pa / static_cast<double>(count)};
  }
  std::vector<StressPoint> points;
  for (const auto& interval : shear_intervals) {
    if (!interval.empty()) points.push_back(failure_point(interval));
  }
  return evaluate_yield_locus(preshear, points);
}

std::vector<LevelLocus> yield_loci(const MeasuredData& data, std::size_t steady_samples) {
  struct Level {
    std::string test;
    std::vector<std::vector<StressPoint>> preshear, shear;
  };
  std::vector<Level> levels;
  for (const MeasuredTest& run : data.tests) {
    if (levels.empty() || levels.back().test != run.id) levels.push_back({run.id, {}, {}});
    std::vector<StressPoint> samples;
    samples.reserve(run.samples.size());
    for (const MeasuredSample& m : run.samples) samples.push_back({m.normal_stress_pa, m.shear_stress_pa});
    (run.phase == "preshear" ? levels.back().preshear : levels.back().shear).push_back(std::move(samples));
  }
  std::vector<LevelLocus> loci;
  loci.reserve(levels.size());
  for (const Level& level : levels) {
    loci.push_back({level.test, yield_locus_from_intervals(level.preshear, level.shear, steady_samples)});
  }
  return loci;
}

}  // namespace cofsweep::observe
