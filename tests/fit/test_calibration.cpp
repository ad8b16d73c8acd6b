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
// Each bound below is set from the scatter of its statistic, measured on 6000 draws of
// this setup with other seeds (3046 where the slope is >= 0.5) and 3000 more where it is,
// and on 10000 resamples of this test's 500 draws from them.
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
    // Measured over 6046 such draws: resolution fraction at most 0.035 (the bound 0.1),
    // width at most 0.078 (0.8); never flagged: P_ff ~ 0.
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
  // Coverage 0.902 +- 0.004 (6000 draws; bench_fit: 0.896 of 2000), binomial sd over 500
  // draws 0.013: P(< 0.85) = 1e-4, P(> 0.95) = 3e-5 (at most 9e-4 for a rate 2 sd either
  // way). The former 0.86 .. 0.94: 1.9e-3.
  EXPECT_GE(coverage, 0.85);
  EXPECT_LE(coverage, 0.95);
  // rms error 0.0072, sd 0.0005: 24 sd below the bound; P_ff ~ 0.
  EXPECT_LE(std::sqrt(rms), 0.02);
  // 95th percentile of the error 0.0154, sd 0.0015, with a long upper tail (the largest of
  // 10000 resamples 0.0218): P(> 0.024) < 1e-4. The former bound 0.02 failed in 0.5 %.
  EXPECT_LE(quantile(error, 0.95), 0.024);
  // Half-widths, over 6046 draws: median 0.0084, 90 % 0.0183, 99 % 0.026, the largest
  // 0.039; above the 90th percentile an exponential tail of mean excess 0.0034. Their
  // 90th percentile over the test's ~247 draws: 0.0183, sd 0.0009 (the largest of 10000
  // resamples 0.0211): the bound 0.023 lies 5.3 sd above; P_ff < 1e-6.
  EXPECT_LE(quantile(half_width, 0.9), 0.023);
  // The former bound on the largest, 0.03 (exceeded in about half of the resamples), as a
  // count: one draw exceeds it in 10 of 6046 (9 of the first 3046), 0.41 of the ~247 on
  // average (0.74 at the higher rate): P(> 5) <= 1.2e-4 (Poisson). The largest only
  // against gross failure: the fitted tail puts 0.06 at 5e-7 per draw: P_ff ~ 1.2e-4.
  EXPECT_LE(std::count_if(half_width.begin(), half_width.end(), [](double h) { return h > 0.03; }), 5);
  EXPECT_LE(*std::max_element(half_width.begin(), half_width.end()), 0.06);
  // The seed sd estimate / true, mean over 500 draws 0.990, sd 0.005: 18 sd; P_ff ~ 0.
  EXPECT_NEAR(mean_ratio, 1.0, 0.1);
  // Within 25 % in 0.975 of the draws, sd 0.007: 11 sd; P_ff ~ 0.
  EXPECT_GE(within, 0.9);
}

// Where tau/sigma hardly changes with mu (slope 0.1 at mu = 0.9, against a noise of 0.022
// per feature) the interval is wide, often runs into the prior's upper bound, and the
// result says mu is not identifiable there. Whether one draw is flagged is itself a draw:
// measured over 1000 seeds, 959 flagged (all three conditions below hold together or not
// at all), rate 0.959 (binomial sd 0.006). At least 15 of 20 draws must be flagged:
// P_ff = P(>= 6 of 20 not flagged | 0.041) = 1.1e-4 (5e-4 at a rate 2 sd lower). A flag
// rate of 0.5 would pass with probability 0.02.
TEST(OneParameter, SaturatedFrictionIsNotIdentifiable) {
  const synthetic::Model model = synthetic::one_parameter(0.02, 0.01);
  int flagged = 0;
  const int draws = 20;
  for (int d = 0; d < draws; ++d) {
    const synthetic::Draw draw = synthetic::draw(model, {0.9}, 300 + d);
    const ParameterResult& p = draw.result.parameters[0];
    const bool says_so = draw.result.text.find("mu: not identifiable") != std::string::npos;
    flagged += !p.identifiable && p.resolution_fraction > 0.1 && says_so;
    EXPECT_EQ(says_so, !p.identifiable) << draw.result.text;  // the text says what the flag does
    if (d == 0) std::printf("%s", draw.result.text.c_str());
  }
  std::printf("flagged not identifiable in %d of %d draws\n", flagged, draws);
  EXPECT_GE(flagged, 15);
  // Where the features are steep (mu = 0.2) the same noise resolves mu: over 1000 seeds
  // the resolution fraction is at most 0.029 (the bound 0.1) and the interval at most
  // 0.055 wide, never at a prior bound: P_ff ~ 0.
  const synthetic::Draw steep = synthetic::draw(model, {0.2}, 300);
  EXPECT_TRUE(steep.result.parameters[0].identifiable) << steep.result.text;
  EXPECT_FALSE(steep.result.parameters[0].low_end_is_prior || steep.result.parameters[0].high_end_is_prior);
}

TEST(OneParameter, DoublingTheMeasurementNoiseWidensTheInterval) {
  const synthetic::Model model = synthetic::one_parameter(0.01, 0.005);
  // The same measured values, told with twice the measurement sd. The design adapts to
  // what it is told, so the wider variance does not widen every interval: measured over
  // 1000 seeds (250 at each mu*), 32 not wider (4-10 per mu*), rate 0.032 (binomial sd
  // 0.006). At most 4 of 16 not wider: P_ff = P(>= 5 of 16 | 0.032) = 1.1e-4 (4e-4 at a
  // rate 2 sd higher). Were the told variance ignored (a coin flip), P(pass) = 0.04.
  int not_wider = 0;
  const int draws = 16;
  for (int d = 0; d < draws; ++d) {
    const double mu = 0.1 + 0.1 * (d % 4);
    Random random(500 + d);
    const Measured measured = synthetic::measure(model, {mu}, random);
    Measured noisier = measured;
    for (double& v : noisier.variance) v *= 4;
    const Result a = synthetic::calibrate(model, measured, 500 + d), b = synthetic::calibrate(model, noisier, 500 + d);
    not_wider += !(b.parameters[0].ci_high - b.parameters[0].ci_low > a.parameters[0].ci_high - a.parameters[0].ci_low);
  }
  std::printf("told twice the measurement sd: %d of %d intervals not wider\n", not_wider, draws);
  EXPECT_LE(not_wider, 4);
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
  // Measured on 1000 pairs of draws (33 disjoint sets of 30: 1.196 .. 1.286) and 100000
  // resamples of 30: the ratio of the summed widths is 1.242, sd 0.026, its 1e-4 quantile
  // 1.134; the bound 1.1 lies 5.5 sd below: P_ff < 1e-5 (0 of 100000 resamples).
  EXPECT_GT(width[1], 1.1 * width[0]);
}

// Two features that carry one piece of information (seed noise correlated 0.95, tiny
// measurement noise) must not give a narrower interval than one of them alone, as
// independent features would (by 1/sqrt(2)).
TEST(OneParameter, CorrelatedFeaturesAreNotCountedTwice) {
  const synthetic::Model one = synthetic::one_parameter(0.02, 0.002, {1.0});
  synthetic::Model two = synthetic::one_parameter(0.02, 0.002, {1.0, 1.0});
  two.seed_correlation = 0.95;
  // One draw's ratio scatters widely (each calibration estimates its own seed scatter from
  // its own ~15 replicate dof): measured over 1000 seeds, mean 1.010, sd 0.34 (0.21 ..
  // 3.0). The mean of 64 draws (8 at each mu*): sd 0.042 (40000 resamples: 1e-4 quantile
  // 0.874); the bound 0.85 lies 3.8 sd below: P_ff ~ 8e-5 (the mean of the former 8 draws:
  // sd 0.12, P_ff 0.074). Independent features would give ~0.71.
  double ratio = 0;
  const int draws = 64;
  for (int d = 0; d < draws; ++d) {
    const double mu = 0.1 + 0.04 * (d % 8);
    const Result a = synthetic::draw(one, {mu}, 800 + d).result, b = synthetic::draw(two, {mu}, 800 + d).result;
    ratio +=
        (b.parameters[0].ci_high - b.parameters[0].ci_low) / (a.parameters[0].ci_high - a.parameters[0].ci_low) / draws;
  }
  std::printf("interval width, two correlated features / one: %.3f (independent would be ~0.71)\n", ratio);
  EXPECT_GT(ratio, 0.85);
}

// A seed scatter proportional to f (the same coefficient of variation, 3 %), estimated
// as such. Measured over 1000 seeds (100 at each mu*): one draw's estimate / true has
// mean 0.98, sd 0.18; its interval covers in 0.879 of the draws (binomial sd 0.010).
TEST(OneParameter, ProportionalSeedScatter) {
  synthetic::Model model = synthetic::one_parameter(0.03, 0.005);
  model.proportional = true;
  double ratio = 0;
  int covered = 0;
  const int draws = 20;
  for (int d = 0; d < draws; ++d) {
    const double mu = 0.05 + 0.04 * (d % 10);
    const synthetic::Draw draw = synthetic::draw(model, {mu}, 900 + d, {.scatter = ScatterModel::proportional});
    const double f = synthetic::stress_ratio(draw.result.parameters[0].estimate);  // the middle feature's factor is 1
    ratio += draw.result.seed_scatter_sd[1] / (0.03 * f) / draws;
    covered += synthetic::covered(draw, 0);
  }
  std::printf("proportional seed scatter: estimate / true %.3f, %d of %d intervals cover\n", ratio, covered, draws);
  // The mean of 20 (2 at each mu*): 0.980, sd 0.040 (100000 resamples: 1e-4 quantiles
  // 0.835, 1.134); the bounds lie >= 5.7 sd away: P_ff < 1e-5.
  EXPECT_NEAR(ratio, 1.0, 0.25);
  // P_ff = P(<= 11 of 20 | 0.879) = 2.7e-4 (resampled: 2.8e-4; 9e-4 at a coverage 2 sd
  // lower). The former >= 7 of 10: 0.025.
  EXPECT_GE(covered, 12);
}

// A parameter on a log scale: a stiffness-like E in [1e6, 1e9] Pa, features linear in
// log10(E). It is calibrated as log10(E) on [6, 9] would be on a linear scale: on the
// same measured values and seed the two give the same interval up to rounding, which the
// adaptive design (its hyperparameter fits) can amplify. Measured over 1000 seeds: the
// same ends and estimate to 1e-6 decades in 879 (the rest within 0.23 decades), the
// interval covers E* in 891, E identifiable in 999, ci_high / ci_low median 2.23 (99 %
// below 3.03, the largest 6.4). 20 draws, each count with its binomial tail:
TEST(OneParameter, LogScaleParameter) {
  synthetic::Model model;
  model.parameters = {{.name = "youngs_modulus_pa", .lo = 1e6, .hi = 1e9, .log_scale = true}};
  model.f = [](const std::vector<double>& t) {
    const double x = std::log10(t[0]);
    return std::vector<double>{0.2 + 0.1 * x, 0.5 + 0.05 * x};
  };
  model.seed_sd = {0.01, 0.01};
  model.measurement_sd = {0.005, 0.005};
  synthetic::Model linear = model;
  linear.parameters = {{.name = "log10_youngs_modulus", .lo = 6, .hi = 9}};
  linear.f = [](const std::vector<double>& t) { return std::vector<double>{0.2 + 0.1 * t[0], 0.5 + 0.05 * t[0]}; };
  const int draws = 20;
  int same = 0, covered = 0, identifiable = 0;
  std::vector<double> ratio;
  for (int d = 0; d < draws; ++d) {
    const synthetic::Draw draw = synthetic::draw(model, {3e7}, 31 + d);
    const ParameterResult& p = draw.result.parameters[0];
    const ParameterResult q = synthetic::calibrate(linear, draw.measured, 31 + d).parameters[0];
    if (d == 0) std::printf("%s", draw.result.text.c_str());
    same += std::abs(std::log10(p.ci_low) - q.ci_low) <= 1e-6 && std::abs(std::log10(p.ci_high) - q.ci_high) <= 1e-6 &&
            std::abs(std::log10(p.estimate) - q.estimate) <= 1e-6;
    covered += synthetic::covered(draw, 0);
    identifiable += p.identifiable;
    ratio.push_back(p.ci_high / p.ci_low);
  }
  std::printf("log scale: %d of %d as log10(E) on a linear scale, %d cover, %d identifiable, median ci ratio %.3f\n",
              same, draws, covered, identifiable, quantile(ratio, 0.5));
  EXPECT_GE(same, 12);          // P_ff = P(<= 11 of 20 | 0.879) = 2.7e-4 (9e-4 at a rate 2 sd lower)
  EXPECT_GE(covered, 12);       // P(<= 11 of 20 | 0.891) = 1.2e-4 (4e-4 at 2 sd lower)
  EXPECT_GE(identifiable, 18);  // P(<= 17 of 20 | 0.999) = 1e-6 (2e-4 at the rate's 95 % bound 0.994)
  // A factor, not an absolute width: the median of 20 ratios is 2.25, sd 0.07 (20000
  // resamples: the largest 2.57); the bound 3 lies 10 sd above: P_ff ~ 0.
  EXPECT_LT(quantile(ratio, 0.5), 3.0);
}

// mu with mu_r: tau/sigma = g(mu) + 0.8 mu_r at two stresses and a dilation feature.
// Four simulations in flight, 10 draws in the interior of the prior. The intervals are
// compared with the exact posterior's (true f, true variances): with correlated
// parameters misses come in pairs, so their count says little over 10 draws.
TEST(TwoParameters, RecoversMuAndRollingFriction) {
  const synthetic::Model model = synthetic::two_parameters(0.01, 0.005);
  Random random(99);
  int missed = 0, missed_exact = 0, draws_off = 0;  // draws_off: with an end off by > 0.3 of the exact width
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
      EXPECT_TRUE(p.identifiable) << draw.result.text;  // in all of 1000 x 2 measured: P_ff ~ 0
    }
    draws_off += std::max(end_error.end()[-1], end_error.end()[-2]) > 0.3;
    if (d == 0) std::printf("truth (%.3f, %.3f):\n%s", truth[0], truth[1], draw.result.text.c_str());
  }
  std::printf(
      "two parameters: %d of 20 intervals miss the truth (the exact posterior's: %d); %d of 10 draws with an "
      "end off by > 0.3 of the exact width\n",
      missed, missed_exact, draws_off);
  print_distribution("simulations", simulations);
  print_distribution("|end - exact end| / width", end_error);
  // Measured on 1000 draws with other seeds (both parameters identifiable in all): one
  // value's median 0.099, 90 % 0.18, 99 % 0.29, the largest 0.52; the two of a draw are
  // correlated (0.58), so a draw is off as a whole. The median of the 20 values: 0.103,
  // sd 0.018 (40000 resamples of 10 draws: the largest 0.192): P(> 0.2) < 1e-4.
  EXPECT_LE(quantile(end_error, 0.5), 0.2);
  // The former 90th percentile <= 0.25 (the second largest value: one draw with both ends
  // off does it) failed in 7.6 % of the resamples, the largest <= 0.4 in 3.0 %. Instead
  // count the draws: one draw's larger value exceeds 0.3 in 13 of 1000 (p = 0.013): at
  // most 2 of 10, P_ff = P(>= 3 of 10 | 0.013) = 2.5e-4 (9e-4 at p 2 sd higher).
  EXPECT_LE(draws_off, 2);
  // The largest, against gross failure: above its 99th percentile (0.32) one draw's larger
  // value has an exponential tail of mean excess 0.071, which puts 0.8 at 1.1e-5 per
  // draw: P_ff = 1.1e-4.
  EXPECT_LE(*std::max_element(end_error.begin(), end_error.end()), 0.8);
}

// Measured over 778 seeds: mu identifiable in all (its resolution fraction at most 0.009,
// the bound 0.1), cohesion flagged not identifiable in all, and said so. Its interval's
// width is a draw: the surrogate can read a slope in cohesion into the seed noise, and
// the interval covered <= 80 % of the prior in 15 of 778 (p = 0.019, the lowest 0.46):
// the former single draw's width_fraction > 0.8 failed with that probability. The wider
// of two draws' intervals: P_ff = p^2 = 3.7e-4 (8e-4 at p 2 sd higher).
TEST(TwoParameters, AParameterTheFeaturesIgnoreIsFlagged) {
  synthetic::Model model = synthetic::one_parameter(0.01, 0.005);
  model.parameters.push_back({.name = "cohesion_pa", .lo = 0, .hi = 100});
  double widest = 0;
  for (int d = 0; d < 2; ++d) {
    const synthetic::Draw draw = synthetic::draw(model, {0.2, 40}, 1300 + d, {}, 4);
    if (d == 0) std::printf("%s", draw.result.text.c_str());
    EXPECT_TRUE(draw.result.parameters[0].identifiable) << draw.result.text;
    EXPECT_FALSE(draw.result.parameters[1].identifiable) << draw.result.text;
    EXPECT_NE(draw.result.text.find("cohesion_pa: not identifiable"), std::string::npos) << draw.result.text;
    widest = std::max(widest, draw.result.parameters[1].width_fraction);
  }
  EXPECT_GT(widest, 0.8);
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
