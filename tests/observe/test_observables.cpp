// The derived observables: hand-computed values for the steady window, the statistics
// of replicates and the grouping by swept axes.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "observe/grouping.h"
#include "observe/shear_curve.h"
#include "observe/statistics.h"

namespace cofsweep::observe {
namespace {

TEST(SteadyWindow, IsTheSecondHalfOfTheDisplacement) {
  const std::vector<double> d{0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0};
  EXPECT_EQ(steady_window_start(d), 3u);  // 1.5 = half of 3.0 belongs to the window
  const std::vector<double> uneven{0.0, 0.2, 1.4, 1.6, 3.0};
  EXPECT_EQ(steady_window_start(uneven), 3u);
  EXPECT_EQ(steady_window_start(std::vector<double>{}), 0u);
}

TEST(SteadyState, MeansOverTheWindowPeakOverTheCurveForceRatioOfMeans) {
  const std::vector<double> d{0, 1, 2, 3, 4}, tau{10, 30, 20, 22, 24}, sigma{100, 100, 100, 110, 90};
  const std::vector<double> fs{1, 3, 2, 2, 4}, fn{10, 10, 10, 10, 30}, lid{5.0, 5.1, 5.2, 5.3, 5.5};
  const SteadyState s = steady_state({.displacement_m = d,
                                      .shear_stress_pa = tau,
                                      .normal_stress_pa = sigma,
                                      .shear_force_n = fs,
                                      .normal_force_n = fn,
                                      .lid_position_m = lid});
  EXPECT_EQ(s.tau_peak_pa, 30.0);
  EXPECT_DOUBLE_EQ(s.tau_steady_pa, 22.0);  // samples 2, 3, 4
  EXPECT_DOUBLE_EQ(s.sigma_steady_pa, 100.0);
  EXPECT_DOUBLE_EQ(s.force_ratio_steady, (8.0 / 3) / (50.0 / 3));  // ratio of the means, not mean of ratios
  EXPECT_DOUBLE_EQ(s.lid_rise_m, 0.5);
}

TEST(StressRatio, IsUndefinedWithoutLoad) {
  EXPECT_EQ(stress_ratio(50, 100), 0.5);
  EXPECT_TRUE(std::isnan(stress_ratio(50, 0)));
  const std::vector<double> tau{1, 2, 3}, sigma{2, 0, 6};
  const auto r = stress_ratios(tau, sigma);
  EXPECT_EQ(r[0], 0.5);
  EXPECT_TRUE(std::isnan(r[1]));
  EXPECT_EQ(r[2], 0.5);
  const std::vector<double> x{0, 1, 2, 3};
  EXPECT_DOUBLE_EQ(window_ratio(x, tau, std::vector<double>{2, 2, 6, 1}, 1, 3), 5.0 / 8.0);
  EXPECT_TRUE(std::isnan(window_ratio(x, tau, sigma, 5, 6)));
}

TEST(SampleStatistics, MeanStandardDeviationAndErrorOfTheMean) {
  const std::vector<double> v{2, 4, 4, 4, 5, 5, 7, 9};
  const SampleStatistics s = sample_statistics(v);
  EXPECT_EQ(s.n, 8u);
  EXPECT_DOUBLE_EQ(s.mean, 5.0);
  EXPECT_DOUBLE_EQ(s.sd, std::sqrt(32.0 / 7.0));
  EXPECT_DOUBLE_EQ(s.sem, std::sqrt(32.0 / 7.0) / std::sqrt(8.0));
  EXPECT_TRUE(std::isnan(sample_statistics(std::vector<double>{1.0}).sd));
  EXPECT_TRUE(std::isnan(mean(std::vector<double>{})));
}

TEST(SampleStatistics, PooledStandardDeviationWeighsGroupsByTheirDegreesOfFreedom) {
  // Group sums of squares 2 (dof 1) and 8 (dof 2); a single run adds nothing.
  EXPECT_DOUBLE_EQ(pooled_sd({{1, 3}, {0, 2, 4}, {7}}), std::sqrt(10.0 / 3.0));
  EXPECT_TRUE(std::isnan(pooled_sd({{1}, {2}})));
}

TEST(Grouping, SweptAxesAreTheVaryingColumnsButNotTheSeed) {
  const std::vector<std::string> names{"mu", "sigma_pre_pa", "seed", "d_p"};
  const std::vector<std::vector<double>> rows{
      {0.1, 1000, 1, 5e-4}, {0.1, 1000, 2, 5e-4}, {0.2, 1000, 1, 5e-4}, {0.1, 2000, 1, 5e-4}, {0.2, 2000, 2, 5e-4}};
  const auto varying = varying_columns(names, rows);
  EXPECT_EQ(varying, (std::vector<std::size_t>{0, 1}));
  const auto groups = group_rows(rows, varying);
  ASSERT_EQ(groups.size(), 4u);  // never two stresses in one group
  EXPECT_EQ(groups[0].key, (std::vector<double>{0.1, 1000}));
  EXPECT_EQ(groups[0].members, (std::vector<std::size_t>{0, 1}));
  EXPECT_EQ(groups[3].key, (std::vector<double>{0.2, 2000}));
  EXPECT_EQ(groups[3].members, (std::vector<std::size_t>{4}));
}

}  // namespace
}  // namespace cofsweep::observe

namespace cofsweep::observe {
namespace {

// A steady curve (a flat ratio with noise, a lid that stays put) and two that are not:
// a ratio rising 10 % across the window, a lid still rising 0.3 d_p; a peak at the end.
TEST(SteadyCheck, DriftsOfTheForceRatioAndTheLidAcrossTheWindow) {
  const double dp = 5e-4;
  std::vector<double> d, fs, fn, lid_flat, lid_rising, fs_rising, tau;
  for (int k = 0; k <= 100; ++k) {
    d.push_back(1e-5 * k);
    fn.push_back(1.0);
    fs.push_back(0.5 + 0.01 * ((k * 37) % 7 - 3));  // +-0.03 noise around 0.5
    fs_rising.push_back(0.5 * (1 + 0.2 * k / 100.0));
    lid_flat.push_back(0.004 + 1e-6 * ((k * 13) % 5 - 2));
    lid_rising.push_back(0.004 + 0.6 * dp * k / 100.0);
    tau.push_back(100.0 + k);
  }
  ShearCurve c{.displacement_m = d,
               .shear_stress_pa = fs,
               .shear_force_n = fs,
               .normal_force_n = fn,
               .lid_position_m = lid_flat};
  const SteadyCheck flat = check_steady(c, dp);
  EXPECT_TRUE(flat.steady);
  EXPECT_LT(std::abs(flat.force_ratio_drift), 0.02);
  EXPECT_FALSE(flat.peak_at_end);
  c.shear_force_n = fs_rising;
  const SteadyCheck rising = check_steady(c, dp);
  EXPECT_FALSE(rising.steady);
  EXPECT_NEAR(rising.force_ratio_drift, 0.1 / 1.15, 1e-3);  // +10 % of 0.5 over a window whose mean is 0.575
  c.shear_force_n = fs;
  c.lid_position_m = lid_rising;
  const SteadyCheck dilating = check_steady(c, dp);
  EXPECT_FALSE(dilating.steady);
  EXPECT_NEAR(dilating.lid_drift_dp, 0.3, 1e-9);
  c.shear_stress_pa = tau;
  EXPECT_TRUE(check_steady(c, dp).peak_at_end);
  EXPECT_NEAR(fitted_slope(std::vector<double>{0, 1, 2}, std::vector<double>{1, 3, 5}), 2.0, 1e-12);
}

// The fitted drift's standard error against the drift's actual scatter over realisations
// of stationary AR(1) noise (sd 5 % of the ratio) about a flat ratio: the fraction of
// windows whose drift is within 1.645 standard errors of zero is the nominal 90 % where
// the window holds many correlation lengths (white noise over 75 samples; rho 0.5 over
// 300), within +-0.04 over 1000 draws. A short window of a slow swing (rho 0.9, 75
// samples, like the DEM's 30 d_p cell) has its error underestimated (docs/physics.md
// section 5.3), and the check must still call such noise steady in at least 88 % of
// windows while flagging a real 30 % rise in at least 93 %.
// The rates cofsweep gives, measured over 300 generator seeds of 1000 draws each (their
// scatter is the binomial one): white within 0.905 (sd 0.0095), medium within 0.890 (sd
// 0.0093; the numpy prototype's 0.881 was lower), slow within 0.714 (sd 0.014), slow
// steady 0.921 (sd 0.0088), slow flagged 0.979 (sd 0.0046); white steady and flagged
// 1.000 (9 of 300000 windows not steady, all flagged). Each bound below is >= 3.7
// binomial sd from the measured rate; the exact binomial tails are in the comments.
struct Ar1Panel {
  double within_nominal = 0;  // |drift| < 1.645 se
  double steady = 0;          // check_steady's verdict on the noise alone
  double flagged = 0;         // ... and with a 30 % rise across the window added
};
Ar1Panel ar1_panel(double rho, int n, int draws, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  Ar1Panel out;
  const double dp = 5e-4;
  for (int t = 0; t < draws; ++t) {
    std::vector<double> d, fs, fs_rising, fn, lid;
    double e = normal(rng) / std::sqrt(1 - rho * rho);
    for (int k = 0; k < 2 * n; ++k) {  // the window is the second half
      if (k > 0) e = rho * e + normal(rng);
      const double x = static_cast<double>(k) / (2 * n - 1);
      d.push_back(1e-3 * x);
      const double noise = 0.05 * std::sqrt(1 - rho * rho) * e;
      fs.push_back(0.5 * (1 + noise));
      fs_rising.push_back(0.5 * (1 + noise + 0.6 * (x - 0.75)));  // 0.3 across the second half
      fn.push_back(1.0);
      lid.push_back(0.004);
    }
    ShearCurve c{.displacement_m = d, .shear_force_n = fs, .normal_force_n = fn, .lid_position_m = lid};
    const SteadyCheck flat = check_steady(c, dp);
    out.within_nominal += std::abs(flat.force_ratio_drift) < 1.645 * flat.force_ratio_drift_se;
    out.steady += flat.steady;
    c.shear_force_n = fs_rising;
    out.flagged += !check_steady(c, dp).steady;
  }
  out.within_nominal /= draws;
  out.steady /= draws;
  out.flagged /= draws;
  return out;
}

TEST(SteadyCheck, TheDriftErrorMatchesTheScatterOfCorrelatedNoise) {
  const Ar1Panel white = ar1_panel(0.0, 75, 1000, 11);
  EXPECT_NEAR(white.within_nominal, 0.90, 0.04);  // 0.905: 3.7 sd below 0.94, 4.9 above 0.86; P_ff 3e-5
  EXPECT_GT(white.steady, 0.99);                  // 1.000: P_ff ~ 0
  EXPECT_GT(white.flagged, 0.99);                 // 1.000: P_ff ~ 0
  const Ar1Panel medium = ar1_panel(0.5, 300, 1000, 12);
  EXPECT_NEAR(medium.within_nominal, 0.89, 0.04);  // 0.890: 4.0 sd from each bound; P_ff 5e-5 (was 0.88: 3.0 sd, 7e-4)
  const Ar1Panel slow = ar1_panel(0.9, 75, 1000, 13);
  EXPECT_LT(slow.within_nominal, 0.80) << "the underestimate the docs state";  // 0.714: 6.1 sd; P_ff 3e-10
  EXPECT_GT(slow.steady, 0.88);                                                // 0.921: 4.8 sd; P_ff 4e-6
  EXPECT_GT(slow.flagged, 0.93);                                               // 0.979: 11 sd; P_ff ~ 0
}

TEST(InertialNumber, IsShearRateTimesDiameterOverTheConfinementTime) {
  // 0.1 m/s over a 5 mm band = 20 /s; d = 0.5 mm; sqrt(2000 / 2500) = 0.894 m/s.
  EXPECT_NEAR(inertial_number(20.0, 5e-4, 2000.0, 2500.0), 20.0 * 5e-4 / std::sqrt(0.8), 1e-15);
}

}  // namespace
}  // namespace cofsweep::observe
