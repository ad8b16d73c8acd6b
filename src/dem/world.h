// The DEM world: particles, mesh walls, neighbour lists and the velocity-Verlet loop.
//
//   World w(settings);            // materials, contact model, time step, domain
//   w.add_mesh(mesh);             // walls (kinematic: velocity set by the caller)
//   w.particles().add(...);       // spheres
//   w.step();                     // half kick, drift, forces, half kick
//   w.mesh(k).force_n;            // load the particles put on wall k
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "dem/contact/pair_constants.h"
#include "dem/mesh.h"
#include "dem/neighbour_list.h"
#include "dem/particles.h"

namespace cofsweep::dem {

struct ContactBatch;

// Which build of the contact loop this process runs: "x86-64-v4" (AVX-512, chosen where
// the CPU has it) or "default" (the build's baseline; forced on any CPU by
// COFSWEEP_SIMD=default in the environment, read once). Results are bit-identical
// across rank counts on one code path, not across the two. Throws
// std::invalid_argument for a COFSWEEP_SIMD other than "default" or "auto".
[[nodiscard]] const char* contact_loop_code_path();

struct WorldSettings {
  double time_step_s = 2e-6;
  Vec3 gravity_m_s2{0.0, 0.0, -9.81};
  double skin_m = 1.5e-4;  // Verlet skin; lists are rebuilt when anything moved skin/2
  // The contact sub-models, by name (dem/contact/models.h): "none", "epsd2", "cdt";
  // "none", "sjkr", ...
  std::string rolling_model = "epsd2";
  std::string cohesion_model = "none";
  PairConstants particle_particle;
  PairConstants particle_wall;
  // Particles that leave this box are removed (and counted): a sheared cell loses
  // the odd grain over a flange edge, a broken run loses many.
  Vec3 domain_lo{-1, -1, -1};
  Vec3 domain_hi{1, 1, 1};
};

struct StepStatistics {
  std::uint64_t neighbour_builds = 0;
  std::uint64_t pair_contacts = 0;  // in the last force evaluation
  std::uint64_t wall_contacts = 0;
  double max_overlap_m = 0;         // largest overlap in the last force evaluation
  std::uint64_t escaped_particles = 0;
};

class World {
 public:
  explicit World(const WorldSettings& settings);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  Particles& particles() { return particles_; }
  [[nodiscard]] const Particles& particles() const { return particles_; }
  std::size_t add_mesh(TriangleMesh mesh);
  TriangleMesh& mesh(std::size_t k) { return meshes_[k]; }
  [[nodiscard]] const TriangleMesh& mesh(std::size_t k) const { return meshes_[k]; }
  [[nodiscard]] std::size_t mesh_count() const { return meshes_.size(); }
  [[nodiscard]] const WorldSettings& settings() const { return settings_; }
  void set_time_step(double dt_s) { settings_.time_step_s = dt_s; }
  // Other coefficients for the same sub-models from the next force evaluation on (a
  // protocol that fills without cohesion and switches it on to consolidate). The contact
  // histories are kept; the interaction ranges must stay as they were (the neighbour lists
  // were built for them), else std::invalid_argument and nothing changes.
  void set_pair_constants(const PairConstants& particle_particle, const PairConstants& particle_wall);

  // One step of velocity Verlet (translation and rotation), meshes moved with their
  // velocities. The first call builds the neighbour lists.
  void step();
  void run(std::uint64_t steps) {
    for (std::uint64_t s = 0; s < steps; ++s) step();
  }

  [[nodiscard]] double time_s() const { return time_s_; }
  [[nodiscard]] std::uint64_t step_count() const { return steps_; }
  [[nodiscard]] const StepStatistics& statistics() const { return stats_; }

  // Forces for the current positions and velocities, without moving anything
  // (also called by step()). Tests use it to read contact forces directly.
  void compute_forces();
  // The whole dynamic state (particles, mesh motions and loads, neighbour lists with
  // every contact history, clock, counters), for checkpoints and for branching several
  // runs from one state. load_state needs a world built with the same settings and
  // meshes; a run continued from a loaded state is bit for bit the run that was saved.
  [[nodiscard]] std::string save_state() const;
  void load_state(const std::string& state);

  // Marks the neighbour lists stale (after particles were added or moved by hand).
  void invalidate_neighbours() { neighbours_valid_ = false; }

 private:
  template <class Model>
  void configure_contact_model();
  template <class Model>
  void compute_contact_forces();
  template <class Model>
  void compute_pair_forces();
  template <class Model, bool Uniform>
  void compute_pair_forces();
  template <class Model>
  void compute_wall_forces();
  void rebuild_neighbours();
  void update_neighbours();                                  // rebuild, refresh the near list, or nothing
  void apply_staleness(NeighbourList::Staleness staleness);  // what update_neighbours does for an answer
  void compute_contact_forces_now();                         // compute_forces without the neighbour update
  void half_kick(double half_dt);
  void remove_escaped();

  WorldSettings settings_;
  Particles particles_;
  std::vector<TriangleMesh> meshes_;
  std::size_t cohesion_model_ = 0, rolling_model_ = 0;  // indices in the sub-model lists
  std::unique_ptr<NeighbourList> neighbours_;
  bool neighbours_valid_ = false;
  bool uniform_particles_ = false;        // all radii and masses equal: R*, m* constant
  std::unique_ptr<ContactBatch> batch_;  // scratch of the contact loops
  double time_s_ = 0;
  std::uint64_t steps_ = 0;
  StepStatistics stats_;
};

}  // namespace cofsweep::dem
