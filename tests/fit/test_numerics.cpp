// The small numerical pieces: quantiles, the pooled seed scatter and its shrinkage, the
// minimiser.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "fit/distributions.h"
#include "fit/minimize.h"
#include "fit/seed_scatter.h"
#include "fit/synthetic.h"
#include "observe/statistics.h"

namespace cofsweep::fit {
namespace {

TEST(Distributions, QuantilesMatchTables) {
  EXPECT_NEAR(normal_quantile(0.95), 1.6448536270, 1e-9);
  EXPECT_NEAR(normal_quantile(0.5), 0.0, 1e-12);
  // Student t, 0.95 quantiles (Abramowitz & Stegun, table 26.10).
  EXPECT_NEAR(student_t_quantile(0.95, 1), 6.313752, 1e-5);
  EXPECT_NEAR(student_t_quantile(0.95, 2), 2.919986, 1e-5);
  EXPECT_NEAR(student_t_quantile(0.95, 5), 2.015048, 1e-5);
  EXPECT_NEAR(student_t_quantile(0.95, 30), 1.697261, 1e-5);
  EXPECT_NEAR(student_t_quantile(0.05, 5), -2.015048, 1e-5);
  EXPECT_NEAR(student_t_quantile(0.95, 1e9), 1.6448536270, 1e-9);
  EXPECT_NEAR(student_t_cdf(0.0, 3.5), 0.5, 1e-14);
  EXPECT_THROW(student_t_quantile(1.0, 4), std::invalid_argument);
}

TEST(SeedScatter, PoolsTheWithinGroupCovarianceByDegreesOfFreedom) {
  // Two groups of two-feature runs and one run alone (no scatter information).
  const std::vector<std::vector<Eigen::VectorXd>> groups{
      {Eigen::Vector2d(1, 10), Eigen::Vector2d(3, 14)},
      {Eigen::Vector2d(5, 20), Eigen::Vector2d(6, 22), Eigen::Vector2d(7, 18)},
      {Eigen::Vector2d(100, 100)}};
  const SeedScatter s = pool_seed_scatter(groups, ScatterModel::constant);
  EXPECT_EQ(s.dof, 3.0);
  // Deviations: (-1, -2), (1, 2); (-1, 0), (0, 2), (1, -2).
  EXPECT_DOUBLE_EQ(s.covariance(0, 0), 4.0 / 3);
  EXPECT_DOUBLE_EQ(s.covariance(1, 1), 16.0 / 3);
  // Raw covariance (2 + 2 + 0 + 0 - 2) / 3 = 2/3, correlation 0.25, shrunk by lambda.
  const double r = 0.25, lambda = std::min(1.0, (1 - r * r) * (1 - r * r) / 3 / (r * r));
  EXPECT_DOUBLE_EQ(s.shrinkage, lambda);
  EXPECT_NEAR(s.covariance(0, 1), (1 - lambda) * 2.0 / 3, 1e-12);
  EXPECT_EQ(pool_seed_scatter({{Eigen::Vector2d(1, 1)}, {Eigen::Vector2d(2, 2)}}, ScatterModel::constant).dof, 0.0);
}

// One definition of the seed statistics: per feature, the pooled variance is the square
// of observe's pooled sd.
TEST(SeedScatter, DiagonalIsThePooledSdOfObserve) {
  synthetic::Random random(13);
  std::vector<std::vector<Eigen::VectorXd>> groups(4);
  std::vector<std::vector<std::vector<double>>> per_feature(2, std::vector<std::vector<double>>(4));
  for (std::size_t g = 0; g < groups.size(); ++g)
    for (std::size_t r = 0; r < g + 1; ++r) {
      const Eigen::Vector2d y(random.normal(), 3 * random.normal());
      groups[g].push_back(y);
      for (int k = 0; k < 2; ++k) per_feature[static_cast<std::size_t>(k)][g].push_back(y(k));
    }
  const SeedScatter s = pool_seed_scatter(groups, ScatterModel::constant);
  for (int k = 0; k < 2; ++k)
    EXPECT_NEAR(s.covariance(k, k), std::pow(observe::pooled_sd(per_feature[static_cast<std::size_t>(k)]), 2), 1e-12);
}

// Runs whose pooled within-group correlations are set exactly (random runs, their
// deviations from the group means transformed to the target sample covariance), so that
// the outcome does not depend on the draw: correlations of the size chance gives with 18
// degrees of freedom (+-1/sqrt(18) = 0.236, one sd each) are shrunk by the
// Schafer-Strimmer lambda = sum (1 - r^2)^2 / dof / sum r^2 = (17/18)^2 = 0.892, a strong
// one (0.9) by 0.19^2 / 18 / 0.81 = 0.0025. (With draws of independent features instead,
// lambda < 0.5 whenever 18 sum r^2 (about chi^2_3) exceeds ~6: in about 11 % of the draws.)
TEST(SeedScatter, KeepsStrongCorrelationsAndShrinksChanceOnes) {
  for (const bool strong : {false, true}) {
    const double rho = strong ? 0.9 : 1 / std::sqrt(18.0), r02 = strong ? rho : -rho;
    Eigen::MatrixXd target(3, 3);  // the sample correlation the runs are given
    target << 1, rho, r02, rho, 1, rho, r02, rho, 1;
    synthetic::Random random(11);
    std::vector<std::vector<Eigen::VectorXd>> groups(6);
    Eigen::MatrixXd raw = Eigen::MatrixXd::Zero(3, 3);  // the draws' own pooled covariance (x 18)
    std::vector<Eigen::VectorXd> means;
    for (auto& g : groups) {
      for (int r = 0; r < 4; ++r) {
        Eigen::VectorXd y(3);
        for (int k = 0; k < 3; ++k) y(k) = 0.02 * random.normal();
        g.push_back(y);
      }
      Eigen::VectorXd mean = Eigen::VectorXd::Zero(3);
      for (const auto& y : g) mean += y / 4;
      means.push_back(mean);
      for (const auto& y : g) raw += (y - mean) * (y - mean).transpose();
    }
    // Deviations d -> L_target L_raw^-1 d: their pooled covariance becomes 0.02^2 target.
    const Eigen::MatrixXd to = Eigen::MatrixXd(Eigen::LLT<Eigen::MatrixXd>(0.0004 * target).matrixL()) *
                               Eigen::MatrixXd(Eigen::LLT<Eigen::MatrixXd>(raw / 18).matrixL()).inverse();
    const Eigen::VectorXd offset = Eigen::Vector3d(0.5, 0.6, 0.7);
    for (std::size_t i = 0; i < groups.size(); ++i)
      for (auto& y : groups[i]) y = offset + to * (y - means[i]);
    const SeedScatter s = pool_seed_scatter(groups, ScatterModel::constant);
    EXPECT_EQ(s.dof, 18.0);
    const double r2 = rho * rho, lambda = (1 - r2) * (1 - r2) / 18 / r2;
    EXPECT_NEAR(s.shrinkage, lambda, 1e-9);
    const double r01 = s.covariance(0, 1) / std::sqrt(s.covariance(0, 0) * s.covariance(1, 1));
    EXPECT_NEAR(r01, (1 - lambda) * rho, 1e-9);
    if (strong) {
      EXPECT_LT(s.shrinkage, 0.1);
      EXPECT_GT(r01, 0.75);
    } else {
      EXPECT_GT(s.shrinkage, 0.5);
      EXPECT_LT(std::abs(r01), 0.15);
    }
  }
}

TEST(SeedScatter, ProportionalScatterIsRelativeToTheGroupMean) {
  const std::vector<std::vector<Eigen::VectorXd>> groups{
      {Eigen::VectorXd::Constant(1, 9), Eigen::VectorXd::Constant(1, 11)},
      {Eigen::VectorXd::Constant(1, 95), Eigen::VectorXd::Constant(1, 105)}};
  const SeedScatter s = pool_seed_scatter(groups, ScatterModel::proportional);
  EXPECT_NEAR(s.covariance(0, 0), (2 * 0.01 + 2 * 0.0025) / 2, 1e-15);  // (1/10)^2 twice, (5/100)^2 twice
  EXPECT_NEAR(s.at(Eigen::VectorXd::Constant(1, 50))(0, 0), 2500 * s.covariance(0, 0), 1e-12);
}

TEST(SeedScatter, SatterthwaiteDegreesOfFreedom) {
  EXPECT_DOUBLE_EQ(likelihood_dof(10, 1.0), 10.0);
  EXPECT_DOUBLE_EQ(likelihood_dof(10, 0.5), 40.0);  // half the variance uncertain: 4 times the dof
  EXPECT_GT(likelihood_dof(10, 0.0), 1e100);
}

TEST(Minimize, FindsTheMinimumOfRosenbrock) {
  const Objective rosenbrock = [](const Eigen::VectorXd& x, Eigen::VectorXd& g) {
    g.resize(2);
    g(0) = -2 * (1 - x(0)) - 400 * x(0) * (x(1) - x(0) * x(0));
    g(1) = 200 * (x(1) - x(0) * x(0));
    return (1 - x(0)) * (1 - x(0)) + 100 * (x(1) - x(0) * x(0)) * (x(1) - x(0) * x(0));
  };
  const Minimum m = minimize_bfgs(rosenbrock, Eigen::Vector2d(-1.2, 1.0), 200, 1e-8);
  EXPECT_NEAR(m.x(0), 1.0, 1e-4);
  EXPECT_NEAR(m.x(1), 1.0, 1e-4);
}

}  // namespace
}  // namespace cofsweep::fit
