// Core piece: the Hertz normal force with restitution damping (docs/physics.md 2.2).
#pragma once

#include <array>
#include <cmath>

#include "dem/contact/contact_data.h"
#include "dem/contact/pair_constants.h"

namespace cofsweep::dem {

// k_n = 4/3 Y* sqrt(R* d_n), S_n = 2 Y* sqrt(R* d_n),
// gamma_n = -2 sqrt(5/6) beta sqrt(S_n m*), F_n = k_n d_n - gamma_n v_n.
// Like LIGGGHTS (limitForce off), the total is not clamped: near the end of a damped
// contact it can pull briefly, which is what makes the rebound velocity exactly e.
// Also sets the tangential stiffness k_t = S_t = 8 G* sqrt(R* d_n) and damping
// gamma_t = -2 sqrt(5/6) beta sqrt(S_t m*), which share the square roots.
struct HertzNormal {
  static constexpr int history_size = 0;
  static constexpr std::array<double, 0> history_swap_sign{};
  static void apply(const PairConstants& p, ContactData& c, double* /*history*/) {
    const double sqrt_rd = std::sqrt(c.radius_eff_m * c.overlap_m);
    c.k_normal = (4.0 / 3.0) * p.youngs_modulus_eff_pa * sqrt_rd;
    c.k_tangential = 8.0 * p.shear_modulus_eff_pa * sqrt_rd;
    const double damping_root = std::sqrt(sqrt_rd * c.mass_eff_kg);  // (S_n m*)^(1/2) / sqrt(2 Y*)
    const double gamma_n = p.damping_normal * damping_root;
    c.gamma_tangential = p.damping_tangential * damping_root;
    c.v_normal = dot(c.v_rel, c.normal);
    c.force_normal_n = c.k_normal * c.overlap_m - gamma_n * c.v_normal;
  }
};

}  // namespace cofsweep::dem
