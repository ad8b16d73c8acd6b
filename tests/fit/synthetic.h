// Synthetic stand-ins for the DEM, for the calibration's tests and bench/bench_fit.cpp:
// known feature functions f(theta), Gaussian seed scatter of a known sd, a "measured"
// sample that is itself one realisation plus measurement noise of known variance.
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <numbers>
#include <random>
#include <vector>

#include "fit/calibration.h"
#include "fit/posterior.h"

namespace cofsweep::fit::synthetic {

// The steady tau/sigma of the stand-in: 0.35 + 0.9 (1 - exp(-mu / 0.25)); its slope is
// 3.6 at mu = 0 and falls below 0.5 beyond mu = 0.25 ln 7.2 = 0.49.
inline double stress_ratio(double mu) { return 0.35 + 0.9 * (1 - std::exp(-mu / 0.25)); }
inline double stress_ratio_slope(double mu) { return 3.6 * std::exp(-mu / 0.25); }
inline double mu_where_slope_is(double slope) { return 0.25 * std::log(3.6 / slope); }

struct Model {
  std::vector<Parameter> parameters;
  std::function<std::vector<double>(const std::vector<double>&)> f;  // the true features
  std::vector<double> seed_sd;         // per feature, of one run (and of the measured sample)
  std::vector<double> measurement_sd;  // per feature
  double seed_correlation = 0;         // between the features' seed noise (equicorrelated)
  bool proportional = false;           // seed sd relative to f (then seed_sd is a coefficient of variation)
};

// mu in [0, 1]; K features tau/sigma at "stresses" with small multiplicative differences.
inline Model one_parameter(double seed_sd, double measurement_sd, std::vector<double> factors = {0.97, 1.0, 1.03}) {
  Model m;
  m.parameters = {{.name = "mu", .lo = 0, .hi = 1}};
  m.f = [factors](const std::vector<double>& t) {
    std::vector<double> y;
    for (const double c : factors) y.push_back(c * stress_ratio(t[0]));
    return y;
  };
  m.seed_sd.assign(factors.size(), seed_sd);
  m.measurement_sd.assign(factors.size(), measurement_sd);
  return m;
}

// mu in [0, 1] and mu_r in [0, 0.3]: tau/sigma = g(mu) + 0.8 mu_r at two stresses, and a
// dilation feature 0.3 + 0.6 mu_r - 0.1 mu that breaks the degeneracy of g(mu) + 0.8 mu_r.
inline Model two_parameters(double seed_sd, double measurement_sd) {
  Model m;
  m.parameters = {{.name = "mu", .lo = 0, .hi = 1}, {.name = "mu_r", .lo = 0, .hi = 0.3}};
  m.f = [](const std::vector<double>& t) {
    const double g = stress_ratio(t[0]);
    return std::vector<double>{g + 0.8 * t[1], 1.03 * g + 0.8 * t[1], 0.3 + 0.6 * t[1] - 0.1 * t[0]};
  };
  m.seed_sd.assign(3, seed_sd);
  m.measurement_sd.assign(3, measurement_sd);
  return m;
}

// Portable deviates: std::mt19937_64 is the same everywhere, the standard's
// distributions are not. Normal by Box-Muller.
class Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }  // [0, 1)
  double normal() {
    const double u1 = 1 - uniform(), u2 = uniform();
    return std::sqrt(-2 * std::log(u1)) * std::cos(2 * std::numbers::pi * u2);
  }

 private:
  std::mt19937_64 engine_;
};

// Seed noise of one realisation: equicorrelated with correlation rho.
inline std::vector<double> seed_noise(const Model& m, const std::vector<double>& f, Random& random) {
  const double common = random.normal();
  std::vector<double> e;
  for (std::size_t k = 0; k < f.size(); ++k) {
    const double z = std::sqrt(m.seed_correlation) * common + std::sqrt(1 - m.seed_correlation) * random.normal();
    e.push_back(z * m.seed_sd[k] * (m.proportional ? std::abs(f[k]) : 1.0));
  }
  return e;
}

struct Draw {
  std::vector<double> truth;
  Measured measured;
  Result result;
};

// The measured sample at `truth`: one realisation plus measurement noise (scaled by
// noise_factor, with the variance told accordingly).
inline Measured measure(const Model& m, const std::vector<double>& truth, Random& random, double noise_factor = 1) {
  const std::vector<double> f = m.f(truth);
  const std::vector<double> e = seed_noise(m, f, random);
  Measured out;
  for (std::size_t k = 0; k < f.size(); ++k) {
    const double sd = noise_factor * m.measurement_sd[k];
    out.value.push_back(f[k] + e[k] + sd * random.normal());
    out.variance.push_back(sd * sd);
  }
  return out;
}

// One calibration against `measured`: `workers` simulations in flight, the results told
// in reverse order of their proposal (the calibration must not care).
inline Result calibrate(const Model& m, const Measured& measured, std::uint64_t seed, Options options = {},
                        std::size_t workers = 1) {
  Random random(seed * 7919 + 17);
  Calibration cal(m.parameters, measured, options);
  while (!cal.done()) {
    const auto batch = cal.propose(workers);
    if (batch.empty()) break;
    for (auto it = batch.rbegin(); it != batch.rend(); ++it) {
      std::vector<double> y = m.f(*it);
      const std::vector<double> e = seed_noise(m, y, random);
      for (std::size_t k = 0; k < y.size(); ++k) y[k] += e[k];
      cal.tell(*it, {y});
    }
  }
  return cal.result();
}

inline Draw draw(const Model& m, const std::vector<double>& truth, std::uint64_t seed, Options options = {},
                 std::size_t workers = 1, double noise_factor = 1) {
  Random random(seed);
  Draw d{truth, measure(m, truth, random, noise_factor), {}};
  d.result = calibrate(m, d.measured, seed, options, workers);
  return d;
}

inline bool covered(const Draw& d, std::size_t j) {
  return d.result.parameters[j].ci_low <= d.truth[j] && d.truth[j] <= d.result.parameters[j].ci_high;
}

// The exact posterior of the stand-in, from the true f and the true seed and measurement
// variances (normal likelihood, flat prior, linear parameters only): what a calibration
// with unlimited simulations would give. Per parameter: (ci_low, ci_high) at `confidence`.
inline std::vector<std::pair<double, double>> exact_interval(const Model& m, const Measured& measured,
                                                             double confidence = 0.9, std::size_t points = 0) {
  const std::size_t d = m.parameters.size();
  if (points == 0) points = d == 1 ? 2000 : 200;
  const UnitGrid grid(std::vector<std::size_t>(d, points));
  const Eigen::MatrixXd x = grid.centres();
  const auto k = static_cast<Eigen::Index>(measured.value.size());
  FeatureLikelihood likelihood(k, 1e300);
  Eigen::VectorXd log_density(x.cols()), residual(k);
  Eigen::MatrixXd cov(k, k);
  std::vector<double> theta(d);
  for (Eigen::Index c = 0; c < x.cols(); ++c) {
    for (std::size_t j = 0; j < d; ++j) {
      const Parameter& q = m.parameters[j];
      theta[j] = q.lo + x(static_cast<Eigen::Index>(j), c) * (q.hi - q.lo);
    }
    const std::vector<double> f = m.f(theta);
    for (Eigen::Index a = 0; a < k; ++a) {
      const auto ua = static_cast<std::size_t>(a);
      residual(a) = measured.value[ua] - f[ua];
      for (Eigen::Index b = 0; b < k; ++b) {
        const auto ub = static_cast<std::size_t>(b);
        const double sa = m.seed_sd[ua] * (m.proportional ? std::abs(f[ua]) : 1.0);
        const double sb = m.seed_sd[ub] * (m.proportional ? std::abs(f[ub]) : 1.0);
        cov(a, b) = (a == b ? sa * sa + measured.variance[ua] : m.seed_correlation * sa * sb);
      }
    }
    log_density(c) = likelihood(residual, cov);
  }
  const GridPosterior posterior(grid, log_density);
  std::vector<std::pair<double, double>> out;
  for (std::size_t j = 0; j < d; ++j) {
    const Parameter& q = m.parameters[j];
    const GridPosterior::Interval interval = posterior.interval(j, confidence);  // as the calibration reports it
    out.emplace_back(q.lo + interval.low * (q.hi - q.lo), q.lo + interval.high * (q.hi - q.lo));
  }
  return out;
}

}  // namespace cofsweep::fit::synthetic
