// The surrogate: a Gaussian process that interpolates noise-free data, whose variance is
// honest on functions drawn from its own prior, and that treats replicates as noise.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "fit/gaussian_process.h"
#include "fit/synthetic.h"

namespace cofsweep::fit {
namespace {

Eigen::MatrixXd row(const std::vector<double>& v) {
  Eigen::MatrixXd x(1, static_cast<Eigen::Index>(v.size()));
  for (std::size_t i = 0; i < v.size(); ++i) x(0, static_cast<Eigen::Index>(i)) = v[i];
  return x;
}

Eigen::MatrixXd linspace(double lo, double hi, int n) {
  Eigen::MatrixXd x(1, n);
  for (int i = 0; i < n; ++i) x(0, i) = lo + (hi - lo) * i / (n - 1);
  return x;
}

double smooth(double x) { return std::sin(2 * std::numbers::pi * x) + x; }

TEST(GaussianProcess, InterpolatesNoiseFreeData) {
  const Eigen::MatrixXd x = linspace(0, 1, 9);
  Eigen::VectorXd y(x.cols());
  for (Eigen::Index i = 0; i < x.cols(); ++i) y(i) = smooth(x(0, i));
  const GaussianProcess gp(x, y, Eigen::VectorXd::Zero(x.cols()), MeanFunction::linear);
  const auto at_data = gp.predict(x);
  for (Eigen::Index i = 0; i < x.cols(); ++i) {
    EXPECT_NEAR(at_data.mean(i), y(i), 1e-6);
    EXPECT_LT(at_data.variance(i), 1e-8);
  }
  const Eigen::MatrixXd between = linspace(0.03, 0.97, 40);
  const auto p = gp.predict(between);
  for (Eigen::Index i = 0; i < between.cols(); ++i) {
    const double error = std::abs(p.mean(i) - smooth(between(0, i)));
    EXPECT_LT(error, 0.02) << "at x = " << between(0, i);
    EXPECT_LT(error, 4 * std::sqrt(p.variance(i)) + 1e-6) << "at x = " << between(0, i);
  }
}

// Functions drawn from the prior (Matern 5/2, length 0.2, variance 1) observed with noise
// at 12 points: the predictive mean and variance are right if the squared errors at
// other points average to the variance. With the true hyperparameters the equations alone
// are tested; with fitted ones the fit too, and its lengths should come out near 0.2.
// 1000 functions (0.3 s): the mean of one function's z^2 over the 25 points scatters with
// sd 0.40 (known) and 0.67 (fitted, a long right tail: 28.6 the largest of 40000).
TEST(GaussianProcess, RecoversAFunctionsMeanAndVarianceOnItsOwnPrior) {
  const Eigen::MatrixXd all = linspace(0, 1, 12 + 25);
  Eigen::MatrixXd x(1, 12), test(1, 25);
  for (int i = 0, a = 0, b = 0; i < all.cols(); ++i) (i % 3 == 0 && a < 12 ? x(0, a++) : test(0, b++)) = all(0, i);
  // The prior covariance over all points, from the formula (R&W eq. 4.17).
  Eigen::MatrixXd k(all.cols(), all.cols());
  for (Eigen::Index a = 0; a < all.cols(); ++a)
    for (Eigen::Index b = 0; b < all.cols(); ++b) {
      const double r = std::abs(all(0, a) - all(0, b)) / 0.2;
      k(a, b) = (1 + std::sqrt(5.0) * r + 5.0 / 3.0 * r * r) * std::exp(-std::sqrt(5.0) * r);
    }
  const Eigen::LLT<Eigen::MatrixXd> prior((k + 1e-9 * Eigen::MatrixXd::Identity(all.cols(), all.cols())).eval());
  const double noise_sd = 0.05;
  synthetic::Random random(42);
  double z2_known = 0, z2_fitted = 0;
  std::vector<double> lengths;
  const int draws = 1000;
  for (int d = 0; d < draws; ++d) {
    Eigen::VectorXd u(all.cols());
    for (Eigen::Index i = 0; i < u.size(); ++i) u(i) = random.normal();
    const Eigen::VectorXd f = prior.matrixL() * u;
    Eigen::VectorXd y(12), f_test(25);
    for (int i = 0, a = 0, b = 0; i < all.cols(); ++i) {
      if (i % 3 == 0 && a < 12)
        y(a++) = f(i) + noise_sd * random.normal();
      else
        f_test(b++) = f(i);
    }
    const Eigen::VectorXd noise = Eigen::VectorXd::Constant(12, noise_sd * noise_sd);
    // The signal variance is of the standardised values: 1 / var(y) for variance 1.
    const double var_y = (y.array() - y.mean()).square().sum() / 11;
    const GaussianProcess known(x, y, noise, MeanFunction::constant, {Eigen::VectorXd::Constant(1, 0.2), 1.0 / var_y});
    const GaussianProcess fitted(x, y, noise, MeanFunction::constant);
    const auto pk = known.predict(test);
    const auto pf = fitted.predict(test);
    z2_known += ((pk.mean - f_test).array().square() / pk.variance.array()).mean();
    z2_fitted += ((pf.mean - f_test).array().square() / pf.variance.array()).mean();
    lengths.push_back(fitted.hyperparameters().length(0));
  }
  z2_known /= draws;
  z2_fitted /= draws;
  std::sort(lengths.begin(), lengths.end());
  std::printf("mean squared z: known hyperparameters %.3f, fitted %.3f; median fitted length %.3f (true 0.2)\n",
              z2_known, z2_fitted, lengths[draws / 2]);
  // Measured on 40000 functions (40 disjoint runs of this test's 1000, and 8000 resamples
  // of 1000): z2_known mean 1.000, sd 0.012-0.013 (over the former 200 functions sd 0.028:
  // the old tolerance 0.1 was 3.5 sd with a skewed tail, 10 of 20000 resamples outside);
  // bound at 0.06 = 4.7 sd: P_ff ~ 1e-5 (0 of 8000 resamples beyond +-0.047).
  EXPECT_NEAR(z2_known, 1.0, 0.06);
  // z2_fitted mean 1.111 (the fitted hyperparameters make the variance 11 % too small), sd
  // 0.019-0.022, skewed to the right (largest of 8000 resamples 1.20); the bound 1.3 lies
  // 8.8 sd away: P_ff < 1e-6 (over 200 functions: 19 of 20000 resamples above 1.3).
  EXPECT_NEAR(z2_fitted, 1.0, 0.3);
  // Median fitted length mean 0.196, sd 0.002 (0.187 .. 0.206 over 8000 resamples); the
  // bound 0.14 .. 0.26 lies 26 sd away: P_ff ~ 0.
  EXPECT_NEAR(lengths[draws / 2], 0.2, 0.06);
}

// Runs at 5 points with 1 to 6 replicates: the process of the site means with noise
// s^2 / n equals the one of all runs with noise s^2 (same hyperparameters), and it
// smooths the noisy means instead of interpolating them.
TEST(GaussianProcess, TreatsReplicatesAsNoise) {
  const std::vector<double> sites{0.1, 0.3, 0.5, 0.7, 0.9};
  const std::vector<int> runs{1, 6, 2, 4, 1};
  const double s = 0.05;
  synthetic::Random random(7);
  std::vector<double> all_x, all_y;
  Eigen::VectorXd mean(5), mean_noise(5);
  for (int i = 0; i < 5; ++i) {
    double sum = 0;
    for (int r = 0; r < runs[i]; ++r) {
      all_x.push_back(sites[i]);
      all_y.push_back(smooth(sites[i]) + s * random.normal());
      sum += all_y.back();
    }
    mean(i) = sum / runs[i];
    mean_noise(i) = s * s / runs[i];
  }
  const GaussianProcess of_means(row(sites), mean, mean_noise, MeanFunction::linear);
  const Eigen::VectorXd y = Eigen::Map<const Eigen::VectorXd>(all_y.data(), static_cast<Eigen::Index>(all_y.size()));
  // The same hyperparameters in the units of each process's standardisation.
  const double var_means = (mean.array() - mean.mean()).square().sum() / 4;
  const double var_runs = (y.array() - y.mean()).square().sum() / static_cast<double>(y.size() - 1);
  GpHyperparameters h = of_means.hyperparameters();
  h.signal_variance *= var_means / var_runs;
  const GaussianProcess of_runs(row(all_x), y, Eigen::VectorXd::Constant(y.size(), s * s), MeanFunction::linear, h);
  const Eigen::MatrixXd grid = linspace(0, 1, 21);
  const auto a = of_means.predict(grid), b = of_runs.predict(grid);
  for (Eigen::Index i = 0; i < grid.cols(); ++i) {
    EXPECT_NEAR(a.mean(i), b.mean(i), 1e-9);
    EXPECT_NEAR(a.variance(i), b.variance(i), 1e-9 * (1 + a.variance(i)));
  }
  const auto at_sites = of_means.predict(row(sites));
  // The noise is a draw: over 2000 seeds the variance at a site is 0.988 .. 0.998 of the
  // site's noise, far from both bounds (P_ff ~ 0).
  for (int i = 0; i < 5; ++i) {
    EXPECT_GT(at_sites.variance(i), 0.2 * mean_noise(i)) << "interpolates the noisy mean at " << sites[i];
    EXPECT_LT(at_sites.variance(i), mean_noise(i));
  }
}

// A proposal in flight changes the variance (not the mean) as if it had been run.
TEST(GaussianProcess, InputsInFlightReduceTheVarianceOnly) {
  const std::vector<double> sites{0.1, 0.4, 0.6, 0.9};
  Eigen::VectorXd y(4);
  for (int i = 0; i < 4; ++i) y(i) = smooth(sites[i]);
  const Eigen::VectorXd noise = Eigen::VectorXd::Constant(4, 1e-4);
  const GaussianProcess gp(row(sites), y, noise, MeanFunction::linear);
  const GaussianProcess more = gp.with_inputs(row({0.25, 0.25}), Eigen::Vector2d(1e-4, 1e-4));
  const Eigen::MatrixXd grid = linspace(0, 1, 11);
  const auto before = gp.predict(grid), after = more.predict(grid);
  for (Eigen::Index i = 0; i < grid.cols(); ++i) {
    EXPECT_NEAR(after.mean(i), before.mean(i), 1e-9);
    EXPECT_LE(after.variance(i), before.variance(i) + 1e-15);
  }
  EXPECT_LT(more.predict(row({0.25})).variance(0), 0.5 * gp.predict(row({0.25})).variance(0));
  // The same as a process built with the two runs (at the values believed), same hyperparameters.
  const double believed = gp.predict(row({0.25})).mean(0);
  Eigen::VectorXd y6(6), noise6 = Eigen::VectorXd::Constant(6, 1e-4);
  y6 << y, believed, believed;
  GpHyperparameters h = gp.hyperparameters();
  const double var4 = (y.array() - y.mean()).square().sum() / 3, var6 = (y6.array() - y6.mean()).square().sum() / 5;
  h.signal_variance *= var4 / var6;
  const GaussianProcess built(row({0.1, 0.4, 0.6, 0.9, 0.25, 0.25}), y6, noise6, MeanFunction::linear, h);
  const auto direct = built.predict(grid);
  for (Eigen::Index i = 0; i < grid.cols(); ++i) EXPECT_NEAR(direct.variance(i), after.variance(i), 1e-9);
}

// The fitted hyperparameters are a maximum of the restricted likelihood: moving any of
// them a little lowers it (this checks the gradient and the optimiser together, on data
// whose maximum lies inside the bounds).
TEST(GaussianProcess, FittedHyperparametersMaximiseTheRestrictedLikelihood) {
  constexpr int n = 30;
  Eigen::MatrixXd x(2, n);
  synthetic::Random random(3);
  Eigen::VectorXd y(n);
  for (int i = 0; i < n; ++i) {
    x(0, i) = (i + 0.5) / n;
    x(1, i) = std::fmod(0.618034 * i + 0.1, 1.0);
    y(i) = std::sin(9 * x(0, i)) * std::cos(7 * x(1, i)) + 0.01 * random.normal();
  }
  const Eigen::VectorXd noise = Eigen::VectorXd::Constant(n, 1e-4);
  const GaussianProcess gp(x, y, noise, MeanFunction::linear);
  const GpHyperparameters best = gp.hyperparameters();
  // The noise (sd 0.01 on values of order 1) is a draw: over 20000 seeds every move
  // lowers the likelihood by at least 0.0166 (the same to 3 digits for all), against the
  // tolerance 1e-6: P_ff ~ 0.
  std::printf("lengths %.3f %.3f, signal variance %.3f\n", best.length(0), best.length(1), best.signal_variance);
  for (int p = 0; p < 3; ++p)
    for (const double step : {-0.05, 0.05}) {
      GpHyperparameters h = best;
      if (p < 2)
        h.length(p) *= std::exp(step);
      else
        h.signal_variance *= std::exp(step);
      EXPECT_LE(GaussianProcess(x, y, noise, MeanFunction::linear, h).log_marginal_likelihood(),
                gp.log_marginal_likelihood() + 1e-6)
          << "hyperparameter " << p << " moved by " << step;
    }
}

TEST(GaussianProcess, RefusesTooFewPointsAndBadNoise) {
  EXPECT_THROW(GaussianProcess(row({0.2, 0.8}), Eigen::Vector2d(1, 2), Eigen::Vector2d(0, 0), MeanFunction::linear),
               std::invalid_argument);
  EXPECT_THROW(
      GaussianProcess(row({0.2, 0.5, 0.8}), Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(0, -1, 0), MeanFunction::linear),
      std::invalid_argument);
}

}  // namespace
}  // namespace cofsweep::fit
