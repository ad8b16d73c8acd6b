// Contact-model pieces, composed at compile time (PHYSICS.md section 2).
//
// Each piece knows the physics of one contact and nothing else: it reads and writes a
// ContactData that the caller (the pair loop or the wall loop, which share this code)
// fills with geometry and kinematics. The order is fixed, as in LIGGGHTS 3.x:
// normal -> cohesion -> tangential -> rolling.
//
// Sign conventions, stated once: `normal` points from the partner (particle j or the
// wall) to particle i; `overlap_m` > 0 in contact; `v_rel` = v_i - v_j (wall: v_i - v_wall);
// forces and torques in ContactData act on particle i; the partner gets -force and
// `torque_j`.
#pragma once

#include <cmath>

#include "dem/material.h"
#include "dem/vec3.h"

namespace cofsweep::dem {

inline double select(bool condition, double a, double b) { return condition ? a : b; }
inline Vec3 select(bool condition, const Vec3& a, const Vec3& b) {
  return {condition ? a.x : b.x, condition ? a.y : b.y, condition ? a.z : b.z};
}

// Per-contact memory: tangential spring xi (m) and rolling torque M (N m).
struct ContactHistory {
  Vec3 tangential_m;
  Vec3 rolling_nm;
};

struct ContactData {
  // Inputs.
  Vec3 normal;
  double overlap_m = 0;
  double distance_m = 0;  // |x_i - x_j| (pair) or centre-to-wall distance (wall)
  double radius_i_m = 0;
  double radius_j_m = 0;  // 0 for a wall
  double contact_radius_i_m = 0;  // lever arm from centre i to the contact point
  double contact_radius_j_m = 0;
  double radius_eff_m = 0;  // R* (wall: R_i)
  double mass_eff_kg = 0;   // m* (wall: m_i)
  Vec3 v_rel;
  Vec3 w_i, w_j;  // w_j = 0 for a wall
  double dt_s = 0;
  bool wall = false;

  // Intermediate values shared between pieces.
  double v_normal = 0;  // v_rel . normal (< 0 approaching)
  double k_normal = 0;
  double k_tangential = 0;
  double gamma_tangential = 0;
  double force_normal_n = 0;    // Hertz elastic + damping, signed, > 0 repulsive
  double force_cohesion_n = 0;  // <= 0 (attractive); not part of the friction caps (LIGGGHTS default)

  // Outputs.
  Vec3 force;     // on particle i
  Vec3 torque_i;  // on particle i
  Vec3 torque_j;  // on partner j
};

// Hertz normal force with restitution damping:
// k_n = 4/3 Y* sqrt(R* d_n), S_n = 2 Y* sqrt(R* d_n),
// gamma_n = -2 sqrt(5/6) beta sqrt(S_n m*), F_n = k_n d_n - gamma_n v_n.
// Like LIGGGHTS (limitForce off), the total is not clamped: near the end of a damped
// contact it can pull briefly, which is what makes the rebound velocity exactly e.
struct HertzNormal {
  static void apply(const PairConstants& p, ContactData& c) {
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

struct NoCohesion {
  static void apply(const PairConstants&, ContactData&) {}
};

// Simplified JKR cohesion: F = -k_c A along the normal, A the overlap area:
// pair: A = -(pi/4) (r-Ri-Rj)(r+Ri-Rj)(r-Ri+Rj)(r+Ri+Rj) / r^2 ; wall: A = pi (R^2 - r_w^2).
struct SjkrCohesion {
  static void apply(const PairConstants& p, ContactData& c) {
    constexpr double pi = 3.14159265358979323846;
    const double r = c.distance_m;
    double area;
    if (c.wall) {
      area = pi * (c.radius_i_m * c.radius_i_m - r * r);
    } else {
      const double ri = c.radius_i_m, rj = c.radius_j_m;
      area = -(pi / 4.0) * ((r - ri - rj) * (r + ri - rj) * (r - ri + rj) * (r + ri + rj)) / (r * r);
    }
    c.force_cohesion_n = -p.cohesion_energy_density_j_m3 * area;
  }
};

// Tangential spring with history and Coulomb cap (Mindlin no-slip stiffness):
// v_tr = v_t + n x (c_i w_i + c_j w_j), the slip velocity of the two surfaces at the
// contact point (contact point at x_i - c_i n; LIGGGHTS 3.8 has the same sign; the
// form "v_t + (c_i w_i + c_j w_j) x n" would oppose rolling instead of sliding);
// xi += v_tr dt, projected on the tangent plane;
// F_t = -k_t xi ; if |F_t| > mu |F_n| then F_t = mu |F_n| F_t/|F_t| and xi = -F_t/k_t
// (sliding, no damping) else F_t -= gamma_t v_tr.
// Torques: T_i = -c_i (n x F_t), T_j = -c_j (n x F_t).
struct TangentialHistory {
  static void apply(const PairConstants& p, ContactData& c, ContactHistory& h) {
    const Vec3& n = c.normal;
    const Vec3 v_t = c.v_rel - n * c.v_normal;
    const Vec3 w_lever = c.w_i * c.contact_radius_i_m + c.w_j * c.contact_radius_j_m;
    const Vec3 v_tr = v_t + cross(n, w_lever);
    Vec3 xi = h.tangential_m + v_tr * c.dt_s;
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
    h.tangential_m = xi;
    c.force = n * (c.force_normal_n + c.force_cohesion_n) + f_t;
    const Vec3 n_x_ft = cross(n, f_t);
    c.torque_i = n_x_ft * (-c.contact_radius_i_m);
    c.torque_j = n_x_ft * (-c.contact_radius_j_m);
  }
};

struct NoRolling {
  static void apply(const PairConstants&, ContactData&, ContactHistory&) {}
};

// Relative angular velocity seen by the rolling models: w_i - w_j for a pair; for a
// wall LIGGGHTS uses w_i c_i / r (c_i = R - d/2, r = R - d), slightly more than w_i.
inline Vec3 rolling_relative_velocity(const ContactData& c) {
  if (c.wall) return c.w_i * (c.contact_radius_i_m / c.distance_m);
  return c.w_i - c.w_j;
}

// Elastic-plastic spring rolling resistance, LIGGGHTS "epsd2" (no dashpot):
// k_r = k_t R*^2 ; M += k_r w_r dt with w_r the relative angular velocity without its
// torsion part (the stored M itself is not re-projected, as in LIGGGHTS);
// |M| <= mu_r |F_n| R* ; T_i -= M, T_j += M.
struct RollingEpsd2 {
  static void apply(const PairConstants& p, ContactData& c, ContactHistory& h) {
    const Vec3 w_rel = rolling_relative_velocity(c);
    const Vec3 w_r = w_rel - c.normal * dot(w_rel, c.normal);
    const double k_r = c.k_tangential * c.radius_eff_m * c.radius_eff_m;
    Vec3 m = h.rolling_nm + w_r * (k_r * c.dt_s);
    const double m_max = p.rolling_friction * std::abs(c.force_normal_n) * c.radius_eff_m;
    const double m2 = norm2(m);
    const bool capped = m2 > m_max * m_max;
    const double cap_scale = m_max / std::sqrt(capped ? m2 : 1.0);  // computed always: no branch
    m *= capped ? cap_scale : 1.0;
    h.rolling_nm = m;
    c.torque_i -= m;
    c.torque_j += m;
  }
};

// Constant directional torque, LIGGGHTS "cdt": M = mu_r k_n d_n R* w/|w| from the full
// relative angular velocity w, then its torsion part removed; T_i -= M, T_j += M.
struct RollingCdt {
  static void apply(const PairConstants& p, ContactData& c, ContactHistory&) {
    const Vec3 w_rel = rolling_relative_velocity(c);
    const double w = norm(w_rel);
    const double magnitude_per_w = p.rolling_friction * c.k_normal * c.overlap_m * c.radius_eff_m / (w > 0.0 ? w : 1.0);
    Vec3 m = w_rel * (w > 0.0 ? magnitude_per_w : 0.0);
    m -= c.normal * dot(m, c.normal);
    c.torque_i -= m;
    c.torque_j += m;
  }
};

template <class Normal, class Cohesion, class Tangential, class Rolling>
struct ContactModel {
  static void evaluate(const PairConstants& p, ContactData& c, ContactHistory& h) {
    Normal::apply(p, c);
    Cohesion::apply(p, c);
    Tangential::apply(p, c, h);
    Rolling::apply(p, c, h);
  }
};

enum class RollingModel { None, Epsd2, Cdt };
enum class CohesionModel { None, Sjkr };

}  // namespace cofsweep::dem
