// The three-phase shear test on a small, soft cell: deterministic, in equilibrium after
// settling, holding sigma_pre during shear, failing with a message that says what to
// change.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "dem/packing.h"
#include "dem/world.h"
#include "shear/protocol.h"
#include "shear/small_case.h"

namespace cofsweep::shear {
namespace {

using namespace cofsweep::dem;

TEST(ShearTest, SameSeedGivesBitIdenticalSeries) {
  const CaseParameters p = small_case();
  const CaseResult a = run_shear_test(p);
  const CaseResult b = run_shear_test(p);
  ASSERT_GT(a.shear.size(), 20u);
  EXPECT_EQ(a.shear.shear_force_n, b.shear.shear_force_n);
  EXPECT_EQ(a.shear.normal_force_n, b.shear.normal_force_n);
  EXPECT_EQ(a.shear.lid_position_m, b.shear.lid_position_m);
  EXPECT_EQ(a.consolidation.normal_force_n, b.consolidation.normal_force_n);
  EXPECT_EQ(a.settle.kinetic_energy_j, b.settle.kinetic_energy_j);
  EXPECT_EQ(a.steps, b.steps);
  CaseParameters other = p;
  other.seed = 2;
  EXPECT_NE(run_shear_test(other).shear.shear_force_n, a.shear.shear_force_n) << "the seed must matter";
}

// The protocol is a straight run of named phases (settle, consolidation, shear, the
// shear-to-failure stages); each ends in its own contract, seen through the phase hook in
// this order: the settled bed's kinetic energy below settle.energy_ratio x n m g d_p;
// the lid at sigma_pre (the last four consolidation samples within consolidate.tolerance);
// the ring at the shear displacement; one yield point per failure stress, each past its
// peak or at the stage's limit.
TEST(ShearTest, EachPhaseEndsInItsOwnContract) {
  CaseParameters p = small_case();
  p.failure_normal_stresses_pa = {800.0, 1400.0};
  std::vector<std::string> phases;
  double settled_energy = -1, energy_scale = 0, ring_at_shear_end = -1, ring_at_start = 0;
  const CaseResult r = run_shear_test(p, {}, [&](World& w, const char* phase) {
    phases.emplace_back(phase);
    const Particles& q = w.particles();
    if (phases.back() == "settle") {
      settled_energy = 0;
      for (std::size_t i = 0; i < q.size(); ++i) {
        settled_energy += 0.5 * q.mass[i] * (q.vx[i] * q.vx[i] + q.vy[i] * q.vy[i] + q.vz[i] * q.vz[i]);
        energy_scale += q.mass[i] * p.gravity_m_s2 * p.particle_diameter_m;
      }
    }
    if (phases.back() == "consolidation") ring_at_start = w.mesh(0).displacement().x;
    if (phases.back() == "shear") ring_at_shear_end = w.mesh(0).displacement().x;
  });
  EXPECT_EQ(phases, (std::vector<std::string>{"settle", "consolidation", "shear", "failure"}));
  EXPECT_TRUE(r.settled);
  // The criterion is on the sampled energy (rotations included); the translational part
  // at the phase's end is below it too.
  EXPECT_LT(settled_energy, p.settle_energy_ratio * energy_scale);
  EXPECT_TRUE(r.consolidated);
  const auto& sigma = r.consolidation.normal_stress_pa;
  ASSERT_GE(sigma.size(), 4u);
  const double last_four =
      (sigma[sigma.size() - 1] + sigma[sigma.size() - 2] + sigma[sigma.size() - 3] + sigma[sigma.size() - 4]) / 4.0;
  EXPECT_LT(std::abs(last_four - p.sigma_pre_pa), p.consolidate_tolerance * p.sigma_pre_pa);
  EXPECT_GE(ring_at_shear_end - ring_at_start, p.shear_displacement_m * (1.0 - 1e-9));
  EXPECT_NEAR(r.shear.displacement_m.back(), p.shear_displacement_m, p.sample_interval_m);
  ASSERT_EQ(r.yield_points.size(), 2u);
  ASSERT_EQ(r.failure.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_EQ(r.yield_points[k].sigma_set_pa, p.failure_normal_stresses_pa[k]);
    EXPECT_GT(r.yield_points[k].tau_pa, 0.0);
    EXPECT_TRUE(r.yield_points[k].peak_passed ||
                r.failure[k].displacement_m.back() - r.failure[k].displacement_m.front() >=
                    p.failure_max_displacement_m * (1.0 - 1e-9) - p.sample_interval_m);
  }
  EXPECT_EQ(r.steps,
            r.settle_timing.steps + r.consolidation_timing.steps + r.shear_timing.steps + r.failure_timing.steps);
}

TEST(ShearTest, ServoHoldsSigmaAndTheAreaCorrectionIsApplied) {
  const CaseParameters p = small_case();
  const CaseResult r = run_shear_test(p);
  EXPECT_TRUE(r.settled);
  EXPECT_TRUE(r.consolidated);
  EXPECT_EQ(r.n_particles, p.particle_count);
  // The integral term removes the offset a P-controller leaves when the bed dilates:
  // mean sigma over the steady half within 2 % of sigma_pre.
  EXPECT_NEAR(r.sigma_steady_pa, p.sigma_pre_pa, 0.02 * p.sigma_pre_pa);
  const double radius = 0.5 * p.cell.cell_diameter_m;
  for (std::size_t k = 0; k < r.shear.size(); ++k) {
    const double area = sheared_area_m2(radius, r.shear.displacement_m[k]);
    ASSERT_DOUBLE_EQ(r.shear.contact_area_m2[k], area);
    ASSERT_DOUBLE_EQ(r.shear.shear_stress_pa[k], r.shear.shear_force_n[k] / area);
  }
  EXPECT_NEAR(r.shear.displacement_m.back(), p.shear_displacement_m, 1e-3 * p.shear_displacement_m);
  EXPECT_GT(r.tau_steady_pa, 0.0);
  EXPECT_GE(r.tau_peak_pa, r.tau_steady_pa);
}

TEST(ShearTest, SheardAreaOfTwoCircles) {
  const double r = 0.005;
  EXPECT_DOUBLE_EQ(sheared_area_m2(r, 0.0), std::numbers::pi * r * r);
  // delta = r: h = r/2, alpha = 2 acos(1/2) = 2 pi/3, A = r^2 (2 pi/3 - sqrt(3)/2).
  EXPECT_NEAR(sheared_area_m2(r, r), r * r * (2 * std::numbers::pi / 3 - std::sqrt(3.0) / 2), 1e-18);
  EXPECT_NEAR(sheared_area_m2(r, 2 * r), 0.0, 1e-18);
}

// Static equilibrium after settling: the walls carry the weight of the bed.
TEST(ShearTest, SettledBedIsCarriedByTheWalls) {
  const CaseParameters p = small_case();
  WorldSettings ws;
  ws.time_step_s = p.time_step_s;
  const ElasticMaterial m = p.particle_material;
  ws.particle_particle = derive_pair_constants(m, m, p.particle_particle);
  ws.particle_wall = derive_pair_constants(m, m, p.particle_wall());
  ws.skin_m = 1.5e-4;
  ws.domain_lo = {-0.005, -0.005, -0.002};
  ws.domain_hi = {0.005, 0.005, 0.012};
  World w(ws);
  w.add_mesh(TriangleMesh("bottom", bottom_ring_triangles(p.cell), 1e-9));
  w.add_mesh(TriangleMesh("top", top_ring_triangles(p.cell), 1e-9));
  for (const auto& s : random_packing({2.2e-3, 3e-4, 8e-3}, 300, 2.5e-4, 0.1, 11)) {
    w.particles().add(s.position, s.radius_m, p.particle_density_kg_m3);
  }
  double weight = 0;
  for (double mass : w.particles().mass) weight += mass * 9.81;
  // Settled: kinetic energy below 1e-4 weight d_p, then the wall force averaged over 5000
  // steps (a settled bed still trembles: the force of one step is off by up to 3 %,
  // measured). Measured on 40 draws (packing seeds 1-20, both contact-loop code paths):
  // at a tenth of that energy after 50,000-70,000 steps in all but two (a rattler kept
  // 0.2 of the bound), the mean carried force then within 0.041 % of the weight (the
  // tolerance: 1 %, 24 times that). A fixed 60,000 steps, the test before, left 9 of the
  // 40 above the energy bound, and single steps' forces 3 % off.
  const double settled_energy_j = 1e-4 * weight * 5e-4;
  w.run(50000);
  for (int chunk = 0; chunk < 25 && w.particles().kinetic_energy_j() > settled_energy_j; ++chunk) w.run(5000);
  ASSERT_LT(w.particles().kinetic_energy_j(), settled_energy_j) << "not settled in 0.35 s";
  double carried = 0;
  for (int k = 0; k < 50; ++k) {
    w.run(100);
    carried += (w.mesh(0).force_n.z + w.mesh(1).force_n.z) / 50;
  }
  EXPECT_NEAR(-carried, weight, 0.01 * weight);
}

// The servo across the stresses of a yield locus, soft and stiff grains (docs/servo.md):
// sigma near sigma_pre (mean over the steady half) and no step-to-step swing of the lid
// force like a limit cycle's there. The stiff grains (Y 0.5 GPa) run at 0.13 of their
// Rayleigh time. Both are draws of the chaotic bed; measured on 3 to 12 draws per
// instance (seeds 2-10, both contact-loop code paths): sigma / sigma_pre within 0.3 % for the soft grains, and for
// the stiff ones 0.984-1.009 at 250 Pa (sd 0.0085; within 0.7 % from 500 Pa up); the
// largest step change 0.1-0.6 % (soft) and up to 6.3 % (stiff, 250 Pa: single contact
// events of few stiff contacts; 5 %, the bound before, failed 3 of 6 draws on the
// baseline path). Bounds: 2 % (soft, over 6 sd) and 4 % (stiff, 4.7 sd); the step change
// below 20 %, three times the largest seen and below the 34-45 % swing of a period-2
// cycle (ShearTest.SamplesAreIntervalMeans...), which the watch would fail anyway.
struct ServoCase {
  double sigma_pa;
  double youngs_pa;
  double time_step_s;
};

class ServoAcrossStresses : public ::testing::TestWithParam<ServoCase> {};

TEST_P(ServoAcrossStresses, HoldsSigmaWithoutJitter) {
  CaseParameters p = small_case();
  p.sigma_pre_pa = GetParam().sigma_pa;
  p.particle_material.youngs_modulus_pa = GetParam().youngs_pa;
  p.time_step_s = GetParam().time_step_s;
  const CaseResult r = run_shear_test(p);
  std::printf("sigma_pre %5.0f Pa  Y %.0e Pa: sigma_steady / sigma_pre %.4f, lid force jitter %.3f %%\n",
              p.sigma_pre_pa, p.particle_material.youngs_modulus_pa, r.sigma_steady_pa / p.sigma_pre_pa,
              100 * r.lid_force_jitter);
  const double tolerance = p.particle_material.youngs_modulus_pa > 1e8 ? 0.04 : 0.02;
  EXPECT_NEAR(r.sigma_steady_pa, p.sigma_pre_pa, tolerance * p.sigma_pre_pa);
  EXPECT_LT(r.lid_force_jitter, 0.2);
}

std::vector<ServoCase> servo_cases() {
  std::vector<ServoCase> cases;
  for (const auto& [youngs, dt] : {std::pair{5e6, 2e-6}, std::pair{5e8, 4e-7}}) {
    for (double sigma : {250.0, 500.0, 1000.0, 2000.0, 4000.0, 8000.0}) cases.push_back({sigma, youngs, dt});
  }
  return cases;
}

INSTANTIATE_TEST_SUITE_P(SoftAndStiff, ServoAcrossStresses, ::testing::ValuesIn(servo_cases()),
                         [](const ::testing::TestParamInfo<ServoCase>& info) {
                           return std::to_string(static_cast<int>(info.param.sigma_pa)) + "Pa_Y" +
                                  std::to_string(static_cast<long long>(info.param.youngs_pa / 1e6)) + "MPa";
                         });

// The message of the error E that running the case must end with ("" and a test
// failure if it ends otherwise).
template <class E>
std::string error_of(const CaseParameters& p) {
  try {
    run_shear_test(p);
  } catch (const E& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected " << (std::is_same_v<E, InvalidCase> ? "InvalidCase" : "CaseFailure");
  return "";
}

TEST(ShearTest, TimeStepAboveTheRayleighLimitIsRejected) {
  CaseParameters p = small_case();
  p.time_step_s = 2e-5;
  const std::string e = error_of<InvalidCase>(p);
  EXPECT_NE(e.find("Rayleigh time"), std::string::npos) << e;
}

TEST(ShearTest, DivergenceAndTimeLimitAreReportedAsFailures) {
  CaseParameters p = small_case();
  p.max_overlap_fraction = 1e-4;
  std::string e = error_of<CaseFailure>(p);
  EXPECT_NE(e.find("overlap"), std::string::npos) << e;
  // An energy blow-up: the limit below the speed of settling grains (about 0.2 m/s
  // after a 2 mm fall) makes the settle phase count as blown up.
  p = small_case();
  p.max_rms_speed_m_s = 0.01;
  e = error_of<CaseFailure>(p);
  EXPECT_NE(e.find("energy blow-up in the settle phase"), std::string::npos) << e;
  EXPECT_NE(e.find("lower numerics.time_step_s"), std::string::npos) << e;
  p = small_case();
  p.wall_time_limit_s = 0.05;
  e = error_of<CaseFailure>(p);
  EXPECT_NE(e.find("wall-time limit"), std::string::npos) << e;
}

// LIGGGHTS' servo (P only, g = kp v_max / F_set) at 1 kPa, with a gain far past the
// period-2 boundary g G = 2 (docs/servo.md). The seed's kp 5 puts the small cell's
// loop gain at about 2, on the boundary, where whether the lid falls into the cycle is
// a draw of the round-off (it did on a CPU with AVX-512 and not on one without); kp 15
// puts it at 5-6, where every trajectory cycles.
constexpr double kKpCycle = 15;
constexpr double kCertainCycleGain = 4;  // asserted: twice the boundary at least

CaseParameters liggghts_servo_at_1kpa() {
  CaseParameters p = small_case();
  p.servo_mode = servo::ServoMode::Liggghts;
  p.servo_kp = kKpCycle;
  p.servo_ki_per_s = 0;
  p.sigma_pre_pa = 1000;
  return p;
}

// The lid falls into the period-2 limit cycle, and the watch fails the case saying what
// to change.
TEST(ShearTest, LiggghtsServoLimitCycleAtLowStressFailsTheCase) {
  const CaseParameters p = liggghts_servo_at_1kpa();
  const std::string e = error_of<CaseFailure>(p);
  EXPECT_NE(e.find("the servo lid oscillates step to step"), std::string::npos) << e;
  EXPECT_NE(e.find("period-2 limit cycle (loop gain g G = "), std::string::npos) << e;
  EXPECT_NE(e.find("servo.mode = \"adaptive\""), std::string::npos) << e;
}

// The samples are means over their interval: with the watch off, the same limit cycle
// (the force alternating by tens of % of the set point every step) is recorded as its
// mean, steady from sample to sample, where samples of single steps would catch one
// phase of it (off by half the swing) or alternate between phases (scattered by it);
// the reference cell's single-step samples spread over 0.78 to 1.2 of the set point.
// The saturated cycle's own mean is not the set point (0.9 of it in consolidation, 1.1 in
// shear here), so the consolidation tolerance is widened to let the case run.
// The loop gain, printed, is asserted well past the boundary, so that the cycle is
// certain on every CPU. Measured on 12 draws (seeds 2-7, each on both contact-loop code
// paths): gain 5.0-6.2 (asserted > 4), jitter 0.34-0.45 (> 0.2), the samples' sd over
// the steady half 0.005-0.041 (< 0.25 jitter, >= 0.085), their mean's offset from the
// set point 0.22-0.31 of the jitter (< 0.5). Each bound lies 3.7 or more of the draws'
// sd beyond their mean (the sd's tail: twice the largest drawn), below 1e-3 together.
TEST(ShearTest, SamplesAreIntervalMeansSoALimitCycleDoesNotAlias) {
  CaseParameters p = liggghts_servo_at_1kpa();
  p.max_lid_force_alternation = 100;  // the watch never fires
  p.consolidate_tolerance = 0.2;
  const CaseResult r = run_shear_test(p);
  const PhaseSeries& s = r.shear;
  std::vector<double> steady;
  for (std::size_t k = 0; k < s.size(); ++k) {
    if (s.displacement_m[k] >= 0.5 * p.shear_displacement_m) steady.push_back(s.normal_stress_pa[k] / p.sigma_pre_pa);
  }
  ASSERT_GE(steady.size(), 10u);
  double mean = 0, var = 0;
  for (double v : steady) mean += v / static_cast<double>(steady.size());
  for (double v : steady) var += (v - mean) * (v - mean) / static_cast<double>(steady.size() - 1);
  std::printf(
      "LIGGGHTS law, kp %.0f, 1 kPa: mean loop gain g G %.2f over the steady half, jitter %.3f; %zu samples "
      "there: sigma / sigma_pre %.4f +- %.4f (sd)\n",
      p.servo_kp, r.lid_loop_gain, r.lid_force_jitter, steady.size(), mean, std::sqrt(var));
  EXPECT_GT(r.lid_loop_gain, kCertainCycleGain) << "the gain must be far past the period-2 boundary 2";
  EXPECT_GT(r.lid_force_jitter, 0.2) << "the lid must be in the limit cycle for this test to mean anything";
  EXPECT_LT(std::sqrt(var), 0.25 * r.lid_force_jitter) << "samples scattered by the cycle";
  EXPECT_LT(std::abs(r.sigma_steady_pa / p.sigma_pre_pa - 1.0), 0.5 * r.lid_force_jitter)
      << "samples stuck at one phase of the cycle";
}

// The adaptive law on the same case holds its loop gain at servo.loop_gain (0.5), a
// factor 4 inside the boundary, and the lid does not alternate.
TEST(ShearTest, AdaptiveServoHoldsItsLoopGainFarInsideTheBoundary) {
  CaseParameters p = small_case();
  p.sigma_pre_pa = 1000;
  const CaseResult r = run_shear_test(p);
  std::printf("adaptive law, 1 kPa: mean loop gain g G %.3f over the steady half, jitter %.4f\n", r.lid_loop_gain,
              r.lid_force_jitter);
  EXPECT_NEAR(r.lid_loop_gain, p.servo_loop_gain, 0.02 * p.servo_loop_gain);
  EXPECT_LT(r.lid_force_jitter, 0.05);
}

// A consolidation that does not reach sigma_pre in time is a failed case with sigma
// reached and the set point, not a result at the wrong stress.
TEST(ShearTest, ConsolidationThatMissesTheSetPointFailsTheCase) {
  CaseParameters p = small_case();
  p.consolidate_max_time_s = 0.006;  // the lid is still on its way to the bed
  p.consolidate_min_time_s = 0.005;
  const std::string e = error_of<CaseFailure>(p);
  EXPECT_NE(e.find("consolidation did not reach the set point: sigma = "), std::string::npos) << e;
  EXPECT_NE(e.find("against servo.sigma_pre_pa = 2e+03 Pa"), std::string::npos) << e;
  EXPECT_NE(e.find("raise consolidate.max_time_s"), std::string::npos) << e;
}

// Particles escaping, for real: 4 mm of shear in a 5 mm cell with 1 mm flanges opens a
// gap between the rings that grains fall through.
TEST(ShearTest, ParticlesEscapingThroughTheOpenedGapFailTheCase) {
  CaseParameters p = small_case();
  p.shear_displacement_m = 4e-3;
  const std::string e = error_of<CaseFailure>(p);
  EXPECT_NE(e.find("particles left the cell in the shear phase"), std::string::npos) << e;
  EXPECT_NE(e.find("check the geometry (flange width"), std::string::npos) << e;
}

}  // namespace
}  // namespace cofsweep::shear

namespace cofsweep::shear {
namespace {

// The tester's yield-locus protocol: preshear at sigma_pre, then from that state shear to
// failure at lower normal stresses. Each stage's peak lies at its set point, past the
// peak tau falls, and the yield shear stress grows with the normal stress; an
// overconsolidated sample (lower sigma) is stronger relative to its load than the
// preshear (the locus lies above the line through the origin and the preshear point,
// as measured loci of free-flowing powders do).
TEST(ShearToFailure, YieldPointsLieAtTheirSetPointsAndRiseWithTheNormalStress) {
  // The orderings are asserted on means over four seeds: single runs of this small cell
  // scatter too much for them. Measured on 24 draws (seeds 1-12, each on both
  // contact-loop code paths): tau_y(1300) / tau_y(700) 1.21-2.30 (mean 1.63, sd 0.29),
  // tau_y(1300) / tau_steady(2000) 0.56-1.17 (0.82, 0.14), the 700 Pa point's force ratio
  // over the preshear's 0.91-1.78 (1.27, 0.23), each stage's sigma within 1.2 % of its
  // set point. On four-seed means the bounds below lie 4.3, 4.0 and 3.7 standard errors
  // from the measured means (one-sided tails 1e-5, 3e-5, 1.1e-4; together below 2e-4);
  // single runs failed them in up to 1 in 12 draws.
  constexpr int kSeeds = 4;
  double tau_rise = 0, below_preshear = 0, overconsolidated = 0;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    CaseParameters p = small_case();
    p.seed = static_cast<std::uint64_t>(seed);
    p.failure_normal_stresses_pa = {700.0, 1300.0};
    p.failure_max_displacement_m = 6e-4;
    const CaseResult r = run_shear_test(p);
    ASSERT_EQ(r.failure.size(), 2u);
    ASSERT_EQ(r.yield_points.size(), 2u);
    for (const auto& y : r.yield_points) {
      std::printf("seed %d, sigma_set %.0f: sigma %.1f tau %.1f (F ratio %.3f) at %.3f mm, peak passed %d\n", seed,
                  y.sigma_set_pa, y.sigma_pa, y.tau_pa, y.force_ratio, 1e3 * y.displacement_m, y.peak_passed);
      EXPECT_NEAR(y.sigma_pa, y.sigma_set_pa, 0.05 * y.sigma_set_pa) << "the servo holds the stage's set point";
    }
    std::printf("seed %d, preshear: sigma %.1f tau %.1f (F ratio %.3f)\n", seed, r.sigma_steady_pa, r.tau_steady_pa,
                r.force_ratio_steady);
    tau_rise += r.yield_points[1].tau_pa / r.yield_points[0].tau_pa / kSeeds;
    below_preshear += r.yield_points[1].tau_pa / r.tau_steady_pa / kSeeds;
    overconsolidated += r.yield_points[0].force_ratio / r.force_ratio_steady / kSeeds;
    EXPECT_EQ(r.steps,
              r.settle_timing.steps + r.consolidation_timing.steps + r.shear_timing.steps + r.failure_timing.steps);
    if (seed == 1) {
      // Without stages the same case is the plain shear test, bit for bit.
      const CaseResult q = run_shear_test(small_case());
      EXPECT_EQ(q.shear.shear_force_n, r.shear.shear_force_n);
      EXPECT_TRUE(q.failure.empty());
    }
  }
  std::printf(
      "means over %d seeds: tau_y(1300)/tau_y(700) %.3f, tau_y(1300)/tau_steady %.3f, "
      "F ratio at 700 Pa / preshear %.3f\n",
      kSeeds, tau_rise, below_preshear, overconsolidated);
  EXPECT_GT(tau_rise, 1.0) << "the yield shear stress grows with the normal stress";
  EXPECT_LT(below_preshear, 1.1) << "the yield points lie below the preshear's steady flow";
  EXPECT_GT(overconsolidated, 0.85) << "an overconsolidated sample is about as strong or stronger for its load";
}

// The hooks for snapshots look and do not touch: with them the run is the same bit for
// bit; the watch sees each 0.2 mm of shear once, not the end (the phase hook's); the
// final packing is the state of the last phase end, ordered by id.
TEST(ShearTest, HooksDoNotChangeTheRunAndTheFinalPackingIsTheLastPhaseEnd) {
  const CaseParameters p = small_case();
  std::vector<std::string> phases;
  std::vector<double> watched;
  ParticlePacking last;
  const CaseResult hooked = run_shear_test(p, {},
                                           [&](World& w, const char* phase) {
                                             phases.emplace_back(phase);
                                             last = capture_packing(w);
                                           },
                                           {.every_m = 2e-4, .at = [&](World&, double d) { watched.push_back(d); }});
  const CaseResult plain = run_shear_test(p);
  EXPECT_EQ(hooked.shear.shear_force_n, plain.shear.shear_force_n);
  EXPECT_EQ(hooked.steps, plain.steps);
  EXPECT_EQ(phases, (std::vector<std::string>{"settle", "consolidation", "shear"}));
  ASSERT_EQ(watched.size(), 2u);
  for (std::size_t k = 0; k < watched.size(); ++k) {
    EXPECT_GE(watched[k], 2e-4 * static_cast<double>(k + 1) * (1 - 1e-9));
    EXPECT_LT(watched[k], 2e-4 * static_cast<double>(k + 1) + p.v_ring_m_s * hooked.time_step_s * 1.001);
  }
  const ParticlePacking& f = hooked.final_packing;
  ASSERT_EQ(static_cast<double>(f.size()), hooked.shear.particle_count.back());
  EXPECT_EQ(f.position_m, last.position_m);
  EXPECT_EQ(f.velocity_m_s, last.velocity_m_s);
  EXPECT_EQ(f.angular_velocity_rad_s, last.angular_velocity_rad_s);
  EXPECT_EQ(f.radius_m, last.radius_m);
  EXPECT_EQ(f.position_m.size(), 3 * f.size());
  for (std::size_t i = 1; i < f.size(); ++i) EXPECT_LT(f.id[i - 1], f.id[i]);
  EXPECT_EQ(f.position_m, plain.final_packing.position_m);
  for (std::size_t i = 0; i < f.size(); ++i) {
    EXPECT_GT(f.radius_m[i], 0.5 * p.particle_diameter_m * (1 - p.diameter_spread) * (1 - 1e-12));
    EXPECT_LT(f.radius_m[i], 0.5 * p.particle_diameter_m * (1 + p.diameter_spread) * (1 + 1e-12));
    EXPECT_GT(f.position_m[3 * i + 2], 0.0);
    EXPECT_LT(f.position_m[3 * i + 2], hooked.shear.lid_position_m.back());
  }
}

// settle.cohesion = "off": the packing is made as if the cohesion model's strength were
// zero (its settle bit for bit the settle of k_c = 0) and cohesion acts from the
// consolidation on (which then differs from k_c = 0); "on" settles with cohesion.
TEST(ShearTest, ADrySettleIsTheCohesionlessOneAndCohesionActsFromConsolidation) {
  auto with_kc = [](double kc, const char* settle_cohesion) {
    CaseParameters p = small_case();
    p.cohesion_model = "sjkr";
    dem::set_sub_model_parameter(p.particle_particle.sub_models, "cohesion_energy_density_j_m3", kc);
    p.settle_cohesion = settle_cohesion;
    return p;
  };
  const CaseResult dry = run_shear_test(with_kc(2e5, "off"));
  const CaseResult none = run_shear_test(with_kc(0, "on"));
  const CaseResult sticky = run_shear_test(with_kc(2e5, "on"));
  ASSERT_GT(dry.settle.size(), 5u);
  EXPECT_EQ(dry.settle.kinetic_energy_j, none.settle.kinetic_energy_j);
  EXPECT_EQ(dry.settle.lid_position_m, none.settle.lid_position_m);
  EXPECT_NE(dry.consolidation.normal_force_n, none.consolidation.normal_force_n);
  EXPECT_NE(sticky.settle.kinetic_energy_j, dry.settle.kinetic_energy_j);
  std::printf("steady F_s/F_n: dry fill %.4f, sticky fill %.4f, no cohesion %.4f\n", dry.force_ratio_steady,
              sticky.force_ratio_steady, none.force_ratio_steady);
  // The strength parameter of each model is what "off" zeroes; a model it does not know is refused.
  dem::PairConstants c;
  dem::set_sub_model_parameter(c.sub_models, "surface_tension_n_m", 0.07);
  dem::set_sub_model_parameter(c.sub_models, "bridge_volume_m3", 2e-13);
  const dem::PairConstants off = without_cohesion("capillary", c);
  EXPECT_EQ(dem::get_sub_model_parameter(off.sub_models, "surface_tension_n_m"), 0.0);
  EXPECT_EQ(dem::get_sub_model_parameter(off.sub_models, "bridge_volume_m3"), 2e-13);  // its range stays
  EXPECT_EQ(dem::get_sub_model_parameter(without_cohesion("none", c).sub_models, "surface_tension_n_m"), 0.07);
  EXPECT_THROW(without_cohesion("no such model", c), InvalidCase);
  CaseParameters bad = small_case();
  bad.settle_cohesion = "dry";
  EXPECT_THROW(validate(bad), InvalidCase);
}

}  // namespace
}  // namespace cofsweep::shear
