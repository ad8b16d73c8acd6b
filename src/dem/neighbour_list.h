// Neighbour search: a cell grid, a half Verlet list of particle pairs with the contact
// histories of the touching ones, per-particle lists of candidate wall triangles, and the
// wall contacts with their history.
//
// A build reorders the particles in cell order (better cache use in the force loop)
// and carries every contact history across the reorder by particle tag. Lists hold
// everything within the skin, so they stay valid until a particle or a mesh has moved
// skin/2 since the build.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "dem/contact/models.h"
#include "dem/mesh.h"
#include "dem/particles.h"
#include "dem/state_io.h"

namespace cofsweep::dem {

struct WallTriangle {
  Vec3 a, b, c;  // mesh frame
  Vec3 normal;
  std::uint32_t mesh = 0;
  std::uint32_t local = 0;  // triangle index within its mesh
  std::uint32_t plane = 0;  // flat face it belongs to, unique over all meshes
};

struct WallContact {
  std::uint32_t particle = 0;
  std::uint32_t key = 0;  // mesh key offset + TriangleMesh::feature_key
  std::uint32_t mesh = 0;
  Vec3 point;  // contact point in the mesh frame
  std::array<double, kMaxHistorySize> history{};
};

// The per-contact memory of the pairs that touch, in slots of `stride` doubles: the
// contact model's history, then the number of the force evaluation in which the pair
// last touched (a pair is a continuing contact if that is the previous evaluation;
// otherwise its history counts as zero, so the search loop never has to branch on
// separations). Slot 0 is the never-touching slot of list entries without one.
class PairHistoryPool {
 public:
  PairHistoryPool() { set_layout(0, nullptr); }
  // A history of `size` doubles (at most kMaxHistorySize) and, per slot, the sign it
  // takes when the pair is seen from the other particle. Clears the pool.
  void set_layout(std::uint32_t size, const double* swap_sign);
  [[nodiscard]] std::uint32_t history_size() const { return size_; }
  [[nodiscard]] std::uint32_t stride() const { return size_ + 1; }
  [[nodiscard]] double swap_sign(std::uint32_t k) const { return swap_sign_[k]; }

  [[nodiscard]] std::uint32_t slots() const { return static_cast<std::uint32_t>(data_.size() / stride()); }
  double* data() { return data_.data(); }
  [[nodiscard]] const double* history(std::uint32_t slot) const { return data_.data() + slot * stride(); }
  double* history(std::uint32_t slot) { return data_.data() + slot * stride(); }
  // Stored as a double: exact for any number of evaluations a run can make (< 2^53).
  [[nodiscard]] double stamp(std::uint32_t slot) const { return data_[slot * stride() + size_]; }
  void set_stamp(std::uint32_t slot, double evaluation) { data_[slot * stride() + size_] = evaluation; }

  // Empties the pool but for slot 0, keeping room for `expected` slots.
  void reset(std::size_t expected);
  void save(StateWriter& out) const;
  void load(StateReader& in);
  std::uint32_t add();  // a new slot, zero history, never touched; may move data()

 private:
  std::uint32_t size_ = 0;
  std::array<double, kMaxHistorySize> swap_sign_{};
  std::vector<double> data_;
};

class NeighbourList {
 public:
  // Stamp of a slot that never touched.
  static constexpr double kNever = -1.0;

  // Must be called before the first build: the contact model's history layout and its
  // reach beyond touching (pairs and walls; 0 for contact-only models).
  void configure(std::uint32_t history_size, const double* swap_sign, double pair_range_m, double wall_range_m);

  // Removes particles outside [lo, hi] (returns how many), reorders the rest in cell
  // order and rebuilds pair and wall lists, keeping all contact histories.
  std::size_t build(Particles& particles, const std::vector<TriangleMesh>& meshes, double skin_m, const Vec3& lo,
                    const Vec3& hi);

  // What is out of date: nothing; only the near list (a particle moved a quarter skin
  // since its refresh); the lists (a particle or a mesh moved skin/2 since the build).
  enum class Staleness { Fresh, Near, Full };
  [[nodiscard]] Staleness check(const Particles& particles, const std::vector<TriangleMesh>& meshes) const;
  [[nodiscard]] bool stale(const Particles& particles, const std::vector<TriangleMesh>& meshes) const {
    return check(particles, meshes) == Staleness::Full;
  }
  // The same check split in two, for a pass that moves the particles and checks them
  // as it goes (World::step): the reference positions (at the build and at the near
  // refresh) and the squared limits, which that pass compares as check() does, counting
  // the particles beyond each (valid is false where the list is not of these particles:
  // check() says Full); then the answer from the counts, the meshes checked here.
  struct MoveLimits {
    bool valid = false;
    double limit2 = 0, near_limit2 = 0;
    const double *x0 = nullptr, *y0 = nullptr, *z0 = nullptr, *nx0 = nullptr, *ny0 = nullptr, *nz0 = nullptr;
  };
  [[nodiscard]] MoveLimits move_limits(std::size_t n_particles) const;
  [[nodiscard]] Staleness check_counted(std::size_t n_particles, const std::vector<TriangleMesh>& meshes,
                                        std::size_t beyond, std::size_t near_beyond) const;
  // Rebuilds the near list from the half list, and the near wall candidates (build()
  // does it too).
  void refresh_near(const Particles& particles, const std::vector<TriangleMesh>& meshes);
  // Rebuilds the near wall candidates if a mesh moved an eighth of the skin since they
  // were made (particles are held to that by the near list's own check); the force loop
  // calls it every evaluation.
  void refresh_near_walls_if_meshes_moved(const Particles& particles, const std::vector<TriangleMesh>& meshes);

  // Half list in CSR form: the partners of i are pair_partner()[pair_start()[i] ..
  // pair_start()[i+1]), all within r_i + r_j + range + skin at the build.
  [[nodiscard]] const std::vector<std::uint32_t>& pair_start() const { return pair_start_; }
  [[nodiscard]] const std::vector<std::uint32_t>& pair_partner() const { return pair_partner_; }

  // The contact history lives only for pairs that touch, not for every entry of the
  // list (a dense bed has ~5 entries but ~2.4 contacts per particle): pair_slot(k) is the
  // entry's slot in the pool, 0 for an entry that has none. A build gives slots to the
  // pairs touching at the last evaluation, in list order; a pair that starts to touch
  // between builds gets the next free slot (open_slot) and keeps it until the next
  // build, even if it parts in between.
  [[nodiscard]] std::uint32_t pair_slot(std::uint32_t k) const { return pair_slot_[k]; }
  PairHistoryPool& histories() { return pool_; }
  [[nodiscard]] const PairHistoryPool& histories() const { return pool_; }
  // The slot of entry k, given one if it has none (may move histories().data()).
  std::uint32_t open_slot(std::uint32_t k);
  // The history of entry k if it touched at the last evaluation, else nullptr.
  [[nodiscard]] const double* touching(std::uint32_t k) const {
    return pool_.stamp(pair_slot_[k]) == static_cast<double>(evaluation_) ? pool_.history(pair_slot_[k]) : nullptr;
  }
  // The force evaluation under way or last done; the force loop advances it.
  [[nodiscard]] std::uint64_t evaluation() const { return evaluation_; }
  void advance_evaluation() { ++evaluation_; }

  // The candidate contacts of the force loop: the pairs within a quarter of the skin
  // (plus the range), as entries of the half list: near_entry()[near_start()[i] ..
  // near_start()[i+1]) are the k of i's candidates, with copies of their partner and
  // slot beside them, so that the force loop, which scans these, reaches both without
  // going through k.
  [[nodiscard]] const std::vector<std::uint32_t>& near_start() const { return near_start_; }
  [[nodiscard]] const std::vector<std::uint32_t>& near_entry() const { return near_entry_; }
  [[nodiscard]] const std::vector<std::uint32_t>& near_partner() const { return near_partner_; }
  [[nodiscard]] const std::vector<std::uint32_t>& near_slot() const { return near_slot_; }
  // open_slot for near-list entry e, updating both copies of the slot.
  std::uint32_t open_near_slot(std::uint32_t e);

  // Candidate triangles of particle i: wall_candidate()[wall_start()[i] ..
  // wall_start()[i+1]), grouped by flat face and, within a face, nearest first (at the
  // build): once the triangle under the sphere is found, the rest of that face need
  // not be looked at.
  [[nodiscard]] const std::vector<std::uint32_t>& wall_start() const { return wall_start_; }
  [[nodiscard]] const std::vector<std::uint32_t>& wall_candidate() const { return wall_candidate_; }
  [[nodiscard]] const std::vector<WallTriangle>& triangles() const { return triangles_; }
  // The candidates of the force loop: those of wall_candidate() within a quarter of the
  // skin (plus the range) of the particle at the near refresh, in the same order. A
  // candidate left out cannot touch before the next refresh (neither the particle nor
  // a mesh moves more than skin/8 in between), so the force loop finds the same contacts
  // in the same order as with the whole list, from about a third of the triangles.
  // Not valid (use the whole list) after load() until the next refresh.
  [[nodiscard]] bool near_walls_valid() const { return near_walls_valid_; }
  [[nodiscard]] const std::vector<std::uint32_t>& near_wall_start() const { return near_wall_start_; }
  [[nodiscard]] const std::vector<std::uint32_t>& near_wall_candidate() const { return near_wall_candidate_; }
  // The particles that have near wall candidates, ascending (a fifth of a dense bed).
  [[nodiscard]] const std::vector<std::uint32_t>& near_wall_particles() const { return near_wall_particles_; }
  [[nodiscard]] std::uint32_t mesh_key_offset(std::uint32_t mesh) const { return mesh_key_offset_[mesh]; }

  // Wall contacts of the last force evaluation, sorted by particle. The force loop
  // writes the next set into next_wall_contacts() (emptied by begin_wall_contacts())
  // and makes it the current one with commit_wall_contacts().
  [[nodiscard]] const std::vector<WallContact>& wall_contacts() const { return wall_contacts_; }
  std::vector<WallContact>& begin_wall_contacts() {
    wall_contacts_next_.clear();
    return wall_contacts_next_;
  }
  void commit_wall_contacts() { wall_contacts_.swap(wall_contacts_next_); }

  // Everything, for checkpoints: a restored list continues exactly as the saved one.
  void save(StateWriter& out) const;
  void load(StateReader& in);

  // The grid axis that varies fastest in the cell order, then the next (0 x, 1 y, 2 z).
  [[nodiscard]] const std::array<int, 3>& grid_axes() const { return axis_; }

 private:
  void sort_particles(Particles& particles);
  void build_pairs(const Particles& particles);
  void build_wall_candidates(const Particles& particles, const std::vector<TriangleMesh>& meshes);
  void refresh_near_walls(const Particles& particles, const std::vector<TriangleMesh>& meshes);
  [[nodiscard]] std::uint32_t cell_of(double x, double y, double z) const;
  [[nodiscard]] Vec3 grid_order(const Vec3& v) const;  // coordinates along grid axes 0, 1, 2

  static constexpr std::size_t kMaxLayerCells = 4096;  // cells of axes 0 and 1 before the axes are reordered

  double skin_m_ = 0;
  double pair_range_m_ = 0;
  double wall_range_m_ = 0;
  double cell_size_m_ = 0;
  std::array<int, 3> axis_{0, 1, 2};  // grid axis -> coordinate (0 x, 1 y, 2 z)
  Vec3 origin_;                       // grid order, as nx_, ny_, nz_ (cells along grid axes 0, 1, 2)
  int nx_ = 0, ny_ = 0, nz_ = 0;
  std::vector<std::uint32_t> cell_start_;  // particles of cell c: [cell_start_[c], cell_start_[c+1])
  std::vector<std::uint32_t> particle_cell_;
  std::vector<double> x0_, y0_, z0_;     // positions at the last build
  std::vector<double> nx0_, ny0_, nz0_;  // positions at the last near refresh
  std::vector<Vec3> mesh_displacement0_;

  std::vector<std::uint32_t> pair_start_, pair_partner_, pair_slot_;
  PairHistoryPool pool_;
  std::uint64_t evaluation_ = 0;
  std::vector<std::uint32_t> near_start_, near_entry_, near_partner_, near_slot_;
  std::vector<std::uint32_t> wall_start_, wall_candidate_;
  bool near_walls_valid_ = false;
  std::vector<std::uint32_t> near_wall_start_, near_wall_candidate_, near_wall_particles_;
  std::vector<Vec3> near_mesh_displacement0_;  // mesh displacements at the near wall refresh
  std::vector<WallTriangle> triangles_;
  std::vector<std::uint32_t> mesh_key_offset_;
  std::vector<WallContact> wall_contacts_, wall_contacts_next_;
};

}  // namespace cofsweep::dem
