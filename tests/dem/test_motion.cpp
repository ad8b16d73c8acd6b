// Friction laws on whole trajectories: sliding on an inclined plane starts at
// tan(theta) = mu; rolling resistance stops a rolling sphere as the model predicts.
#include <gtest/gtest.h>

#include <cmath>

#include "dem/test_support.h"

namespace cofsweep::dem {
namespace {

using test::kDensity;
using test::kRadius;

constexpr double g = 9.81;

struct InclineRun {
  double displacement_m;       // down the slope during the measurement window
  double acceleration_m_s2;    // down the slope, from the velocity change in the window
};

// A 2 x 2 block of spheres on a plane tilted by theta about y. Rolling resistance is
// high (mu_r = 2 > mu), so the spheres can only slide.
InclineRun run_incline(double mu, double theta) {
  WorldSettings s = test::settings(0.5, mu, 2.0, "epsd2");
  s.gravity_m_s2 = {0, 0, -g};
  s.time_step_s = 2e-6;
  s.domain_lo = {-0.2, -0.2, -0.2};
  s.domain_hi = {0.2, 0.2, 0.2};
  World w(s);
  const Vec3 up_slope{std::cos(theta), 0, std::sin(theta)};
  const Vec3 across{0, 1, 0};
  const Vec3 normal = cross(up_slope, across);
  w.add_mesh(test::square_mesh({0, 0, 0}, up_slope, across, 0.1));
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) {
      w.particles().add(up_slope * (i * 2.2 * kRadius) + across * (j * 2.2 * kRadius) + normal * (kRadius * 0.999),
                        kRadius, kDensity);
    }
  auto mean_along = [&](auto value) {
    double sum = 0;
    for (std::size_t k = 0; k < w.particles().size(); ++k) sum += value(k);
    return sum / static_cast<double>(w.particles().size());
  };
  auto position = [&] { return mean_along([&](std::size_t k) { return -dot(w.particles().position(k), up_slope); }); };
  auto velocity = [&] { return mean_along([&](std::size_t k) { return -dot(w.particles().velocity(k), up_slope); }); };
  w.run(10000);  // 0.02 s: the contacts settle
  const double x0 = position(), v0 = velocity();
  const int steps = 20000;  // 0.04 s
  w.run(steps);
  return {position() - x0, (velocity() - v0) / (steps * s.time_step_s)};
}

TEST(Incline, BlockStaysBelowTheFrictionAngle) {
  const double mu = 0.3;
  const InclineRun r = run_incline(mu, std::atan(0.95 * mu));
  // Creep of the contact springs only: far below a particle radius.
  EXPECT_LT(std::abs(r.displacement_m), 1e-3 * kRadius);
}

TEST(Incline, BlockSlidesAboveTheFrictionAngleWithCoulombAcceleration) {
  for (double mu : {0.2, 0.5}) {
    const double theta = std::atan(1.05 * mu);
    const InclineRun r = run_incline(mu, theta);
    const double expected = g * (std::sin(theta) - mu * std::cos(theta));
    EXPECT_GT(r.displacement_m, 10 * kRadius * 1e-3) << "mu " << mu;
    EXPECT_NEAR(r.acceleration_m_s2, expected, 0.02 * expected) << "mu " << mu;
  }
}

// A sphere rolling without slip on a floor, resisted by a constant torque
// M = mu_r F_n R, decelerates at a = M / (m R (1 + I/(m R^2))) = mu_r g / 1.4
// and stops after s = v0^2 / (2 a).
double rolling_distance(const char* model, double mu_r, double v0) {
  WorldSettings s = test::settings(0.5, 1.0, mu_r, model);
  s.gravity_m_s2 = {0, 0, -g};
  s.time_step_s = 2e-6;
  World w(s);
  w.add_mesh(test::square_mesh({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, 0.02));
  const double mass = test::sphere_mass();
  const double settle_overlap = std::pow(mass * g / (4.0 / 3.0 * s.particle_wall.youngs_modulus_eff_pa * std::sqrt(kRadius)), 2.0 / 3.0);
  w.particles().add({0, 0, kRadius - settle_overlap}, kRadius, kDensity);
  w.particles().set_velocity(0, {v0, 0, 0});
  w.particles().set_angular_velocity(0, {0, v0 / (kRadius - settle_overlap), 0});
  const double x0 = w.particles().x[0];
  for (int k = 0; k < 200000; ++k) {
    w.step();
    if (w.particles().vx[0] <= 0) break;
  }
  return w.particles().x[0] - x0;
}

TEST(RollingFriction, StopsARollingSphereAtThePredictedDistance) {
  const double v0 = 0.05;
  for (const char* model : {"epsd2", "cdt"}) {
    for (double mu_r : {0.05, 0.2}) {
      const double expected = v0 * v0 / (2 * mu_r * g / 1.4);
      EXPECT_NEAR(rolling_distance(model, mu_r, v0), expected, 0.03 * expected)
          << model << " mu_r " << mu_r;
    }
  }
}

TEST(RollingFriction, WithoutRollingResistanceTheSphereKeepsRolling) {
  const double v0 = 0.05;
  WorldSettings s = test::settings(0.5, 1.0, 0.0, "none");
  s.gravity_m_s2 = {0, 0, -g};
  s.time_step_s = 2e-6;
  World w(s);
  w.add_mesh(test::square_mesh({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, 0.02));
  w.particles().add({0, 0, kRadius * 0.9999}, kRadius, kDensity);
  w.particles().set_velocity(0, {v0, 0, 0});
  w.particles().set_angular_velocity(0, {0, v0 / kRadius, 0});
  w.run(20000);
  // Rolling without slip: no tangential force, no loss beyond the vertical bounce.
  EXPECT_NEAR(w.particles().vx[0], v0, 1e-3 * v0);
}

}  // namespace
}  // namespace cofsweep::dem
