// Contact physics against analytic values and conservation laws (docs/physics.md section 2).
#include <gtest/gtest.h>

#include <cmath>

#include "dem/test_support.h"

namespace cofsweep::dem {
namespace {

using test::kDensity;
using test::kRadius;

TEST(Hertz, PairForceMatchesAnalyticAtRest) {
  for (double overlap_fraction : {1e-4, 1e-3, 1e-2, 5e-2}) {
    World w(test::settings(0.9, 0.3));
    const double overlap = overlap_fraction * 2 * kRadius;
    w.particles().add({0, 0, 0}, kRadius, kDensity);
    w.particles().add({2 * kRadius - overlap, 0, 0}, kRadius, kDensity);
    w.compute_forces();
    const double expected = test::hertz_force(w.settings().particle_particle, kRadius / 2, overlap);
    // Particles may be reordered by the neighbour build: find the one on the left.
    const std::size_t left = w.particles().x[0] < w.particles().x[1] ? 0 : 1;
    EXPECT_NEAR(w.particles().fx[left], -expected, 1e-12 * expected) << overlap_fraction;
    EXPECT_NEAR(w.particles().fx[1 - left], expected, 1e-12 * expected);
    EXPECT_EQ(w.particles().fy[0], 0.0);
  }
}

TEST(Hertz, WallForceMatchesAnalyticAndWallFeelsTheReaction) {
  World w(test::settings(0.9, 0.3));
  w.add_mesh(test::square_mesh({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, 0.005));
  const double overlap = 2e-6;
  w.particles().add({0.001, 0.0005, kRadius - overlap}, kRadius, kDensity);
  w.compute_forces();
  const double expected = test::hertz_force(w.settings().particle_wall, kRadius, overlap);
  EXPECT_NEAR(w.particles().fz[0], expected, 1e-12 * expected);
  EXPECT_NEAR(w.mesh(0).force_n.z, -expected, 1e-12 * expected);
}

// Measures the coefficient of restitution of a head-on collision from the velocities
// long after the contact has ended.
double measured_restitution_pair(double e) {
  World w(test::settings(e, 0.0));
  const double v = 0.2;
  w.particles().add({-kRadius * 1.01, 0, 0}, kRadius, kDensity);
  w.particles().add({kRadius * 1.01, 0, 0}, kRadius, kDensity);
  w.particles().set_velocity(0, {v, 0, 0});
  w.particles().set_velocity(1, {-v, 0, 0});
  w.run(20000);
  const auto& p = w.particles();
  const double v_left = p.x[0] < p.x[1] ? p.vx[0] : p.vx[1];
  const double v_right = p.x[0] < p.x[1] ? p.vx[1] : p.vx[0];
  EXPECT_EQ(w.statistics().pair_contacts, 0u) << "contact not over";
  return (v_right - v_left) / (2 * v);
}

double measured_restitution_wall(double e) {
  World w(test::settings(e, 0.0));
  w.add_mesh(test::square_mesh({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, 0.005));
  const double v = 0.2;
  w.particles().add({0, 0, kRadius * 1.01}, kRadius, kDensity);
  w.particles().set_velocity(0, {0, 0, -v});
  w.run(20000);
  EXPECT_EQ(w.statistics().wall_contacts, 0u) << "contact not over";
  return w.particles().vz[0] / v;
}

// Tolerance: 2 % of e (the requirement); the unclamped Hertz damping of
// LIGGGHTS gives e almost exactly, so this also guards against clamping sneaking in.
TEST(Restitution, HeadOnPairCollisionGivesE) {
  for (double e : {0.5, 0.7, 0.9, 0.95}) EXPECT_NEAR(measured_restitution_pair(e), e, 0.02 * e) << "e = " << e;
}

TEST(Restitution, WallCollisionGivesE) {
  for (double e : {0.5, 0.7, 0.9, 0.95}) EXPECT_NEAR(measured_restitution_wall(e), e, 0.02 * e) << "e = " << e;
}

// Oblique collision of spinning spheres with friction and rolling resistance: linear
// and angular momentum (orbital + spin) are conserved to round-off.
TEST(Conservation, MomentumInObliqueFrictionalCollision) {
  World w(test::settings(0.7, 0.5, 0.1, "epsd2"));
  auto& p = w.particles();
  p.add({0, 0, 0}, kRadius, kDensity);
  p.add({2.2 * kRadius, 0.9 * kRadius, 0.3 * kRadius}, 1.3 * kRadius, kDensity);
  p.set_velocity(0, {0.3, 0.05, 0});
  p.set_velocity(1, {-0.2, 0, 0.1});
  p.set_angular_velocity(0, {100, -300, 50});
  p.set_angular_velocity(1, {-20, 80, 400});
  auto momenta = [&](Vec3& linear, Vec3& angular) {
    linear = {};
    angular = {};
    for (std::size_t i = 0; i < p.size(); ++i) {
      linear += p.velocity(i) * p.mass[i];
      angular += cross(p.position(i), p.velocity(i) * p.mass[i]) + p.angular_velocity(i) * (1.0 / p.inv_inertia[i]);
    }
  };
  Vec3 l0, a0, l1, a1;
  momenta(l0, a0);
  std::uint64_t max_contacts = 0;
  for (int s = 0; s < 20000; ++s) {
    w.step();
    max_contacts = std::max<std::uint64_t>(max_contacts, w.statistics().pair_contacts);
  }
  momenta(l1, a1);
  ASSERT_EQ(max_contacts, 1u) << "the spheres must have collided";
  const double l_scale = norm(l0), a_scale = norm(a0);
  EXPECT_LT(norm(l1 - l0), 1e-12 * l_scale);
  EXPECT_LT(norm(a1 - a0), 1e-10 * a_scale);
}

// Hertz elastic energy of a pair: 8/15 Y* sqrt(R*) d^(5/2).
double elastic_energy(const World& w) {
  const auto& p = w.particles();
  const double y = w.settings().particle_particle.youngs_modulus_eff_pa;
  double e = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      const double d = p.radius[i] + p.radius[j] - norm(p.position(i) - p.position(j));
      if (d > 0) e += 8.0 / 15.0 * y * std::sqrt(p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j])) * std::pow(d, 2.5);
    }
  return e;
}

// e = 1, mu = 0: a gas of spheres keeps its total energy (velocity Verlet: bounded
// error of order dt^2). The gas is chaotic, so the error is a draw: measured on 24 draws
// (Random seeds 1-12, both contact-loop code paths), |error| 1e-9 to 8e-8 relative over
// 15,800-26,800 contact-steps; the bound 1e-4 lies a factor 1000 beyond.
TEST(Conservation, EnergyOfElasticFrictionlessGas) {
  WorldSettings s = test::settings(1.0, 0.0);
  s.time_step_s = 2e-7;
  World w(s);
  auto& p = w.particles();
  Random rng(7);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      for (int k = 0; k < 4; ++k) {
        p.add({i * 3.0 * kRadius, j * 3.0 * kRadius, k * 3.0 * kRadius}, kRadius * (0.8 + 0.4 * rng.uniform()), kDensity);
        p.set_velocity(p.size() - 1, {rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5)});
      }
  const double e0 = p.kinetic_energy_j() + elastic_energy(w);
  std::uint64_t collisions = 0;
  for (int step = 0; step < 40000; ++step) {
    w.step();
    collisions += w.statistics().pair_contacts;
  }
  const double e1 = p.kinetic_energy_j() + elastic_energy(w);
  ASSERT_GT(collisions, 1000u) << "the gas must collide";
  EXPECT_NEAR(e1, e0, 1e-4 * e0);
}

}  // namespace
}  // namespace cofsweep::dem
