// Small builders shared by the DEM tests: a world with given materials, flat meshes.
#pragma once

#include <cmath>
#include <numbers>

#include "dem/contact/registry.h"
#include "dem/packing.h"
#include "dem/world.h"

namespace cofsweep::dem::test {

inline constexpr double kRadius = 2.5e-4;  // m
inline constexpr double kDensity = 2500;   // kg/m^3

inline double sphere_mass(double r = kRadius) { return kDensity * 4.0 / 3.0 * std::numbers::pi * r * r * r; }

inline WorldSettings settings(double restitution, double mu, double mu_r = 0.0, const char* rolling_model = "none",
                              double youngs = 5e6, double poisson = 0.45) {
  WorldSettings s;
  const ElasticMaterial m{.youngs_modulus_pa = youngs, .poisson_ratio = poisson};
  PairProperties pair{.restitution = restitution, .sliding_friction = mu};
  set_sub_model_parameter(pair.sub_models, "rolling_friction", mu_r);
  s.particle_particle = derive_pair_constants(m, m, pair);
  s.particle_wall = derive_pair_constants(m, m, pair);
  s.rolling_model = rolling_model;
  s.gravity_m_s2 = {0, 0, 0};
  s.time_step_s = 1e-7;
  s.skin_m = 5e-5;
  s.domain_lo = {-0.02, -0.02, -0.02};
  s.domain_hi = {0.02, 0.02, 0.02};
  return s;
}

// A square of side 2 h centred on `centre`, spanned by unit vectors u and v, as two
// triangles sharing the diagonal from (-h,-h) to (h,h).
inline TriangleMesh square_mesh(const Vec3& centre, const Vec3& u, const Vec3& v, double h) {
  auto p = [&](double a, double b) { return centre + u * a + v * b; };
  return TriangleMesh("square", {{p(-h, -h), p(h, -h), p(h, h)}, {p(-h, -h), p(h, h), p(-h, h)}}, 1e-9);
}

// Hertz elastic force for overlap d: 4/3 Y* sqrt(R* d) d.
inline double hertz_force(const PairConstants& c, double r_eff, double overlap) {
  return 4.0 / 3.0 * c.youngs_modulus_eff_pa * std::sqrt(r_eff * overlap) * overlap;
}

}  // namespace cofsweep::dem::test
