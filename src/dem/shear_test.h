// One DEM shear test of the simplified Jenike cell: a case is a value, parameters in,
// time series out (ARCHITECTURE.md). Three phases (PHYSICS.md section 1):
//   1. fill (random loose packing) and settle under gravity until the kinetic energy is low;
//   2. consolidate: the servo lid moves down and holds sigma_pre;
//   3. shear: the bottom ring moves along +x at v_ring (after an optional ramp) for the
//      set displacement while the servo keeps sigma_pre.
// The defaults of CaseParameters are the defaults of the config schema (src/io/schema.cpp
// reads them from a default-constructed CaseParameters), so they are written only here.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "dem/contact_model.h"
#include "dem/material.h"
#include "dem/shear_cell.h"

namespace cofsweep::dem {

struct CaseParameters {
  // Particles.
  double particle_diameter_m = 5e-4;
  double diameter_spread = 0.0;  // relative half-width of a uniform size distribution
  double particle_density_kg_m3 = 2500;
  ElasticMaterial particle_material{5e6, 0.45};
  PairProperties particle_particle{0.9, 0.2, 0.06, 0.0};
  // Walls: their own material and particle-wall pair properties; a value that is not set
  // is the particle one (the LIGGGHTS reference cell has walls of the particle material).
  struct WallValues {
    std::optional<double> youngs_modulus_pa, poisson_ratio, restitution, sliding_friction, rolling_friction,
        cohesion_energy_density_j_m3;
  } wall;
  RollingModel rolling_model = RollingModel::Epsd2;

  [[nodiscard]] ElasticMaterial wall_material() const {
    return {wall.youngs_modulus_pa.value_or(particle_material.youngs_modulus_pa),
            wall.poisson_ratio.value_or(particle_material.poisson_ratio)};
  }
  [[nodiscard]] PairProperties particle_wall() const {
    return {wall.restitution.value_or(particle_particle.restitution),
            wall.sliding_friction.value_or(particle_particle.sliding_friction),
            wall.rolling_friction.value_or(particle_particle.rolling_friction),
            wall.cohesion_energy_density_j_m3.value_or(particle_particle.cohesion_energy_density_j_m3)};
  }

  // Geometry: the generated standard cell, or the user's meshes: STL paths (read by io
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

  // Consolidation and servo lid (PID on the lid force, PHYSICS.md section 4).
  double sigma_pre_pa = 2000;
  double servo_max_speed_m_s = 0.2;
  double servo_kp = 5.0;
  double servo_ki_per_s = 20.0;
  double servo_kd_s = 0.0;
  double consolidate_min_time_s = 0.02;
  double consolidate_max_time_s = 0.2;
  double consolidate_tolerance = 0.02;  // |sigma - sigma_pre| / sigma_pre, averaged over 1 ms

  // Shear.
  double v_ring_m_s = 0.1;
  double shear_displacement_m = 0.003;
  double shear_ramp_time_s = 0.0;  // linear ramp of the ring speed from 0 (0: start at full speed)
  double sample_interval_m = 2e-5;  // shear displacement between samples

  // Numerics.
  double time_step_s = 2e-6;           // 0: rayleigh_fraction of the Rayleigh time
  double rayleigh_fraction = 0.15;     // the automatic time step
  double max_rayleigh_fraction = 0.2;  // dt must not exceed this fraction of the Rayleigh time
  double skin_in_diameters = 0.3;      // Verlet skin / d_p
  double gravity_m_s2 = 9.81;

  // Failure limits.
  double max_overlap_fraction = 0.2;    // largest overlap / d_p before the case counts as diverged
  double max_escaped_fraction = 0.01;   // particles lost over the flanges / N
  double max_rms_speed_m_s = 5.0;       // sqrt(2 E_kin / M) above which the energy has blown up
  double wall_time_limit_s = 0.0;       // 0: none
};

// Time series of one phase, one sample per row.
struct PhaseSeries {
  std::vector<double> time_s;
  std::vector<double> displacement_m;    // bottom ring displacement
  std::vector<double> shear_force_n;     // x force of the particles on top ring + lid
  std::vector<double> shear_stress_pa;   // shear_force / contact_area
  std::vector<double> contact_area_m2;   // circle-overlap area A_cell(displacement)
  std::vector<double> normal_force_n;    // z force of the particles on the lid
  std::vector<double> normal_stress_pa;  // normal_force / (pi r^2)
  std::vector<double> lid_position_m;    // z of the lid
  std::vector<double> kinetic_energy_j;
  std::vector<double> particle_count;
  [[nodiscard]] std::size_t size() const { return time_s.size(); }
};

struct PhaseTiming {
  std::uint64_t steps = 0;
  double wall_s = 0;
  double particle_steps = 0;  // sum over steps of the particle count
  [[nodiscard]] double ns_per_particle_step() const {
    return particle_steps > 0 ? 1e9 * wall_s / particle_steps : 0.0;
  }
};

struct CaseResult {
  PhaseSeries settle, consolidation, shear;
  PhaseTiming settle_timing, consolidation_timing, shear_timing;
  std::uint64_t n_particles = 0;  // at the start of the shear
  std::uint64_t steps = 0;        // all phases
  double wall_s = 0;
  double time_step_s = 0;
  double rayleigh_time_s = 0;
  bool settled = false;       // kinetic-energy criterion met (else stopped at settle_max_time_s)
  bool consolidated = false;  // sigma within tolerance (else stopped at consolidate_max_time_s)
  // Scalars of the shear phase; "steady" = mean over the second half of the displacement.
  double tau_peak_pa = 0;
  double tau_steady_pa = 0;
  double sigma_steady_pa = 0;
  double force_ratio_steady = 0;  // mean shear force / mean normal force (no area correction)
  double lid_rise_m = 0;          // lid position at the end of shear - at its start
};

// A case that cannot go on (diverged, particles lost, time limit); the message says what
// to change.
class CaseFailure : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Invalid parameters (checked before anything runs).
class InvalidCase : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct Progress {
  const char* phase;
  double phase_fraction;  // 0..1 (settle/consolidate: of the maximum time)
  double time_s;
  double sigma_pa;
  double tau_pa;
};
using ProgressCallback = std::function<void(const Progress&)>;

class World;

// The world of a case before it runs: materials, the three meshes, and the particles of
// the random loose fill (not yet settled).
struct ShearCell {
  ShearCell();
  ShearCell(ShearCell&&) noexcept;
  ~ShearCell();
  std::unique_ptr<World> world;
  std::size_t bottom = 0, top = 1, lid = 2;  // mesh indices
  double lid_z0 = 0;  // lid height = lid_z0 + its displacement along z
};
ShearCell build_shear_cell(const CaseParameters& p);

// Called with the world at the end of each phase ("settle", "consolidation", "shear"):
// lets tests and benchmarks look at, or save, the state a phase leaves behind.
using PhaseHook = std::function<void(World&, const char* phase)>;

// Checks the parameters (time step against the Rayleigh time, servo and ring speed
// against the skin, geometry) and throws InvalidCase with a message naming the problem.
void validate(const CaseParameters& p);

// Checks of user meshes (also part of validate): the cup is closed below its rim; the
// lid fits into the ring. Throw InvalidCase.
void check_cup_mesh(const TriangleSoup& soup, const CaseParameters& p);
void check_lid_mesh(const TriangleSoup& soup, const CaseParameters& p);

// Runs the three phases. Throws InvalidCase or CaseFailure.
CaseResult run_shear_test(const CaseParameters& p, const ProgressCallback& progress = {},
                          const PhaseHook& phase_end = {});

// Rayleigh time of the smallest particle (PHYSICS.md section 3) and the time step in use.
double case_rayleigh_time_s(const CaseParameters& p);
double resolved_time_step_s(const CaseParameters& p);

// Mesh vertices closer than this are one vertex (user meshes are welded with it).
inline double weld_tolerance_m(const CaseParameters& p) { return 1e-6 * p.particle_diameter_m; }

// Number of particles the case will have after filling.
std::uint64_t resolved_particle_count(const CaseParameters& p);

}  // namespace cofsweep::dem
