// The yield-locus evaluation on cases computed by hand (docs/measured-data.md has the
// formulas): a cohesionless locus through the origin, a cohesive one, the fallback
// circle, the clamp of a negative intercept, and what is undefined.
#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <vector>

#include "measured/measured_csv.h"
#include "observe/yield_locus.h"

namespace {

using cofsweep::observe::evaluate_yield_locus;
using cofsweep::observe::StressPoint;
using cofsweep::observe::YieldLocus;

constexpr double kPa = 1e-6;   // absolute tolerance of stresses computed by hand to 1e-6 Pa
constexpr double kDeg = 1e-6;  // and of angles, in degrees

TEST(YieldLocus, CohesionlessLineThroughTheOrigin) {
  // tau = 0.5 sigma: phi_lin = atan(0.5); with c = 0 the circle through (4000, 1800)
  // tangent to the locus has its centre at p = (sigma - sqrt(sigma^2 - cos^2 (sigma^2 + tau^2))) / cos^2
  // = 4025.30..., radius p sin(phi), so phi_e = phi_lin.
  const YieldLocus l = evaluate_yield_locus(StressPoint{4000, 1800}, {{1000, 500}, {2000, 1000}, {3000, 1500}});
  EXPECT_NEAR(*l.phi_lin_deg, 26.565051177, kDeg);
  EXPECT_NEAR(*l.cohesion_pa, 0.0, kPa);
  EXPECT_EQ(*l.tensile_strength_pa, 0.0);
  EXPECT_FALSE(std::signbit(*l.tensile_strength_pa));  // 0, not -0
  EXPECT_NEAR(*l.sigma_c_pa, 0.0, kPa);
  EXPECT_NEAR(*l.sigma_1_pa, 5825.498649, kPa);
  EXPECT_NEAR(*l.phi_e_deg, *l.phi_lin_deg, kDeg);
  EXPECT_NEAR(*l.phi_sf_deg, 24.227745318, kDeg);
  EXPECT_FALSE(l.ff_c.has_value()) << "c = 0: ff_c is infinite";
  EXPECT_FALSE(l.intercept_clamped);
  EXPECT_FALSE(l.circle_at_preshear_sigma);
}

TEST(YieldLocus, CohesiveLocus) {
  // tau = 300 + 0.4 sigma: sigma_t = -300 / 0.4 = -750, sigma_c = 2 c (1 + sin) / cos = 886.2198.
  const YieldLocus l = evaluate_yield_locus(StressPoint{4000, 1850}, {{1000, 700}, {2000, 1100}, {3000, 1500}});
  EXPECT_NEAR(*l.phi_lin_deg, 21.801409486, kDeg);
  EXPECT_NEAR(*l.cohesion_pa, 300.0, kPa);
  EXPECT_NEAR(*l.tensile_strength_pa, -750.0, kPa);
  EXPECT_NEAR(*l.sigma_c_pa, 886.219777, kPa);
  EXPECT_NEAR(*l.sigma_1_pa, 6166.788593, kPa);
  EXPECT_NEAR(*l.phi_e_deg, 25.865765, kDeg);
  EXPECT_NEAR(*l.ff_c, *l.sigma_1_pa / *l.sigma_c_pa, 1e-12);
  EXPECT_FALSE(l.circle_at_preshear_sigma);
}

TEST(YieldLocus, PreshearPointAboveTheLocusTakesTheCircleTangentAtSigmaPre) {
  // The locus gives 300 + 0.4 * 4000 = 1900 < 2000 at sigma_pre: no circle through the
  // preshear point touches it. The circle tangent at (4000, 1900): centre 4000 + 1900 * 0.4
  // = 4760, radius 1900 / cos(phi) = 2046.3627.
  const YieldLocus l = evaluate_yield_locus(StressPoint{4000, 2000}, {{1000, 700}, {2000, 1100}, {3000, 1500}});
  EXPECT_TRUE(l.circle_at_preshear_sigma);
  const double radius = 1900.0 * std::sqrt(1.0 + 0.4 * 0.4);
  EXPECT_NEAR(*l.sigma_1_pa, 4760.0 + radius, kPa);
  EXPECT_NEAR(*l.phi_e_deg, std::asin(radius / 4760.0) * 180.0 / M_PI, kDeg);
  EXPECT_NEAR(*l.phi_sf_deg, 26.565051177, kDeg);
}

TEST(YieldLocus, NegativeInterceptIsNoCohesionWithTheSlopeKept) {
  const YieldLocus l = evaluate_yield_locus(StressPoint{4000, 1800}, {{1000, 400}, {2000, 1000}, {3000, 1600}});
  EXPECT_TRUE(l.intercept_clamped);
  EXPECT_EQ(*l.cohesion_pa, 0.0);
  EXPECT_NEAR(*l.phi_lin_deg, std::atan(0.6) * 180.0 / M_PI, kDeg);
  EXPECT_EQ(*l.sigma_c_pa, 0.0);
  EXPECT_NEAR(*l.sigma_1_pa, 5435.116603, kPa);
  EXPECT_NEAR(*l.phi_e_deg, *l.phi_lin_deg, kDeg);
  EXPECT_FALSE(l.ff_c.has_value());
}

TEST(YieldLocus, NoEffectiveAngleWhenTheMinorPrincipalStressIsNegative) {
  // A strongly cohesive locus and a low preshear: the circle reaches below sigma = 0.
  const YieldLocus l = evaluate_yield_locus(StressPoint{500, 900}, {{100, 1010}, {200, 1020}, {300, 1030}});
  EXPECT_NEAR(*l.sigma_1_pa, 1062.623543, kPa);
  EXPECT_FALSE(l.phi_e_deg.has_value());
  EXPECT_NEAR(*l.ff_c, 0.480831, 1e-6);
}

TEST(YieldLocus, UndefinedValuesStayEmpty) {
  // No preshear: the locus but no circle.
  YieldLocus l = evaluate_yield_locus(std::nullopt, {{1000, 700}, {2000, 1100}});
  EXPECT_NEAR(*l.cohesion_pa, 300.0, kPa);
  EXPECT_TRUE(l.sigma_c_pa.has_value());
  EXPECT_FALSE(l.sigma_1_pa || l.phi_e_deg || l.ff_c || l.phi_sf_deg || l.preshear);
  // One point, or all at one normal stress: no locus, only the preshear angle.
  for (const std::vector<StressPoint>& points :
       {std::vector<StressPoint>{{1000, 700}}, std::vector<StressPoint>{{1000, 700}, {1000, 800}}, {}}) {
    l = evaluate_yield_locus(StressPoint{4000, 1000}, points);
    EXPECT_FALSE(l.phi_lin_deg || l.cohesion_pa || l.tensile_strength_pa || l.sigma_c_pa || l.sigma_1_pa || l.ff_c ||
                 l.phi_e_deg);
    EXPECT_NEAR(*l.phi_sf_deg, std::atan(0.25) * 180.0 / M_PI, kDeg);
    EXPECT_EQ(l.points.size(), points.size());
  }
  // A falling locus: angle and intercept, nothing built on them.
  l = evaluate_yield_locus(StressPoint{4000, 1000}, {{1000, 900}, {2000, 800}});
  EXPECT_LT(*l.phi_lin_deg, 0.0);
  EXPECT_FALSE(l.tensile_strength_pa || l.sigma_c_pa || l.sigma_1_pa || l.phi_e_deg);
}

TEST(YieldLocus, SteadyPreshearAndFailurePointsFromSamples) {
  const std::vector<StressPoint> ramp = {{9000, 100}, {9010, 2000}, {8990, 3000}, {9000, 3100}};
  const StressPoint steady = cofsweep::observe::steady_preshear_point(ramp, 2);
  EXPECT_DOUBLE_EQ(steady.sigma_pa, 8995.0);
  EXPECT_DOUBLE_EQ(steady.tau_pa, 3050.0);
  const StressPoint all = cofsweep::observe::steady_preshear_point(ramp, 20);  // fewer samples than the window
  EXPECT_DOUBLE_EQ(all.tau_pa, 8200.0 / 4.0);
  const StressPoint peak = cofsweep::observe::failure_point({{3600, 1500}, {3706, 1704}, {3650, 1704}, {3612, 1531}});
  EXPECT_EQ(peak.sigma_pa, 3706.0);  // the normal stress of the sample of largest shear stress, the first of equals
  EXPECT_EQ(peak.tau_pa, 1704.0);

  // Two preshear intervals of one level give one preshear point, their mean.
  const YieldLocus l = cofsweep::observe::yield_locus_from_intervals(
      {{{9000, 2800}}, {{8980, 3000}}, {}}, {{{1000, 0}, {1000, 500}}, {{2000, 900}, {2000, 1000}}}, 1);
  EXPECT_DOUBLE_EQ(l.preshear->sigma_pa, 8990.0);
  EXPECT_DOUBLE_EQ(l.preshear->tau_pa, 2900.0);
  ASSERT_EQ(l.points.size(), 2U);
  EXPECT_EQ(l.points[1].tau_pa, 1000.0);
}

TEST(YieldLocus, EveryTestOfAMeasuredFileIsOneLevel) {
  using cofsweep::measured::MeasuredSample;
  auto sample = [](double sigma, double tau) {
    MeasuredSample m;
    m.normal_stress_pa = sigma;
    m.shear_stress_pa = tau;
    return m;
  };
  cofsweep::measured::MeasuredData data;
  data.tests = {{"a", "preshear", 2, {sample(4000, 1800)}}, {"a", "shear", 4, {sample(1000, 500)}},
                {"a", "preshear", 6, {sample(4000, 1800)}}, {"a", "shear", 8, {sample(2000, 1000)}},
                {"b", "shear", 10, {sample(1000, 700)}},    {"b", "", 12, {sample(2000, 1100)}}};
  const auto loci = cofsweep::observe::yield_loci(data);
  ASSERT_EQ(loci.size(), 2U);
  EXPECT_EQ(loci[0].test, "a");
  EXPECT_NEAR(*loci[0].locus.sigma_1_pa, 5825.498649, kPa);
  EXPECT_EQ(loci[1].test, "b");
  EXPECT_FALSE(loci[1].locus.preshear.has_value());
  EXPECT_NEAR(*loci[1].locus.cohesion_pa, 300.0, kPa);
}

}  // namespace
