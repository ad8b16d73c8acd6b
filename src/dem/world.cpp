#include "dem/world.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace cofsweep::dem {

World::World(const WorldSettings& settings) : settings_(settings), neighbours_(std::make_unique<NeighbourList>()) {}

World::~World() = default;

std::size_t World::add_mesh(TriangleMesh mesh) {
  meshes_.push_back(std::move(mesh));
  neighbours_valid_ = false;
  return meshes_.size() - 1;
}

std::size_t World::wall_contact_count() const { return neighbours_->wall_contacts.size(); }

bool World::needs_rebuild() const { return !neighbours_valid_ || neighbours_->stale(particles_, meshes_); }

void World::rebuild_neighbours() {
  stats_.escaped_particles += neighbours_->build(particles_, meshes_, settings_.skin_m, settings_.domain_lo,
                                                 settings_.domain_hi);
  ++stats_.neighbour_builds;
  neighbours_valid_ = true;
}

void World::step() {
  Particles& p = particles_;
  const double dt = settings_.time_step_s;
  const double half_dt = 0.5 * dt;
  const std::size_t n = p.size();
  if (!neighbours_valid_) compute_forces();  // first step: forces of the initial state

  // Half kick and drift (velocity Verlet; w integrated with I = 0.4 m R^2).
  for (std::size_t i = 0; i < n; ++i) {
    const double a = half_dt * p.inv_mass[i];
    p.vx[i] += a * p.fx[i];
    p.vy[i] += a * p.fy[i];
    p.vz[i] += a * p.fz[i];
    const double b = half_dt * p.inv_inertia[i];
    p.wx[i] += b * p.tx[i];
    p.wy[i] += b * p.ty[i];
    p.wz[i] += b * p.tz[i];
    p.x[i] += dt * p.vx[i];
    p.y[i] += dt * p.vy[i];
    p.z[i] += dt * p.vz[i];
  }
  for (auto& m : meshes_) m.translate(m.velocity * dt);

  compute_forces();

  const std::size_t n_after = p.size();  // a rebuild may have removed escaped particles
  for (std::size_t i = 0; i < n_after; ++i) {
    const double a = half_dt * p.inv_mass[i];
    p.vx[i] += a * p.fx[i];
    p.vy[i] += a * p.fy[i];
    p.vz[i] += a * p.fz[i];
    const double b = half_dt * p.inv_inertia[i];
    p.wx[i] += b * p.tx[i];
    p.wy[i] += b * p.ty[i];
    p.wz[i] += b * p.tz[i];
  }
  time_s_ += dt;
  ++steps_;
}

void World::compute_forces() {
  if (needs_rebuild()) rebuild_neighbours();
  using R = RollingModel;
  using C = CohesionModel;
  const R rolling = settings_.rolling;
  const C cohesion = settings_.cohesion;
  // The runtime choice picks one of the compile-time compositions.
  if (cohesion == C::None) {
    if (rolling == R::None) compute_contact_forces<ContactModel<HertzNormal, NoCohesion, TangentialHistory, NoRolling>>();
    if (rolling == R::Epsd2) compute_contact_forces<ContactModel<HertzNormal, NoCohesion, TangentialHistory, RollingEpsd2>>();
    if (rolling == R::Cdt) compute_contact_forces<ContactModel<HertzNormal, NoCohesion, TangentialHistory, RollingCdt>>();
  } else {
    if (rolling == R::None) compute_contact_forces<ContactModel<HertzNormal, SjkrCohesion, TangentialHistory, NoRolling>>();
    if (rolling == R::Epsd2) compute_contact_forces<ContactModel<HertzNormal, SjkrCohesion, TangentialHistory, RollingEpsd2>>();
    if (rolling == R::Cdt) compute_contact_forces<ContactModel<HertzNormal, SjkrCohesion, TangentialHistory, RollingCdt>>();
  }
}

namespace {

// A wall contact found this step, before deduplication and history matching.
struct WallHit {
  std::uint32_t triangle;  // global index
  TrianglePoint point;
  double distance;
};

// Two hits of one particle on one mesh whose closest points coincide are one contact
// (a sphere exactly above a shared edge or vertex is reported by every triangle there).
constexpr double kSamePointTolerance = 1e-9;

}  // namespace

template <class Model>
void World::compute_contact_forces() {
  Particles& p = particles_;
  NeighbourList& nl = *neighbours_;
  const std::size_t n = p.size();
  const double dt = settings_.time_step_s;
  const Vec3 g = settings_.gravity_m_s2;

  for (std::size_t i = 0; i < n; ++i) {
    p.fx[i] = p.mass[i] * g.x;
    p.fy[i] = p.mass[i] * g.y;
    p.fz[i] = p.mass[i] * g.z;
    p.tx[i] = p.ty[i] = p.tz[i] = 0.0;
  }
  for (auto& m : meshes_) {
    m.force_n = {};
    m.torque_nm = {};
  }

  double max_overlap = 0.0;
  std::uint64_t n_pair_contacts = 0;

  // Particle-particle contacts over the half list.
  const PairConstants& pp = settings_.particle_particle;
  for (std::uint32_t i = 0; i < n; ++i) {
    const double xi = p.x[i], yi = p.y[i], zi = p.z[i], ri = p.radius[i];
    for (std::uint32_t k = nl.pair_start[i]; k < nl.pair_start[i + 1]; ++k) {
      const std::uint32_t j = nl.pair_partner[k];
      const double dx = xi - p.x[j], dy = yi - p.y[j], dz = zi - p.z[j];
      const double r2 = dx * dx + dy * dy + dz * dz;
      const double rj = p.radius[j];
      const double sum = ri + rj;
      if (r2 >= sum * sum) {
        if (nl.pair_touching[k]) {
          nl.pair_touching[k] = 0;
          nl.pair_history[k] = ContactHistory{};
        }
        continue;
      }
      const double r = std::sqrt(r2);
      ContactData c;
      c.normal = Vec3{dx, dy, dz} / r;
      c.overlap_m = sum - r;
      c.distance_m = r;
      c.radius_i_m = ri;
      c.radius_j_m = rj;
      c.contact_radius_i_m = ri - 0.5 * c.overlap_m;
      c.contact_radius_j_m = rj - 0.5 * c.overlap_m;
      c.radius_eff_m = ri * rj / sum;
      c.mass_eff_kg = p.mass[i] * p.mass[j] / (p.mass[i] + p.mass[j]);
      c.v_rel = {p.vx[i] - p.vx[j], p.vy[i] - p.vy[j], p.vz[i] - p.vz[j]};
      c.w_i = {p.wx[i], p.wy[i], p.wz[i]};
      c.w_j = {p.wx[j], p.wy[j], p.wz[j]};
      c.dt_s = dt;
      Model::evaluate(pp, c, nl.pair_history[k]);
      nl.pair_touching[k] = 1;
      p.fx[i] += c.force.x;
      p.fy[i] += c.force.y;
      p.fz[i] += c.force.z;
      p.fx[j] -= c.force.x;
      p.fy[j] -= c.force.y;
      p.fz[j] -= c.force.z;
      p.tx[i] += c.torque_i.x;
      p.ty[i] += c.torque_i.y;
      p.tz[i] += c.torque_i.z;
      p.tx[j] += c.torque_j.x;
      p.ty[j] += c.torque_j.y;
      p.tz[j] += c.torque_j.z;
      max_overlap = std::max(max_overlap, c.overlap_m);
      ++n_pair_contacts;
    }
  }

  // Particle-wall contacts.
  const PairConstants& pw = settings_.particle_wall;
  auto& old_contacts = nl.wall_contacts;
  auto& new_contacts = nl.wall_contacts_next;
  new_contacts.clear();
  std::size_t cursor = 0;
  std::array<WallHit, 32> hits;
  std::array<char, 32> old_used;
  for (std::uint32_t i = 0; i < n; ++i) {
    const std::uint32_t cand_begin = nl.wall_start[i], cand_end = nl.wall_start[i + 1];
    while (cursor < old_contacts.size() && old_contacts[cursor].particle < i) ++cursor;
    if (cand_begin == cand_end) continue;
    const std::size_t old_begin = cursor;
    std::size_t old_end = cursor;
    while (old_end < old_contacts.size() && old_contacts[old_end].particle == i) ++old_end;

    const Vec3 pos = p.position(i);
    const double ri = p.radius[i];
    std::size_t n_hits = 0;
    for (std::uint32_t k = cand_begin; k < cand_end; ++k) {
      const std::uint32_t t = nl.wall_candidate[k];
      const WallTriangle& tri = nl.triangles[t];
      const TriangleMesh& mesh = meshes_[tri.mesh];
      const Vec3 local = pos - mesh.displacement();
      if (std::abs(dot(local - tri.a, tri.normal)) >= ri) continue;
      const TrianglePoint tp = closest_point_on_triangle(local, tri.a, tri.b, tri.c);
      const double d2 = norm2(local - tp.point);
      if (d2 >= ri * ri) continue;
      if (!mesh.is_local_minimum(tri.local, tp, local)) continue;
      bool duplicate = false;
      for (std::size_t h = 0; h < n_hits && !duplicate; ++h) {
        duplicate = nl.triangles[hits[h].triangle].mesh == tri.mesh &&
                    norm2(hits[h].point.point - tp.point) < (kSamePointTolerance * ri) * (kSamePointTolerance * ri);
      }
      if (duplicate || n_hits == hits.size()) continue;
      hits[n_hits++] = {t, tp, std::sqrt(d2)};
    }
    if (n_hits == 0) continue;

    std::fill(old_used.begin(), old_used.end(), 0);
    for (std::size_t h = 0; h < n_hits; ++h) {
      const WallHit& hit = hits[h];
      const WallTriangle& tri = nl.triangles[hit.triangle];
      TriangleMesh& mesh = meshes_[tri.mesh];
      const std::uint32_t key = nl.mesh_key_offset[tri.mesh] + mesh.feature_key(tri.local, hit.point);
      // History: the same feature as last step, else the nearest unclaimed contact on the
      // same mesh (the contact moved onto a neighbouring feature), else a new contact.
      ContactHistory history{};
      std::size_t match = old_end;
      for (std::size_t o = old_begin; o < old_end; ++o) {
        if (!old_used[o - old_begin] && old_contacts[o].key == key) {
          match = o;
          break;
        }
      }
      if (match == old_end) {
        double best = 0.25 * ri * ri;
        for (std::size_t o = old_begin; o < old_end; ++o) {
          if (old_used[o - old_begin] || old_contacts[o].mesh != tri.mesh) continue;
          const double d2 = norm2(old_contacts[o].point - hit.point.point);
          if (d2 < best) {
            best = d2;
            match = o;
          }
        }
      }
      if (match != old_end && match - old_begin < old_used.size()) {
        old_used[match - old_begin] = 1;
        history = old_contacts[match].history;
      }

      const Vec3 local = pos - mesh.displacement();
      ContactData c;
      c.normal = hit.distance > 0.0 ? (local - hit.point.point) / hit.distance : tri.normal;
      c.overlap_m = ri - hit.distance;
      c.distance_m = hit.distance;
      c.radius_i_m = ri;
      c.radius_j_m = 0.0;
      c.contact_radius_i_m = ri - 0.5 * c.overlap_m;
      c.contact_radius_j_m = 0.0;
      c.radius_eff_m = ri;
      c.mass_eff_kg = p.mass[i];
      c.v_rel = p.velocity(i) - mesh.velocity;
      c.w_i = p.angular_velocity(i);
      c.w_j = {};
      c.dt_s = dt;
      c.wall = true;
      Model::evaluate(pw, c, history);
      p.fx[i] += c.force.x;
      p.fy[i] += c.force.y;
      p.fz[i] += c.force.z;
      p.tx[i] += c.torque_i.x;
      p.ty[i] += c.torque_i.y;
      p.tz[i] += c.torque_i.z;
      mesh.force_n -= c.force;
      mesh.torque_nm += cross(hit.point.point - mesh.torque_reference, -c.force);
      max_overlap = std::max(max_overlap, c.overlap_m);
      new_contacts.push_back({i, key, tri.mesh, hit.point.point, history});
    }
  }
  old_contacts.swap(new_contacts);

  stats_.pair_contacts = n_pair_contacts;
  stats_.wall_contacts = old_contacts.size();
  stats_.max_overlap_m = max_overlap;
}

}  // namespace cofsweep::dem
