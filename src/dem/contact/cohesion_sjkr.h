// Cohesion sub-model "sjkr": simplified JKR, LIGGGHTS' cohesion model sjkr.
#pragma once

#include <array>
#include <numbers>

#include "dem/contact/contact_data.h"
#include "dem/contact/sub_model.h"

namespace cofsweep::dem {

// F = -k_c A along the normal, A the overlap area of the two spheres:
// pair: A = -(pi/4) (r-Ri-Rj)(r+Ri-Rj)(r-Ri+Rj)(r+Ri+Rj) / r^2 ; wall: A = pi (R^2 - r_w^2).
// Acts only while touching; k_c is an energy density (J/m^3).
struct SjkrCohesion {
  static constexpr const char* name = "sjkr";
  static constexpr const char* description = "simplified JKR: F = -k_c A, A the overlap area (LIGGGHTS sjkr)";
  struct Params {
    double cohesion_energy_density_j_m3 = 0.0;
  };
  static constexpr std::array<ModelParameter<Params>, 1> parameters{{
      {.name = "cohesion_energy_density_j_m3",
       .alias = "k_c",
       .unit = "J/m^3",
       .help = "SJKR cohesion energy density k_c",
       .field = &Params::cohesion_energy_density_j_m3},
  }};
  static constexpr int history_size = 0;
  static constexpr std::array<double, 0> history_swap_sign{};
  static constexpr bool has_range = false;
  static double range_m(const Params&) { return 0.0; }
  static void apply(const Params& p, ContactData& c, double* /*history*/) {
    constexpr double pi = std::numbers::pi;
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

}  // namespace cofsweep::dem
