// The servo controller on a model plant: a wall pressing on an elastic bed, force
// F = k * (penetration), so dF/dt = k u for wall speed u along the axis (0 until the
// wall reaches the bed). Requirements (docs/physics.md section 4): the step response
// settles, saturation holds the limit, no overshoot from windup after a long
// saturation, and all of it for both signs of the set point.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "servo/pid.h"

namespace cofsweep::servo {
namespace {

struct Plant {
  double stiffness_n_m = 2000;  // N/m
  double gap_m = 0;             // wall travel before it touches the bed
  double sign = 1;              // +1: pushing gives positive force; -1: the mirrored problem
  double position_m = 0;
  [[nodiscard]] double force() const { return sign * stiffness_n_m * std::max(0.0, position_m - gap_m); }
};

struct Trace {
  std::vector<double> force, output;
};

Trace simulate(AntiWindup mode, double setpoint, Plant plant, double ki, int steps, double dt = 1e-5) {
  PidSettings s;
  s.kp = 2.0;
  s.ki = ki;
  s.kd = 0.0;
  s.output_limit = 0.05;  // m/s
  s.scale = s.output_limit / std::abs(setpoint);
  s.anti_windup = mode;
  PidController pid(s);
  Trace t;
  for (int k = 0; k < steps; ++k) {
    const double f = plant.force();
    const double u = pid.update(setpoint, f, dt);
    plant.position_m += plant.sign * u * dt;  // the mirrored plant moves the other way
    t.force.push_back(f);
    t.output.push_back(u);
  }
  return t;
}

class PidBothModes : public ::testing::TestWithParam<AntiWindup> {};

TEST_P(PidBothModes, StepResponseSettlesToTheSetPoint) {
  for (double sign : {1.0, -1.0}) {
    Plant plant;
    plant.sign = sign;
    const double setpoint = sign * 1.0;
    const Trace t = simulate(GetParam(), setpoint, plant, 200.0, 20000);
    for (std::size_t k = t.force.size() - 1000; k < t.force.size(); ++k) {
      ASSERT_NEAR(t.force[k], setpoint, 1e-3) << "sign " << sign;
    }
  }
}

TEST_P(PidBothModes, SaturationHoldsTheLimit) {
  for (double sign : {1.0, -1.0}) {
    Plant plant;
    plant.sign = sign;
    plant.gap_m = 1.0;  // far away: the controller saturates for the whole run
    const Trace t = simulate(GetParam(), sign * 1.0, plant, 200.0, 5000);
    for (double u : t.output) ASSERT_EQ(u, sign * 0.05);
  }
}

// A long approach at the speed limit (the lid travelling to the bed) must not wind the
// integrator up. Without anti-windup the integral after 1 s of error 1 N would be 1 N s,
// an unlimited output 100 times the limit: the wall would keep full speed far past the
// set point. With anti-windup the response after contact does not depend on how long
// the controller was saturated: a 1 s approach overshoots exactly as a 10 ms one.
TEST_P(PidBothModes, NoWindupOvershootAfterALongSaturation) {
  for (double sign : {1.0, -1.0}) {
    auto overshoot = [&](double gap_m) {
      Plant plant;
      plant.sign = sign;
      plant.gap_m = gap_m;
      const Trace t = simulate(GetParam(), sign * 1.0, plant, 200.0, 200000);
      double peak = 0;
      for (double f : t.force) peak = std::max(peak, sign * f);
      EXPECT_NEAR(t.force.back(), sign * 1.0, 1e-3);
      return peak - 1.0;
    };
    const double after_long = overshoot(0.05);    // 1 s at the limit
    const double after_short = overshoot(5e-4);   // 10 ms at the limit
    EXPECT_NEAR(after_long, after_short, 1e-3) << "sign " << sign;
    // PI step response from the saturation boundary, damping ratio 0.71: at most 10.4 %.
    EXPECT_LT(after_long, 0.105) << "sign " << sign;
  }
}

INSTANTIATE_TEST_SUITE_P(AntiWindupModes, PidBothModes,
                         ::testing::Values(AntiWindup::ConditionalIntegration, AntiWindup::BackCalculation),
                         [](const ::testing::TestParamInfo<AntiWindup>& info) {
                           return info.param == AntiWindup::ConditionalIntegration ? "ConditionalIntegration"
                                                                                   : "BackCalculation";
                         });

TEST(Pid, OutputIsOddInTheSetPointAndMeasurement) {
  PidSettings s;
  s.kp = 1.5;
  s.ki = 30;
  s.kd = 1e-4;
  s.scale = 0.1;
  s.output_limit = 0.2;
  PidController a(s), b(s);
  for (int k = 0; k < 1000; ++k) {
    const double m = 0.3 * std::sin(0.01 * k);
    ASSERT_EQ(a.update(1.0, m, 1e-4), -b.update(-1.0, -m, 1e-4));
  }
}

TEST(Pid, DerivativeActsOnTheMeasurementOnly) {
  PidSettings s;
  s.kp = 0.0;
  s.ki = 0.0;
  s.kd = 1.0;
  s.output_limit = 1e9;
  PidController pid(s);
  pid.update(1.0, 0.5, 1e-3);
  // A set-point jump with an unchanged measurement gives no derivative kick.
  EXPECT_EQ(pid.update(5.0, 0.5, 1e-3), 0.0);
  // A measurement change does: D = -(0.6 - 0.5)/1e-3.
  EXPECT_NEAR(pid.update(5.0, 0.6, 1e-3), -100.0, 1e-9);
}

TEST(Pid, BackCalculationLeavesTheUnlimitedOutputAtTheLimit) {
  PidSettings s;
  s.kp = 1.0;
  s.ki = 10.0;
  s.scale = 1.0;
  s.output_limit = 0.5;
  s.anti_windup = AntiWindup::BackCalculation;
  PidController pid(s);
  for (double sp : {2.0, -2.0}) {
    pid.reset();
    const double u = pid.update(sp, 0.0, 1e-3);
    EXPECT_EQ(u, std::copysign(0.5, sp));
    EXPECT_NEAR(s.scale * (s.kp * sp + s.ki * pid.integral()), u, 1e-12);
  }
}

}  // namespace
}  // namespace cofsweep::servo
