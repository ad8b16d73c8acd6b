// The small numerical pieces: quantiles, the pooled seed scatter and its shrinkage, the
// minimiser.
#include <gtest/gtest.h>

#include <cmath>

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

TEST(SeedScatter, KeepsStrongCorrelationsAndShrinksChanceOnes) {
  for (const double rho : {0.0, 0.9}) {
    synthetic::Random random(11);
    std::vector<std::vector<Eigen::VectorXd>> groups(6);
    for (auto& g : groups)
      for (int r = 0; r < 4; ++r) {
        const double common = random.normal();
        Eigen::VectorXd y(3);
        for (int k = 0; k < 3; ++k) y(k) = 0.02 * (std::sqrt(rho) * common + std::sqrt(1 - rho) * random.normal());
        g.push_back(y);
      }
    const SeedScatter s = pool_seed_scatter(groups, ScatterModel::constant);
    EXPECT_EQ(s.dof, 18.0);
    const double r01 = s.covariance(0, 1) / std::sqrt(s.covariance(0, 0) * s.covariance(1, 1));
    if (rho == 0) {
      EXPECT_GT(s.shrinkage, 0.5);
      EXPECT_LT(std::abs(r01), 0.15);
    } else {
      EXPECT_LT(s.shrinkage, 0.1);
      EXPECT_GT(r01, 0.75);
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
