// Snapshots of a running case for ParaView (docs/formats.md, "Snapshots"): the particles
// and the cell's meshes as VTK XML UnstructuredGrid files (.vtu, ASCII) and one PVD
// collection per case that lists them with their simulated time:
//
//   <archive stem>.snapshots/<case_id>.pvd
//   <archive stem>.snapshots/<case_id>/particles_000.vtu, meshes_000.vtu, ...
//
// Written at the end of every phase (settle, consolidation, shear, and the last
// shear-to-failure stage) and, on request, every so much ring displacement during the
// shear. Everything a snapshot shows is computed when it is written, from the state the
// engine keeps anyway: the DEM loop does no extra work.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "shear/protocol.h"
#include "shear/snapshot_frame.h"

namespace cofsweep::store {

struct SnapshotOptions {
  bool enabled = false;
  double every_m = 0;  // > 0: also every so much ring displacement during the shear
};

// The folder of an archive's snapshots: the archive's path without its extension, plus
// ".snapshots" (runs/a.h5 -> runs/a.snapshots).
std::string snapshot_folder(const std::string& archive_path);

// Creates the snapshot folder (and its parents) if it does not exist, before anything
// runs; throws InputError naming it if that fails or it is not a folder.
void prepare_snapshot_folder(const std::string& folder);

class SnapshotWriter {
 public:
  // Creates `folder` and folder/<case_id>, and removes the snapshot files an earlier run
  // of this case left there (particles_*.vtu, meshes_*.vtu, the .pvd; nothing else).
  // Throws std::runtime_error naming the path that cannot be written.
  SnapshotWriter(std::string folder, std::string case_id);

  // Writes snapshot number count(): the particle and mesh files, then the collection
  // file again with it added (each file under a temporary name and renamed: a viewer or
  // an interrupted case never leaves half a file). `phase` labels it in the collection.
  // Throws std::runtime_error if a file cannot be written.
  void write(const shear::SnapshotFrame& frame, const std::string& phase);

  // The hooks for run_shear_test: a snapshot at every phase end, and every `every_m`
  // of shear (none when every_m <= 0).
  shear::PhaseHook phase_hook();
  shear::ShearWatch shear_watch(double every_m);

  [[nodiscard]] std::size_t count() const { return entries_.size(); }
  [[nodiscard]] std::string collection_path() const;

 private:
  struct Entry {
    double time_s;
    std::string phase, particles_file, meshes_file;  // files relative to the collection
  };
  std::string folder_, case_id_;
  std::vector<Entry> entries_;
};

// The VTU texts (for the writer and its tests). The particle file has one vertex cell
// per particle, ordered by id, with the point data id, radius_m, velocity_m_s,
// angular_velocity_rad_s and contact_force_n (the magnitude of the net contact force:
// the particle's total force minus its weight); the mesh file has every triangle of
// the frame's meshes at their position, with the cell data `mesh` (its index: 0 bottom
// ring, 1 top ring, 2 lid).
std::string particles_vtu(const shear::SnapshotFrame& frame);
std::string meshes_vtu(const shear::SnapshotFrame& frame);

}  // namespace cofsweep::store
