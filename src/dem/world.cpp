#include "dem/world.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <string_view>

#include "dem/contact/compose.h"

namespace cofsweep::dem {

World::World(const WorldSettings& settings) : settings_(settings), neighbours_(std::make_unique<NeighbourList>()) {
  (void)contact_loop_code_path();  // a wrong COFSWEEP_SIMD is an error here, not in the first step
  cohesion_model_ = model_index<CohesionModels>(settings.cohesion_model);
  rolling_model_ = model_index<RollingModels>(settings.rolling_model);
  if (cohesion_model_ == CohesionModels::size) {
    throw std::invalid_argument("unknown cohesion model '" + settings.cohesion_model + "'");
  }
  if (rolling_model_ == RollingModels::size) {
    throw std::invalid_argument("unknown rolling model '" + settings.rolling_model + "'");
  }
  with_contact_model(cohesion_model_, rolling_model_, [&]<class Model>() { configure_contact_model<Model>(); });
}

// The history layout and the reach beyond touching of the chosen composition.
template <class Model>
void World::configure_contact_model() {
  constexpr auto signs = Model::history_swap_sign();
  neighbours_->configure(Model::history_size, signs.data(), Model::range_m(settings_.particle_particle),
                         Model::range_m(settings_.particle_wall));
}

World::~World() = default;

void World::set_pair_constants(const PairConstants& particle_particle, const PairConstants& particle_wall) {
  const bool same_range = with_contact_model(cohesion_model_, rolling_model_, [&]<class Model>() {
    return Model::range_m(particle_particle) == Model::range_m(settings_.particle_particle) &&
           Model::range_m(particle_wall) == Model::range_m(settings_.particle_wall);
  });
  if (!same_range) throw std::invalid_argument("set_pair_constants: the contact model's range would change");
  settings_.particle_particle = particle_particle;
  settings_.particle_wall = particle_wall;
}

namespace {
constexpr std::uint32_t kStateVersion = 1;
}  // namespace

std::string World::save_state() const {
  StateWriter out;
  out.put_tag("CSWS");  // cofsweep world state
  out.put(kStateVersion);
  out.put(static_cast<std::uint64_t>(cohesion_model_));
  out.put(static_cast<std::uint64_t>(rolling_model_));
  out.put(static_cast<std::uint64_t>(meshes_.size()));
  particles_.save(out);
  for (const auto& m : meshes_) m.save_motion(out);
  neighbours_->save(out);
  out.put(neighbours_valid_);
  out.put(uniform_particles_);
  out.put(time_s_);
  out.put(steps_);
  out.put(stats_);
  return out.take();
}

void World::load_state(const std::string& state) {
  StateReader in(state);
  in.expect_tag("CSWS");
  std::uint32_t version = 0;
  in.get(version);
  if (version != kStateVersion) throw std::runtime_error("simulation state: version " + std::to_string(version));
  std::uint64_t cohesion = 0, rolling = 0, meshes = 0;
  in.get(cohesion);
  in.get(rolling);
  in.get(meshes);
  if (cohesion != cohesion_model_ || rolling != rolling_model_ || meshes != meshes_.size()) {
    throw std::runtime_error("simulation state: saved with another contact model or other meshes");
  }
  particles_.load(in);
  for (auto& m : meshes_) m.load_motion(in);
  neighbours_->load(in);
  in.get(neighbours_valid_);
  in.get(uniform_particles_);
  in.get(time_s_);
  in.get(steps_);
  in.get(stats_);
  if (!in.at_end()) throw std::runtime_error("simulation state: trailing bytes");
}

std::size_t World::add_mesh(TriangleMesh mesh) {
  meshes_.push_back(std::move(mesh));
  neighbours_valid_ = false;
  return meshes_.size() - 1;
}

void World::update_neighbours() {
  if (!neighbours_valid_) {
    rebuild_neighbours();
    return;
  }
  apply_staleness(neighbours_->check(particles_, meshes_));
}

void World::apply_staleness(NeighbourList::Staleness staleness) {
  switch (staleness) {
    case NeighbourList::Staleness::Full:
      rebuild_neighbours();
      break;
    case NeighbourList::Staleness::Near:
      neighbours_->refresh_near(particles_, meshes_);
      break;
    case NeighbourList::Staleness::Fresh:
      neighbours_->refresh_near_walls_if_meshes_moved(particles_, meshes_);
      break;
  }
}

void World::rebuild_neighbours() {
  stats_.escaped_particles +=
      neighbours_->build(particles_, meshes_, settings_.skin_m, settings_.domain_lo, settings_.domain_hi);
  const auto& r = particles_.radius;
  const auto& m = particles_.mass;
  uniform_particles_ = std::all_of(r.begin(), r.end(), [&](double v) { return v == r.front(); }) &&
                       std::all_of(m.begin(), m.end(), [&](double v) { return v == m.front(); });
  ++stats_.neighbour_builds;
  neighbours_valid_ = true;
}

namespace {

// The half kick and the reset of the forces, with their arrays as restrict parameters:
// GCC honours restrict on parameters, not on local pointers, and without it these loops
// were scalar (a runtime alias check of 14 arrays is more than it will version a loop
// for). Vectorised, with the same operations per particle as before.
[[gnu::noinline]] void kick_arrays(std::size_t n, double half_dt, double* __restrict vx, double* __restrict vy,
                                   double* __restrict vz, double* __restrict wx, double* __restrict wy,
                                   double* __restrict wz, const double* __restrict fx, const double* __restrict fy,
                                   const double* __restrict fz, const double* __restrict tx,
                                   const double* __restrict ty, const double* __restrict tz,
                                   const double* __restrict inv_mass, const double* __restrict inv_inertia) {
  for (std::size_t i = 0; i < n; ++i) {
    const double a = half_dt * inv_mass[i];
    vx[i] += a * fx[i];
    vy[i] += a * fy[i];
    vz[i] += a * fz[i];
    const double b = half_dt * inv_inertia[i];
    wx[i] += b * tx[i];
    wy[i] += b * ty[i];
    wz[i] += b * tz[i];
  }
}

[[gnu::noinline]] void reset_force_arrays(std::size_t n, Vec3 g, double* __restrict fx, double* __restrict fy,
                                          double* __restrict fz, double* __restrict tx, double* __restrict ty,
                                          double* __restrict tz, const double* __restrict mass) {
  for (std::size_t i = 0; i < n; ++i) {
    fx[i] = mass[i] * g.x;
    fy[i] = mass[i] * g.y;
    fz[i] = mass[i] * g.z;
    tx[i] = ty[i] = tz[i] = 0.0;
  }
}

// The first half kick, the drift and the staleness check in one pass: per particle the
// same operations as the half kick, the drift loop (x += dt v with the new v) and
// NeighbourList::check's count of the particles beyond its limits, in one sweep over the
// arrays instead of three (restrict parameters: vectorised).
template <bool Check>
[[gnu::noinline]] void kick_drift_arrays(std::size_t n, double half_dt, double dt, double* __restrict x,
                                         double* __restrict y, double* __restrict z, double* __restrict vx,
                                         double* __restrict vy, double* __restrict vz, double* __restrict wx,
                                         double* __restrict wy, double* __restrict wz, const double* __restrict fx,
                                         const double* __restrict fy, const double* __restrict fz,
                                         const double* __restrict tx, const double* __restrict ty,
                                         const double* __restrict tz, const double* __restrict inv_mass,
                                         const double* __restrict inv_inertia, double limit2, double near_limit2,
                                         const double* __restrict x0, const double* __restrict y0,
                                         const double* __restrict z0, const double* __restrict nx0,
                                         const double* __restrict ny0, const double* __restrict nz0,
                                         std::size_t* beyond_out, std::size_t* near_beyond_out) {
  std::size_t beyond = 0, near_beyond = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double a = half_dt * inv_mass[i];
    const double ux = vx[i] + a * fx[i];
    const double uy = vy[i] + a * fy[i];
    const double uz = vz[i] + a * fz[i];
    vx[i] = ux;
    vy[i] = uy;
    vz[i] = uz;
    const double b = half_dt * inv_inertia[i];
    wx[i] += b * tx[i];
    wy[i] += b * ty[i];
    wz[i] += b * tz[i];
    const double xi = x[i] + dt * ux;
    const double yi = y[i] + dt * uy;
    const double zi = z[i] + dt * uz;
    x[i] = xi;
    y[i] = yi;
    z[i] = zi;
    if constexpr (Check) {
      const double dx = xi - x0[i], dy = yi - y0[i], dz = zi - z0[i];
      beyond += dx * dx + dy * dy + dz * dz > limit2;
      const double ex = xi - nx0[i], ey = yi - ny0[i], ez = zi - nz0[i];
      near_beyond += ex * ex + ey * ey + ez * ez > near_limit2;
    }
  }
  *beyond_out = beyond;
  *near_beyond_out = near_beyond;
}

void kick(Particles& p, double half_dt) {
  kick_arrays(p.size(), half_dt, p.vx.data(), p.vy.data(), p.vz.data(), p.wx.data(), p.wy.data(), p.wz.data(),
              p.fx.data(), p.fy.data(), p.fz.data(), p.tx.data(), p.ty.data(), p.tz.data(), p.inv_mass.data(),
              p.inv_inertia.data());
}

void reset_forces(Particles& p, const Vec3& g) {
  reset_force_arrays(p.size(), g, p.fx.data(), p.fy.data(), p.fz.data(), p.tx.data(), p.ty.data(), p.tz.data(),
                     p.mass.data());
}

}  // namespace

void World::step() {
  Particles& p = particles_;
  const double dt = settings_.time_step_s;
  const double half_dt = 0.5 * dt;
  if (!neighbours_valid_) compute_forces();  // first step: forces of the initial state

  // Half kick and drift (velocity Verlet; w integrated with I = 0.4 m R^2), with the
  // neighbour lists' staleness check of the new positions in the same pass.
  const NeighbourList::MoveLimits limits = neighbours_->move_limits(p.size());
  std::size_t beyond = 0, near_beyond = 0;
  auto pass = limits.valid ? &kick_drift_arrays<true> : &kick_drift_arrays<false>;
  pass(p.size(), half_dt, dt, p.x.data(), p.y.data(), p.z.data(), p.vx.data(), p.vy.data(), p.vz.data(),
       p.wx.data(), p.wy.data(), p.wz.data(), p.fx.data(), p.fy.data(), p.fz.data(), p.tx.data(), p.ty.data(),
       p.tz.data(), p.inv_mass.data(), p.inv_inertia.data(), limits.limit2, limits.near_limit2, limits.x0, limits.y0,
       limits.z0, limits.nx0, limits.ny0, limits.nz0, &beyond, &near_beyond);
  for (auto& m : meshes_) m.drift(dt);

  if (neighbours_valid_) {
    apply_staleness(neighbours_->check_counted(p.size(), meshes_, beyond, near_beyond));
  } else {
    rebuild_neighbours();
  }
  compute_contact_forces_now();
  half_kick(half_dt);  // of the particles still there: a rebuild may have removed escaped ones
  time_s_ += dt;
  ++steps_;
}

void World::half_kick(double half_dt) { kick(particles_, half_dt); }

void World::compute_forces() {
  update_neighbours();
  compute_contact_forces_now();
}

void World::compute_contact_forces_now() {
  // The runtime choice picks one of the compile-time compositions.
  with_contact_model(cohesion_model_, rolling_model_, [&]<class Model>() { compute_contact_forces<Model>(); });
}

namespace {

// A wall contact found this step, before deduplication and history matching.
struct WallHit {
  std::uint32_t triangle;  // global index
  TrianglePoint point;
  double distance2;  // squared: only whether it is zero is asked, and sqrt(d2) > 0 exactly when d2 > 0
};

// Two hits of one particle on one mesh whose closest points coincide are one contact
// (a sphere exactly above a shared edge or vertex is reported by every triangle there).
constexpr double kSamePointTolerance = 1e-9;

}  // namespace

template <class Model>
void World::compute_contact_forces() {
  Particles& p = particles_;
  const Vec3 g = settings_.gravity_m_s2;

  reset_forces(p, g);
  for (auto& m : meshes_) {
    m.force_n = {};
    m.torque_nm = {};
    m.contact_stiffness_n_m = {};
    m.contact_damping_n_s_m = {};
  }

  stats_.max_overlap_m = 0.0;
  compute_pair_forces<Model>();
  compute_wall_forces<Model>();
}

template <class Model>
void World::compute_pair_forces() {
  if (uniform_particles_) {
    compute_pair_forces<Model, true>();
  } else {
    compute_pair_forces<Model, false>();
  }
}

// Contacts are evaluated in batches, structure of arrays: the pair and wall loops find
// the contacts and gather their data, one loop evaluates the contact model on the whole
// batch, and the results are scattered back. The model pieces are branch-free, so the
// compiler vectorises that loop: the model's dependency chain (three square roots, a
// division) runs side by side in SIMD lanes instead of one contact after the other.
// The same loop serves particle-particle and particle-wall contacts (Wall: the partner
// is a wall, radius 0, no rotation).
struct ContactBatch {
  static constexpr std::uint32_t kSize = 256;
  // Each array is one cache line longer than kSize entries: arrays 2 KB apart would all
  // fall into the same two sets of the 8-way L1 cache and evict each other.
  static constexpr std::uint32_t kDoubles = kSize + 8, kIndices = kSize + 16;
  // pairs: particles i, j, near-list entry k; walls: j = mesh, k = key
  std::uint32_t i[kIndices], j[kIndices], k[kIndices];
  std::uint32_t slot[kIndices];                     // pairs: the contact's history slot (0: none yet)
  std::uint32_t fresh[kIndices];                    // pairs: the batch entries that need a slot
  double dx[kDoubles], dy[kDoubles], dz[kDoubles];  // from the partner (or the wall point) to the centre of i
  double ri[kDoubles], rj[kDoubles], r_eff[kDoubles], m_eff[kDoubles];
  double vx[kDoubles], vy[kDoubles], vz[kDoubles];  // v_i - v_partner
  double wix[kDoubles], wiy[kDoubles], wiz[kDoubles], wjx[kDoubles], wjy[kDoubles], wjz[kDoubles];
  double history[kMaxHistorySize][kDoubles];        // the contact model's memory, slot by slot
  double fx[kDoubles], fy[kDoubles], fz[kDoubles];
  double tix[kDoubles], tiy[kDoubles], tiz[kDoubles], tjx[kDoubles], tjy[kDoubles], tjz[kDoubles];
  double overlap[kDoubles];
  double px[kDoubles], py[kDoubles], pz[kDoubles];  // walls: contact point in the mesh frame
};

// The contact loop, built twice on x86-64 (GCC): for AVX-512 (arch=x86-64-v4, 8 lanes)
// and for the baseline of the build (-march, x86-64-v3 by default: AVX2). The first
// runs where the CPU has AVX-512, unless COFSWEEP_SIMD=default in the environment forces
// the baseline on any CPU (CI runs the physics and fit tests once so). This is what
// target_clones did before, with the choice made here instead of by the loader, so that
// it can be forced. The two round differently: on one CPU every result is bit-identical
// across rank counts, but not across the code paths (docs/validation.md).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__SANITIZE_ADDRESS__)
#define COFSWEEP_HAS_WIDE_SIMD 1
#else
#define COFSWEEP_HAS_WIDE_SIMD 0
#endif
namespace {

bool read_forced_baseline() {
  const char* v = std::getenv("COFSWEEP_SIMD");
  if (v == nullptr || *v == '\0' || std::string_view(v) == "auto") return false;
  if (std::string_view(v) == "default") return true;
  throw std::invalid_argument("COFSWEEP_SIMD='" + std::string(v) +
                              "': expected 'default' (the baseline contact loop on any CPU) or 'auto'");
}

bool choose_wide_loop() {
  if (read_forced_baseline()) return false;
#if COFSWEEP_HAS_WIDE_SIMD
  __builtin_cpu_init();
  return __builtin_cpu_supports("x86-64-v4");
#else
  return false;
#endif
}

bool contact_loop_is_wide() {
  static const bool wide = choose_wide_loop();
  return wide;
}

}  // namespace

const char* contact_loop_code_path() { return contact_loop_is_wide() ? "x86-64-v4" : "default"; }

// The loop is one text in two functions, a macro on purpose: a function of the default
// target called from one of arch=x86-64-v4 is not inlined into it (tried), so the two
// copies could not share it otherwise. It expects b, n, pp, dt and Model, Wall in scope.
// `pp` by value on purpose: as a reference the compiler must assume the stores to the
// batch may change it, and the loop does not vectorise.
#define COFSWEEP_EVALUATE_BATCH_LOOP \
  for (std::uint32_t a = 0; a < n; ++a) {                                                           \
    const Vec3 d{b.dx[a], b.dy[a], b.dz[a]};                                                        \
    const double r = std::sqrt(norm2(d));                                                           \
    ContactData c;                                                                                  \
    c.normal = d * (1.0 / r);                                                                       \
    c.overlap_m = b.ri[a] + b.rj[a] - r;                                                            \
    c.distance_m = r;                                                                               \
    c.radius_i_m = b.ri[a];                                                                         \
    c.radius_j_m = b.rj[a];                                                                         \
    c.contact_radius_i_m = b.ri[a] - 0.5 * c.overlap_m;                                             \
    c.contact_radius_j_m = Wall ? 0.0 : b.rj[a] - 0.5 * c.overlap_m;                                \
    c.radius_eff_m = b.r_eff[a];                                                                    \
    c.mass_eff_kg = b.m_eff[a];                                                                     \
    c.v_rel = {b.vx[a], b.vy[a], b.vz[a]};                                                          \
    c.w_i = {b.wix[a], b.wiy[a], b.wiz[a]};                                                         \
    c.w_j = {b.wjx[a], b.wjy[a], b.wjz[a]};                                                         \
    c.dt_s = dt;                                                                                    \
    c.wall = Wall;                                                                                  \
    constexpr int kHistory = Model::history_size;                                                   \
    std::array<double, kHistory> h;                                                                 \
    for_each_slot<kHistory>([&](auto s) { h[s] = b.history[s][a]; });                               \
    Model::evaluate(pp, c, h.data());                                                               \
    b.fx[a] = c.force.x;                                                                            \
    b.fy[a] = c.force.y;                                                                            \
    b.fz[a] = c.force.z;                                                                            \
    b.tix[a] = c.torque_i.x;                                                                        \
    b.tiy[a] = c.torque_i.y;                                                                        \
    b.tiz[a] = c.torque_i.z;                                                                        \
    b.tjx[a] = c.torque_j.x;                                                                        \
    b.tjy[a] = c.torque_j.y;                                                                        \
    b.tjz[a] = c.torque_j.z;                                                                        \
    for_each_slot<kHistory>([&](auto s) { b.history[s][a] = h[s]; });                               \
    b.overlap[a] = c.overlap_m;                                                                     \
  }                                                                                                 \
  /* end of COFSWEEP_EVALUATE_BATCH_LOOP */

#if COFSWEEP_HAS_WIDE_SIMD
template <class Model, bool Wall>
[[gnu::target("arch=x86-64-v4"), gnu::noinline]] void evaluate_batch_wide(ContactBatch& b, std::uint32_t n,  // NOLINT
                                                                          const PairConstants pp, double dt) {
  COFSWEEP_EVALUATE_BATCH_LOOP
}
#endif

template <class Model, bool Wall>
[[gnu::noinline]] void evaluate_batch_baseline(ContactBatch& b, std::uint32_t n, const PairConstants pp,  // NOLINT
                                               double dt) {
  COFSWEEP_EVALUATE_BATCH_LOOP
}

#undef COFSWEEP_EVALUATE_BATCH_LOOP

template <class Model, bool Wall>
void evaluate_batch(ContactBatch& b, std::uint32_t n, const PairConstants pp, double dt) {  // NOLINT
#if COFSWEEP_HAS_WIDE_SIMD
  if (contact_loop_is_wide()) {
    evaluate_batch_wide<Model, Wall>(b, n, pp, dt);
    return;
  }
#endif
  evaluate_batch_baseline<Model, Wall>(b, n, pp, dt);
}

template <class Model, bool Uniform>
void World::compute_pair_forces() {
  Particles& p = particles_;
  NeighbourList& nl = *neighbours_;
  const std::uint32_t n = static_cast<std::uint32_t>(p.size());
  const double dt = settings_.time_step_s;
  const PairConstants pp = settings_.particle_particle;
  if (!batch_) batch_ = std::make_unique<ContactBatch>();
  ContactBatch& b = *batch_;
  double max_overlap = stats_.max_overlap_m;
  std::uint64_t n_pair_contacts = 0;
  // The pool's slots: the model's history, then the stamp (PairHistoryPool).
  constexpr int kHistory = Model::history_size;
  constexpr std::uint32_t kStride = kHistory + 1;
  PairHistoryPool& pool = nl.histories();
  // Raw pointers, taken once: stores through them cannot be mistaken by the compiler
  // for changes of the vectors themselves, so nothing is reloaded inside the loops.
  const double* __restrict x = p.x.data();
  const double* __restrict y = p.y.data();
  const double* __restrict z = p.z.data();
  const double* __restrict radius = p.radius.data();
  const std::uint32_t* __restrict near_start = nl.near_start().data();
  const std::uint32_t* __restrict near_partner = nl.near_partner().data();
  const std::uint32_t* __restrict near_slot = nl.near_slot().data();
  double* histories = pool.data();  // moves when a slot is opened
  // Contacts of the last evaluation carry their history.
  const double previous = static_cast<double>(nl.evaluation());
  const double current = static_cast<double>(nl.evaluation() + 1);
  double* __restrict fx = p.fx.data();
  double* __restrict fy = p.fy.data();
  double* __restrict fz = p.fz.data();
  double* __restrict tx = p.tx.data();
  double* __restrict ty = p.ty.data();
  double* __restrict tz = p.tz.data();
  const double uniform_radius = Uniform && n ? radius[0] : 0.0;
  const double uniform_r_eff = Uniform && n ? 0.5 * radius[0] : 0.0;
  const double uniform_m_eff = Uniform && n ? 0.5 * p.mass[0] : 0.0;
  // A model with a range also evaluates pairs up to that gap (liquid bridges).
  const double range = Model::has_range ? Model::range_m(pp) : 0.0;

  auto store_history = [&](std::uint32_t slot, std::uint32_t a) {
    double* h = histories + std::size_t{slot} * kStride;
    for_each_slot<kHistory>([&](auto s) { h[s] = b.history[s][a]; });
    h[kHistory] = current;
  };

  auto flush = [&](std::uint32_t count) {
    for (std::uint32_t a = 0; a < count; ++a) {  // gather (dx, dy, dz came with the search)
      const std::uint32_t i = b.i[a], j = b.j[a];
      if constexpr (!Uniform) {
        b.ri[a] = radius[i];
        b.rj[a] = radius[j];
        b.r_eff[a] = radius[i] * radius[j] / (radius[i] + radius[j]);
        b.m_eff[a] = 1.0 / (p.inv_mass[i] + p.inv_mass[j]);
      }
      b.vx[a] = p.vx[i] - p.vx[j];
      b.vy[a] = p.vy[i] - p.vy[j];
      b.vz[a] = p.vz[i] - p.vz[j];
      b.wix[a] = p.wx[i];
      b.wiy[a] = p.wy[i];
      b.wiz[a] = p.wz[i];
      b.wjx[a] = p.wx[j];
      b.wjy[a] = p.wy[j];
      b.wjz[a] = p.wz[j];
      // A new contact (not touching at the last evaluation) starts from zero history.
      const double* h = histories + std::size_t{b.slot[a]} * kStride;
      const double keep = h[kHistory] == previous ? 1.0 : 0.0;
      for_each_slot<kHistory>([&](auto s) { b.history[s][a] = keep * h[s]; });
    }
    evaluate_batch<Model, false>(b, count, pp, dt);
    // Scatter. Contacts come grouped by i (the search runs i by i): i's sums stay in
    // registers until i changes, only j's are read-modify-written per contact. Plain
    // local scalars, as is the running maximum of the overlaps: as a Vec3 updated by a
    // lambda and a variable captured by reference, GCC kept them on the stack, and
    // each contact waited on the store of the one before (a chain through memory).
    // The same additions in the same order as before, so the same sums bit for bit.
    double fix = 0.0, fiy = 0.0, fiz = 0.0, tix = 0.0, tiy = 0.0, tiz = 0.0;
    double overlap_max = max_overlap;
    double* const pool_data = histories;
    std::uint32_t owner = count ? b.i[0] : 0;
    std::uint32_t n_fresh = 0;
    for (std::uint32_t a = 0; a < count; ++a) {
      const std::uint32_t i = b.i[a], j = b.j[a], s = b.slot[a];
      if (i != owner) {
        fx[owner] += fix;
        fy[owner] += fiy;
        fz[owner] += fiz;
        tx[owner] += tix;
        ty[owner] += tiy;
        tz[owner] += tiz;
        fix = fiy = fiz = tix = tiy = tiz = 0.0;
        owner = i;
      }
      fix += b.fx[a];
      fiy += b.fy[a];
      fiz += b.fz[a];
      tix += b.tix[a];
      tiy += b.tiy[a];
      tiz += b.tiz[a];
      fx[j] -= b.fx[a];
      fy[j] -= b.fy[a];
      fz[j] -= b.fz[a];
      tx[j] += b.tjx[a];
      ty[j] += b.tjy[a];
      tz[j] += b.tjz[a];
      // Without a slot (s = 0) this writes the never-touching slot, restored below, and
      // the pair is queued for a slot: no branch, no call in this loop.
      double* h = pool_data + std::size_t{s} * kStride;
      for_each_slot<kHistory>([&](auto k) { h[k] = b.history[k][a]; });
      h[kHistory] = current;
      b.fresh[n_fresh] = a;
      n_fresh += s == 0;
      overlap_max = std::max(overlap_max, b.overlap[a]);
    }
    if (count) {
      fx[owner] += fix;
      fy[owner] += fiy;
      fz[owner] += fiz;
      tx[owner] += tix;
      ty[owner] += tiy;
      tz[owner] += tiz;
    }
    max_overlap = overlap_max;
    for_each_slot<kHistory>([&](auto s) { histories[s] = 0.0; });
    histories[kHistory] = NeighbourList::kNever;
    for (std::uint32_t f = 0; f < n_fresh; ++f) {  // pairs that started to touch since the build
      const std::uint32_t a = b.fresh[f];
      const std::uint32_t s = nl.open_near_slot(b.k[a]);
      histories = pool.data();
      store_history(s, a);
    }
    n_pair_contacts += count;
  };

  if constexpr (Uniform) {
    // The same for every contact: filled once per evaluation, not per contact (the wall
    // loop, which shares the batch, runs after this one and overwrites them).
    std::fill_n(b.ri, ContactBatch::kSize, uniform_radius);
    std::fill_n(b.rj, ContactBatch::kSize, uniform_radius);
    std::fill_n(b.r_eff, ContactBatch::kSize, uniform_r_eff);
    std::fill_n(b.m_eff, ContactBatch::kSize, uniform_m_eff);
  }
  std::uint32_t count = 0;
  for (std::uint32_t i = 0; i < n; ++i) {
    const double xi = x[i], yi = y[i], zi = z[i], ri = radius[i];
    const std::uint32_t begin = near_start[i], end = near_start[i + 1];
    if (count + (end - begin) > ContactBatch::kSize) {
      flush(count);
      count = 0;
    }
    for (std::uint32_t e = begin; e < end; ++e) {
      const std::uint32_t j = near_partner[e];
      const double dx = xi - x[j], dy = yi - y[j], dz = zi - z[j];
      double sum = Uniform ? 2.0 * uniform_radius : ri + radius[j];
      if constexpr (Model::has_range) sum += range;
      const bool in_contact = dx * dx + dy * dy + dz * dz < sum * sum;
      b.i[count] = i;
      b.j[count] = j;
      b.k[count] = e;
      b.slot[count] = near_slot[e];
      // The history is read only when the batch is flushed, up to kSize contacts later:
      // fetching it now hides the miss on it (in a cell larger than the cache, the
      // stamp's load was the step's slowest instruction).
      __builtin_prefetch(histories + std::size_t{near_slot[e]} * kStride);
      b.dx[count] = dx;
      b.dy[count] = dy;
      b.dz[count] = dz;
      count += in_contact;
    }
  }
  flush(count);
  nl.advance_evaluation();

  stats_.pair_contacts = n_pair_contacts;
  stats_.max_overlap_m = max_overlap;
}

template <class Model>
void World::compute_wall_forces() {
  Particles& p = particles_;
  NeighbourList& nl = *neighbours_;
  const std::uint32_t n = static_cast<std::uint32_t>(p.size());
  const double dt = settings_.time_step_s;
  const PairConstants pw = settings_.particle_wall;
  if (!batch_) batch_ = std::make_unique<ContactBatch>();
  ContactBatch& b = *batch_;
  double max_overlap = stats_.max_overlap_m;
  constexpr int kHistory = Model::history_size;
  // A model with a range also acts on walls up to that gap.
  const double range = Model::has_range ? Model::range_m(pw) : 0.0;

  const std::vector<WallContact>& old_contacts = nl.wall_contacts();
  std::vector<WallContact>& new_contacts = nl.begin_wall_contacts();
  std::uint32_t count = 0;
  // The load of the mesh being summed, kept in local variables while consecutive
  // contacts are on the same mesh (most are): summed into the mesh's own members, the
  // sums went through memory at every contact, and the compiler's mixed-width loads and
  // stores of them stalled on store forwarding. Each sum starts from the mesh's value
  // and takes the same terms in the same order, so the results are the same bit for bit.
  struct MeshLoad {
    Vec3 force, torque, torque_reference;
    SymmetricTensor stiffness, damping;
  };
  auto load_of = [](const TriangleMesh& m) {
    return MeshLoad{m.force_n, m.torque_nm, m.torque_reference, m.contact_stiffness_n_m, m.contact_damping_n_s_m};
  };
  auto store_load = [](TriangleMesh& m, const MeshLoad& l) {
    m.force_n = l.force;
    m.torque_nm = l.torque;
    m.contact_stiffness_n_m = l.stiffness;
    m.contact_damping_n_s_m = l.damping;
  };
  auto flush = [&] {
    evaluate_batch<Model, true>(b, count, pw, dt);
    const std::size_t first = new_contacts.size();
    new_contacts.resize(first + count);  // written field by field below, not built and copied
    std::uint32_t mesh_index = count ? b.j[0] : 0;
    MeshLoad load = count ? load_of(meshes_[mesh_index]) : MeshLoad{};
    double overlap_max = max_overlap;
    for (std::uint32_t a = 0; a < count; ++a) {
      const std::uint32_t i = b.i[a];
      if (b.j[a] != mesh_index) {
        store_load(meshes_[mesh_index], load);
        mesh_index = b.j[a];
        load = load_of(meshes_[mesh_index]);
      }
      const Vec3 force{b.fx[a], b.fy[a], b.fz[a]};
      p.fx[i] += force.x;
      p.fy[i] += force.y;
      p.fz[i] += force.z;
      p.tx[i] += b.tix[a];
      p.ty[i] += b.tiy[a];
      p.tz[i] += b.tiz[a];
      load.force -= force;
      const Vec3 d{b.dx[a], b.dy[a], b.dz[a]};
      const Vec3 normal = d * (1.0 / std::sqrt(norm2(d)));
      const double sqrt_rd = std::sqrt(b.r_eff[a] * b.overlap[a]);  // as in HertzNormal
      load.stiffness.add_outer(normal, 2.0 * pw.youngs_modulus_eff_pa * sqrt_rd);
      load.damping.add_outer(normal, pw.damping_normal * std::sqrt(sqrt_rd * b.m_eff[a]));
      const Vec3 point{b.px[a], b.py[a], b.pz[a]};
      load.torque += cross(point - load.torque_reference, -force);
      overlap_max = std::max(overlap_max, b.overlap[a]);
      WallContact& contact = new_contacts[first + a];
      contact.particle = i;
      contact.key = b.k[a];
      contact.mesh = b.j[a];
      contact.point = point;
      for_each_slot<kHistory>([&](auto s) { contact.history[s] = b.history[s][a]; });
    }
    if (count) store_load(meshes_[mesh_index], load);
    max_overlap = overlap_max;
    count = 0;
  };

  // The near candidates where they are valid: the same contacts from fewer triangles.
  const bool use_near = nl.near_walls_valid();
  const std::uint32_t* __restrict wall_start = use_near ? nl.near_wall_start().data() : nl.wall_start().data();
  const std::uint32_t* __restrict wall_candidate =
      use_near ? nl.near_wall_candidate().data() : nl.wall_candidate().data();
  // With the near candidates only the particles that have any are visited, in order.
  const std::uint32_t* visit = use_near ? nl.near_wall_particles().data() : nullptr;
  const std::uint32_t n_visit = use_near ? static_cast<std::uint32_t>(nl.near_wall_particles().size()) : n;
  std::size_t cursor = 0;
  std::array<WallHit, 32> hits;
  std::array<char, 32> old_used;
  for (std::uint32_t v = 0; v < n_visit; ++v) {
    const std::uint32_t i = visit ? visit[v] : v;
    const std::uint32_t cand_begin = wall_start[i], cand_end = wall_start[i + 1];
    while (cursor < old_contacts.size() && old_contacts[cursor].particle < i) ++cursor;
    if (cand_begin == cand_end) continue;
    const std::size_t old_begin = cursor;
    std::size_t old_end = cursor;
    while (old_end < old_contacts.size() && old_contacts[old_end].particle == i) ++old_end;

    const Vec3 pos = p.position(i);
    const double ri = p.radius[i];
    double reach = ri;  // the radius, plus the range of a model that acts across a gap
    if constexpr (Model::has_range) reach += range;
    std::size_t n_hits = 0;
    // A face contact is the only contact a sphere can have with that flat face: the
    // face's remaining candidates (coplanar triangles, listed after it) are skipped.
    std::uint32_t face_plane = std::numeric_limits<std::uint32_t>::max();
    for (std::uint32_t k = cand_begin; k < cand_end; ++k) {
      const std::uint32_t t = wall_candidate[k];
      const WallTriangle& tri = nl.triangles()[t];
      if (tri.plane == face_plane) continue;
      const TriangleMesh& mesh = meshes_[tri.mesh];
      const Vec3 local = pos - mesh.displacement();
      if (std::abs(dot(local - tri.a, tri.normal)) >= reach) continue;
      const TrianglePoint tp = closest_point_on_triangle(local, tri.a, tri.b, tri.c);
      const double d2 = norm2(local - tp.point);
      if (d2 >= reach * reach) continue;
      if (!mesh.is_local_minimum(tri.local, tp, local)) continue;
      bool duplicate = false;
      for (std::size_t h = 0; h < n_hits && !duplicate; ++h) {
        duplicate = nl.triangles()[hits[h].triangle].mesh == tri.mesh &&
                    norm2(hits[h].point.point - tp.point) < (kSamePointTolerance * ri) * (kSamePointTolerance * ri);
      }
      if (duplicate || n_hits == hits.size()) continue;
      hits[n_hits++] = {t, tp, d2};
      if (tp.feature == SurfaceFeature::Face) face_plane = tri.plane;
    }
    if (n_hits == 0) continue;
    if (count + n_hits > ContactBatch::kSize) flush();

    std::fill(old_used.begin(), old_used.end(), 0);
    for (std::size_t h = 0; h < n_hits; ++h) {
      const WallHit& hit = hits[h];
      const WallTriangle& tri = nl.triangles()[hit.triangle];
      const TriangleMesh& mesh = meshes_[tri.mesh];
      const std::uint32_t key = nl.mesh_key_offset(tri.mesh) + mesh.feature_key(tri.local, hit.point);
      // History: the same feature as last step, else the nearest unclaimed contact on the
      // same mesh (the contact moved onto a neighbouring feature), else a new contact.
      const double* history = nullptr;  // none: a new contact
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
        history = old_contacts[match].history.data();
      }

      // A centre exactly on the surface has no direction to the wall: use the facet normal.
      const Vec3 local = pos - mesh.displacement();
      const Vec3 d = hit.distance2 > 0.0 ? local - hit.point.point : tri.normal * (1e-12 * ri);
      const std::uint32_t a = count++;
      b.i[a] = i;
      b.j[a] = tri.mesh;
      b.k[a] = key;
      b.dx[a] = d.x;
      b.dy[a] = d.y;
      b.dz[a] = d.z;
      b.ri[a] = ri;
      b.rj[a] = 0.0;
      b.r_eff[a] = ri;
      b.m_eff[a] = p.mass[i];
      b.vx[a] = p.vx[i] - mesh.velocity.x;
      b.vy[a] = p.vy[i] - mesh.velocity.y;
      b.vz[a] = p.vz[i] - mesh.velocity.z;
      b.wix[a] = p.wx[i];
      b.wiy[a] = p.wy[i];
      b.wiz[a] = p.wz[i];
      b.wjx[a] = b.wjy[a] = b.wjz[a] = 0.0;
      for_each_slot<kHistory>([&](auto s) { b.history[s][a] = history ? history[s] : 0.0; });
      b.px[a] = hit.point.point.x;
      b.py[a] = hit.point.point.y;
      b.pz[a] = hit.point.point.z;
    }
  }
  flush();
  nl.commit_wall_contacts();
  stats_.wall_contacts = nl.wall_contacts().size();
  stats_.max_overlap_m = max_overlap;
}

}  // namespace cofsweep::dem
