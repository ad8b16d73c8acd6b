// What a snapshot of a running case shows (store/snapshots.h writes it for ParaView),
// taken from the engine's state here, so that the writer needs no engine: the particles
// ordered by id with the magnitude of their net contact force, and the cell's meshes at
// their current position.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "shear/case_result.h"
#include "shear/protocol.h"

namespace cofsweep::shear {

struct SnapshotFrame {
  ParticlePacking particles;            // ordered by id, at particles.time_s
  std::vector<double> contact_force_n;  // per particle: |total force - weight|
  struct Mesh {
    std::vector<std::array<double, 3>> vertices_m;  // at the mesh's current position
    std::vector<std::array<std::uint32_t, 3>> triangles;
  };
  std::vector<Mesh> meshes;  // in the world's order: 0 bottom ring, 1 top ring, 2 lid
  [[nodiscard]] double time_s() const { return particles.time_s; }
};

SnapshotFrame snapshot_frame(const World& world);

// Hooks for run_shear_test that take a frame and hand it on with its label: at every
// phase end (the phase's name), and every `every_m` of shear ("shear at 0.5 mm"; none
// when every_m <= 0).
using FrameSink = std::function<void(const SnapshotFrame&, const std::string& label)>;
PhaseHook frame_phase_hook(FrameSink sink);
ShearWatch frame_shear_watch(double every_m, FrameSink sink);

}  // namespace cofsweep::shear
