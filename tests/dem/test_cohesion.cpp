// Cohesion sub-models against their formulas: SJKR while touching, the capillary
// bridge across a gap with its formation at contact and rupture distance.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "dem/contact/registry.h"
#include "dem/test_support.h"

namespace cofsweep::dem {
namespace {

using test::kDensity;
using test::kRadius;

constexpr double kPi = std::numbers::pi;

WorldSettings cohesive(const char* model, std::initializer_list<std::pair<const char*, double>> coefficients) {
  WorldSettings s = test::settings(0.9, 0.3);
  s.cohesion_model = model;
  for (auto* pair : {&s.particle_particle, &s.particle_wall}) {
    for (const auto& [name, value] : coefficients) set_sub_model_parameter(pair->sub_models, name, value);
  }
  return s;
}

// Two spheres on the x axis, the right one at centre distance `distance`; returns the x
// force on the right one (> 0 repulsive).
double pair_force_x(World& w, double distance) {
  auto& p = w.particles();
  const std::size_t right = p.x[0] > p.x[1] ? 0 : 1;
  p.x[right] = p.x[1 - right] + distance;
  w.invalidate_neighbours();
  w.compute_forces();
  return p.fx[right];
}

TEST(Sjkr, PairAttractionIsTheEnergyDensityTimesTheOverlapArea) {
  const double k_c = 3e5;
  World w(cohesive("sjkr", {{"cohesion_energy_density_j_m3", k_c}}));
  w.particles().add({0, 0, 0}, kRadius, kDensity);
  w.particles().add({2 * kRadius, 0, 0}, kRadius, kDensity);
  const double overlap = 2e-6, r = 2 * kRadius - overlap;
  const double f = pair_force_x(w, r);
  // Equal spheres: A = -(pi/4) (r - 2R) r (r) (r + 2R) / r^2 = (pi/4) (4R^2 - r^2).
  const double area = kPi / 4.0 * (4 * kRadius * kRadius - r * r);
  const double hertz = test::hertz_force(w.settings().particle_particle, kRadius / 2, overlap);
  EXPECT_NEAR(f, hertz - k_c * area, 1e-12 * hertz);
}

TEST(Sjkr, WallAttractionUsesTheCircleOfTheCutSphere) {
  const double k_c = 3e5;
  World w(cohesive("sjkr", {{"cohesion_energy_density_j_m3", k_c}}));
  w.add_mesh(test::square_mesh({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, 0.005));
  const double overlap = 2e-6, r_w = kRadius - overlap;
  w.particles().add({0.001, 0.0005, r_w}, kRadius, kDensity);
  w.compute_forces();
  const double hertz = test::hertz_force(w.settings().particle_wall, kRadius, overlap);
  const double expected = hertz - k_c * kPi * (kRadius * kRadius - r_w * r_w);
  EXPECT_NEAR(w.particles().fz[0], expected, 1e-12 * hertz);
  EXPECT_NEAR(w.mesh(0).force_n.z, -expected, 1e-12 * hertz);
}

// The capillary bridge (dem/contact/cohesion_capillary.h), the recipe's worked example.
struct Bridge {
  double gamma = 0.072, theta_deg = 20.0, volume = 2e-13;
  [[nodiscard]] double rupture_m() const { return (1 + 0.5 * theta_deg * kPi / 180) * std::cbrt(volume); }
  // Willett et al. 2000 with R = 2 R* (R* = R/2 for equal spheres, R for a wall).
  [[nodiscard]] double force(double radius, double gap) const {
    const double s = gap * std::sqrt(radius / volume);
    return 2 * kPi * radius * gamma * std::cos(theta_deg * kPi / 180) / (1 + 1.05 * s + 2.5 * s * s);
  }
};

WorldSettings capillary(const Bridge& b) {
  return cohesive("capillary",
                  {{"surface_tension_n_m", b.gamma}, {"contact_angle_deg", b.theta_deg}, {"bridge_volume_m3", b.volume}});
}

TEST(Capillary, BridgeFormsAtContactHoldsAcrossTheGapAndRupturesAtItsDistance) {
  const Bridge b;
  ASSERT_GT(b.rupture_m(), 1e-6);
  World w(capillary(b));
  w.particles().add({0, 0, 0}, kRadius, kDensity);
  w.particles().add({2 * kRadius + 0.5 * b.rupture_m(), 0, 0}, kRadius, kDensity);
  // Approaching without having touched: no bridge, no force.
  EXPECT_EQ(pair_force_x(w, 2 * kRadius + 0.5 * b.rupture_m()), 0.0);
  // Touching: Hertz repulsion minus the bridge at zero gap.
  const double overlap = 1e-7;
  const double hertz = test::hertz_force(w.settings().particle_particle, kRadius / 2, overlap);
  EXPECT_NEAR(pair_force_x(w, 2 * kRadius - overlap), hertz - b.force(kRadius, 0.0), 1e-12 * hertz);
  // Pulled apart: the bridge holds with Willett's force until its rupture distance.
  for (double fraction : {0.1, 0.5, 0.99}) {
    const double gap = fraction * b.rupture_m();
    const double expected = -b.force(kRadius, gap);
    EXPECT_NEAR(pair_force_x(w, 2 * kRadius + gap), expected, 1e-12 * std::abs(expected)) << fraction;
  }
  EXPECT_EQ(pair_force_x(w, 2 * kRadius + 1.01 * b.rupture_m()), 0.0) << "ruptured";
  EXPECT_EQ(pair_force_x(w, 2 * kRadius + 0.5 * b.rupture_m()), 0.0) << "a ruptured bridge does not come back";
}

TEST(Capillary, WallBridgeIsTheSpherePlaneForce) {
  const Bridge b;
  World w(capillary(b));
  w.add_mesh(test::square_mesh({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, 0.005));
  w.particles().add({0.001, 0.0005, kRadius - 1e-7}, kRadius, kDensity);
  w.compute_forces();  // touching: the bridge forms
  const double hertz = test::hertz_force(w.settings().particle_wall, kRadius, 1e-7);
  // At contact 4 pi R gamma cos(theta) (R = 2 R_i in Willett's form).
  EXPECT_NEAR(w.particles().fz[0], hertz - b.force(2 * kRadius, 0.0), 1e-12 * hertz);
  const double gap = 0.3 * b.rupture_m();
  w.particles().z[0] = kRadius + gap;
  w.compute_forces();
  EXPECT_NEAR(w.particles().fz[0], -b.force(2 * kRadius, gap), 1e-12 * b.force(2 * kRadius, gap));
  EXPECT_NEAR(w.mesh(0).force_n.z, b.force(2 * kRadius, gap), 1e-12 * b.force(2 * kRadius, gap));
  EXPECT_EQ(w.particles().fx[0], 0.0) << "no friction across a gap";
}

// A bridged pair pulled apart at 1 cm/s: over a short time (the gap barely changes) the
// bridge decelerates each sphere at F / m, and the motion conserves momentum.
TEST(Capillary, BridgedPairDeceleratesAtTheBridgeForceAndConservesMomentum) {
  const Bridge b;
  World w(capillary(b));
  w.particles().add({0, 0, 0}, kRadius, kDensity);
  w.particles().add({2 * kRadius - 1e-7, 0, 0}, kRadius, kDensity);
  w.compute_forces();  // form the bridge
  auto& p = w.particles();
  const std::size_t right = p.x[0] > p.x[1] ? 0 : 1;
  const double gap = 0.5 * b.rupture_m(), v = 0.01, steps = 20;
  p.x[right] = p.x[1 - right] + 2 * kRadius + gap;
  p.vx[right] = v;
  w.invalidate_neighbours();
  w.run(static_cast<std::uint64_t>(steps));
  const double t = steps * w.settings().time_step_s;
  EXPECT_NEAR(p.vx[right], v - b.force(kRadius, gap) / p.mass[right] * t, 1e-3 * v);
  const double momentum = p.mass[0] * p.vx[0] + p.mass[1] * p.vx[1];
  EXPECT_NEAR(momentum, p.mass[right] * v, 1e-12 * p.mass[right] * v);
}

TEST(SubModels, ListsNameEveryModelAndMergeSharedCoefficients) {
  EXPECT_EQ(model_names(SubModelKind::Cohesion), (std::vector<std::string>{"none", "sjkr", "capillary"}));
  EXPECT_EQ(model_names(SubModelKind::Rolling), (std::vector<std::string>{"none", "epsd2", "cdt"}));
  const auto* mu_r = find_sub_model_parameter("rolling_friction");
  ASSERT_NE(mu_r, nullptr);
  EXPECT_EQ(mu_r->models, (std::vector<std::string>{"epsd2", "cdt"}));
  SubModelParameters values;
  set_sub_model_parameter(values, "rolling_friction", 0.3);
  EXPECT_EQ(get_sub_model_parameter(values, "rolling_friction"), 0.3);
  EXPECT_EQ(values.of<RollingEpsd2>().rolling_friction, 0.3);
  EXPECT_EQ(values.of<RollingCdt>().rolling_friction, 0.3) << "one key sets every model that declares it";
  EXPECT_EQ(values.of<SjkrCohesion>().cohesion_energy_density_j_m3, 0.0) << "defaults from the model's Params";
  EXPECT_THROW(set_sub_model_parameter(values, "no_such_coefficient", 1.0), std::invalid_argument);
}

}  // namespace
}  // namespace cofsweep::dem
