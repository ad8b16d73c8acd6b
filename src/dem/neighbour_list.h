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

#include "dem/contact_model.h"
#include "dem/mesh.h"
#include "dem/particles.h"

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
  ContactHistory history;
};

class NeighbourList {
 public:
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
  // Rebuilds the near list from the half list (build() does it too).
  void refresh_near(const Particles& particles);

  // Half list in CSR form: partners of i are partner[start[i] .. start[i+1]).
  std::vector<std::uint32_t> pair_start;
  std::vector<std::uint32_t> pair_partner;
  // The contact history lives only for pairs that touch, not for every entry of the
  // list (a dense bed has ~5 entries but ~2.4 contacts per particle): pair_slot[k] is the
  // entry's place in `contacts`, 0 for an entry that has none. A build gives slots to
  // the pairs touching at the last evaluation, in list order; a pair that starts to
  // touch between builds gets the next free slot (open_slot) and keeps it until the
  // next build, even if it parts in between.
  std::vector<std::uint32_t> pair_slot;
  struct PairContact {
    ContactHistory history;
    // The force evaluation in which the pair last touched. A pair is a continuing
    // contact if its stamp is the previous evaluation; otherwise its history is stale
    // and counts as zero (the search loop then never has to branch on separations).
    std::uint64_t stamp = ~std::uint64_t{0};
  };
  std::vector<PairContact> contacts;  // contacts[0]: the never-touching slot of entries without one
  std::uint64_t evaluation = 0;       // number of the force evaluation under way / last done
  // The slot of entry k, given one if it has none (may reallocate `contacts`).
  std::uint32_t open_slot(std::uint32_t k) {
    if (pair_slot[k] == 0) {
      pair_slot[k] = static_cast<std::uint32_t>(contacts.size());
      contacts.emplace_back();
    }
    return pair_slot[k];
  }
  // The contact of entry k if it touched at the last evaluation, else nullptr.
  [[nodiscard]] const PairContact* touching(std::uint32_t k) const {
    const PairContact& c = contacts[pair_slot[k]];
    return c.stamp == evaluation ? &c : nullptr;
  }

  // The pairs within a quarter of the skin, as entries of the half list:
  // near_entry[near_start[i] .. near_start[i+1]) are the k of i's candidate contacts,
  // with copies of their partner and slot beside them (near_partner[e] =
  // pair_partner[k], near_slot[e] = pair_slot[k]), so that the force loop, which scans
  // these, reaches both without going through k. Opening a slot updates both copies.
  std::vector<std::uint32_t> near_start;
  std::vector<std::uint32_t> near_entry;
  std::vector<std::uint32_t> near_partner;
  std::vector<std::uint32_t> near_slot;

  // Candidate triangles of particle i: wall_candidate[wall_start[i] .. wall_start[i+1]),
  // grouped by flat face and, within a face, nearest first (at the build): once the
  // triangle under the sphere is found, the rest of that face need not be looked at.
  std::vector<std::uint32_t> wall_start;
  std::vector<std::uint32_t> wall_candidate;
  std::vector<WallTriangle> triangles;
  std::vector<std::uint32_t> mesh_key_offset;

  // Wall contacts of the last force evaluation, sorted by particle; the force loop
  // writes the next set into wall_contacts_next and swaps.
  std::vector<WallContact> wall_contacts;
  std::vector<WallContact> wall_contacts_next;

  [[nodiscard]] std::size_t memory_bytes() const;
  // The grid axis that varies fastest in the cell order, then the next (0 x, 1 y, 2 z).
  [[nodiscard]] const std::array<int, 3>& grid_axes() const { return axis_; }

 private:
  void sort_particles(Particles& particles);
  void build_pairs(const Particles& particles);
  void build_wall_candidates(const Particles& particles, const std::vector<TriangleMesh>& meshes);
  [[nodiscard]] std::uint32_t cell_of(double x, double y, double z) const;
  [[nodiscard]] Vec3 grid_order(const Vec3& v) const;  // coordinates along grid axes 0, 1, 2

  static constexpr std::size_t kMaxLayerCells = 4096;  // cells of axes 0 and 1 before the axes are reordered

  double skin_m_ = 0;
  double cell_size_m_ = 0;
  std::array<int, 3> axis_{0, 1, 2};  // grid axis -> coordinate (0 x, 1 y, 2 z)
  Vec3 origin_;                       // grid order, as nx_, ny_, nz_ (cells along grid axes 0, 1, 2)
  int nx_ = 0, ny_ = 0, nz_ = 0;
  std::vector<std::uint32_t> cell_start_;  // particles of cell c: [cell_start_[c], cell_start_[c+1])
  std::vector<std::uint32_t> particle_cell_;
  std::vector<double> x0_, y0_, z0_;     // positions at the last build
  std::vector<double> nx0_, ny0_, nz0_;  // positions at the last near refresh
  std::vector<Vec3> mesh_displacement0_;
};

}  // namespace cofsweep::dem
