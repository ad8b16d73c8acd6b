// Rolling sub-model "epsd2": elastic-plastic spring, LIGGGHTS' rolling_friction epsd2.
#pragma once

#include <array>
#include <cmath>

#include "dem/contact/contact_data.h"
#include "dem/contact/sub_model.h"

namespace cofsweep::dem {

// The rolling friction coefficient, shared by the rolling models (one config key).
template <class Params>
constexpr ModelParameter<Params> rolling_friction_parameter() {
  return {.name = "rolling_friction",
          .alias = "mu_r",
          .unit = "1",
          .hi = 10.0,
          .help = "rolling friction coefficient mu_r",
          .field = &Params::rolling_friction};
}

// k_r = k_t R*^2 ; M += k_r w_r dt with w_r the relative angular velocity without its
// torsion part (the stored M itself is not re-projected, as in LIGGGHTS);
// |M| <= mu_r |F_n| R* ; T_i -= M, T_j += M. No dashpot.
struct RollingEpsd2 {
  static constexpr const char* name = "epsd2";
  static constexpr const char* description = "elastic-plastic spring, capped at mu_r |F_n| R* (LIGGGHTS epsd2)";
  struct Params {
    double rolling_friction = 0.06;
  };
  static constexpr std::array<ModelParameter<Params>, 1> parameters{rolling_friction_parameter<Params>()};
  static constexpr int history_size = 3;
  static constexpr std::array<double, 3> history_swap_sign{-1.0, -1.0, -1.0};  // torque on i from j
  static void apply(const Params& p, ContactData& c, double* history) {
    const Vec3 w_rel = rolling_relative_velocity(c);
    const Vec3 w_r = w_rel - c.normal * dot(w_rel, c.normal);
    const double k_r = c.k_tangential * c.radius_eff_m * c.radius_eff_m;
    Vec3 m = Vec3{history[0], history[1], history[2]} + w_r * (k_r * c.dt_s);
    const double m_max = p.rolling_friction * std::abs(c.force_normal_n) * c.radius_eff_m;
    const double m2 = norm2(m);
    const bool capped = m2 > m_max * m_max;
    const double cap_scale = m_max / std::sqrt(capped ? m2 : 1.0);  // computed always: no branch
    m *= capped ? cap_scale : 1.0;
    history[0] = m.x;
    history[1] = m.y;
    history[2] = m.z;
    c.torque_i -= m;
    c.torque_j += m;
  }
};

}  // namespace cofsweep::dem
