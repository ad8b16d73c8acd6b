// The shear-test protocol of the simplified Jenike cell (docs/physics.md, section 5):
//   1. fill (random loose packing) and settle under gravity until the kinetic energy is low;
//   2. consolidate: the servo lid moves down and holds sigma_pre;
//   3. shear: the bottom ring moves along +x at v_ring (after an optional ramp) for the
//      set displacement while the servo keeps sigma_pre.
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <string>

#include "shear/case_parameters.h"
#include "shear/case_result.h"

namespace cofsweep::dem {
class World;
}

namespace cofsweep::shear {

using dem::World;

struct Progress {
  const char* phase;
  double phase_fraction;  // 0..1 (settle/consolidate: of the maximum time)
  double time_s;
  double sigma_pa;
  double tau_pa;
};
using ProgressCallback = std::function<void(const Progress&)>;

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

// Called during the shear each time the bottom ring's displacement has passed another
// multiple of every_m (not at the end of the shear: the phase hook sees that state).
// Nothing is evaluated when `at` is empty.
struct ShearWatch {
  double every_m = 0;
  std::function<void(World&, double displacement_m)> at;
};

// The particles of a world ordered by id (tag), with positions, radii and velocities.
ParticlePacking capture_packing(const World& world);

// Checks the parameters (time step against the Rayleigh time, servo and ring speed
// against the skin, geometry) and throws InvalidCase with a message naming the problem.
void validate(const CaseParameters& p);

// Checks of user meshes (also part of validate): the cup is closed below its rim; the
// lid fits into the ring. Throw InvalidCase.
void check_cup_mesh(const TriangleSoup& soup, const CaseParameters& p);
void check_lid_mesh(const TriangleSoup& soup, const CaseParameters& p);

// The lid's servo of a case: sigma_pre on the cell's area, the servo.* settings.
servo::ServoSettings lid_servo_settings(const CaseParameters& p);

// A case's state at the end of its consolidation (docs/physics.md section 5.5): the
// world, the lid's servo and the result so far, as opaque bytes. A case run from it
// continues bit for bit as the case that wrote it; what a killed long case (a Slurm time
// limit, SIGTERM) resumes from instead of filling and consolidating again. Valid only for
// the same parameters and the same cofsweep build (ensemble/case_execution.cpp checks).
struct ProtocolCheckpoint {
  std::string bytes;
};
struct CheckpointOptions {
  std::function<void(const ProtocolCheckpoint&)> write;  // called once, after consolidation
  const ProtocolCheckpoint* resume = nullptr;             // continue from this, skipping fill and consolidation
};

// Runs the three phases. Throws InvalidCase or CaseFailure; std::runtime_error for a
// checkpoint that does not belong to this case.
CaseResult run_shear_test(const CaseParameters& p, const ProgressCallback& progress = {},
                          const PhaseHook& phase_end = {}, const ShearWatch& during_shear = {},
                          const CheckpointOptions& checkpoint = {});


}  // namespace cofsweep::shear
