// The servo wall's stability (docs/servo.md): first on the one-step model of the lid
// (F_{n+1} - F_n = k dt v_n + gamma (v_n - v_{n-1})), whose period-2 boundary is
// g (k dt + 2 gamma) = 2; then on a real contact cell of the engine: a layer of nine
// spheres between a floor and a servo lid, across the stresses and stiffnesses a
// calibration needs.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "dem/test_support.h"
#include "servo/servo_wall.h"

namespace cofsweep::servo {
namespace {

// The one-step model of a velocity-driven wall on spring-dashpot contacts: the
// particles do not move within a step.
struct SpringDashpot {
  double stiffness_n_m;
  double damping_n_s_m;
  double force_n = 0;
  double previous_speed_m_s = 0;
  void step(double speed_m_s, double dt) {
    force_n += stiffness_n_m * speed_m_s * dt + damping_n_s_m * (speed_m_s - previous_speed_m_s);
    previous_speed_m_s = speed_m_s;
  }
};

// Runs a P-controller of gain g (m/s per N) from 10 % below the set point; returns the
// force series.
std::vector<double> run_p_controller(double gain_m_s_n, SpringDashpot plant, double setpoint, int steps,
                                     double dt = 2e-6) {
  PidSettings s;
  s.kp = 1.0;
  s.scale = gain_m_s_n;
  s.output_limit = 0.2;
  PidController pid(s);
  plant.force_n = 0.9 * setpoint;
  std::vector<double> force;
  for (int k = 0; k < steps; ++k) {
    force.push_back(plant.force_n);
    plant.step(pid.update(setpoint, plant.force_n, dt), dt);
  }
  return force;
}

// The lid contacts of the reference cell at 1 kPa (measured in the cell: k = 29,500 N/m,
// gamma = 0.056 N s/m, dt = 2 us): G = k dt + 2 gamma = 0.171 N s/m.
constexpr double kStiffness = 29500, kDamping = 0.056, kDt = 2e-6, kSetpoint = 0.0785;
constexpr double kResponse = kStiffness * kDt + 2 * kDamping;

TEST(ServoStability, PeriodTwoBoundaryOfTheOneStepModelIsTwo) {
  const SpringDashpot plant{kStiffness, kDamping};
  // g G = 1.8: the alternating mode decays; g G = 2.2: it grows until the output limit
  // holds it, a limit cycle of +-v_max.
  const auto below = run_p_controller(1.8 / kResponse, plant, kSetpoint, 400);
  const auto above = run_p_controller(2.2 / kResponse, plant, kSetpoint, 400);
  EXPECT_LT(std::abs(below.back() - kSetpoint), 1e-6 * kSetpoint);
  double amplitude = 0;
  for (std::size_t k = 300; k + 1 < above.size(); ++k) {
    const double change = above[k + 1] - above[k];
    ASSERT_LT(change * (above[k] - above[k - 1]), 0.0) << "alternates at step " << k;
    amplitude = std::max(amplitude, std::abs(change));
  }
  // At the limit v alternates between +-v_max: F changes by k dt v_max + 2 gamma v_max.
  EXPECT_NEAR(amplitude, kResponse * 0.2, 1e-3 * kResponse * 0.2);
}

TEST(ServoStability, TodaysLiggghtsGainAtOneKilopascalIsBeyondTheBoundary) {
  // kp 5, v_max 0.2 m/s, F_set 0.0785 N: g = 12.7 m/s/N, g G = 2.18 (the cycle the
  // reference cell shows).
  const double g = 5.0 * 0.2 / kSetpoint;
  EXPECT_GT(g * kResponse, 2.0);
  StepChangeMonitor monitor(0.05 * kSetpoint);
  for (double f : run_p_controller(g, SpringDashpot{kStiffness, kDamping}, kSetpoint, 400)) monitor.add(f);
  EXPECT_GE(monitor.alternating_steps(), 300u);
  EXPECT_GT(monitor.max_change_n(), 0.4 * kSetpoint);  // the reference cell: 0.063 <-> 0.097 N
}

// Roots of the error's recursion e_{n+1} = (1 - a - b) e_n + b e_{n-1}, with a = g k dt,
// b = g gamma and g = 0.25 / (k dt + 2 gamma): a + 2 b = 0.25, so |roots| < 1 and the
// alternating root is -b >= -0.125. The error never changes sign; a step changes the
// force by at most 0.25 of the initial error (the damping's share answers the lid's
// deceleration, so with much damping the error may grow by a little for a step or two).
TEST(ServoStability, AdaptiveGainConvergesWithoutOvershoot) {
  for (double damping : {0.0, kDamping, 10 * kDamping}) {
    const SpringDashpot plant{kStiffness, damping};
    const double g = adaptive_scale_m_s_n(0.25, kStiffness * kDt + 2 * damping, 0.2, kSetpoint);
    const auto force = run_p_controller(g, plant, kSetpoint, 3000);
    const double initial_error = kSetpoint - force.front();
    for (std::size_t k = 1; k < force.size(); ++k) {
      ASSERT_LE(force[k], kSetpoint * (1 + 1e-12)) << "overshoot at step " << k << ", damping " << damping;
      ASSERT_LE(std::abs(force[k] - force[k - 1]), 0.25 * initial_error * (1 + 1e-12)) << k;
    }
    EXPECT_LT(std::abs(force.back() - kSetpoint), 1e-6 * kSetpoint) << "damping " << damping;
  }
}

TEST(ServoStability, AdaptiveScaleIsCappedWithoutContact) {
  // No contact: an error of 0.1 % of the set point saturates the output.
  EXPECT_DOUBLE_EQ(adaptive_scale_m_s_n(0.25, 0.0, 0.2, 0.1), 0.2 / 1e-4);
  EXPECT_DOUBLE_EQ(adaptive_scale_m_s_n(0.25, 0.5, 0.2, 0.1), 0.5);
}

TEST(StepChangeMonitor, CountsAlternationsAboveTheThresholdOnly) {
  StepChangeMonitor m(0.05);
  for (int k = 0; k < 30; ++k) m.add(k % 2 ? 1.1 : 1.0);  // +-0.1, above the threshold
  EXPECT_EQ(m.alternating_steps(), 28u);                  // the first change has no predecessor
  EXPECT_NEAR(m.max_change_n(), 0.1, 1e-12);
  m.add(1.2);  // the last change was up (1.0 -> 1.1), so is this one: the run breaks
  m.add(1.3);
  EXPECT_EQ(m.alternating_steps(), 0u);
  StepChangeMonitor small(0.05);
  for (int k = 0; k < 30; ++k) small.add(k % 2 ? 1.04 : 1.0);  // below the threshold
  EXPECT_EQ(small.alternating_steps(), 0u);
  StepChangeMonitor ramp(0.05);
  for (int k = 0; k < 30; ++k) ramp.add(0.1 * k);  // large but monotone
  EXPECT_EQ(ramp.alternating_steps(), 0u);
  ramp.reset_maximum();
  EXPECT_EQ(ramp.max_change_n(), 0.0);
}

// Nine spheres (d 0.5 mm, 3 d apart, no pair contacts) between a floor and a lid, no
// gravity: the lid's contacts are those of a bed's top layer, with the engine's contact
// model, at the stress sigma on the spheres' share of the area (d^2 each).
struct ContactCell {
  dem::World world;
  std::size_t lid = 0;
  double target_force_n = 0;
  double dt_s = 0;

  ContactCell(double sigma_pa, double youngs_pa) : world(make_settings(youngs_pa)) {
    using dem::test::kRadius;
    const double d = 2 * kRadius;
    world.add_mesh(dem::test::square_mesh({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, 6 * d));
    lid = world.add_mesh(dem::test::square_mesh({0, 0, d + 1e-9}, {0, 1, 0}, {1, 0, 0}, 6 * d));
    for (int i = -1; i <= 1; ++i)
      for (int j = -1; j <= 1; ++j) world.particles().add({3 * d * i, 3 * d * j, kRadius}, kRadius, dem::test::kDensity);
    target_force_n = sigma_pa * 9 * d * d;
    dt_s = world.settings().time_step_s;
  }

  static dem::WorldSettings make_settings(double youngs_pa) {
    dem::WorldSettings s = dem::test::settings(0.9, 0.5, 0.0, "none", youngs_pa);
    s.time_step_s = 0.15 * dem::rayleigh_time_s(dem::test::kRadius, dem::test::kDensity, {.youngs_modulus_pa = youngs_pa, .poisson_ratio = 0.45});
    s.skin_m = 1e-4;
    return s;
  }

  ServoSettings servo_settings(ServoMode mode) const {
    ServoSettings s;
    s.mode = mode;
    s.target_force_n = target_force_n;
    s.max_speed_m_s = 0.2;
    s.ki_per_s = 20000;  // the case default (CaseParameters)
    return s;
  }
};

struct Held {
  double mean_force_n = 0;
  double max_change_n = 0;
  bool limit_cycle = false;
};

// Runs the servo for `steps`; statistics over the second half.
Held hold(ContactCell& cell, ServoWall& servo, int steps) {
  Held h;
  int n = 0;
  for (int k = 0; k < steps; ++k) {
    cell.world.step();
    servo.update(cell.world, cell.dt_s);
    h.limit_cycle = h.limit_cycle || servo.in_limit_cycle();
    if (k == steps / 2) servo.steps().reset_maximum();
    if (k < steps / 2) continue;
    h.mean_force_n += servo.process_value(cell.world);
    ++n;
  }
  h.mean_force_n /= n;
  h.max_change_n = servo.steps().max_change_n();
  return h;
}

struct StressAndStiffness {
  double sigma_pa;
  double youngs_pa;
};

class AdaptiveServoOnContacts : public ::testing::TestWithParam<StressAndStiffness> {};

// Requirement: sigma within 1 % (mean over the second half), step-to-step change below
// 5 % of the set point, and after lowering the set point to 0.3 of it (a shear-to-failure
// step) the same at the new one.
TEST_P(AdaptiveServoOnContacts, HoldsTheSetPointWithoutOscillation) {
  const auto [sigma, youngs] = GetParam();
  ContactCell cell(sigma, youngs);
  ServoWall servo(cell.lid, {0, 0, -1}, cell.servo_settings(ServoMode::Adaptive));
  for (double fraction : {1.0, 0.3}) {
    const double target = fraction * cell.target_force_n;
    servo.set_target_force(target);
    const Held h = hold(cell, servo, 20000);
    std::printf("sigma %6.0f Pa  Y %7.1e Pa  set point x %.1f: mean force / set point %.5f, largest step change "
                "%.3f %% of it\n", sigma, youngs, fraction, h.mean_force_n / target, 100 * h.max_change_n / target);
    EXPECT_NEAR(h.mean_force_n, target, 0.01 * target) << "sigma " << sigma << " Y " << youngs << " at " << fraction;
    EXPECT_LT(h.max_change_n, 0.05 * target) << "sigma " << sigma << " Y " << youngs << " at " << fraction;
    EXPECT_FALSE(h.limit_cycle);
  }
}

INSTANTIATE_TEST_SUITE_P(
    CalibrationRange, AdaptiveServoOnContacts,
    ::testing::Values(StressAndStiffness{200, 5e6}, StressAndStiffness{2000, 5e6}, StressAndStiffness{20000, 5e6},
                      StressAndStiffness{200, 5e8}, StressAndStiffness{2000, 5e8}, StressAndStiffness{20000, 5e8},
                      StressAndStiffness{200, 65e9}, StressAndStiffness{2000, 65e9}, StressAndStiffness{20000, 65e9}),
    [](const ::testing::TestParamInfo<StressAndStiffness>& info) {
      return std::to_string(static_cast<int>(info.param.sigma_pa)) + "Pa_Y" +
             std::to_string(static_cast<long long>(info.param.youngs_pa / 1e6)) + "MPa";
    });

// The same cell with LIGGGHTS' law (kp 5): the period-2 cycle at low stress, caught by
// the monitor; at high stress and soft grains it holds, as LIGGGHTS does at 4 kPa.
TEST(LiggghtsServoOnContacts, FallsIntoThePeriodTwoCycleAtLowStress) {
  for (double youngs : {5e6, 5e8}) {
    ContactCell cell(200, youngs);
    ServoWall servo(cell.lid, {0, 0, -1}, cell.servo_settings(ServoMode::Liggghts));
    const Held h = hold(cell, servo, 20000);
    EXPECT_TRUE(h.limit_cycle) << "Y " << youngs;
    EXPECT_GT(h.max_change_n, 0.2 * cell.target_force_n) << "Y " << youngs;
  }
  ContactCell cell(20000, 5e6);
  ServoWall servo(cell.lid, {0, 0, -1}, cell.servo_settings(ServoMode::Liggghts));
  const Held h = hold(cell, servo, 20000);
  EXPECT_FALSE(h.limit_cycle);
  EXPECT_NEAR(h.mean_force_n, cell.target_force_n, 0.01 * cell.target_force_n);
}

}  // namespace
}  // namespace cofsweep::servo
