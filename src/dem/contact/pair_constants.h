// What belongs to a pair of materials rather than to one (particle-particle or
// particle-wall), and the constants derived from it once (docs/physics.md section 2.1).
#pragma once

#include <cmath>
#include <numbers>

#include "dem/contact/models.h"
#include "dem/material.h"

namespace cofsweep::dem {

struct PairProperties {
  double restitution = 0.9;
  double sliding_friction = 0.2;  // mu
  SubModelParameters sub_models;  // rolling friction, cohesion, ...: each sub-model's own
};

struct PairConstants {
  double youngs_modulus_eff_pa = 0;  // Y*: 1/Y* = (1-nu_i^2)/Y_i + (1-nu_j^2)/Y_j
  double shear_modulus_eff_pa = 0;   // G*: 1/G* = 2(2-nu_i)(1+nu_i)/Y_i + 2(2-nu_j)(1+nu_j)/Y_j
  double damping_factor = 0;         // -2 sqrt(5/6) beta, beta = ln e / sqrt(ln^2 e + pi^2)
  // gamma_n = damping_factor sqrt(S_n m*) = damping_normal sqrt(sqrt(R* d) m*), with
  // damping_normal = damping_factor sqrt(2 Y*); likewise gamma_t with sqrt(8 G*):
  // one square root per contact for both.
  double damping_normal = 0;
  double damping_tangential = 0;
  double sliding_friction = 0;
  SubModelParameters sub_models;
};

inline PairConstants derive_pair_constants(const ElasticMaterial& a, const ElasticMaterial& b,
                                           const PairProperties& pair) {
  PairConstants c;
  c.youngs_modulus_eff_pa = 1.0 / ((1.0 - a.poisson_ratio * a.poisson_ratio) / a.youngs_modulus_pa +
                                   (1.0 - b.poisson_ratio * b.poisson_ratio) / b.youngs_modulus_pa);
  c.shear_modulus_eff_pa = 1.0 / (2.0 * (2.0 - a.poisson_ratio) * (1.0 + a.poisson_ratio) / a.youngs_modulus_pa +
                                  2.0 * (2.0 - b.poisson_ratio) * (1.0 + b.poisson_ratio) / b.youngs_modulus_pa);
  const double log_e = std::log(pair.restitution);
  const double beta = log_e / std::sqrt(log_e * log_e + std::numbers::pi * std::numbers::pi);
  c.damping_factor = -2.0 * std::sqrt(5.0 / 6.0) * beta;
  c.damping_normal = c.damping_factor * std::sqrt(2.0 * c.youngs_modulus_eff_pa);
  c.damping_tangential = c.damping_factor * std::sqrt(8.0 * c.shear_modulus_eff_pa);
  c.sliding_friction = pair.sliding_friction;
  c.sub_models = pair.sub_models;
  return c;
}

}  // namespace cofsweep::dem
