// What a fit compares: the preshear and yield ratios of each measured level with their
// measurement variances, against hand-computed values and the real glass-bead file.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "measured/measured_csv.h"
#include "observe/calibration_targets.h"

namespace cofsweep::observe {
namespace {

using namespace cofsweep::measured;  // the measured data the observables are taken from

MeasuredTest run(const std::string& test, const std::string& phase, std::vector<std::pair<double, double>> samples,
                 double displacement_step = NAN) {
  MeasuredTest t{.id = test, .phase = phase};
  for (std::size_t k = 0; k < samples.size(); ++k) {
    t.samples.push_back({.normal_stress_pa = samples[k].first,
                         .shear_stress_pa = samples[k].second,
                         .displacement_m = displacement_step * static_cast<double>(k)});
  }
  return t;
}

TEST(CalibrationTargets, ReplicatePreshearIntervalsGiveTheVarianceOfTheirMean) {
  MeasuredData d;
  // Three preshear intervals of a level (ratios 0.40, 0.42, 0.44 over their last samples).
  for (double ratio : {0.40, 0.42, 0.44})
    d.tests.push_back(run("1", "preshear", {{1000, 999 * ratio}, {1000, 1000 * ratio}}));
  // Three failure intervals: peaks (500, 260), (600, 300), (700, 345): a line with residuals.
  d.tests.push_back(run("1", "shear", {{500, 200}, {500, 260}, {500, 250}}));
  d.tests.push_back(run("1", "shear", {{600, 300}, {600, 280}}));
  d.tests.push_back(run("1", "shear", {{700, 345}}));
  const auto t = calibration_targets(d);
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].preshear_intervals, 3u);
  EXPECT_NEAR(t[0].sigma_pre_pa, 1000.0, 1e-9);
  EXPECT_NEAR(t[0].preshear_ratio, (1999 * 0.40 + 1999 * 0.42 + 1999 * 0.44) / 3 / 2000, 1e-12);
  EXPECT_NEAR(t[0].preshear_ratio_variance, std::pow(0.02 * 1999 / 2000, 2) / 3, 1e-12);  // sd 0.02, n 3
  ASSERT_EQ(t[0].failure_ratio.size(), 3u);
  EXPECT_NEAR(t[0].failure_ratio[0], 260.0 / 500, 1e-12);
  EXPECT_NEAR(t[0].failure_sigma_pa[2], 700.0, 1e-12);
  // Line through (500,260), (600,300), (700,345): slope 0.425, residuals 5/6, -5/3, 5/6,
  // their squares summed over n - 2 = 1 degree of freedom.
  const double residual_variance = 25.0 / 36 + 100.0 / 36 + 25.0 / 36;
  EXPECT_NEAR(t[0].failure_ratio_variance[1], residual_variance / (600.0 * 600.0), 1e-9);
}

// An analysis report: one preshear reading and single yield readings per level. The
// preshear point takes the yield points' residual variance about their line (one reading
// of this instrument on this sample) over sigma_pre^2; a stated --measurement-sd replaces
// it; with two yield points nothing gives it (variance 0, no description).
TEST(CalibrationTargets, AReportsPreshearPointTakesTheScatterOfItsYieldPoints) {
  MeasuredData d;
  d.tests.push_back(run("1", "preshear", {{2000, 800}}));
  // Yield points about tau = 100 + 0.4 sigma with residuals +10, -20, +10: residual
  // variance (100 + 400 + 100) / (3 - 2) = 600 Pa^2.
  d.tests.push_back(run("1", "shear", {{500, 310}}));
  d.tests.push_back(run("1", "shear", {{1000, 480}}));
  d.tests.push_back(run("1", "shear", {{1500, 710}}));
  auto t = calibration_targets(d);
  ASSERT_EQ(t.size(), 1u);
  EXPECT_TRUE(t[0].preshear_single_reading);
  EXPECT_NEAR(t[0].preshear_ratio, 0.4, 1e-12);
  EXPECT_NEAR(t[0].locus_residual_variance_pa2, 600.0, 1e-9);
  EXPECT_NEAR(t[0].preshear_ratio_variance, 600.0 / (2000.0 * 2000.0), 1e-15);
  EXPECT_NEAR(t[0].failure_ratio_variance[1], 600.0 / (1000.0 * 1000.0), 1e-15);
  EXPECT_NE(t[0].preshear_noise.find("the scatter of its 3 yield points"), std::string::npos) << t[0].preshear_noise;
  set_single_reading_sd(t[0], 0.05);
  EXPECT_NEAR(t[0].preshear_ratio_variance, std::pow(0.05 * 0.4, 2), 1e-15);
  EXPECT_NEAR(t[0].failure_ratio_variance[1], 600.0 / (1000.0 * 1000.0), 1e-15) << "the locus's own scatter stays";
  EXPECT_NE(t[0].preshear_noise.find("--measurement-sd, 5 %"), std::string::npos) << t[0].preshear_noise;

  d.tests.pop_back();  // two yield points: no scatter to take
  t = calibration_targets(d);
  EXPECT_EQ(t[0].preshear_ratio_variance, 0.0);
  EXPECT_TRUE(t[0].preshear_noise.empty());
  set_single_reading_sd(t[0], 0.02);
  EXPECT_NEAR(t[0].preshear_ratio_variance, std::pow(0.02 * 0.4, 2), 1e-15);
  EXPECT_NEAR(t[0].failure_ratio_variance[0], std::pow(0.02 * 310.0 / 500.0, 2), 1e-15);
  // An interval export's preshear (many samples) is no single reading.
  MeasuredData e;
  std::vector<std::pair<double, double>> samples(40, {2000.0, 800.0});
  e.tests.push_back(run("1", "preshear", samples));
  EXPECT_FALSE(calibration_targets(e)[0].preshear_single_reading);
}

TEST(CalibrationTargets, OneSimulatedCurveUsesItsSecondHalfAndBatchMeans) {
  MeasuredData d;
  std::vector<std::pair<double, double>> s;
  for (int k = 0; k <= 100; ++k) s.push_back({2000, k < 50 ? 600.0 : 1000.0 + ((k % 2) ? 20.0 : -20.0)});
  d.tests.push_back(run("a", "", s, 1e-5));
  const auto t = calibration_targets(d);
  ASSERT_EQ(t.size(), 1u);
  EXPECT_NEAR(t[0].preshear_ratio, 0.5, 2e-4) << "the rise in the first half is not in the steady value";
  EXPECT_GT(t[0].preshear_ratio_variance, 0.0);
  EXPECT_LT(std::sqrt(t[0].preshear_ratio_variance), 0.005);
  EXPECT_TRUE(t[0].failure_ratio.empty());
}

// The peak as the objectives take it: the largest mean ratio of a running window of 5 %
// of the samples (3 at least), not a single sample's excursion.
TEST(CalibrationTargets, ThePeakIsTheLargestRunningWindowRatio) {
  // 100 samples: the window is 5. A plateau at 0.5 with one spike of 0.9 and a broad bump
  // of 0.7 over 6 samples: the spike's window mean is 0.58, the bump's 0.7.
  std::vector<double> tau(100, 500.0), sigma(100, 1000.0);
  tau[20] = 900;
  for (int k = 60; k < 66; ++k) tau[k] = 700;
  EXPECT_EQ(peak_window(100), 5u);
  EXPECT_EQ(peak_window(10), 3u);
  EXPECT_EQ(peak_window(2), 2u);
  EXPECT_NEAR(peak_ratio(tau, sigma), 0.7, 1e-12);
  // A ratio of sums: the window's forces, not the mean of the per-sample ratios.
  const std::vector<double> a{1, 1, 1}, b{1, 2, 3};
  EXPECT_NEAR(peak_ratio(a, b), 3.0 / 6.0, 1e-12);
  EXPECT_TRUE(std::isnan(peak_ratio({}, {})));
}

TEST(CalibrationTargets, CurveBinsCoverTheDisplacementAndHoldItsLastSample) {
  const auto edges = curve_bin_edges(0.003);
  ASSERT_EQ(edges.size(), kCurveBins + 1);
  EXPECT_EQ(edges.front(), 0.0);
  EXPECT_NEAR(edges[1], 0.003 / kCurveBins, 1e-15);
  EXPECT_GT(edges.back(), 0.003);
  // 0, 0.1 .. 3 mm: ratio k/10 of displacement k; each bin's ratio of sums, by hand.
  std::vector<double> x, num, den;
  for (int k = 0; k <= 30; ++k) x.push_back(1e-4 * k), num.push_back(k), den.push_back(10);
  const auto bins = binned_ratios(x, num, den, edges);
  ASSERT_EQ(bins.size(), kCurveBins);
  // Bin 0 is [0, 0.375) mm: samples 0..3, mean ratio 0.15; the last bin [2.625, 3] mm:
  // samples 27..30, 2.85.
  EXPECT_NEAR(bins.front(), (0 + 1 + 2 + 3) / 40.0, 1e-12);
  EXPECT_NEAR(bins.back(), (27 + 28 + 29 + 30) / 40.0, 1e-12);
}

// The white-noise estimate from second differences: a smooth rise cancels, Gaussian noise
// of known sd is found within its sampling error. The estimate's relative sd is
// sqrt(2 (1 + 2 (16 + 1) / 36) / n) = 1.97 / sqrt(n) (neighbouring second differences are
// correlated -2/3 and 1/6): 4.4 % for 2000 samples, 1.4 % for the 20000 here.
TEST(CalibrationTargets, WhiteNoiseVarianceIgnoresASmoothTrend) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 0.01);
  std::vector<double> y;
  for (int k = 0; k < 20000; ++k) y.push_back(0.6 * (1 - std::exp(-k / 3000.0)) + noise(rng));
  // Measured over 3000 seeds: estimate / true mean 1.000, sd 0.0137 (largest deviation
  // 0.054); bound at 7 % = 5.1 sd: P_ff ~ 3e-7. (The former 2000 samples with 10 %:
  // sd 0.045, 2.2 sd, 128 of 5000 seeds outside: P_ff 0.026.)
  EXPECT_NEAR(white_noise_variance(y), 1e-4, 0.07e-4);
  std::vector<double> smooth;
  for (int k = 0; k < 100; ++k) smooth.push_back(0.3 + 0.002 * k);
  EXPECT_NEAR(white_noise_variance(smooth), 0.0, 1e-20);
  EXPECT_EQ(white_noise_variance(std::vector<double>{1.0, 2.0}), 0.0);
}

TEST(CalibrationTargets, TheFirstPreshearIntervalGivesThePeakAndTheCurve) {
  MeasuredData d;
  // A curve with displacement (1 mm in 81 samples): a rise to a peak of 0.8 at 0.1 mm, then
  // 0.5; a second preshear interval without a peak must not change the level's peak.
  std::vector<std::pair<double, double>> first, second;
  for (int k = 0; k <= 80; ++k) {
    const double x = k / 80.0;
    first.push_back({1000, 1000 * (x < 0.1 ? 8 * x : x < 0.2 ? 0.8 : 0.5)});
    second.push_back({1000, 500});
  }
  d.tests.push_back(run("1", "preshear", first, 1e-3 / 80));
  d.tests.push_back(run("1", "preshear", second, 1e-3 / 80));
  const auto t = calibration_targets(d);
  ASSERT_EQ(t.size(), 1u);
  EXPECT_NEAR(t[0].preshear_peak_ratio, 0.8, 1e-12);  // the window (4 samples) fits in the plateau
  ASSERT_EQ(t[0].curve_ratio.size(), kCurveBins);
  EXPECT_NEAR(t[0].curve_edges_m.back(), 1e-3, 1e-11);  // just past the last sample
  EXPECT_NEAR(t[0].curve_ratio.back(), 0.5, 1e-12);
  // A noiseless curve: its kinks are all the estimate sees as noise: second differences
  // -0.1 at the peak's start, -0.3 and +0.3 at the drop, over 6 x 79; the last bin's mean
  // is over its 11 samples (0.875 .. 1 mm).
  EXPECT_NEAR(t[0].curve_ratio_variance.back(), 0.19 / (6 * 79) / 11, 1e-15);
  // Without displacement (an instrument export): a peak but no curve.
  MeasuredData e;
  e.tests.push_back(run("1", "preshear", first));
  const auto u = calibration_targets(e);
  EXPECT_NEAR(u[0].preshear_peak_ratio, 0.8, 1e-12);
  EXPECT_TRUE(u[0].curve_ratio.empty());
}

TEST(CalibrationTargets, TheGlassBeadMeasurementHasOneLevelAtNineKilopascal) {
  const MeasuredData d =
      read_measured_csv(std::string(COFSWEEP_TEST_DATA_DIR) + "/measured/glass-beads-0.5mm-mineral-oil.v2.csv");
  const auto t = calibration_targets(d);
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].preshear_intervals, 7u);
  // The instrument's preshear point is 8978 / 2921 Pa; cofsweep's rule (docs/measured-data.md)
  // gives 8997 / 2934 from the same intervals.
  EXPECT_NEAR(t[0].sigma_pre_pa, 8978, 0.003 * 8978);
  EXPECT_NEAR(t[0].preshear_ratio, 2921.0 / 8978, 0.01 * 2921.0 / 8978);
  EXPECT_GT(t[0].preshear_ratio_variance, 0.0);
  // The instrument's seven failure points.
  const double sigma[] = {3706, 4267, 4848, 5525, 6057, 6663, 7250}, tau[] = {1704, 2004, 2271, 2641, 3009, 3325, 3269};
  ASSERT_EQ(t[0].failure_ratio.size(), 7u);
  for (int k = 0; k < 7; ++k) {
    EXPECT_NEAR(t[0].failure_sigma_pa[k], sigma[k], 1.0) << k;
    EXPECT_NEAR(t[0].failure_ratio[k], tau[k] / sigma[k], 1e-3) << k;
    EXPECT_GT(t[0].failure_ratio_variance[k], 0.0);
  }
  EXPECT_THROW(calibration_targets(MeasuredData{.tests = {run("x", "shear", {{1, 1}})}}), std::invalid_argument);
}

}  // namespace
}  // namespace cofsweep::observe
