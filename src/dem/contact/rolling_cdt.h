// Rolling sub-model "cdt": constant directional torque, LIGGGHTS' rolling_friction cdt.
#pragma once

#include <array>
#include <cmath>

#include "dem/contact/contact_data.h"
#include "dem/contact/rolling_epsd2.h"
#include "dem/contact/sub_model.h"

namespace cofsweep::dem {

// M = mu_r k_n d_n R* w/|w| from the full relative angular velocity w, then its torsion
// part removed; T_i -= M, T_j += M. No memory.
struct RollingCdt {
  static constexpr const char* name = "cdt";
  static constexpr const char* description = "constant directional torque mu_r k_n d_n R* (LIGGGHTS cdt)";
  struct Params {
    double rolling_friction = 0.06;
  };
  static constexpr std::array<ModelParameter<Params>, 1> parameters{rolling_friction_parameter<Params>()};
  static constexpr int history_size = 0;
  static constexpr std::array<double, 0> history_swap_sign{};
  static void apply(const Params& p, ContactData& c, double* /*history*/) {
    const Vec3 w_rel = rolling_relative_velocity(c);
    const double w = norm(w_rel);
    const double magnitude_per_w = p.rolling_friction * c.k_normal * c.overlap_m * c.radius_eff_m / (w > 0.0 ? w : 1.0);
    Vec3 m = w_rel * (w > 0.0 ? magnitude_per_w : 0.0);
    m -= c.normal * dot(m, c.normal);
    c.torque_i -= m;
    c.torque_j += m;
  }
};

}  // namespace cofsweep::dem
