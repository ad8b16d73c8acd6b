// Core piece: the tangential spring with history and Coulomb cap (docs/physics.md 2.3).
#pragma once

#include <array>
#include <cmath>

#include "dem/contact/contact_data.h"
#include "dem/contact/pair_constants.h"

namespace cofsweep::dem {

// Mindlin no-slip stiffness k_t (set by the normal piece), history xi (3 slots):
// v_tr = v_t + n x (c_i w_i + c_j w_j), the slip velocity of the two surfaces at the
// contact point (contact point at x_i - c_i n; LIGGGHTS 3.8 has the same sign; the
// form "v_t + (c_i w_i + c_j w_j) x n" would oppose rolling instead of sliding);
// xi += v_tr dt, projected on the tangent plane;
// F_t = -k_t xi ; if |F_t| > mu |F_n| then F_t = mu |F_n| F_t/|F_t| and xi = -F_t/k_t
// (sliding, no damping) else F_t -= gamma_t v_tr.
// Torques: T_i = -c_i (n x F_t), T_j = -c_j (n x F_t).
struct TangentialHistory {
  static constexpr int history_size = 3;
  static constexpr std::array<double, 3> history_swap_sign{-1.0, -1.0, -1.0};  // xi of i relative to j
  static void apply(const PairConstants& p, ContactData& c, double* history) {
    const Vec3& n = c.normal;
    const Vec3 v_t = c.v_rel - n * c.v_normal;
    const Vec3 w_lever = c.w_i * c.contact_radius_i_m + c.w_j * c.contact_radius_j_m;
    const Vec3 v_tr = v_t + cross(n, w_lever);
    Vec3 xi = Vec3{history[0], history[1], history[2]} + v_tr * c.dt_s;
    xi -= n * dot(xi, n);
    Vec3 f_t = xi * (-c.k_tangential);
    const double f_max = p.sliding_friction * std::abs(c.force_normal_n);
    // Sliding or sticking, written as selects rather than branches: the batch loop over
    // contacts vectorises, and the choice is data-dependent (branches would mispredict).
    const double f_t2 = norm2(f_t);
    const bool sliding = f_t2 > f_max * f_max;
    const double slide_scale = f_max / std::sqrt(sliding ? f_t2 : 1.0);
    const Vec3 f_slide = f_t * slide_scale;
    const Vec3 f_stick = f_t - v_tr * c.gamma_tangential;
    const Vec3 xi_slide = xi * slide_scale;  // = -f_slide / k_t, without the division
    f_t = select(sliding, f_slide, f_stick);
    xi = select(sliding, xi_slide, xi);
    history[0] = xi.x;
    history[1] = xi.y;
    history[2] = xi.z;
    c.force_tangential = f_t;
    const Vec3 n_x_ft = cross(n, f_t);
    c.torque_i = n_x_ft * (-c.contact_radius_i_m);
    c.torque_j = n_x_ft * (-c.contact_radius_j_m);
  }
};

}  // namespace cofsweep::dem
