#include "observe/calibration_targets.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "measured/measured_csv.h"
#include "observe/shear_curve.h"
#include "observe/statistics.h"
#include "observe/yield_locus.h"

namespace cofsweep::observe {

using measured::MeasuredData;
using measured::MeasuredSample;
using measured::MeasuredTest;

namespace {

constexpr std::size_t kBatches = 5;

struct Steady {
  double ratio = 0, sigma = 0, batch_variance = 0;
};

// The steady part of one preshear interval: its ratio of mean stresses, its mean normal
// stress, and the variance of that ratio by batch means.
Steady steady_of(const std::vector<MeasuredSample>& samples) {
  std::size_t from = samples.size() > kSteadyPreshearSamples ? samples.size() - kSteadyPreshearSamples : 0;
  if (std::isfinite(samples.front().displacement_m) && std::isfinite(samples.back().displacement_m)) {
    const double half = 0.5 * samples.back().displacement_m;
    from = 0;
    while (from < samples.size() && samples[from].displacement_m < half) ++from;
  }
  double tau = 0, sigma = 0;
  for (std::size_t k = from; k < samples.size(); ++k)
    tau += samples[k].shear_stress_pa, sigma += samples[k].normal_stress_pa;
  Steady s;
  s.ratio = tau / sigma;
  s.sigma = sigma / static_cast<double>(samples.size() - from);
  const std::size_t n = samples.size() - from;
  if (n >= 2 * kBatches) {
    std::vector<double> batches;
    for (std::size_t b = 0; b < kBatches; ++b) {
      double bt = 0, bs = 0;
      for (std::size_t k = from + b * n / kBatches; k < from + (b + 1) * n / kBatches; ++k) {
        bt += samples[k].shear_stress_pa;
        bs += samples[k].normal_stress_pa;
      }
      batches.push_back(bt / bs);
    }
    const double sd = sample_statistics(batches).sd;
    s.batch_variance = sd * sd / static_cast<double>(kBatches);
  }
  return s;
}

// The peak and the curve of a level's first preshear interval (LevelTarget).
void first_preshear_features(const std::vector<MeasuredSample>& samples, LevelTarget& t) {
  std::vector<double> tau, sigma, ratio, x;
  bool has_displacement = true;
  for (const auto& m : samples) {
    tau.push_back(m.shear_stress_pa);
    sigma.push_back(m.normal_stress_pa);
    ratio.push_back(m.shear_stress_pa / m.normal_stress_pa);
    x.push_back(m.displacement_m);
    has_displacement = has_displacement && std::isfinite(m.displacement_m);
  }
  const double noise = white_noise_variance(ratio);
  std::vector<double> lid;
  for (const auto& m : samples) {
    if (std::isfinite(m.lid_height_m)) lid.push_back(m.lid_height_m);
  }
  if (lid.size() == samples.size() && lid.size() >= 3) {
    t.dilation_m = lid.back() - lid.front();
    t.dilation_variance = 2 * std::max(white_noise_variance(lid), kLidHeightResolutionM * kLidHeightResolutionM);
  }
  t.preshear_peak_ratio = peak_ratio(tau, sigma);
  t.preshear_peak_variance = noise / static_cast<double>(peak_window(samples.size()));
  if (!has_displacement || !(x.back() > 0)) return;
  t.curve_edges_m = curve_bin_edges(x.back());
  t.curve_ratio = binned_ratios(x, tau, sigma, t.curve_edges_m);
  for (std::size_t k = 0; k + 1 < t.curve_edges_m.size(); ++k) {
    std::size_t in_bin = 0;
    for (const double d : x) in_bin += d >= t.curve_edges_m[k] && d < t.curve_edges_m[k + 1];
    t.curve_ratio_variance.push_back(in_bin > 0 ? noise / static_cast<double>(in_bin)
                                                : std::numeric_limits<double>::quiet_NaN());
  }
}

}  // namespace

std::size_t peak_window(std::size_t samples) {
  const auto w = static_cast<std::size_t>(std::lround(kPeakWindowFraction * static_cast<double>(samples)));
  return std::min(samples, std::max(kPeakWindowMin, w));
}

double peak_ratio(std::span<const double> numerator, std::span<const double> denominator) {
  const std::size_t n = std::min(numerator.size(), denominator.size());
  if (n == 0) return std::numeric_limits<double>::quiet_NaN();
  const std::size_t w = peak_window(n);
  double a = 0, b = 0, best = -std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < n; ++k) {
    a += numerator[k], b += denominator[k];
    if (k >= w) a -= numerator[k - w], b -= denominator[k - w];
    if (k + 1 >= w && b != 0) best = std::max(best, a / b);
  }
  return std::isfinite(best) ? best : std::numeric_limits<double>::quiet_NaN();
}

std::vector<double> curve_bin_edges(double last_displacement_m) {
  std::vector<double> edges;
  for (std::size_t k = 0; k <= kCurveBins; ++k) {
    edges.push_back(last_displacement_m * static_cast<double>(k) / static_cast<double>(kCurveBins));
  }
  edges.back() = last_displacement_m * (1 + 1e-9) + 1e-15;  // the last sample belongs to the last bin
  return edges;
}

std::vector<double> binned_ratios(std::span<const double> displacement_m, std::span<const double> numerator,
                                  std::span<const double> denominator, std::span<const double> edges) {
  std::vector<double> out;
  for (std::size_t k = 0; k + 1 < edges.size(); ++k) {
    out.push_back(window_ratio(displacement_m, numerator, denominator, edges[k], edges[k + 1]));
  }
  return out;
}

double white_noise_variance(std::span<const double> values) {
  if (values.size() < 3) return 0.0;
  double ss = 0;
  for (std::size_t k = 1; k + 1 < values.size(); ++k) ss += std::pow(values[k + 1] - 2 * values[k] + values[k - 1], 2);
  return ss / (6.0 * static_cast<double>(values.size() - 2));
}

static std::string format_sd(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

void set_single_reading_sd(LevelTarget& level, double relative_sd) {
  const std::string sd = format_sd(100 * relative_sd) + " % of tau/sigma";
  if (level.preshear_single_reading) {
    level.preshear_ratio_variance = std::pow(relative_sd * level.preshear_ratio, 2);
    level.preshear_noise = "one reading (an analysis report's point): the stated --measurement-sd, " + sd;
  }
  if (level.locus_residual_variance_pa2 < 0) {
    for (std::size_t k = 0; k < level.failure_ratio.size(); ++k) {
      level.failure_ratio_variance[k] = std::pow(relative_sd * level.failure_ratio[k], 2);
    }
  }
}

std::vector<LevelTarget> calibration_targets(const MeasuredData& data) {
  std::vector<LevelTarget> levels;
  std::vector<std::vector<Steady>> preshear;
  std::vector<std::vector<StressPoint>> failures;
  std::vector<std::size_t> preshear_samples;
  for (const MeasuredTest& run : data.tests) {
    if (run.samples.empty()) continue;
    if (levels.empty() || levels.back().test != run.id) {
      levels.push_back({.test = run.id});
      preshear.emplace_back();
      failures.emplace_back();
      preshear_samples.push_back(0);
    }
    if (run.phase == "preshear" || run.phase.empty()) {
      if (preshear.back().empty()) first_preshear_features(run.samples, levels.back());
      preshear_samples.back() += run.samples.size();
      preshear.back().push_back(steady_of(run.samples));
    } else {
      std::vector<StressPoint> points;
      for (const auto& m : run.samples) points.push_back({m.normal_stress_pa, m.shear_stress_pa});
      failures.back().push_back(failure_point(points));
    }
  }
  for (std::size_t l = 0; l < levels.size(); ++l) {
    LevelTarget& t = levels[l];
    if (const auto it = data.metadata.find("instrument_level_" + t.test); it != data.metadata.end()) {
      const std::string key = "rho_b_kg_m3=";
      const auto at = it->second.find(key);
      if (at != std::string::npos && (at == 0 || it->second[at - 1] == ' ')) {
        char* end = nullptr;
        const double rho = std::strtod(it->second.c_str() + at + key.size(), &end);
        if (end != it->second.c_str() + at + key.size() && std::isfinite(rho) && rho > 0) {
          t.bulk_density_kg_m3 = rho;
          t.bulk_density_variance = std::pow(kBulkDensityRelativeSd * rho, 2);
        }
      }
    }
    if (preshear[l].empty()) {
      throw std::invalid_argument("test " + t.test + " has no preshear interval: nothing to set sigma_pre from");
    }
    std::vector<double> ratios, sigmas;
    for (const auto& s : preshear[l]) ratios.push_back(s.ratio), sigmas.push_back(s.sigma);
    t.preshear_intervals = ratios.size();
    t.preshear_ratio = mean(ratios);
    t.sigma_pre_pa = mean(sigmas);
    if (ratios.size() >= 2) {
      const double sd = sample_statistics(ratios).sd;
      t.preshear_ratio_variance = sd * sd / static_cast<double>(ratios.size());
      t.preshear_noise = "the scatter of the mean over its " + std::to_string(ratios.size()) + " preshear intervals";
    } else {
      t.preshear_ratio_variance = preshear[l].front().batch_variance;
      if (t.preshear_ratio_variance > 0) t.preshear_noise = "batch means of its preshear interval";
    }
    t.preshear_single_reading = ratios.size() == 1 && preshear_samples[l] == 1;
    const double relative_variance = t.preshear_ratio_variance / (t.preshear_ratio * t.preshear_ratio);
    const auto& points = failures[l];
    double residual_variance = -1;
    if (points.size() >= 3) {
      // Residuals of the least-squares line tau = a + b sigma, n - 2 degrees of freedom.
      double ms = 0, mt = 0;
      for (const auto& p : points) ms += p.sigma_pa, mt += p.tau_pa;
      ms /= static_cast<double>(points.size());
      mt /= static_cast<double>(points.size());
      double sxy = 0, sxx = 0;
      for (const auto& p : points)
        sxy += (p.sigma_pa - ms) * (p.tau_pa - mt), sxx += (p.sigma_pa - ms) * (p.sigma_pa - ms);
      const double b = sxx > 0 ? sxy / sxx : 0.0;
      double ss = 0;
      for (const auto& p : points) ss += std::pow(p.tau_pa - (mt + b * (p.sigma_pa - ms)), 2);
      residual_variance = ss / static_cast<double>(points.size() - 2);
      t.locus_residual_variance_pa2 = residual_variance;
    }
    if (t.preshear_single_reading && residual_variance > 0) {
      t.preshear_ratio_variance = residual_variance / (t.sigma_pre_pa * t.sigma_pre_pa);
      t.preshear_noise = "one reading (an analysis report's point): the scatter of its " +
                         std::to_string(points.size()) + " yield points about the level's linear locus, " +
                         format_sd(std::sqrt(residual_variance)) + " Pa of tau";
    }
    for (const auto& p : points) {
      const double ratio = p.tau_pa / p.sigma_pa;
      t.failure_sigma_pa.push_back(p.sigma_pa);
      t.failure_ratio.push_back(ratio);
      t.failure_ratio_variance.push_back(residual_variance >= 0 ? residual_variance / (p.sigma_pa * p.sigma_pa)
                                                                : relative_variance * ratio * ratio);
    }
  }
  return levels;
}

}  // namespace cofsweep::observe
