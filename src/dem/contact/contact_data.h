// The data one contact's pieces share (docs/physics.md section 2).
//
// The caller (the pair loop or the wall loop, which share the composer) fills the inputs
// with geometry and kinematics; each piece reads them and the intermediate values of the
// pieces before it, and writes its own. Sign conventions, stated once: `normal` points
// from the partner (particle j or the wall) to particle i; `overlap_m` > 0 in contact;
// `v_rel` = v_i - v_j (wall: v_i - v_wall); forces and torques act on particle i; the
// partner gets -force and `torque_j`.
#pragma once

#include "dem/vec3.h"

namespace cofsweep::dem {

// Branch-free choices: the batch loop over contacts vectorises only without branches.
inline double select(bool condition, double a, double b) { return condition ? a : b; }
inline Vec3 select(bool condition, const Vec3& a, const Vec3& b) {
  return {condition ? a.x : b.x, condition ? a.y : b.y, condition ? a.z : b.z};
}

struct ContactData {
  // Inputs.
  Vec3 normal;
  double overlap_m = 0;   // > 0 touching; <= 0 a gap (only compositions with a range see those)
  double gap_m = 0;       // surface gap, 0 while touching (set by the composer when it has a range)
  double distance_m = 0;  // |x_i - x_j| (pair) or centre-to-wall distance (wall)
  double radius_i_m = 0;
  double radius_j_m = 0;          // 0 for a wall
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
  Vec3 force_tangential;

  // Outputs (the composer sums the force).
  Vec3 force;     // on particle i
  Vec3 torque_i;  // on particle i
  Vec3 torque_j;  // on partner j
};

// Relative angular velocity seen by the rolling models: w_i - w_j for a pair; for a
// wall LIGGGHTS uses w_i c_i / r (c_i = R - d/2, r = R - d), slightly more than w_i.
inline Vec3 rolling_relative_velocity(const ContactData& c) {
  if (c.wall) return c.w_i * (c.contact_radius_i_m / c.distance_m);
  return c.w_i - c.w_j;
}

}  // namespace cofsweep::dem
