// Cohesion sub-model "capillary": a pendular liquid bridge of constant volume, the
// glass beads' water or oil (docs/physics.md section 2.5).
#pragma once

#include <array>
#include <cmath>
#include <numbers>

#include "dem/contact/contact_data.h"
#include "dem/contact/sub_model.h"

namespace cofsweep::dem {

// Willett, Adams, Johnson, Seville (2000), Langmuir 16, 9396, their closed form for
// spheres at a surface gap S with a bridge of volume V and contact angle theta:
//   F = 2 pi R gamma cos(theta) / (1 + 1.05 S^ + 2.5 S^2),  S^ = S sqrt(R / V),
// with R = 2 R* (the harmonic-mean radius of two spheres; 2 R_i against a wall, which
// gives the sphere-plane value 4 pi R_i gamma cos(theta) at contact). The bridge forms
// when the surfaces touch and ruptures beyond S_c = (1 + theta/2) V^(1/3) (Lian,
// Thornton, Adams 1993, theta in radians); one history slot says whether it exists.
// The attraction is not part of the friction cap (as SJKR); the bridge's viscous
// force is neglected.
struct CapillaryCohesion {
  static constexpr const char* name = "capillary";
  static constexpr const char* description =
      "liquid bridge of constant volume, formed at contact, ruptured at (1 + theta/2) V^(1/3) (Willett 2000)";
  struct Params {
    double surface_tension_n_m = 0.072;  // water at 20 C
    double contact_angle_deg = 0.0;
    double bridge_volume_m3 = 1e-13;
  };
  static constexpr std::array<ModelParameter<Params>, 3> parameters{{
      {.name = "surface_tension_n_m",
       .alias = "gamma",
       .unit = "N/m",
       .hi = 1.0,
       .help = "surface tension gamma of the bridging liquid (water 0.072)",
       .field = &Params::surface_tension_n_m},
      {.name = "contact_angle_deg",
       .alias = "theta",
       .unit = "deg",
       .hi = 90.0,
       .help = "contact angle theta of the liquid on the solid",
       .field = &Params::contact_angle_deg},
      {.name = "bridge_volume_m3",
       .alias = "v_bridge",
       .unit = "m^3",
       .lo_open = true,
       .help = "liquid volume V of one bridge (liquid per particle / half the coordination number)",
       .field = &Params::bridge_volume_m3},
  }};
  static constexpr int history_size = 1;
  static constexpr std::array<double, 1> history_swap_sign{1.0};  // 1: the bridge exists
  static constexpr bool has_range = true;
  static double range_m(const Params& p) {
    return (1.0 + 0.5 * p.contact_angle_deg * std::numbers::pi / 180.0) * std::cbrt(p.bridge_volume_m3);
  }
  static void apply(const Params& p, ContactData& c, double* history) {
    const bool touching = c.overlap_m > 0.0;
    const bool bridge = touching || (history[0] > 0.0 && c.gap_m <= range_m(p));
    const double radius = 2.0 * c.radius_eff_m;
    const double s = c.gap_m * std::sqrt(radius / p.bridge_volume_m3);
    const double f_contact =
        2.0 * std::numbers::pi * radius * p.surface_tension_n_m * std::cos(p.contact_angle_deg * std::numbers::pi / 180.0);
    c.force_cohesion_n = bridge ? -f_contact / (1.0 + 1.05 * s + 2.5 * s * s) : 0.0;
    history[0] = bridge ? 1.0 : 0.0;
  }
};

}  // namespace cofsweep::dem
