// The posterior on its grid against analytic posteriors: a linear model with Gaussian
// (and Student-t) noise, directly and through the whole calibration.
#include <gtest/gtest.h>

#include <cmath>

#include "fit/calibration.h"
#include "fit/distributions.h"
#include "fit/posterior.h"
#include "fit/synthetic.h"

namespace cofsweep::fit {
namespace {

// f(theta) = a + b theta with two correlated features; measured m ~ N(f(theta), C). With a
// flat prior the posterior is normal: precision b^T C^-1 b, mean b^T C^-1 (m - a) / that.
TEST(GridPosterior, LinearGaussianIntervalIsTheAnalyticOne) {
  const Eigen::Vector2d a(0.3, 0.5), b(0.8, -0.4), m(0.72, 0.31);
  Eigen::Matrix2d c;
  c << 4e-4, 1e-4, 1e-4, 9e-4;
  const UnitGrid grid({2000});
  const Eigen::MatrixXd x = grid.centres();
  FeatureLikelihood likelihood(2, 1e300);
  Eigen::VectorXd log_density(x.cols());
  for (Eigen::Index i = 0; i < x.cols(); ++i) log_density(i) = likelihood(m - a - b * x(0, i), c);
  const GridPosterior posterior(grid, log_density);
  const double precision = b.dot(c.ldlt().solve(b));
  const double mean = b.dot(c.ldlt().solve(m - a)) / precision, sd = 1 / std::sqrt(precision);
  const double z = normal_quantile(0.95), half = z * sd;
  ASSERT_GT(mean - 6 * sd, 0.0);
  ASSERT_LT(mean + 6 * sd, 1.0);
  EXPECT_NEAR(posterior.quantile(0, 0.05), mean - half, 0.01 * half);
  EXPECT_NEAR(posterior.quantile(0, 0.95), mean + half, 0.01 * half);
  EXPECT_NEAR(posterior.quantile(0, 0.5), mean, 0.01 * half);
}

// One feature with a Student-t likelihood (an estimated seed variance): the posterior is
// the location-scale t, whose quantiles are mean +- t_nu sd.
TEST(GridPosterior, LinearStudentTIntervalIsTheAnalyticOne) {
  const double a = 0.2, b = 1.5, m = 0.9, s = 0.03, nu = 4;
  const UnitGrid grid({2000});
  const Eigen::MatrixXd x = grid.centres();
  FeatureLikelihood likelihood(1, nu);
  Eigen::VectorXd log_density(x.cols());
  for (Eigen::Index i = 0; i < x.cols(); ++i)
    log_density(i) =
        likelihood(Eigen::VectorXd::Constant(1, m - a - b * x(0, i)), Eigen::MatrixXd::Constant(1, 1, s * s));
  const GridPosterior posterior(grid, log_density);
  const double mean = (m - a) / b, half = student_t_quantile(0.95, nu) * s / b;
  // The t's tails reach the prior's bounds: compare the quantiles of the truncated t.
  const double lo_mass = student_t_cdf((0 - mean) / (s / b), nu), hi_mass = 1 - student_t_cdf((1 - mean) / (s / b), nu);
  ASSERT_LT(lo_mass + hi_mass, 1e-4);
  EXPECT_NEAR(posterior.quantile(0, 0.05), mean - half, 0.01 * half);
  EXPECT_NEAR(posterior.quantile(0, 0.95), mean + half, 0.01 * half);
}

TEST(GridPosterior, MarginalsAndSamplesFollowTheDensity) {
  // A 2-D product of a normal in x and a uniform in y.
  const UnitGrid grid({100, 50});
  const Eigen::MatrixXd x = grid.centres();
  Eigen::VectorXd log_density(x.cols());
  for (Eigen::Index i = 0; i < x.cols(); ++i) log_density(i) = -0.5 * std::pow((x(0, i) - 0.4) / 0.1, 2);
  const GridPosterior posterior(grid, log_density);
  EXPECT_NEAR(posterior.marginal(1).maxCoeff(), 1.0 / 50, 1e-12);
  EXPECT_NEAR(posterior.quantile(0, 0.5), 0.4, 1e-3);
  EXPECT_NEAR(posterior.quantile(1, 0.25), 0.25, 1e-9);
  // 4000 stratified samples, measured over 5000 seeds: the mean of x scatters with sd
  // 0.0001 (largest deviation 0.0004), the sd of x with sd 0.00025 (largest 0.0010), the
  // mean of y with sd 0.0001 (largest 0.0003); bounds at 0.003: >= 12 sd and 3 x the
  // largest of 5000: P_ff ~ 0. (With 400 samples and bounds 0.01, 0.01, 0.02 the sd of x
  // had a long tail: 1 of 20000 seeds outside, 0.0100 against an sd of 0.0021.)
  const Eigen::MatrixXd s = posterior.sample(4000, 5);
  EXPECT_NEAR(s.row(0).mean(), 0.4, 0.003);
  EXPECT_NEAR(std::sqrt((s.row(0).array() - s.row(0).mean()).square().mean()), 0.1, 0.003);
  EXPECT_NEAR(s.row(1).mean(), 0.5, 0.003);
  EXPECT_TRUE(s.isApprox(posterior.sample(4000, 5)));  // deterministic in the seed
}

// A correlated 2-D normal: the profile likelihood of x is normal with the marginal's
// variance, so its likelihood-ratio interval is the marginal's mean +- z sd, as is the
// equal-tailed one; the reported interval (their hull) is the same.
TEST(GridPosterior, ProfileIntervalOfACorrelatedNormalIsTheMarginalOne) {
  const double mx = 0.45, my = 0.55, sx = 0.06, sy = 0.09, rho = 0.8;
  const UnitGrid grid({400, 400});
  const Eigen::MatrixXd x = grid.centres();
  Eigen::VectorXd log_density(x.cols());
  for (Eigen::Index i = 0; i < x.cols(); ++i) {
    const double u = (x(0, i) - mx) / sx, v = (x(1, i) - my) / sy;
    log_density(i) = -0.5 * (u * u - 2 * rho * u * v + v * v) / (1 - rho * rho);
  }
  const GridPosterior posterior(grid, log_density);
  const double half = normal_quantile(0.95) * sx;
  const auto [low, high] = posterior.profile_interval(0, 0.9);
  // 400 cells: a cell is 0.0025, the profile's maximum over y is taken on the grid.
  EXPECT_NEAR(low, mx - half, 0.02 * half);
  EXPECT_NEAR(high, mx + half, 0.02 * half);
  const GridPosterior::Interval hull = posterior.interval(0, 0.9);
  const double hull_low = hull.low, hull_high = hull.high;
  EXPECT_NEAR(hull_low, mx - half, 0.02 * half);
  EXPECT_NEAR(hull_high, mx + half, 0.02 * half);
}

// A likelihood that rises to a plateau: N(0.1, 0.02) below 0.1, flat above it to the
// prior's bound 1 (features that saturate). The shoulder holds 0.02 sqrt(pi / 2) = 0.0251
// of the unnormalised mass, the plateau 0.9: the posterior's 5 % quantile lies on the
// plateau at 0.1 + 0.05 x 0.9251 - 0.0251 = 0.121, and the truth 0.08 is outside the
// equal-tailed interval. The likelihood ratio at 0.08 is exp(-0.5), inside the 90 %
// threshold exp(-1.353): the likelihood-ratio interval is [0.1 - 1.645 x 0.02, 1], and so
// is the reported one.
TEST(GridPosterior, OnAPlateauTheLikelihoodRatioIntervalKeepsTheShoulder) {
  const double shoulder = 0.1, sd = 0.02;
  const UnitGrid grid({2000});
  const Eigen::MatrixXd x = grid.centres();
  Eigen::VectorXd log_density(x.cols());
  for (Eigen::Index i = 0; i < x.cols(); ++i)
    log_density(i) = x(0, i) < shoulder ? -0.5 * std::pow((x(0, i) - shoulder) / sd, 2) : 0.0;
  const GridPosterior posterior(grid, log_density);
  EXPECT_NEAR(posterior.quantile(0, 0.05),
              shoulder + 0.05 * (0.9 + sd * std::sqrt(std::acos(-1.0) / 2)) - sd * std::sqrt(std::acos(-1.0) / 2),
              1e-3);
  const auto [low, high] = posterior.profile_interval(0, 0.9);
  EXPECT_NEAR(low, shoulder - normal_quantile(0.95) * sd, 1e-3);
  EXPECT_EQ(high, 1.0);
  const GridPosterior::Interval hull = posterior.interval(0, 0.9);
  const double hull_low = hull.low, hull_high = hull.high;
  EXPECT_EQ(hull_low, low);
  EXPECT_EQ(hull_high, 1.0);
  EXPECT_LT(hull_low, 0.08);
  EXPECT_GT(posterior.quantile(0, 0.05), 0.08);
}

// The whole calibration on a linear model whose seed scatter is tiny against the
// measurement noise: the surrogate is exact (a linear mean, runs nearly noise-free) and
// the t-correction vanishes, so the interval is the analytic m -+ z sqrt(v + s^2) / b.
TEST(Calibration, LinearModelGivesTheAnalyticInterval) {
  const double a = 0.3, b = 0.9, theta = 0.42, v_sd = 0.02, seed_sd = 1e-4;
  synthetic::Model model;
  model.parameters = {{.name = "mu", .lo = 0, .hi = 1}};
  model.f = [&](const std::vector<double>& t) { return std::vector<double>{a + b * t[0]}; };
  model.seed_sd = {seed_sd};
  model.measurement_sd = {v_sd};
  synthetic::Random random(21);
  const Measured measured = synthetic::measure(model, {theta}, random);
  const Result r = synthetic::calibrate(model, measured, 21);
  ASSERT_EQ(r.parameters.size(), 1u);
  const double s = r.seed_scatter_sd[0];
  const double mean = (measured.value[0] - a) / b, half = normal_quantile(0.95) * std::sqrt(v_sd * v_sd + s * s) / b;
  std::printf("%s", r.text.c_str());
  // The measured value and the runs' noise are draws: over 1000 seeds the estimate and
  // ends are off by at most 0.0024, 0.0050 and 0.0039 of the half-width (99 % below
  // 0.0029), a tail falling by ~0.002 per decade: 0.01 lies near 1e-6; P_ff ~ 1e-6.
  EXPECT_NEAR(r.parameters[0].estimate, mean, 0.01 * half);
  EXPECT_NEAR(r.parameters[0].ci_low, mean - half, 0.01 * half);
  EXPECT_NEAR(r.parameters[0].ci_high, mean + half, 0.01 * half);
}

}  // namespace
}  // namespace cofsweep::fit
