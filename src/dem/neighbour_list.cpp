#include "dem/neighbour_list.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace cofsweep::dem {

namespace {

constexpr std::uint32_t kNoIndex = std::numeric_limits<std::uint32_t>::max();

// A touching pair of the old list, filed under the smaller of its two tags.
struct PairRecord {
  std::uint32_t other_tag;  // the larger tag
  std::uint32_t first_tag;  // tag of the particle the history is oriented from
  std::uint32_t slot;       // its place in the old pool
};

// The touching pairs of the old list by their smaller tag (CSR): a new list entry finds
// its pair among the two or three records of one tag, not by a binary search over all
// of them (that search was two thirds of a rebuild). A pair is in the list once, so
// the record found is the one the search found.
struct PairRecords {
  std::vector<std::uint32_t> start;  // records of tag t: [start[t], start[t + 1])
  std::vector<PairRecord> records;

  [[nodiscard]] const PairRecord* find(std::uint32_t a, std::uint32_t b) const {
    const std::uint32_t lo = std::min(a, b), hi = std::max(a, b);
    if (std::size_t{lo} + 1 >= start.size()) return nullptr;
    for (std::uint32_t r = start[lo]; r < start[lo + 1]; ++r) {
      if (records[r].other_tag == hi) return &records[r];
    }
    return nullptr;
  }
};

}  // namespace

void PairHistoryPool::set_layout(std::uint32_t size, const double* swap_sign) {
  if (size > kMaxHistorySize) throw std::invalid_argument("contact history larger than kMaxHistorySize");
  size_ = size;
  swap_sign_.fill(1.0);
  for (std::uint32_t k = 0; k < size; ++k) swap_sign_[k] = swap_sign[k];
  reset(0);
}

void PairHistoryPool::reset(std::size_t expected) {
  std::vector<double>().swap(data_);  // the old slots, freed now
  data_.reserve((expected + 1) * stride());
  add();  // slot 0: never touching
}

std::uint32_t PairHistoryPool::add() {
  const auto slot = static_cast<std::uint32_t>(data_.size() / stride());
  data_.resize(data_.size() + stride(), 0.0);
  data_.back() = NeighbourList::kNever;
  return slot;
}

void NeighbourList::configure(std::uint32_t history_size, const double* swap_sign, double pair_range_m,
                              double wall_range_m) {
  pool_.set_layout(history_size, swap_sign);
  pair_range_m_ = pair_range_m;
  wall_range_m_ = wall_range_m;
}

std::uint32_t NeighbourList::open_slot(std::uint32_t k) {
  if (pair_slot_[k] == 0) pair_slot_[k] = pool_.add();
  return pair_slot_[k];
}

std::uint32_t NeighbourList::open_near_slot(std::uint32_t e) {
  const std::uint32_t slot = open_slot(near_entry_[e]);
  near_slot_[e] = slot;
  return slot;
}

Vec3 NeighbourList::grid_order(const Vec3& v) const {
  const double c[3] = {v.x, v.y, v.z};
  return {c[axis_[0]], c[axis_[1]], c[axis_[2]]};
}

std::uint32_t NeighbourList::cell_of(double x, double y, double z) const {
  auto clamp_index = [](double v, int n) { return std::clamp(static_cast<int>(v), 0, n - 1); };
  const Vec3 g = grid_order({x, y, z});
  const int cx = clamp_index((g.x - origin_.x) / cell_size_m_, nx_);
  const int cy = clamp_index((g.y - origin_.y) / cell_size_m_, ny_);
  const int cz = clamp_index((g.z - origin_.z) / cell_size_m_, nz_);
  return static_cast<std::uint32_t>((cz * ny_ + cy) * nx_ + cx);
}

std::size_t NeighbourList::build(Particles& particles, const std::vector<TriangleMesh>& meshes, double skin_m,
                                 const Vec3& lo, const Vec3& hi) {
  skin_m_ = skin_m;
  // 1. Remember the histories by particle tag, so they survive removal and reordering.
  PairRecords records;
  {
    std::uint32_t max_tag = 0;
    for (std::uint32_t t : particles.tag) max_tag = std::max(max_tag, t);
    std::vector<std::uint32_t>& start = records.start;
    start.assign(pair_start_.size() > 1 ? std::size_t{max_tag} + 2 : 0, 0);
    std::size_t n_records = 0;
    for (int pass = 0; pass < 2; ++pass) {  // count per smaller tag, then file
      if (pass == 1) {
        for (std::size_t t = 1; t < start.size(); ++t) start[t] += start[t - 1];
        records.records.resize(n_records);
      }
      for (std::uint32_t i = 0; i + 1 < pair_start_.size(); ++i) {
        for (std::uint32_t k = pair_start_[i]; k < pair_start_[i + 1]; ++k) {
          if (!touching(k)) continue;
          const std::uint32_t ti = particles.tag[i], tj = particles.tag[pair_partner_[k]];
          const std::uint32_t lo = std::min(ti, tj);
          if (pass == 0) {
            ++start[lo + 1];
            ++n_records;
          } else {
            records.records[start[lo]++] = {std::max(ti, tj), ti, pair_slot_[k]};
          }
        }
      }
    }
    // start[t] now ends tag t's records: shift back to where they begin.
    for (std::size_t t = start.size(); t-- > 1;) start[t] = start[t - 1];
    if (!start.empty()) start[0] = 0;
  }
  for (auto& c : wall_contacts_) c.particle = particles.tag[c.particle];  // index -> tag for now

  // 2. Remove particles that left the domain (or whose state is no longer finite).
  std::vector<char> escaped(particles.size(), 0);
  std::size_t n_escaped = 0;
  for (std::size_t i = 0; i < particles.size(); ++i) {
    const double x = particles.x[i], y = particles.y[i], z = particles.z[i];
    const bool inside = x >= lo.x && x <= hi.x && y >= lo.y && y <= hi.y && z >= lo.z && z <= hi.z;
    if (!inside) {  // also catches NaN
      escaped[i] = 1;
      ++n_escaped;
    }
  }
  if (n_escaped) particles.remove_if_flagged(escaped);

  // 3. Grid over the particles' bounding box (not the whole domain: a sparse gas in a
  // big box must not allocate billions of cells), at least the pair reach wide, and
  // coarse enough that there are at most ~4 cells per particle.
  const double reach = 2.0 * particles.max_radius() + (skin_m + pair_range_m_);
  Vec3 box_lo = hi, box_hi = lo;
  for (std::size_t i = 0; i < particles.size(); ++i) {
    box_lo = {std::min(box_lo.x, particles.x[i]), std::min(box_lo.y, particles.y[i]),
              std::min(box_lo.z, particles.z[i])};
    box_hi = {std::max(box_hi.x, particles.x[i]), std::max(box_hi.y, particles.y[i]),
              std::max(box_hi.z, particles.z[i])};
  }
  if (particles.size() == 0) box_lo = box_hi = lo;
  const Vec3 box_extent = box_hi - box_lo + Vec3{2 * reach, 2 * reach, 2 * reach};
  const double volume = box_extent.x * box_extent.y * box_extent.z;
  cell_size_m_ = std::max({reach, std::cbrt(volume / (4.0 * static_cast<double>(particles.size()) + 1.0)), 1e-12});
  auto count = [&](double e) { return std::max(1, static_cast<int>(std::floor(e / cell_size_m_))); };
  // Cell order runs along grid axis 0 fastest, 2 slowest, so a particle's partners one
  // cell up the slowest axis lie (cells of axes 0 and 1) entries further on. Past a
  // few thousand cells per layer (a wide, flat bed: ~50,000 particles in the shear
  // cell) their data leave the L2 cache between the visits as partner and as particle:
  // then the axis with the fewest cells goes fastest and the one with the most slowest
  // (the bed's height first). Smaller grids keep x, y, z, whose sums are those of
  // earlier versions bit for bit.
  axis_ = {0, 1, 2};
  const std::array<int, 3> cells{count(box_extent.x), count(box_extent.y), count(box_extent.z)};
  if (static_cast<std::size_t>(cells[0]) * static_cast<std::size_t>(cells[1]) > kMaxLayerCells) {
    std::stable_sort(axis_.begin(), axis_.end(), [&](int a, int b) { return cells[a] < cells[b]; });
  }
  origin_ = grid_order(box_lo - Vec3{reach, reach, reach});
  const Vec3 extent = grid_order(box_extent);
  nx_ = count(extent.x);
  ny_ = count(extent.y);
  nz_ = count(extent.z);
  // Stretch the cells to fill the box exactly (each stays at least the reach wide).
  cell_size_m_ = std::max({extent.x / nx_, extent.y / ny_, extent.z / nz_, cell_size_m_});
  sort_particles(particles);

  // 4. Pairs, with history carried over by tag into new slots in list order (room for
  // the contacts that will form before the next build).
  build_pairs(particles);
  std::vector<double> old_histories(pool_.data(), pool_.data() + static_cast<std::size_t>(pool_.slots()) * pool_.stride());
  const std::uint32_t stride = pool_.stride(), history_size = pool_.history_size();
  const std::size_t n_records = records.records.size();
  pool_.reset(n_records + n_records / 8 + 64);
  for (std::uint32_t i = 0; i + 1 < pair_start_.size(); ++i) {
    for (std::uint32_t k = pair_start_[i]; k < pair_start_[i + 1]; ++k) {
      const std::uint32_t ti = particles.tag[i], tj = particles.tag[pair_partner_[k]];
      if (const PairRecord* it = records.find(ti, tj)) {
        const double* old = old_histories.data() + static_cast<std::size_t>(it->slot) * stride;
        const bool flip = it->first_tag != ti;  // stored from the partner's side
        const std::uint32_t slot = pool_.add();
        double* h = pool_.history(slot);
        for (std::uint32_t s = 0; s < history_size; ++s) h[s] = flip ? pool_.swap_sign(s) * old[s] : old[s];
        pool_.set_stamp(slot, static_cast<double>(evaluation_));
        pair_slot_[k] = slot;
      }
    }
  }

  // 5. Walls: candidate triangles_ per particle; wall contacts re-indexed by tag.
  build_wall_candidates(particles, meshes);
  std::uint32_t max_tag = 0;
  for (std::uint32_t t : particles.tag) max_tag = std::max(max_tag, t);
  std::vector<std::uint32_t> index_of_tag(particles.size() ? max_tag + 1 : 0, kNoIndex);
  for (std::uint32_t i = 0; i < particles.size(); ++i) index_of_tag[particles.tag[i]] = i;
  std::vector<WallContact> kept;
  kept.reserve(wall_contacts_.size());
  for (auto& c : wall_contacts_) {
    if (c.particle < index_of_tag.size() && index_of_tag[c.particle] != kNoIndex) {
      c.particle = index_of_tag[c.particle];
      kept.push_back(c);
    }
  }
  std::stable_sort(kept.begin(), kept.end(),
                   [](const WallContact& a, const WallContact& b) { return a.particle < b.particle; });
  wall_contacts_.swap(kept);

  // 6. Reference state for the staleness test; the near list.
  refresh_near(particles, meshes);
  x0_ = particles.x;
  y0_ = particles.y;
  z0_ = particles.z;
  mesh_displacement0_.clear();
  for (const auto& m : meshes) mesh_displacement0_.push_back(m.displacement());
  return n_escaped;
}

void NeighbourList::sort_particles(Particles& particles) {
  const std::size_t n = particles.size();
  const std::size_t n_cells = static_cast<std::size_t>(nx_) * ny_ * nz_;
  particle_cell_.resize(n);
  cell_start_.assign(n_cells + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    particle_cell_[i] = cell_of(particles.x[i], particles.y[i], particles.z[i]);
    ++cell_start_[particle_cell_[i] + 1];
  }
  for (std::size_t c = 0; c < n_cells; ++c) cell_start_[c + 1] += cell_start_[c];
  std::vector<std::uint32_t> order(n);
  std::vector<std::uint32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
  for (std::uint32_t i = 0; i < n; ++i) order[fill[particle_cell_[i]]++] = i;
  particles.permute(order);
  for (std::size_t k = 0; k < n; ++k) particle_cell_[k] = cell_of(particles.x[k], particles.y[k], particles.z[k]);
}

void NeighbourList::build_pairs(const Particles& p) {
  const std::size_t n = p.size();
  pair_start_.assign(n + 1, 0);
  pair_partner_.clear();
  const double reach = skin_m_ + pair_range_m_;
  for (std::uint32_t i = 0; i < n; ++i) {
    pair_start_[i] = static_cast<std::uint32_t>(pair_partner_.size());
    const std::uint32_t c = particle_cell_[i];
    const int cx = static_cast<int>(c % nx_);
    const int cy = static_cast<int>((c / nx_) % ny_);
    const int cz = static_cast<int>(c / (static_cast<std::uint32_t>(nx_) * ny_));
    for (int dz = -1; dz <= 1; ++dz) {
      const int z = cz + dz;
      if (z < 0 || z >= nz_) continue;
      for (int dy = -1; dy <= 1; ++dy) {
        const int y = cy + dy;
        if (y < 0 || y >= ny_) continue;
        // Cells along x are contiguous: one range covers x-1..x+1.
        const int x_lo = std::max(cx - 1, 0), x_hi = std::min(cx + 1, nx_ - 1);
        const std::uint32_t row = static_cast<std::uint32_t>((z * ny_ + y) * nx_);
        const std::uint32_t begin = std::max(cell_start_[row + x_lo], i + 1);
        const std::uint32_t end = cell_start_[row + x_hi + 1];
        for (std::uint32_t j = begin; j < end; ++j) {
          const double dx = p.x[i] - p.x[j], dyv = p.y[i] - p.y[j], dzv = p.z[i] - p.z[j];
          const double cut = p.radius[i] + p.radius[j] + reach;
          if (dx * dx + dyv * dyv + dzv * dzv < cut * cut) pair_partner_.push_back(j);
        }
      }
    }
  }
  pair_start_[n] = static_cast<std::uint32_t>(pair_partner_.size());
  pair_slot_.assign(pair_partner_.size(), 0);
}

void NeighbourList::build_wall_candidates(const Particles& p, const std::vector<TriangleMesh>& meshes) {
  triangles_.clear();
  mesh_key_offset_.clear();
  std::uint32_t key_offset = 0;
  for (std::uint32_t m = 0; m < meshes.size(); ++m) {
    const auto& mesh = meshes[m];
    mesh_key_offset_.push_back(key_offset);
    key_offset += mesh.key_count();
    for (std::uint32_t t = 0; t < mesh.triangle_count(); ++t) {
      const auto& idx = mesh.triangle(t);
      triangles_.push_back({mesh.vertex(idx[0]), mesh.vertex(idx[1]), mesh.vertex(idx[2]), mesh.triangle_normal(t), m, t,
                           mesh_key_offset_[m] + mesh.plane_of(t)});
    }
  }
  // Bin triangles_ into every cell their inflated bounding box touches.
  const double wall_reach = p.max_radius() + (skin_m_ + wall_range_m_);
  const std::size_t n_cells = static_cast<std::size_t>(nx_) * ny_ * nz_;
  // Cell range of [v_lo, v_hi] along one axis; false if it misses the grid.
  auto range = [&](double v_lo, double v_hi, double o, int n, int& a, int& b) {
    const double fa = std::floor((v_lo - o) / cell_size_m_), fb = std::floor((v_hi - o) / cell_size_m_);
    if (fb < 0 || fa > n - 1) return false;
    a = static_cast<int>(std::max(fa, 0.0));
    b = static_cast<int>(std::min(fb, static_cast<double>(n - 1)));
    return true;
  };
  std::vector<std::uint32_t> bin_start(n_cells + 1, 0);
  std::vector<std::uint32_t> bins;
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<std::uint32_t> fill;
    if (pass == 1) {
      for (std::size_t c = 0; c < n_cells; ++c) bin_start[c + 1] += bin_start[c];
      bins.resize(bin_start[n_cells]);
      fill.assign(bin_start.begin(), bin_start.end() - 1);
    }
    for (std::uint32_t t = 0; t < triangles_.size(); ++t) {
      const auto& tri = triangles_[t];
      const Vec3 d = meshes[tri.mesh].displacement();
      const Vec3 a = grid_order(tri.a + d), b = grid_order(tri.b + d), c = grid_order(tri.c + d);
      int x0, x1, y0, y1, z0, z1;
      if (!range(std::min({a.x, b.x, c.x}) - wall_reach, std::max({a.x, b.x, c.x}) + wall_reach, origin_.x, nx_, x0,
                 x1) ||
          !range(std::min({a.y, b.y, c.y}) - wall_reach, std::max({a.y, b.y, c.y}) + wall_reach, origin_.y, ny_, y0,
                 y1) ||
          !range(std::min({a.z, b.z, c.z}) - wall_reach, std::max({a.z, b.z, c.z}) + wall_reach, origin_.z, nz_, z0,
                 z1)) {
        continue;
      }
      for (int z = z0; z <= z1; ++z)
        for (int y = y0; y <= y1; ++y)
          for (int x = x0; x <= x1; ++x) {
            const std::size_t cell = (static_cast<std::size_t>(z) * ny_ + y) * nx_ + x;
            if (pass == 0)
              ++bin_start[cell + 1];
            else
              bins[fill[cell]++] = t;
          }
    }
  }
  wall_start_.assign(p.size() + 1, 0);
  wall_candidate_.clear();
  struct Candidate {
    std::uint32_t plane;
    double distance2;
    std::uint32_t triangle;
  };
  std::vector<Candidate> near;
  for (std::uint32_t i = 0; i < p.size(); ++i) {
    wall_start_[i] = static_cast<std::uint32_t>(wall_candidate_.size());
    const std::uint32_t c = particle_cell_[i];
    const double r_cut = p.radius[i] + (skin_m_ + wall_range_m_);
    near.clear();
    for (std::uint32_t k = bin_start[c]; k < bin_start[c + 1]; ++k) {
      const auto& tri = triangles_[bins[k]];
      const Vec3 pos = p.position(i) - meshes[tri.mesh].displacement();
      const double plane_distance = dot(pos - tri.a, tri.normal);
      if (std::abs(plane_distance) >= r_cut) continue;
      const TrianglePoint tp = closest_point_on_triangle(pos, tri.a, tri.b, tri.c);
      const double d2 = norm2(pos - tp.point);
      if (d2 < r_cut * r_cut) near.push_back({tri.plane, d2, bins[k]});
    }
    std::sort(near.begin(), near.end(), [](const Candidate& a, const Candidate& b) {
      return a.plane != b.plane ? a.plane < b.plane : a.distance2 < b.distance2;
    });
    for (const auto& n : near) wall_candidate_.push_back(n.triangle);
  }
  wall_start_[p.size()] = static_cast<std::uint32_t>(wall_candidate_.size());
}

namespace {
// The near list holds pairs within this fraction of the skin; it stays valid while no
// particle moved half of that.
constexpr double kNearSkinFraction = 0.25;
}  // namespace

namespace {

// Whether any particle moved more than sqrt(limit2) since the build (Full) or more than
// sqrt(near_limit2) since the near refresh (Near). The same test as a running maximum
// compared at the end (std::max ignores a NaN there as the comparisons do here), as
// counts of the particles beyond, so that the loop vectorises; restrict parameters
// because GCC does not honour restrict on local pointers.
[[gnu::noinline]] NeighbourList::Staleness moved_beyond(std::size_t n, double limit2, double near_limit2,
                                                        const double* __restrict x, const double* __restrict y,
                                                        const double* __restrict z, const double* __restrict x0,
                                                        const double* __restrict y0, const double* __restrict z0,
                                                        const double* __restrict nx0, const double* __restrict ny0,
                                                        const double* __restrict nz0) {
  std::size_t beyond = 0, near_beyond = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double dx = x[i] - x0[i], dy = y[i] - y0[i], dz = z[i] - z0[i];
    beyond += dx * dx + dy * dy + dz * dz > limit2;
    const double ex = x[i] - nx0[i], ey = y[i] - ny0[i], ez = z[i] - nz0[i];
    near_beyond += ex * ex + ey * ey + ez * ez > near_limit2;
  }
  if (beyond) return NeighbourList::Staleness::Full;
  return near_beyond ? NeighbourList::Staleness::Near : NeighbourList::Staleness::Fresh;
}

}  // namespace

NeighbourList::Staleness NeighbourList::check(const Particles& p, const std::vector<TriangleMesh>& meshes) const {
  if (x0_.size() != p.size() || mesh_displacement0_.size() != meshes.size()) return Staleness::Full;
  const double limit2 = 0.25 * skin_m_ * skin_m_;
  for (std::size_t m = 0; m < meshes.size(); ++m) {
    if (norm2(meshes[m].displacement() - mesh_displacement0_[m]) > limit2) return Staleness::Full;
  }
  const double near_half = 0.5 * kNearSkinFraction * skin_m_;
  return moved_beyond(p.size(), limit2, near_half * near_half, p.x.data(), p.y.data(), p.z.data(), x0_.data(),
                      y0_.data(), z0_.data(), nx0_.data(), ny0_.data(), nz0_.data());
}

NeighbourList::MoveLimits NeighbourList::move_limits(std::size_t n_particles) const {
  MoveLimits l;
  if (x0_.size() != n_particles || nx0_.size() != n_particles) return l;
  const double near_half = 0.5 * kNearSkinFraction * skin_m_;
  l.valid = true;
  l.limit2 = 0.25 * skin_m_ * skin_m_;
  l.near_limit2 = near_half * near_half;
  l.x0 = x0_.data();
  l.y0 = y0_.data();
  l.z0 = z0_.data();
  l.nx0 = nx0_.data();
  l.ny0 = ny0_.data();
  l.nz0 = nz0_.data();
  return l;
}

NeighbourList::Staleness NeighbourList::check_counted(std::size_t n_particles, const std::vector<TriangleMesh>& meshes,
                                                      std::size_t beyond, std::size_t near_beyond) const {
  if (x0_.size() != n_particles || mesh_displacement0_.size() != meshes.size()) return Staleness::Full;
  const double limit2 = 0.25 * skin_m_ * skin_m_;
  for (std::size_t m = 0; m < meshes.size(); ++m) {
    if (norm2(meshes[m].displacement() - mesh_displacement0_[m]) > limit2) return Staleness::Full;
  }
  if (beyond) return Staleness::Full;
  return near_beyond ? Staleness::Near : Staleness::Fresh;
}

void NeighbourList::refresh_near_walls(const Particles& p, const std::vector<TriangleMesh>& meshes) {
  // Both the particle (from its place at the near refresh, nx0_: the near list's check)
  // and the mesh (from now: refresh_near_walls_if_meshes_moved) move at most skin/8
  // before the next refresh, so a triangle farther than the reach plus
  // skin/4 now stays beyond the reach; the 0.1 % on top keeps the force loop's tests
  // (|plane distance| >= reach, d^2 >= reach^2) far from rounding at the boundary.
  const double margin = (skin_m_ * kNearSkinFraction) * 1.001 + wall_range_m_;
  const std::size_t n = p.size();
  near_wall_start_.assign(n + 1, 0);
  near_wall_candidate_.clear();
  near_wall_particles_.clear();
  for (std::uint32_t i = 0; i < n; ++i) {
    near_wall_start_[i] = static_cast<std::uint32_t>(near_wall_candidate_.size());
    const std::uint32_t begin = wall_start_[i], end = wall_start_[i + 1];
    if (begin == end) continue;
    const double cut = p.radius[i] + margin;
    for (std::uint32_t k = begin; k < end; ++k) {
      const std::uint32_t t = wall_candidate_[k];
      const WallTriangle& tri = triangles_[t];
      const Vec3 local = Vec3{nx0_[i], ny0_[i], nz0_[i]} - meshes[tri.mesh].displacement();
      if (std::abs(dot(local - tri.a, tri.normal)) >= cut) continue;
      const TrianglePoint tp = closest_point_on_triangle(local, tri.a, tri.b, tri.c);
      if (norm2(local - tp.point) < cut * cut) near_wall_candidate_.push_back(t);
    }
    if (near_wall_candidate_.size() > near_wall_start_[i]) near_wall_particles_.push_back(i);
  }
  near_wall_start_[n] = static_cast<std::uint32_t>(near_wall_candidate_.size());
  near_mesh_displacement0_.clear();
  for (const auto& m : meshes) near_mesh_displacement0_.push_back(m.displacement());
  near_walls_valid_ = true;
}

void NeighbourList::refresh_near_walls_if_meshes_moved(const Particles& p, const std::vector<TriangleMesh>& meshes) {
  if (!near_walls_valid_) return;  // after load(): the whole list until the next near refresh
  if (near_mesh_displacement0_.size() != meshes.size()) {
    near_walls_valid_ = false;
    return;
  }
  const double limit = 0.5 * kNearSkinFraction * skin_m_;
  for (std::size_t m = 0; m < meshes.size(); ++m) {
    if (norm2(meshes[m].displacement() - near_mesh_displacement0_[m]) > limit * limit) {
      refresh_near_walls(p, meshes);
      return;
    }
  }
}

void NeighbourList::refresh_near(const Particles& p, const std::vector<TriangleMesh>& meshes) {
  const std::size_t n = p.size();
  near_start_.assign(n + 1, 0);
  near_entry_.clear();
  near_partner_.clear();
  near_slot_.clear();
  const double margin = kNearSkinFraction * skin_m_ + pair_range_m_;
  for (std::uint32_t i = 0; i < n; ++i) {
    near_start_[i] = static_cast<std::uint32_t>(near_entry_.size());
    for (std::uint32_t k = pair_start_[i]; k < pair_start_[i + 1]; ++k) {
      const std::uint32_t j = pair_partner_[k];
      const double dx = p.x[i] - p.x[j], dy = p.y[i] - p.y[j], dz = p.z[i] - p.z[j];
      const double cut = p.radius[i] + p.radius[j] + margin;
      if (dx * dx + dy * dy + dz * dz < cut * cut) {
        near_entry_.push_back(k);
        near_partner_.push_back(j);
        near_slot_.push_back(pair_slot_[k]);
      }
    }
  }
  near_start_[n] = static_cast<std::uint32_t>(near_entry_.size());
  nx0_ = p.x;
  ny0_ = p.y;
  nz0_ = p.z;
  refresh_near_walls(p, meshes);
}


void PairHistoryPool::save(StateWriter& out) const {
  out.put(size_);
  out.put(swap_sign_);
  out.put(data_);
}

void PairHistoryPool::load(StateReader& in) {
  in.get(size_);
  in.get(swap_sign_);
  in.get(data_);
}

void NeighbourList::save(StateWriter& out) const {
  out.put_tag("NBRS");
  for (double v : {skin_m_, pair_range_m_, wall_range_m_, cell_size_m_}) out.put(v);
  out.put(axis_);
  out.put(origin_);
  for (int v : {nx_, ny_, nz_}) out.put(v);
  for (const auto* v : {&cell_start_, &particle_cell_, &pair_start_, &pair_partner_, &pair_slot_, &near_start_,
                        &near_entry_, &near_partner_, &near_slot_, &wall_start_, &wall_candidate_, &mesh_key_offset_}) {
    out.put(*v);
  }
  for (const auto* v : {&x0_, &y0_, &z0_, &nx0_, &ny0_, &nz0_}) out.put(*v);
  out.put(mesh_displacement0_);
  pool_.save(out);
  out.put(evaluation_);
  out.put(triangles_);
  out.put(wall_contacts_);
}

void NeighbourList::load(StateReader& in) {
  in.expect_tag("NBRS");
  for (double* v : {&skin_m_, &pair_range_m_, &wall_range_m_, &cell_size_m_}) in.get(*v);
  in.get(axis_);
  in.get(origin_);
  for (int* v : {&nx_, &ny_, &nz_}) in.get(*v);
  for (auto* v : {&cell_start_, &particle_cell_, &pair_start_, &pair_partner_, &pair_slot_, &near_start_, &near_entry_,
                  &near_partner_, &near_slot_, &wall_start_, &wall_candidate_, &mesh_key_offset_}) {
    in.get(*v);
  }
  for (auto* v : {&x0_, &y0_, &z0_, &nx0_, &ny0_, &nz0_}) in.get(*v);
  in.get(mesh_displacement0_);
  pool_.load(in);
  in.get(evaluation_);
  in.get(triangles_);
  in.get(wall_contacts_);
  wall_contacts_next_.clear();
  near_walls_valid_ = false;  // not saved: the whole candidate list until the next near refresh
}

}  // namespace cofsweep::dem
