// What a fit compares: the preshear and yield ratios of each measured level with their
// measurement variances, against hand-computed values and the real glass-bead file.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "observe/calibration_targets.h"
#include "observe/measured_csv.h"

namespace cofsweep::observe {
namespace {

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
  for (double ratio : {0.40, 0.42, 0.44}) d.tests.push_back(run("1", "preshear", {{1000, 999 * ratio}, {1000, 1000 * ratio}}));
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
