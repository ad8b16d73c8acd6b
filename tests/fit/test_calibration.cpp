// The calibration on synthetic stand-ins of the DEM (tests/fit/synthetic.h): coverage,
// accuracy and simulations used, the seed scatter it estimates, what it says where the
// features saturate, two parameters, and the ask/tell mechanics.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "fit/calibration.h"
#include "fit/synthetic.h"

namespace cofsweep::fit {
namespace {

using synthetic::Random;

double quantile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
}

void print_distribution(const char* what, const std::vector<double>& v) {
  std::printf("  %-28s median %.4g  90 %% %.4g  max %.4g\n", what, quantile(v, 0.5), quantile(v, 0.9),
              *std::max_element(v.begin(), v.end()));
}

// 500 draws of mu* uniform over the prior [0, 1]; seed sd 0.01, measurement sd 0.005, 3
// features. Coverage over all draws; accuracy where the slope of tau/sigma is >= 0.5.
TEST(OneParameter, CoverageAccuracyAndSeedScatter) {
  const synthetic::Model model = synthetic::one_parameter(0.01, 0.005);
  const double mu_steep = synthetic::mu_where_slope_is(0.5);
  Random random(2024);
  int covered = 0, draws = 500;
  std::vector<double> error, half_width, simulations, scatter_ratio;
  for (int d = 0; d < draws; ++d) {
    const double mu = random.uniform();
    const synthetic::Draw draw = synthetic::draw(model, {mu}, 10000 + d);
    ASSERT_EQ(draw.result.parameters.size(), 1u);
    const ParameterResult& p = draw.result.parameters[0];
    covered += synthetic::covered(draw, 0);
    ASSERT_LE(draw.result.n_simulations, 20u);
    // The estimate of one run's sd, pooled over the features (all have the true sd 0.01).
    double s2 = 0;
    for (const double s : draw.result.seed_scatter_sd) s2 += s * s / 3;
    scatter_ratio.push_back(std::sqrt(s2) / 0.01);
    if (mu > mu_steep) continue;
    error.push_back(std::abs(p.estimate - mu));
    half_width.push_back(0.5 * (p.ci_high - p.ci_low));
    simulations.push_back(static_cast<double>(draw.result.n_simulations));
    EXPECT_TRUE(p.identifiable) << "mu* = " << mu;
  }
  const double coverage = static_cast<double>(covered) / draws;
  double rms = 0, mean_ratio = 0;
  for (const double e : error) rms += e * e / static_cast<double>(error.size());
  for (const double r : scatter_ratio) mean_ratio += r / static_cast<double>(draws);
  const double within = static_cast<double>(std::count_if(scatter_ratio.begin(), scatter_ratio.end(),
                                                          [](double r) { return std::abs(r - 1) <= 0.25; })) /
                        draws;
  std::printf("coverage of the 90 %% interval: %.3f over %d draws\n", coverage, draws);
  std::printf("where the slope is >= 0.5 (mu* <= %.3f, %zu draws): rms error %.4f\n", mu_steep, error.size(),
              std::sqrt(rms));
  print_distribution("|mu_hat - mu*|", error);
  print_distribution("half-width", half_width);
  print_distribution("simulations", simulations);
  std::printf("seed scatter estimate / true: mean %.3f, within 25 %% in %.1f %% of the draws\n", mean_ratio,
              100 * within);
  EXPECT_GE(coverage, 0.86);
  EXPECT_LE(coverage, 0.94);
  EXPECT_LE(std::sqrt(rms), 0.02);
  EXPECT_LE(quantile(error, 0.95), 0.02);
  EXPECT_LE(*std::max_element(half_width.begin(), half_width.end()), 0.03);
  EXPECT_NEAR(mean_ratio, 1.0, 0.1);
  EXPECT_GE(within, 0.9);
}

// Where tau/sigma hardly changes with mu (slope 0.1 at mu = 0.9, against a noise of 0.022
// per feature) the interval is wide, often runs into the prior's upper bound, and the
// result says mu is not identifiable there.
TEST(OneParameter, SaturatedFrictionIsNotIdentifiable) {
  const synthetic::Model model = synthetic::one_parameter(0.02, 0.01);
  for (int d = 0; d < 6; ++d) {
    const synthetic::Draw draw = synthetic::draw(model, {0.9}, 300 + d);
    const ParameterResult& p = draw.result.parameters[0];
    EXPECT_FALSE(p.identifiable) << draw.result.text;
    EXPECT_GT(p.resolution_fraction, 0.1) << draw.result.text;
    EXPECT_NE(draw.result.text.find("mu: not identifiable"), std::string::npos) << draw.result.text;
    if (d == 0) std::printf("%s", draw.result.text.c_str());
  }
  const synthetic::Draw steep = synthetic::draw(model, {0.2}, 300);
  EXPECT_TRUE(steep.result.parameters[0].identifiable) << steep.result.text;
  EXPECT_FALSE(steep.result.parameters[0].low_end_is_prior || steep.result.parameters[0].high_end_is_prior);
}

TEST(OneParameter, DoublingTheMeasurementNoiseWidensTheInterval) {
  const synthetic::Model model = synthetic::one_parameter(0.01, 0.005);
  // The same measured values, told with twice the measurement sd.
  for (int d = 0; d < 4; ++d) {
    Random random(500 + d);
    const Measured measured = synthetic::measure(model, {0.1 + 0.1 * d}, random);
    Measured noisier = measured;
    for (double& v : noisier.variance) v *= 4;
    const Result a = synthetic::calibrate(model, measured, 500 + d), b = synthetic::calibrate(model, noisier, 500 + d);
    EXPECT_GT(b.parameters[0].ci_high - b.parameters[0].ci_low, a.parameters[0].ci_high - a.parameters[0].ci_low)
        << "mu* = " << 0.1 + 0.1 * d;
  }
  // On average over draws whose noise is drawn twice as large.
  double width[2] = {0, 0};
  Random random(77);
  for (int d = 0; d < 30; ++d) {
    const double mu = 0.05 + 0.4 * random.uniform();
    for (int twice = 0; twice < 2; ++twice) {
      const synthetic::Draw draw = synthetic::draw(model, {mu}, 600 + d, {}, 1, twice ? 2.0 : 1.0);
      width[twice] += draw.result.parameters[0].ci_high - draw.result.parameters[0].ci_low;
    }
  }
  std::printf("mean interval width: %.4f, with twice the measurement noise %.4f\n", width[0] / 30, width[1] / 30);
  EXPECT_GT(width[1], 1.1 * width[0]);
}

// Two features that carry one piece of information (seed noise correlated 0.95, tiny
// measurement noise) must not give a narrower interval than one of them alone, as
// independent features would (by 1/sqrt(2)).
TEST(OneParameter, CorrelatedFeaturesAreNotCountedTwice) {
  const synthetic::Model one = synthetic::one_parameter(0.02, 0.002, {1.0});
  synthetic::Model two = synthetic::one_parameter(0.02, 0.002, {1.0, 1.0});
  two.seed_correlation = 0.95;
  double ratio = 0;
  for (int d = 0; d < 8; ++d) {
    const double mu = 0.1 + 0.04 * d;
    const Result a = synthetic::draw(one, {mu}, 800 + d).result, b = synthetic::draw(two, {mu}, 800 + d).result;
    ratio +=
        (b.parameters[0].ci_high - b.parameters[0].ci_low) / (a.parameters[0].ci_high - a.parameters[0].ci_low) / 8;
  }
  std::printf("interval width, two correlated features / one: %.3f (independent would be ~0.71)\n", ratio);
  EXPECT_GT(ratio, 0.85);
}

// A seed scatter proportional to f (the same coefficient of variation, 3 %), estimated
// as such.
TEST(OneParameter, ProportionalSeedScatter) {
  synthetic::Model model = synthetic::one_parameter(0.03, 0.005);
  model.proportional = true;
  double ratio = 0;
  int covered = 0;
  for (int d = 0; d < 10; ++d) {
    const double mu = 0.05 + 0.04 * d;
    const synthetic::Draw draw = synthetic::draw(model, {mu}, 900 + d, {.scatter = ScatterModel::proportional});
    const double f = synthetic::stress_ratio(draw.result.parameters[0].estimate);  // the middle feature's factor is 1
    ratio += draw.result.seed_scatter_sd[1] / (0.03 * f) / 10;
    covered += synthetic::covered(draw, 0);
  }
  std::printf("proportional seed scatter: estimate / true %.3f, %d of 10 intervals cover\n", ratio, covered);
  EXPECT_NEAR(ratio, 1.0, 0.25);
  EXPECT_GE(covered, 7);
}

// A parameter on a log scale: a stiffness-like E in [1e6, 1e9] Pa, features linear in
// log10(E).
TEST(OneParameter, LogScaleParameter) {
  synthetic::Model model;
  model.parameters = {{.name = "youngs_modulus_pa", .lo = 1e6, .hi = 1e9, .log_scale = true}};
  model.f = [](const std::vector<double>& t) {
    const double x = std::log10(t[0]);
    return std::vector<double>{0.2 + 0.1 * x, 0.5 + 0.05 * x};
  };
  model.seed_sd = {0.01, 0.01};
  model.measurement_sd = {0.005, 0.005};
  const synthetic::Draw draw = synthetic::draw(model, {3e7}, 31);
  const ParameterResult& p = draw.result.parameters[0];
  std::printf("%s", draw.result.text.c_str());
  EXPECT_LT(p.ci_low, 3e7);
  EXPECT_GT(p.ci_high, 3e7);
  EXPECT_TRUE(p.identifiable);
  EXPECT_LT(p.ci_high / p.ci_low, 3.0);  // a factor, not an absolute width
}

// mu with mu_r: tau/sigma = g(mu) + 0.8 mu_r at two stresses and a dilation feature.
// Four simulations in flight, 10 draws in the interior of the prior. The intervals are
// compared with the exact posterior's (true f, true variances): with correlated
// parameters misses come in pairs, so their count says little over 10 draws.
TEST(TwoParameters, RecoversMuAndRollingFriction) {
  const synthetic::Model model = synthetic::two_parameters(0.01, 0.005);
  Random random(99);
  int missed = 0, missed_exact = 0;
  std::vector<double> simulations, end_error;
  for (int d = 0; d < 10; ++d) {
    const std::vector<double> truth{0.05 + 0.4 * random.uniform(), 0.03 + 0.24 * random.uniform()};
    const synthetic::Draw draw = synthetic::draw(model, truth, 1200 + d, {}, 4);
    const auto exact = synthetic::exact_interval(model, draw.measured);
    simulations.push_back(static_cast<double>(draw.result.n_simulations));
    EXPECT_LE(draw.result.n_simulations, 120u);
    for (std::size_t j = 0; j < 2; ++j) {
      const ParameterResult& p = draw.result.parameters[j];
      missed += !synthetic::covered(draw, j);
      missed_exact += !(exact[j].first <= truth[j] && truth[j] <= exact[j].second);
      const double width = exact[j].second - exact[j].first;
      end_error.push_back(std::max(std::abs(p.ci_low - exact[j].first), std::abs(p.ci_high - exact[j].second)) / width);
      EXPECT_TRUE(p.identifiable) << draw.result.text;
    }
    if (d == 0) std::printf("truth (%.3f, %.3f):\n%s", truth[0], truth[1], draw.result.text.c_str());
  }
  std::printf("two parameters: %d of 20 intervals miss the truth (the exact posterior's: %d)\n", missed, missed_exact);
  print_distribution("simulations", simulations);
  print_distribution("|end - exact end| / width", end_error);
  EXPECT_LE(quantile(end_error, 0.9), 0.25);
  EXPECT_LE(*std::max_element(end_error.begin(), end_error.end()), 0.4);
}

TEST(TwoParameters, AParameterTheFeaturesIgnoreIsFlagged) {
  synthetic::Model model = synthetic::one_parameter(0.01, 0.005);
  model.parameters.push_back({.name = "cohesion_pa", .lo = 0, .hi = 100});
  const synthetic::Draw draw = synthetic::draw(model, {0.2, 40}, 1300, {}, 4);
  std::printf("%s", draw.result.text.c_str());
  EXPECT_TRUE(draw.result.parameters[0].identifiable);
  EXPECT_FALSE(draw.result.parameters[1].identifiable);
  EXPECT_GT(draw.result.parameters[1].width_fraction, 0.8);
  EXPECT_NE(draw.result.text.find("cohesion_pa: not identifiable"), std::string::npos);
}

// --- ask/tell ---

synthetic::Model small_model() { return synthetic::one_parameter(0.01, 0.005); }

Measured small_measured() {
  Random random(5);
  return synthetic::measure(small_model(), {0.25}, random);
}

// The features of a run as a function of the point and of how often it has been run, so
// that two calibrations told the same results in another order see the same values.
Features run(const std::vector<double>& theta, int repeat) {
  std::vector<double> y = small_model().f(theta);
  for (std::size_t k = 0; k < y.size(); ++k) y[k] += 0.01 * std::sin(1e4 * theta[0] + 3.0 * repeat + k);
  return {y};
}

TEST(AskTell, StartsWithTheInitialDesignThenReplicas) {
  Calibration cal({{.name = "mu", .lo = 0.1, .hi = 0.5}}, small_measured());
  const auto first = cal.propose(10);
  ASSERT_EQ(first.size(), 5u);  // the rest needs results
  EXPECT_DOUBLE_EQ(first[0][0], 0.3);
  EXPECT_DOUBLE_EQ(first[1][0], 0.16);
  EXPECT_DOUBLE_EQ(first[2][0], 0.44);
  EXPECT_EQ(first[3], first[0]);
  EXPECT_EQ(first[4], first[0]);
  EXPECT_EQ(cal.in_flight(), 5u);
  EXPECT_TRUE(cal.propose(3).empty());
  EXPECT_FALSE(cal.done());
  EXPECT_TRUE(cal.result().parameters.empty());
}

TEST(AskTell, TheOrderOfResultsDoesNotMatter) {
  std::vector<std::vector<double>> proposals[2];
  Result results[2];
  for (int reversed = 0; reversed < 2; ++reversed) {
    Calibration cal(small_model().parameters, small_measured());
    std::vector<std::vector<double>> told;
    while (!cal.done()) {
      auto batch = cal.propose(3);
      if (batch.empty()) break;
      proposals[reversed].insert(proposals[reversed].end(), batch.begin(), batch.end());
      if (reversed) std::reverse(batch.begin(), batch.end());
      for (const auto& theta : batch) {
        cal.tell(theta, run(theta, static_cast<int>(std::count(told.begin(), told.end(), theta))));
        told.push_back(theta);
      }
    }
    results[reversed] = cal.result();
  }
  EXPECT_EQ(proposals[0], proposals[1]);
  EXPECT_EQ(results[0].text, results[1].text);
  EXPECT_EQ(results[0].parameters[0].ci_low, results[1].parameters[0].ci_low);
}

TEST(AskTell, BatchesAreSpreadAndTheBudgetHolds) {
  Calibration cal(small_model().parameters, small_measured(), {.max_simulations = 14, .stable_fraction = 1e-9});
  std::size_t told = 0;
  for (const auto& theta : cal.propose(5)) cal.tell(theta, run(theta, static_cast<int>(told++)));
  const auto batch = cal.propose(4);
  ASSERT_EQ(batch.size(), 4u);
  std::vector<std::vector<double>> distinct = batch;
  std::sort(distinct.begin(), distinct.end());
  distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
  EXPECT_GE(distinct.size(), 2u) << "four proposals at one point";
  EXPECT_EQ(cal.propose(10).size(), 5u);  // 5 told + 4 + 5 in flight = the budget of 14
  EXPECT_TRUE(cal.propose(1).empty());
  EXPECT_EQ(cal.in_flight(), 9u);
  cal.abandon(batch[0]);
  EXPECT_EQ(cal.in_flight(), 8u);
  EXPECT_EQ(cal.propose(3).size(), 1u);  // the abandoned run's place
  EXPECT_THROW(cal.abandon({0.123456}), std::invalid_argument);
  // A result for a point never proposed is data too.
  cal.tell({0.3}, run({0.3}, 0));
  EXPECT_EQ(cal.in_flight(), 9u);
}

TEST(AskTell, StopsAtTheBudgetAndSaysSo) {
  Calibration cal(small_model().parameters, small_measured(), {.max_simulations = 8, .stable_fraction = 1e-9});
  int n = 0;
  while (!cal.done()) {
    const auto batch = cal.propose(2);
    ASSERT_FALSE(batch.empty());
    for (const auto& theta : batch) cal.tell(theta, run(theta, n++));
  }
  EXPECT_EQ(n, 8);
  EXPECT_TRUE(cal.propose(4).empty());
  const Result r = cal.result();
  EXPECT_EQ(r.stop_reason, StopReason::budget);
  EXPECT_EQ(r.n_simulations, 8u);
  EXPECT_NE(r.text.find("budget of 8"), std::string::npos);
}

TEST(AskTell, RefusesBadInput) {
  const Measured m = small_measured();
  EXPECT_THROW(Calibration({}, m), std::invalid_argument);
  EXPECT_THROW(Calibration({{.name = "mu", .lo = 1, .hi = 0}}, m), std::invalid_argument);
  EXPECT_THROW(Calibration({{.name = "E", .lo = 0, .hi = 1e9, .log_scale = true}}, m), std::invalid_argument);
  EXPECT_THROW(Calibration({{.name = "mu"}}, {.value = {0.5}, .variance = {}}), std::invalid_argument);
  EXPECT_THROW(Calibration({{.name = "mu"}}, {.value = {0.5}, .variance = {-1}}), std::invalid_argument);
  EXPECT_THROW(Calibration({{.name = "mu"}}, m, {.max_simulations = 3}), std::invalid_argument);
  EXPECT_THROW(Calibration({{.name = "mu"}}, m, {.initial_replicas = 0}), std::invalid_argument);
  Calibration cal({{.name = "mu"}}, m);
  EXPECT_THROW(cal.tell({1.5}, run({0.5}, 0)), std::invalid_argument);
  EXPECT_THROW(cal.tell({0.5}, {{0.5}}), std::invalid_argument);
  EXPECT_THROW(cal.tell({0.5, 0.1}, run({0.5}, 0)), std::invalid_argument);
  EXPECT_THROW(cal.surrogate({0.5}), std::logic_error);
}

}  // namespace
}  // namespace cofsweep::fit
