// The shear-test protocol of the simplified Jenike cell (docs/physics.md, section 5):
//   1. fill (random loose packing) and settle under gravity until the kinetic energy is low;
//   2. consolidate: the servo lid moves down and holds sigma_pre;
//   3. shear: the bottom ring moves along +x at v_ring (after an optional ramp) for the
//      set displacement while the servo keeps sigma_pre.
#pragma once

#include <cstddef>
#include <cstdint>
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
// The pair constants with the cohesion model's strength zero (settle.cohesion = "off"):
// k_c of sjkr, the surface tension of capillary; unchanged for "none". Throws InvalidCase
// for a cohesion model whose strength it does not know.
dem::PairConstants without_cohesion(const std::string& cohesion_model, dem::PairConstants c);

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

// A case's state at one of its checkpoints (docs/physics.md section 5.5): after the
// consolidation, in the middle of the shear, or between shear-to-failure stages; the
// world, the lid's servo, the result so far and the shear loop's bookkeeping, as opaque
// bytes. A case run from it continues bit for bit as the case that wrote it; what a
// killed long case (a Slurm time limit, SIGTERM) resumes from instead of starting again.
// Valid only for the same parameters (ensemble/case_execution.cpp checks) and a build
// that lays the raw records out alike (checkpoint_unreadable_because).
struct ProtocolCheckpoint {
  std::string bytes;
};

// Where a checkpoint stands.
struct CheckpointPosition {
  enum class Stage : std::uint32_t { Consolidated = 0, Shear = 1, FailureStages = 2 };
  Stage stage = Stage::Consolidated;
  double shear_displacement_m = 0;        // Shear: the ring's displacement so far; FailureStages: the whole shear's
  std::uint64_t failure_stages_done = 0;  // FailureStages: the stages before it
};
// Why this build cannot continue from the checkpoint ("" when it can): bytes that are
// not a checkpoint, a version it does not know, or raw records (the servo, the timings,
// the yield points) laid out otherwise than in this build (their fingerprint,
// dem::LayoutFingerprint, differs; versions 1 and 2 carry none). The case then starts
// again from scratch.
std::string checkpoint_unreadable_because(const ProtocolCheckpoint& checkpoint);
// Reads it from the checkpoint's first bytes; std::runtime_error for bytes that are not
// a checkpoint.
CheckpointPosition checkpoint_position(const ProtocolCheckpoint& checkpoint);
// "after its consolidation", "at 0.31 mm of its shear", "before its shear-to-failure stage 2".
std::string describe(const CheckpointPosition& position);

// When checkpoints are written: after the consolidation, then during the shear and
// between shear-to-failure stages (not inside a stage) whenever one of the triggers
// fires. Writing one changes nothing in the simulation.
struct CheckpointOptions {
  std::function<void(const ProtocolCheckpoint&)> write;  // each checkpoint; off when empty
  // Wall-clock interval: also whenever this long has passed since the last one (what a
  // time limit needs; `cofsweep run --checkpoint-every`). 0: no periodic ones.
  double every_s = 0;
  // Deterministic (tests): also each time the ring's displacement in the shear has passed
  // another multiple of every_m, and (at_stages) before each shear-to-failure stage.
  double every_m = 0;
  bool at_stages = false;
  // Also once, at the next step of the shear or stage boundary, after this returned true
  // (polled every step of the shear; execute_case: SIGTERM/SIGINT, so that a case stopped
  // cleanly loses nothing).
  std::function<bool()> requested;
  const ProtocolCheckpoint* resume = nullptr;  // continue from this, skipping what it has done
};

// Runs the three phases. Throws InvalidCase or CaseFailure; std::runtime_error for a
// checkpoint that does not belong to this case.
CaseResult run_shear_test(const CaseParameters& p, const ProgressCallback& progress = {},
                          const PhaseHook& phase_end = {}, const ShearWatch& during_shear = {},
                          const CheckpointOptions& checkpoint = {});

}  // namespace cofsweep::shear
