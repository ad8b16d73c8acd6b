// Materials (docs/physics.md section 2.1) and the time-step limit they set (section 3).
#pragma once

#include <cmath>
#include <numbers>

namespace cofsweep::dem {

struct ElasticMaterial {
  double youngs_modulus_pa = 5e6;
  double poisson_ratio = 0.45;
};

// Rayleigh time step of a sphere (docs/physics.md section 3):
// dt_R = pi R sqrt(rho/G) / (0.1631 nu + 0.8766), G = Y / (2 (1 + nu)).
inline double rayleigh_time_s(double radius_m, double density_kg_m3, const ElasticMaterial& m) {
  const double shear_modulus = m.youngs_modulus_pa / (2.0 * (1.0 + m.poisson_ratio));
  return std::numbers::pi * radius_m * std::sqrt(density_kg_m3 / shear_modulus) /
         (0.1631 * m.poisson_ratio + 0.8766);
}

}  // namespace cofsweep::dem
