// The parameters of one shear-test case: a case is a value, parameters in, time series
// out (docs/architecture.md). The defaults written here are the defaults of the config
// schema (src/io/config/schema.cpp reads them from a default-constructed CaseParameters),
// so they are written only here.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "dem/contact/pair_constants.h"
#include "dem/contact/registry.h"
#include "dem/material.h"
#include "dem/mesh.h"
#include "servo/servo_wall.h"
#include "shear/cell_geometry.h"

namespace cofsweep::shear {

using dem::ElasticMaterial;
using dem::PairProperties;
using dem::TriangleSoup;

struct CaseParameters {
  // Particles.
  double particle_diameter_m = 5e-4;
  double diameter_spread = 0.0;  // relative half-width of a uniform size distribution
  double particle_density_kg_m3 = 2500;
  ElasticMaterial particle_material{.youngs_modulus_pa = 5e6, .poisson_ratio = 0.45};
  // Particle-particle contacts; the sub-models' coefficients (mu_r, k_c, ...) default
  // to the values their headers in dem/contact/ declare.
  PairProperties particle_particle{.restitution = 0.9, .sliding_friction = 0.2};
  // The contact sub-models, by name (dem/contact/models.h).
  std::string rolling_model = "epsd2";
  std::string cohesion_model = "none";
  // Cohesion while the packing is made (fill and settle): "on", the cohesion model's
  // coefficients throughout; "off", its strength (k_c of sjkr, the surface tension of
  // capillary) zero until consolidation begins: a lab sample is poured dry or mixed, not
  // assembled sticky, and cohesion during the fill props the packing open.
  std::string settle_cohesion = "on";
  // A free label stored with the case, no effect on the simulation: a diagnosis names
  // the candidate model a case belongs to by it (several models' cases in one archive).
  std::string label;
  // Walls: their own material and particle-wall pair properties; a value that is not set
  // is the particle one (the LIGGGHTS reference cell has walls of the particle material).
  struct WallValues {
    std::optional<double> youngs_modulus_pa, poisson_ratio, restitution, sliding_friction;
    std::map<std::string, double> sub_models;  // sub-model coefficient name -> wall value
  } wall;

  [[nodiscard]] ElasticMaterial wall_material() const {
    return {.youngs_modulus_pa = wall.youngs_modulus_pa.value_or(particle_material.youngs_modulus_pa),
            .poisson_ratio = wall.poisson_ratio.value_or(particle_material.poisson_ratio)};
  }
  [[nodiscard]] PairProperties particle_wall() const {
    PairProperties w = particle_particle;
    w.restitution = wall.restitution.value_or(particle_particle.restitution);
    w.sliding_friction = wall.sliding_friction.value_or(particle_particle.sliding_friction);
    for (const auto& [name, value] : wall.sub_models) dem::set_sub_model_parameter(w.sub_models, name, value);
    return w;
  }

  // Geometry: the generated standard cell, or the user's meshes: STL paths (read by config
  // into the triangle soups before the case runs).
  ShearCellGeometry cell;
  std::string bottom_stl, top_stl, lid_stl;
  std::optional<TriangleSoup> bottom_mesh, top_mesh, lid_mesh;

  // Filling: `particle_count` spheres, or (count 0) as many as give `bed_height_m` at a
  // packing fraction of 0.6. The region is a cylinder (0 = derived from the cell).
  std::uint64_t particle_count = 3342;
  double bed_height_m = 0.0;
  double fill_region_radius_m = 0.0;  // 0: cell radius - 0.6 d_p
  double fill_region_bottom_m = 0.0;  // 0: 0.6 d_p above the floor
  double fill_region_top_m = 0.0;     // 0: lid start height - 1 d_p
  std::uint64_t seed = 1;

  // Settling: until kinetic energy / (N m g d_p) < settle_energy_ratio, after at least
  // settle_min_time_s, at most settle_max_time_s.
  double settle_energy_ratio = 1e-3;
  double settle_min_time_s = 0.02;
  double settle_max_time_s = 0.5;

  // Consolidation and servo lid (PID on the lid force, docs/physics.md section 4, docs/servo.md).
  double sigma_pre_pa = 2000;
  servo::ServoMode servo_mode = servo::ServoMode::Adaptive;
  double servo_loop_gain = 0.5;  // adaptive mode: force error removed per step
  double servo_max_speed_m_s = 0.2;
  double servo_kp = 5.0;            // liggghts mode only
  double servo_ki_per_s = 20000.0;  // integral rate: follows the bed's dilation within ~0.05 ms
  double servo_kd_s = 0.0;
  double consolidate_min_time_s = 0.02;
  double consolidate_max_time_s = 0.2;
  double consolidate_tolerance = 0.02;  // |sigma - sigma_pre| / sigma_pre, averaged over 1 ms

  // Shear.
  double v_ring_m_s = 0.1;
  double shear_displacement_m = 0.003;
  double shear_ramp_time_s = 0.0;   // linear ramp of the ring speed from 0 (0: start at full speed)
  double sample_interval_m = 2e-5;  // shear displacement between samples

  // Shear to failure, the tester's yield-locus protocol (docs/physics.md section 5.2):
  // after the preshear, from its end state, for each of these normal stresses: stop the
  // ring, lower the lid's set point and let it settle, then shear until tau has passed
  // its peak. Empty: the preshear only.
  std::vector<double> failure_normal_stresses_pa;
  double failure_max_displacement_m = 1.5e-3;  // each stage shears at most this far
  double failure_peak_drop = 0.05;             // past the peak: tau this fraction below its maximum
  double failure_unload_min_time_s = 0.005;    // the lid settles at the lower set point at least this long
  double failure_unload_max_time_s = 0.1;      // ... and at most this long

  // Numerics.
  double time_step_s = 2e-6;           // 0: rayleigh_fraction of the Rayleigh time
  double rayleigh_fraction = 0.15;     // the automatic time step
  double max_rayleigh_fraction = 0.2;  // dt must not exceed this fraction of the Rayleigh time
  double skin_in_diameters = 0.3;      // Verlet skin / d_p
  double gravity_m_s2 = 9.81;

  // Failure limits.
  double max_overlap_fraction = 0.2;        // largest overlap / d_p before the case counts as diverged
  double max_escaped_fraction = 0.01;       // particles lost over the flanges / N
  double max_rms_speed_m_s = 5.0;           // sqrt(2 E_kin / M) above which the energy has blown up
  double max_lid_force_alternation = 0.05;  // step-to-step lid force change / F_set of a limit cycle
  double wall_time_limit_s = 0.0;           // 0: none
};

// Invalid parameters (checked before anything runs).
class InvalidCase : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// Rayleigh time of the smallest particle (docs/physics.md section 3) and the time step in use.
double case_rayleigh_time_s(const CaseParameters& p);
double resolved_time_step_s(const CaseParameters& p);

// Mesh vertices closer than this are one vertex (user meshes are welded with it).
inline double weld_tolerance_m(const CaseParameters& p) { return 1e-6 * p.particle_diameter_m; }

// Number of particles the case will have after filling.
std::uint64_t resolved_particle_count(const CaseParameters& p);

}  // namespace cofsweep::shear
