#include "shear/protocol.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numbers>
#include <optional>
#include <sstream>
#include <tuple>
#include <type_traits>

#include "dem/packing.h"
#include "dem/state_io.h"
#include "dem/world.h"
#include "observe/shear_curve.h"
#include "servo/servo_wall.h"

namespace cofsweep::shear {

using dem::CylinderRegion;
using dem::PackedSphere;
using dem::TriangleMesh;
using dem::Vec3;
using dem::WorldSettings;

namespace {

using Clock = std::chrono::steady_clock;

constexpr double kRandomPackingFraction = 0.6;

std::string format(double v) {
  std::ostringstream s;
  s.precision(3);
  s << v;
  return s.str();
}

double particle_volume_m3(double diameter_m) { return std::numbers::pi / 6.0 * diameter_m * diameter_m * diameter_m; }

CylinderRegion fill_region(const CaseParameters& p) {
  const double dp = p.particle_diameter_m;
  CylinderRegion r;
  r.radius_m = p.fill_region_radius_m > 0 ? p.fill_region_radius_m : p.cell.radius_m() - 0.6 * dp;
  r.z_bottom_m = p.fill_region_bottom_m > 0 ? p.fill_region_bottom_m : 0.6 * dp;
  r.z_top_m = p.fill_region_top_m > 0 ? p.fill_region_top_m : p.cell.lid_start_height_m - dp;
  return r;
}

// The observables of one sample. Forces and stresses are means over the time steps
// since the previous sample, as a load cell or LIGGGHTS' time-averaged output reads
// them, so that a force oscillating faster than the sampling cannot alias into the
// series; positions, energy and particle count are those at the sample's time.
class Observer {
 public:
  Observer(const World& world, std::size_t top, std::size_t lid, double radius_m, double lid_z0)
      : world_(world), top_(top), lid_(lid), radius_m_(radius_m), lid_z0_(lid_z0) {}

  // After every time step.
  void accumulate() {
    shear_force_sum_n_ += world_.mesh(top_).force_n.x + world_.mesh(lid_).force_n.x;
    normal_force_sum_n_ += world_.mesh(lid_).force_n.z;
    ++steps_;
  }
  // Starts a new interval without a sample, at the start of a phase (a sample with no
  // step since is the state at that instant).
  void restart() {
    shear_force_sum_n_ = 0;
    normal_force_sum_n_ = 0;
    steps_ = 0;
  }

  // The interval's accumulators so far (a checkpoint inside a phase carries them).
  struct Sums {
    double shear_force_n = 0, normal_force_n = 0;
    std::uint64_t steps = 0;
  };
  [[nodiscard]] Sums sums() const { return {shear_force_sum_n_, normal_force_sum_n_, steps_}; }
  void set_sums(const Sums& s) {
    shear_force_sum_n_ = s.shear_force_n;
    normal_force_sum_n_ = s.normal_force_n;
    steps_ = s.steps;
  }

  void record(PhaseSeries& s, double t, double displacement) {
    if (steps_ == 0) accumulate();
    const double f_shear = shear_force_sum_n_ / static_cast<double>(steps_);
    const double f_normal = normal_force_sum_n_ / static_cast<double>(steps_);
    restart();
    const double area = sheared_area_m2(radius_m_, displacement);
    s.time_s.push_back(t);
    s.displacement_m.push_back(displacement);
    s.shear_force_n.push_back(f_shear);
    s.contact_area_m2.push_back(area);
    s.shear_stress_pa.push_back(f_shear / area);
    s.normal_force_n.push_back(f_normal);
    s.normal_stress_pa.push_back(f_normal / (std::numbers::pi * radius_m_ * radius_m_));
    s.lid_position_m.push_back(lid_z0_ + world_.mesh(lid_).displacement().z);
    s.kinetic_energy_j.push_back(world_.particles().kinetic_energy_j());
    s.particle_count.push_back(static_cast<double>(world_.particles().size()));
  }

 private:
  const World& world_;
  std::size_t top_, lid_;
  double radius_m_;
  double lid_z0_;
  double shear_force_sum_n_ = 0, normal_force_sum_n_ = 0;
  std::uint64_t steps_ = 0;
};

class FailureWatch {
 public:
  FailureWatch(const CaseParameters& p, const ShearCell& cell, std::uint64_t n0, Clock::time_point start)
      : p_(p), bottom_(cell.bottom), lid_(cell.lid), n0_(n0), start_(start) {}

  void check(const World& w, const char* phase) const {
    const auto& s = w.statistics();
    const double dp = p_.particle_diameter_m;
    const auto& lid = w.mesh(lid_).force_n;
    if (!std::isfinite(lid.x + lid.y + lid.z) || !std::isfinite(w.mesh(bottom_).force_n.x)) {
      throw CaseFailure(std::string("diverged in the ") + phase + " phase at t = " + format(w.time_s()) +
                        " s: forces are not finite; lower numerics.time_step_s");
    }
    if (s.max_overlap_m > p_.max_overlap_fraction * dp) {
      throw CaseFailure(std::string("diverged in the ") + phase + " phase at t = " + format(w.time_s()) +
                        " s: an overlap of " + format(100.0 * s.max_overlap_m / dp) +
                        " % of d_p exceeds the limit of " + format(100.0 * p_.max_overlap_fraction) +
                        " %; raise the Young's modulus, lower sigma_pre_pa or lower numerics.time_step_s");
    }
    // An energy blow-up (a time step too large for a stiff contact pumps energy in):
    // the kinetic energy, as the speed at which all particles would carry it, above
    // any speed that a shear test drives.
    const auto& particles = w.particles();
    double mass = 0;
    for (const double m : particles.mass) mass += m;
    const double rms_speed = mass > 0 ? std::sqrt(2.0 * particles.kinetic_energy_j() / mass) : 0.0;
    if (!(rms_speed <= p_.max_rms_speed_m_s)) {
      throw CaseFailure(std::string("energy blow-up in the ") + phase + " phase at t = " + format(w.time_s()) +
                        " s: the kinetic energy is that of all particles moving at " + format(rms_speed) +
                        " m/s (limits.max_rms_speed_m_s = " + format(p_.max_rms_speed_m_s) +
                        " m/s); lower numerics.time_step_s or numerics.rayleigh_fraction");
    }
    if (static_cast<double>(s.escaped_particles) > p_.max_escaped_fraction * static_cast<double>(n0_)) {
      throw CaseFailure(std::to_string(s.escaped_particles) + " of " + std::to_string(n0_) +
                        " particles left the cell in the " + phase + " phase (limit " +
                        format(100.0 * p_.max_escaped_fraction) +
                        " %); check the geometry (flange width, lid clearance) and the time step");
    }
    if (p_.wall_time_limit_s > 0) {
      const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
      if (elapsed > p_.wall_time_limit_s) {
        throw CaseFailure("wall-time limit of " + format(p_.wall_time_limit_s) + " s exceeded in the " + phase +
                          " phase");
      }
    }
  }

  // Every step while the servo runs: a lid force that flips step to step is a limit
  // cycle, whose samples would catch one phase of it (a stress off by tens of %).
  void check_servo(const servo::ServoWall& servo, const World& w, const char* phase) const {
    if (!servo.in_limit_cycle()) return;
    const bool adaptive = p_.servo_mode == servo::ServoMode::Adaptive;
    throw CaseFailure(std::string("the servo lid oscillates step to step in the ") + phase +
                      " phase at t = " + format(w.time_s()) + " s: its force alternated by more than " +
                      format(100.0 * p_.max_lid_force_alternation) + " % of the set point for " +
                      std::to_string(servo.steps().alternating_steps()) + " steps in a row (last change " +
                      format(100.0 * std::abs(servo.steps().last_change_n() / servo.target_force_n())) +
                      " %), a period-2 limit cycle (loop gain g G = " +
                      format(servo.loop_gain(w, resolved_time_step_s(p_))) + " in the last step, stable below 2); " +
                      (adaptive ? "lower servo.loop_gain" : "use servo.mode = \"adaptive\" or lower servo.kp"));
  }

 private:
  const CaseParameters& p_;
  std::size_t bottom_, lid_;  // mesh indices of the ShearCell
  std::uint64_t n0_;
  Clock::time_point start_;
};

}  // namespace

ShearCell::ShearCell() = default;
ShearCell::ShearCell(ShearCell&&) noexcept = default;
ShearCell::~ShearCell() = default;

double case_rayleigh_time_s(const CaseParameters& p) {
  const double r_min = 0.5 * p.particle_diameter_m * (1.0 - p.diameter_spread);
  return rayleigh_time_s(r_min, p.particle_density_kg_m3, p.particle_material);
}

double resolved_time_step_s(const CaseParameters& p) {
  return p.time_step_s > 0 ? p.time_step_s : p.rayleigh_fraction * case_rayleigh_time_s(p);
}

std::uint64_t resolved_particle_count(const CaseParameters& p) {
  if (p.particle_count > 0) return p.particle_count;
  const double r = p.cell.radius_m();
  return static_cast<std::uint64_t>(std::llround(kRandomPackingFraction * std::numbers::pi * r * r * p.bed_height_m /
                                                 particle_volume_m3(p.particle_diameter_m)));
}

void check_cup_mesh(const TriangleSoup& soup, const CaseParameters& p) {
  // The cup may be open only at its rim (the shear plane, where the flange ends):
  // anywhere else particles would fall out.
  const TriangleMesh cup("bottom", soup, weld_tolerance_m(p));
  Vec3 lo, hi;
  cup.bounds(lo, hi);
  for (const auto& edge : cup.boundary_edges()) {
    const double z = std::min(edge[0].z, edge[1].z);
    if (z < hi.z - 1e-3 * p.particle_diameter_m) {
      throw InvalidCase("the cup is open at z = " + format(z) + " m, below its rim at z = " + format(hi.z) +
                        " m: particles would fall out; close the surface");
    }
  }
}

void check_lid_mesh(const TriangleSoup& soup, const CaseParameters& p) {
  double lid_radius = 0;
  for (const auto& t : soup)
    for (const auto& v : t) lid_radius = std::max(lid_radius, std::hypot(v.x, v.y));
  if (lid_radius >= p.cell.radius_m()) {
    throw InvalidCase("the lid (radius " + format(lid_radius) +
                      " m) is not smaller than the ring (cell.diameter_m / 2 = " + format(p.cell.radius_m()) +
                      " m): it cannot move into the cell");
  }
}

namespace {

std::string quoted_list(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "\"" : ", \"") + n + "\"";
  return s;
}

// The sub-models exist, and no cohesion coefficient is set for a cohesion model that is
// not chosen: before the choice was explicit, k_c > 0 switched SJKR on, and such a
// config must not now run without cohesion unnoticed.
void validate_contact_models(const CaseParameters& p) {
  for (auto [kind, key, name] :
       {std::tuple{dem::SubModelKind::Rolling, "contact.rolling_model", &p.rolling_model},
        std::tuple{dem::SubModelKind::Cohesion, "contact.cohesion_model", &p.cohesion_model}}) {
    const auto names = dem::model_names(kind);
    if (std::find(names.begin(), names.end(), *name) == names.end()) {
      throw InvalidCase(std::string(key) + " = \"" + *name + "\" is not one of " + quoted_list(names));
    }
  }
  const PairProperties wall = p.particle_wall();
  for (const auto& info : dem::sub_model_parameters()) {
    if (info.kind != dem::SubModelKind::Cohesion) continue;
    if (std::find(info.models.begin(), info.models.end(), p.cohesion_model) != info.models.end()) continue;
    for (auto [table, pair] : {std::pair{"contact.", &p.particle_particle}, std::pair{"wall.", &wall}}) {
      const double value = dem::get_sub_model_parameter(pair->sub_models, info.name);
      if (value != info.default_value) {
        throw InvalidCase(table + info.name + " = " + format(value) + " is a coefficient of the cohesion model " +
                          quoted_list(info.models) + ", but contact.cohesion_model is \"" + p.cohesion_model +
                          "\": set contact.cohesion_model = \"" + info.models.front() + "\"");
      }
    }
  }
}

}  // namespace

void validate(const CaseParameters& p) {
  validate_contact_models(p);
  if (p.settle_cohesion != "on" && p.settle_cohesion != "off")
    throw InvalidCase("settle.cohesion = \"" + p.settle_cohesion + "\" is not one of \"on\", \"off\"");
  if (p.settle_cohesion == "off") (void)without_cohesion(p.cohesion_model, dem::PairConstants{});
  const double dp = p.particle_diameter_m;
  const double r_min = 0.5 * dp * (1.0 - p.diameter_spread);
  const double t_rayleigh = case_rayleigh_time_s(p);
  const double dt = resolved_time_step_s(p);
  if (dt > p.max_rayleigh_fraction * t_rayleigh) {
    throw InvalidCase("time step " + format(dt) + " s exceeds " + format(p.max_rayleigh_fraction) +
                      " of the Rayleigh time " + format(t_rayleigh) +
                      " s; set numerics.time_step_s <= " + format(p.max_rayleigh_fraction * t_rayleigh));
  }
  const double skin = p.skin_in_diameters * dp;
  for (auto [name, speed] :
       {std::pair{"servo.max_speed_m_s", p.servo_max_speed_m_s}, std::pair{"shear.v_ring_m_s", p.v_ring_m_s}}) {
    if (speed * dt >= 0.5 * skin) {
      throw InvalidCase(std::string(name) + " = " + format(speed) + " m/s moves a wall more than skin/2 = " +
                        format(0.5 * skin) + " m per time step; lower it or raise numerics.skin_in_diameters");
    }
  }
  if (p.particle_count == 0 && !(p.bed_height_m > 0)) {
    throw InvalidCase("fill.particle_count is 0 and fill.bed_height_m is not set: give one of them");
  }
  const bool generated = !p.bottom_mesh && !p.top_mesh && !p.lid_mesh;
  if (generated) {
    const auto& g = p.cell;
    if (g.lid_radius_m() <= 0) throw InvalidCase("cell.lid_clearance_m must be smaller than the cell radius");
    if (g.lid_clearance_m >= 0.5 * r_min) {
      throw InvalidCase("cell.lid_clearance_m = " + format(g.lid_clearance_m) +
                        " m lets particles pass beside the lid; use less than half the smallest particle radius");
    }
    if (g.top_ring_top_m <= g.ring_height_m) throw InvalidCase("cell.top_ring_top_m must be above cell.ring_height_m");
    if (g.lid_start_height_m <= g.ring_height_m || g.lid_start_height_m >= g.top_ring_top_m) {
      throw InvalidCase("cell.lid_start_height_m must lie between cell.ring_height_m and cell.top_ring_top_m");
    }
    if (p.shear_displacement_m >= g.flange_width_m + g.cell_diameter_m) {
      throw InvalidCase("shear.displacement_m must be smaller than the cell diameter plus the flange width");
    }
  } else if (!(p.bottom_mesh && p.top_mesh && p.lid_mesh)) {
    throw InvalidCase("user meshes need all three of cell.bottom_stl, cell.top_stl and cell.lid_stl");
  } else {
    check_cup_mesh(*p.bottom_mesh, p);
    check_lid_mesh(*p.lid_mesh, p);
  }
  const CylinderRegion region = fill_region(p);
  if (region.radius_m > p.cell.radius_m() || region.z_top_m <= region.z_bottom_m + dp) {
    throw InvalidCase("the fill region (fill.region_*) must lie inside the cell and be taller than one particle");
  }
  // Random sequential insertion jams near a volume fraction of 0.38: ask for less.
  const double r_mean = 0.5 * dp;
  const double usable =
      std::numbers::pi * std::pow(region.radius_m - r_mean, 2) * (region.z_top_m - region.z_bottom_m - 2 * r_mean);
  const double fraction = static_cast<double>(resolved_particle_count(p)) * particle_volume_m3(dp) / usable;
  if (fraction > 0.35) {
    throw InvalidCase(std::to_string(resolved_particle_count(p)) + " particles fill " + format(100 * fraction) +
                      " % of the fill region, more than random insertion can place (about 35 %); raise "
                      "cell.lid_start_height_m (the region reaches up to it) or lower fill.particle_count");
  }
  if (generated && region.z_top_m > p.cell.lid_start_height_m) {
    throw InvalidCase("fill.region_top_m is above the lid (cell.lid_start_height_m)");
  }
}

dem::PairConstants without_cohesion(const std::string& cohesion_model, dem::PairConstants c) {
  // The coefficient that sets each cohesion model's strength; zero gives no force and
  // leaves the model's range as it was.
  static const std::pair<const char*, const char*> kStrength[] = {{"sjkr", "cohesion_energy_density_j_m3"},
                                                                  {"capillary", "surface_tension_n_m"}};
  if (cohesion_model == "none") return c;
  for (const auto& [model, strength] : kStrength) {
    if (cohesion_model == model) {
      dem::set_sub_model_parameter(c.sub_models, strength, 0.0);
      return c;
    }
  }
  throw InvalidCase("settle.cohesion = \"off\" does not know the strength of the cohesion model \"" + cohesion_model +
                    "\"");
}

ShearCell build_shear_cell(const CaseParameters& p) {
  const double dp = p.particle_diameter_m;
  const double dt = resolved_time_step_s(p);
  WorldSettings ws;
  ws.time_step_s = dt;
  ws.gravity_m_s2 = {0.0, 0.0, -p.gravity_m_s2};
  ws.skin_m = p.skin_in_diameters * dp;
  ws.rolling_model = p.rolling_model;
  ws.cohesion_model = p.cohesion_model;
  ws.particle_particle = derive_pair_constants(p.particle_material, p.particle_material, p.particle_particle);
  ws.particle_wall = derive_pair_constants(p.particle_material, p.wall_material(), p.particle_wall());

  const double weld = weld_tolerance_m(p);
  const bool generated = !p.bottom_mesh;
  TriangleMesh bottom("bottom", generated ? bottom_ring_triangles(p.cell) : *p.bottom_mesh, weld);
  TriangleMesh top("top", generated ? top_ring_triangles(p.cell) : *p.top_mesh, weld);
  TriangleMesh lid("lid", generated ? lid_triangles(p.cell) : *p.lid_mesh, weld);
  double lid_z0 = 0;
  if (generated) {
    lid.translate({0.0, 0.0, p.cell.lid_start_height_m});
  } else {
    Vec3 lo, hi;
    lid.bounds(lo, hi);
    lid_z0 = 0.5 * (lo.z + hi.z);
  }
  // Domain: everything the meshes span, with room for the ring displacement.
  Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (const TriangleMesh* m : {&bottom, &top, &lid}) {
    Vec3 a, b;
    m->bounds(a, b);
    lo = {std::min(lo.x, a.x), std::min(lo.y, a.y), std::min(lo.z, a.z)};
    hi = {std::max(hi.x, b.x), std::max(hi.y, b.y), std::max(hi.z, b.z)};
  }
  const double margin = 2.0 * dp;
  ws.domain_lo = lo - Vec3{margin, margin, margin};
  ws.domain_hi = hi + Vec3{margin + p.shear_displacement_m, margin, margin};

  ShearCell cell;
  cell.world = std::make_unique<World>(ws);
  World& world = *cell.world;
  cell.bottom = world.add_mesh(std::move(bottom));
  cell.top = world.add_mesh(std::move(top));
  cell.lid = world.add_mesh(std::move(lid));
  cell.lid_z0 = lid_z0;

  const std::uint64_t n_target = resolved_particle_count(p);
  CylinderRegion region = fill_region(p);
  std::vector<PackedSphere> packing;
  try {
    packing = random_packing(region, n_target, 0.5 * dp, p.diameter_spread, p.seed);
  } catch (const std::runtime_error& e) {
    throw InvalidCase(e.what());
  }
  for (const auto& s : packing) world.particles().add(s.position, s.radius_m, p.particle_density_kg_m3);

  return cell;
}

servo::ServoSettings lid_servo_settings(const CaseParameters& p) {
  const double r_cell = p.cell.radius_m();
  servo::ServoSettings s;
  s.mode = p.servo_mode;
  s.target_force_n = p.sigma_pre_pa * std::numbers::pi * r_cell * r_cell;
  s.max_speed_m_s = p.servo_max_speed_m_s;
  s.loop_gain = p.servo_loop_gain;
  s.kp = p.servo_kp;
  s.ki_per_s = p.servo_ki_per_s;
  s.kd_s = p.servo_kd_s;
  s.alternation_fraction = p.max_lid_force_alternation;
  return s;
}

ParticlePacking capture_packing(const World& world) {
  const dem::Particles& q = world.particles();
  const std::size_t n = q.size();
  std::vector<std::size_t> order(n);
  for (std::size_t i = 0; i < n; ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return q.tag[a] < q.tag[b]; });
  ParticlePacking out;
  out.time_s = world.time_s();
  out.id.reserve(n);
  out.radius_m.reserve(n);
  out.position_m.reserve(3 * n);
  out.velocity_m_s.reserve(3 * n);
  out.angular_velocity_rad_s.reserve(3 * n);
  for (const std::size_t i : order) {
    out.id.push_back(q.tag[i]);
    out.radius_m.push_back(q.radius[i]);
    out.position_m.insert(out.position_m.end(), {q.x[i], q.y[i], q.z[i]});
    out.velocity_m_s.insert(out.velocity_m_s.end(), {q.vx[i], q.vy[i], q.vz[i]});
    out.angular_velocity_rad_s.insert(out.angular_velocity_rad_s.end(), {q.wx[i], q.wy[i], q.wz[i]});
  }
  return out;
}

namespace {

// The checkpoint's bytes (ProtocolCheckpoint): a tag and version, the fingerprint of the
// raw records' layout (version 3 on), where it stands, the result so far, the shear
// loop's bookkeeping, the servo (trivially copyable: its bytes), the world's own state.
// Version 1 (written only after the consolidation, before the mid-shear checkpoints) is
// read as the "consolidated" stage. Versions 1 and 2 carry no fingerprint: their raw
// records cannot be checked, and checkpoint_readable() refuses them.
constexpr std::uint32_t kCheckpointVersion = 3;

using Stage = CheckpointPosition::Stage;

// Where a checkpoint stands and what the shear loop carries from step to step.
struct LoopState {
  CheckpointPosition at;
  // The shear loop (also kept between the failure stages: x0 is their origin).
  double x0 = 0, t_shear0 = 0;  // the ring's x and the clock at the shear's start
  double next_sample_m = 0, next_watch_m = 0;
  bool in_steady_half = false;
  Observer::Sums sums;
  // The shear's run so far (the phase's step index and its timing before it is added up).
  std::uint64_t next_k = 0, steps = 0;
  double particle_steps = 0, wall_s = 0;
};

// Every field of the checkpoint but the servo and the world, in one order for writing
// and reading: `io` is called with each (const for writing). `version` says which
// fields a file has.
template <class Result, class Wall, class Loop, class IO>
void checkpoint_fields(std::uint32_t version, Result& r, Wall& wall_s, Loop& loop, IO&& io) {
  constexpr bool reading = !std::is_const_v<Result>;
  const auto series = [&](auto& s) {
    for (auto* v :
         {&s.time_s, &s.displacement_m, &s.shear_force_n, &s.shear_stress_pa, &s.contact_area_m2, &s.normal_force_n,
          &s.normal_stress_pa, &s.lid_position_m, &s.kinetic_energy_j, &s.particle_count}) {
      io(*v);
    }
  };
  if (version >= 2) {  // first, for checkpoint_position
    io(loop.at.stage);
    io(loop.at.shear_displacement_m);
    io(loop.at.failure_stages_done);
  }
  io(r.time_step_s);
  io(r.rayleigh_time_s);
  io(r.settled);
  io(r.consolidated);
  io(r.settle_timing);
  io(r.consolidation_timing);
  io(wall_s);
  series(r.settle);
  series(r.consolidation);
  if (version < 2) return;
  io(r.n_particles);
  io(r.shear_timing);
  io(r.failure_timing);
  series(r.shear);
  std::uint64_t stages = r.failure.size();
  io(stages);
  if constexpr (reading) {
    if (stages > 1000000) throw std::runtime_error("case checkpoint: damaged");
    r.failure.resize(stages);
  }
  for (auto& s : r.failure) series(s);
  io(r.yield_points);
  io(loop.x0);
  io(loop.t_shear0);
  io(loop.next_sample_m);
  io(loop.next_watch_m);
  io(loop.in_steady_half);
  io(loop.sums.shear_force_n);
  io(loop.sums.normal_force_n);
  io(loop.sums.steps);
  io(loop.next_k);
  io(loop.steps);
  io(loop.particle_steps);
  io(loop.wall_s);
}

static_assert(std::is_trivially_copyable_v<servo::ServoWall>, "the checkpoint stores the servo's bytes");
static_assert(std::is_trivially_copyable_v<PhaseTiming>);
static_assert(std::is_trivially_copyable_v<YieldPoint>);

// The layout of every record the checkpoint stores as raw bytes: the servo (with its
// controller, settings and monitor), the phase timings, the yield points, the stage.
std::uint64_t raw_record_layout() {
  dem::LayoutFingerprint f;
  servo::ServoWall::byte_layout(f);
  f.type<PhaseTiming>()
      .member(offsetof(PhaseTiming, steps), sizeof(PhaseTiming::steps))
      .member(offsetof(PhaseTiming, wall_s), sizeof(PhaseTiming::wall_s))
      .member(offsetof(PhaseTiming, particle_steps), sizeof(PhaseTiming::particle_steps));
  f.type<YieldPoint>()
      .member(offsetof(YieldPoint, sigma_set_pa), sizeof(YieldPoint::sigma_set_pa))
      .member(offsetof(YieldPoint, sigma_pa), sizeof(YieldPoint::sigma_pa))
      .member(offsetof(YieldPoint, tau_pa), sizeof(YieldPoint::tau_pa))
      .member(offsetof(YieldPoint, force_ratio), sizeof(YieldPoint::force_ratio))
      .member(offsetof(YieldPoint, displacement_m), sizeof(YieldPoint::displacement_m))
      .member(offsetof(YieldPoint, peak_passed), sizeof(YieldPoint::peak_passed));
  f.type<Stage>();
  return f.value();
}

std::string write_checkpoint(const CaseResult& r, const LoopState& loop, const servo::ServoWall& servo,
                             const std::string& world_state, double wall_s) {
  dem::StateWriter out;
  out.put_tag("CSCK");
  out.put(kCheckpointVersion);
  out.put(raw_record_layout());
  checkpoint_fields(kCheckpointVersion, r, wall_s, loop, [&](const auto& v) { out.put(v); });
  out.put(servo);
  out.put(std::vector<char>(world_state.begin(), world_state.end()));
  return out.take();
}

std::uint32_t read_version(dem::StateReader& in) {
  in.expect_tag("CSCK");
  std::uint32_t version = 0;
  in.get(version);
  if (version < 1 || version > kCheckpointVersion) {
    throw std::runtime_error("case checkpoint: version " + std::to_string(version) + ", this build reads 1 to " +
                             std::to_string(kCheckpointVersion));
  }
  if (version >= 3) {
    std::uint64_t layout = 0;
    in.get(layout);
    if (layout != raw_record_layout()) {
      throw std::runtime_error("case checkpoint: written by a build whose raw records are laid out otherwise");
    }
  }
  return version;
}

// Restores what write_checkpoint wrote into a freshly built cell's world; returns the
// wall time the case had spent.
double read_checkpoint(const std::string& bytes, CaseResult& r, LoopState& loop, servo::ServoWall& servo,
                       World& world) {
  dem::StateReader in(bytes);
  const std::uint32_t version = read_version(in);
  double wall_s = 0;
  checkpoint_fields(version, r, wall_s, loop, [&](auto& v) { in.get(v); });
  if (static_cast<std::uint32_t>(loop.at.stage) > static_cast<std::uint32_t>(Stage::FailureStages)) {
    throw std::runtime_error("case checkpoint: damaged (unknown stage)");
  }
  in.get(servo);
  std::vector<char> state;
  in.get(state);
  if (!in.at_end()) throw std::runtime_error("case checkpoint: trailing bytes");
  world.load_state(std::string(state.begin(), state.end()));
  return wall_s;
}

}  // namespace

std::string checkpoint_unreadable_because(const ProtocolCheckpoint& checkpoint) {
  try {
    dem::StateReader in(checkpoint.bytes);
    if (read_version(in) < 3) return "it was written by an older build, whose raw records cannot be checked";
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

CheckpointPosition checkpoint_position(const ProtocolCheckpoint& checkpoint) {
  dem::StateReader in(checkpoint.bytes);
  CheckpointPosition at;
  if (read_version(in) >= 2) {
    in.get(at.stage);
    in.get(at.shear_displacement_m);
    in.get(at.failure_stages_done);
  }
  return at;
}

std::string describe(const CheckpointPosition& at) {
  switch (at.stage) {
    case Stage::Consolidated:
      return "after its consolidation";
    case Stage::Shear:
      return "at " + format(1e3 * at.shear_displacement_m) + " mm of its shear";
    case Stage::FailureStages:
      return "before its shear-to-failure stage " + std::to_string(at.failure_stages_done + 1);
  }
  return "at an unknown stage";
}

namespace {

// One run of the protocol (docs/physics.md section 5), as a straight sequence of named
// phases: settle, consolidate, shear, the steady state's scalars, and the shear-to-failure
// stages (each an unload and a shear to the peak). What the phases share (the cell, the
// servo, the observer, the failure checks, the checkpoint triggers, the result) is the
// run's state; what one phase keeps from step to step is that phase's own. A run continued
// from a checkpoint starts at the phase the checkpoint stands in.
class ShearTestRun {
 public:
  ShearTestRun(const CaseParameters& p, const ProgressCallback& progress, const PhaseHook& phase_end,
               const ShearWatch& during_shear, const CheckpointOptions& checkpoint)
      : p_(p),
        progress_(progress),
        phase_end_(phase_end),
        during_shear_(during_shear),
        checkpoint_(checkpoint),
        start_(Clock::now()),
        dp_(p.particle_diameter_m),
        r_cell_(p.cell.radius_m()),
        dt_(resolved_time_step_s(p)),
        cell_(build_shear_cell(p)),
        world_(*cell_.world),
        n_target_(world_.particles().size()),
        // The generated lid is built at z = 0 and translated, so its displacement is its height.
        observe_(world_, cell_.top, cell_.lid, r_cell_, cell_.lid_z0),
        // n m g d_p with the mean particle mass m (in this order: the settle criterion's
        // rounding as before the phases were named).
        energy_scale_(static_cast<double>(n_target_) * (p.particle_density_kg_m3 * particle_volume_m3(dp_)) *
                      p.gravity_m_s2 * dp_),
        progress_every_(static_cast<std::uint64_t>(std::max(1.0, 2e-3 / dt_))),
        servo_(cell_.lid, {0.0, 0.0, -1.0}, lid_servo_settings(p)),
        consolidate_sample_(static_cast<std::uint64_t>(std::max(1.0, std::round(2.5e-4 / dt_)))) {
    result_.time_step_s = dt_;
    result_.rayleigh_time_s = case_rayleigh_time_s(p);
    if (checkpoint_.resume) {
      const double expected_dt = result_.time_step_s;
      wall_before_ = read_checkpoint(checkpoint_.resume->bytes, result_, resumed_, servo_, world_);
      if (result_.time_step_s != expected_dt) {
        throw std::runtime_error("case checkpoint: written for another case (its time step differs)");
      }
    }
    // The wall-time limit counts the case's time before its checkpoint too (as wall_s does).
    watch_.emplace(p, cell_, n_target_,
                   start_ - std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(wall_before_)));
  }

  // Where the run starts: from scratch (Consolidated: settle and consolidate first), or
  // where its checkpoint stands.
  [[nodiscard]] bool from_scratch() const { return !checkpoint_.resume; }
  [[nodiscard]] Stage resumed_stage() const { return resumed_.at.stage; }

  // Phase 1: settle with the lid parked above the fill (without cohesion's strength
  // when settle.cohesion is "off": the pair constants of a dry sample until it ends).
  void settle() {
    const bool dry = p_.settle_cohesion == "off";
    const dem::PairConstants wet_pp = world_.settings().particle_particle, wet_pw = world_.settings().particle_wall;
    if (dry) world_.set_pair_constants(without_cohesion(p_.cohesion_model, wet_pp), without_cohesion(p_.cohesion_model, wet_pw));
    const auto settle_sample = static_cast<std::uint64_t>(std::max(1.0, std::round(5e-4 / dt_)));
    const double t_settle0 = world_.time_s();
    run_phase(result_.settle_timing, [&](std::uint64_t k, auto&&) {
      const double t = world_.time_s() - t_settle0;
      if (k % kCheckEvery == 0) watch_->check(world_, "settle");
      if (progress_ && k % progress_every_ == 0)
        progress_({.phase = "settle",
                   .phase_fraction = t / p_.settle_max_time_s,
                   .time_s = t,
                   .sigma_pa = 0.0,
                   .tau_pa = 0.0});
      if ((k + 1) % settle_sample != 0) return t < p_.settle_max_time_s;
      observe_.record(result_.settle, t, 0.0);
      const double energy = result_.settle.kinetic_energy_j.back();
      if (t >= p_.settle_min_time_s && energy < p_.settle_energy_ratio * energy_scale_) {
        result_.settled = true;
        return false;
      }
      return t < p_.settle_max_time_s;
    });
    if (dry) world_.set_pair_constants(wet_pp, wet_pw);
    if (phase_end_) phase_end_(world_, "settle");
  }

  // Phase 2: consolidate with the servo lid until the mean normal stress of the last four
  // samples is at the set point; then the consolidation's checkpoint.
  void consolidate() {
    const double t_cons0 = world_.time_s();
    observe_.restart();
    run_phase(result_.consolidation_timing, [&](std::uint64_t k, auto&&) {
      servo_.update(world_, dt_);
      watch_->check_servo(servo_, world_, "consolidation");
      const double t = world_.time_s() - t_cons0;
      if (k % kCheckEvery == 0) watch_->check(world_, "consolidation");
      if ((k + 1) % consolidate_sample_ != 0) return t < p_.consolidate_max_time_s;
      observe_.record(result_.consolidation, t, 0.0);
      const auto& sigma = result_.consolidation.normal_stress_pa;
      if (progress_ && k % progress_every_ < consolidate_sample_) {
        progress_({.phase = "consolidate",
                   .phase_fraction = t / p_.consolidate_max_time_s,
                   .time_s = t,
                   .sigma_pa = sigma.back(),
                   .tau_pa = 0.0});
      }
      if (t >= p_.consolidate_min_time_s && sigma.size() >= 4) {
        if (std::abs(last_four_mean(sigma) - p_.sigma_pre_pa) < p_.consolidate_tolerance * p_.sigma_pre_pa) {
          result_.consolidated = true;
          return false;
        }
      }
      return t < p_.consolidate_max_time_s;
    });
    if (!result_.consolidated) {
      const auto& sigma = result_.consolidation.normal_stress_pa;
      const std::size_t n = std::min<std::size_t>(4, sigma.size());
      double reached = 0;
      for (std::size_t k = sigma.size() - n; k < sigma.size(); ++k) reached += sigma[k] / static_cast<double>(n);
      throw CaseFailure("consolidation did not reach the set point: sigma = " + format(reached) +
                        " Pa (mean of the last 1 ms) against servo.sigma_pre_pa = " + format(p_.sigma_pre_pa) +
                        " Pa (consolidate.tolerance " + format(100.0 * p_.consolidate_tolerance) +
                        " %) after consolidate.max_time_s = " + format(p_.consolidate_max_time_s) +
                        " s; raise consolidate.max_time_s (the lid must travel to the bed and compress it)");
    }
    if (phase_end_) phase_end_(world_, "consolidation");
    if (checkpoint_.write) write_checkpoint_now(LoopState{}, servo_, world_.save_state());
  }

  // The shear loop's bookkeeping: from the start of the shear, or as the checkpoint left it.
  void begin_shear() {
    TriangleMesh& ring = world_.mesh(cell_.bottom);
    loop_ = resumed_;
    if (resumed_.at.stage == Stage::Consolidated) {
      result_.n_particles = world_.particles().size();
      loop_.x0 = ring.displacement().x;
      loop_.t_shear0 = world_.time_s();
      observe_.restart();
      observe_.record(result_.shear, 0.0, 0.0);
      loop_.next_sample_m = p_.sample_interval_m;
      loop_.next_watch_m = watching() ? during_shear_.every_m : std::numeric_limits<double>::infinity();
      // The lid's jitter is taken over the steady half, as the steady means are.
      loop_.in_steady_half = false;
    } else {
      observe_.set_sums(resumed_.sums);
      // Snapshots switched on or off for the continued run.
      if (!watching()) {
        loop_.next_watch_m = std::numeric_limits<double>::infinity();
      } else if (!std::isfinite(loop_.next_watch_m)) {
        loop_.next_watch_m = next_multiple(during_shear_.every_m, resumed_.at.shear_displacement_m);
      }
    }
  }

  // Phase 3: shear at the ring speed (ramped up linearly over shear_ramp_time_s) to the
  // shear displacement, with samples, snapshots and checkpoints by displacement.
  void shear() {
    TriangleMesh& ring = world_.mesh(cell_.bottom);
    const double x0 = loop_.x0;
    double next_checkpoint_m = checkpoint_.every_m > 0
                                   ? next_multiple(checkpoint_.every_m, resumed_.at.shear_displacement_m)
                                   : std::numeric_limits<double>::infinity();
    const PhaseRun from{
        .k = loop_.next_k, .steps = loop_.steps, .particle_steps = loop_.particle_steps, .wall_s = loop_.wall_s};
    run_phase(
        result_.shear_timing,
        [&](std::uint64_t k, auto&& so_far) {
          servo_.update(world_, dt_);
          watch_->check_servo(servo_, world_, "shear");
          const double t = world_.time_s() - loop_.t_shear0;
          const double ramp = p_.shear_ramp_time_s > 0 ? std::min(1.0, (t + dt_) / p_.shear_ramp_time_s) : 1.0;
          ring.velocity = {p_.v_ring_m_s * ramp, 0.0, 0.0};
          if (k % kCheckEvery == 0) watch_->check(world_, "shear");
          const double displacement = ring.displacement().x - x0;
          if (!loop_.in_steady_half && displacement >= 0.5 * p_.shear_displacement_m) {
            loop_.in_steady_half = true;
            servo_.steps().reset_maximum();
            servo_.reset_loop_gain();
          }
          const bool done = displacement >= p_.shear_displacement_m * (1.0 - 1e-9);
          if (displacement >= loop_.next_watch_m * (1.0 - 1e-9) && !done) {
            during_shear_.at(world_, displacement);
            while (loop_.next_watch_m <= displacement * (1.0 + 1e-9)) loop_.next_watch_m += during_shear_.every_m;
          }
          bool report = false;
          if (displacement >= loop_.next_sample_m * (1.0 - 1e-9) || done) {
            observe_.record(result_.shear, t, displacement);
            loop_.next_sample_m += p_.sample_interval_m;
            report = progress_ && k % progress_every_ < 50;
          }
          // A checkpoint after the step's sample and before its progress report (which
          // throws when the case is interrupted).
          if (checkpoint_.write && !done) {
            bool due = requested();
            if (displacement >= next_checkpoint_m * (1.0 - 1e-9)) {
              due = true;
              while (next_checkpoint_m <= displacement * (1.0 + 1e-9)) next_checkpoint_m += checkpoint_.every_m;
            }
            if (k % kCheckEvery == 0 && clock_due()) due = true;
            if (due) {
              const PhaseRun run = so_far();
              LoopState state = loop_;
              state.at = {.stage = Stage::Shear, .shear_displacement_m = displacement};
              state.sums = observe_.sums();
              state.next_k = run.k;
              state.steps = run.steps;
              state.particle_steps = run.particle_steps;
              state.wall_s = run.wall_s;
              write_checkpoint_now(state, servo_, world_.save_state());
            }
          }
          if (report) {
            progress_({.phase = "shear",
                       .phase_fraction = displacement / p_.shear_displacement_m,
                       .time_s = t,
                       .sigma_pa = result_.shear.normal_stress_pa.back(),
                       .tau_pa = result_.shear.shear_stress_pa.back()});
          }
          return !done;
        },
        from);
    ring.velocity = {};
    watch_->check(world_, "shear");
    if (phase_end_) phase_end_(world_, "shear");
  }

  // The shear's scalars: the steady window and its means (observe/shear_curve.h), the
  // steady check, the lid's jitter and loop gain, the inertial number.
  void evaluate_steady_state() {
    const PhaseSeries& s = result_.shear;
    const observe::ShearCurve curve{.displacement_m = s.displacement_m,
                                    .shear_stress_pa = s.shear_stress_pa,
                                    .normal_stress_pa = s.normal_stress_pa,
                                    .shear_force_n = s.shear_force_n,
                                    .normal_force_n = s.normal_force_n,
                                    .lid_position_m = s.lid_position_m};
    const observe::SteadyState steady = observe::steady_state(curve);
    result_.tau_peak_pa = steady.tau_peak_pa;
    result_.tau_steady_pa = steady.tau_steady_pa;
    result_.sigma_steady_pa = steady.sigma_steady_pa;
    result_.force_ratio_steady = steady.force_ratio_steady;
    result_.lid_rise_m = steady.lid_rise_m;
    result_.lid_force_jitter = servo_.steps().max_change_n() / servo_.target_force_n();
    result_.lid_loop_gain = servo_.mean_loop_gain();
    const observe::SteadyCheck steadiness = observe::check_steady(curve, dp_);
    result_.steady = steadiness.steady;
    result_.force_ratio_drift = steadiness.force_ratio_drift;
    result_.force_ratio_drift_se = steadiness.force_ratio_drift_se;
    result_.lid_drift_dp = steadiness.lid_drift_dp;
    result_.peak_at_end = steadiness.peak_at_end;
    result_.inertial_number =
        observe::inertial_number(p_.v_ring_m_s / (kShearBandWidthDp * dp_), dp_,
                                 std::max(result_.sigma_steady_pa, 1e-9), p_.particle_density_kg_m3);
  }

  // Shear to failure (docs/physics.md section 5.2): each stage from the preshear's end
  // state, as the tester repeats the preshear before every point. Between stages the
  // state is the preshear's: a checkpoint there holds it, the stages so far and the
  // shear (not a stage's inside).
  void shear_to_failure() {
    if (p_.failure_normal_stresses_pa.empty()) return;
    const std::string preshear_state = world_.save_state();
    const servo::ServoWall preshear_servo = servo_;
    const std::size_t n_stages = p_.failure_normal_stresses_pa.size();
    const auto stage_checkpoint = [&](std::size_t stages_done) {
      if (!checkpoint_.write) return;
      bool due = checkpoint_.at_stages;
      if (requested()) due = true;
      if (clock_due()) due = true;
      if (!due) return;
      LoopState state = loop_;
      state.at = {.stage = Stage::FailureStages,
                  .shear_displacement_m = result_.shear.displacement_m.back(),
                  .failure_stages_done = stages_done};
      write_checkpoint_now(state, preshear_servo, preshear_state);
    };
    const std::size_t first_stage =
        resumed_.at.stage == Stage::FailureStages ? static_cast<std::size_t>(resumed_.at.failure_stages_done) : 0;
    if (resumed_.at.stage != Stage::FailureStages) stage_checkpoint(0);
    for (std::size_t stage = first_stage; stage < n_stages; ++stage) {
      if (stage > 0) {
        world_.load_state(preshear_state);
        servo_ = preshear_servo;
      }
      const double sigma_set = p_.failure_normal_stresses_pa[stage];
      const std::string phase = "shear to failure at " + format(sigma_set) + " Pa";
      unload_to(sigma_set, phase);
      shear_to_peak(sigma_set, phase);
      if (stage + 1 < n_stages) stage_checkpoint(stage + 1);
      if (progress_) {
        progress_({.phase = "failure",
                   .phase_fraction = static_cast<double>(stage + 1) / static_cast<double>(n_stages),
                   .time_s = world_.time_s(),
                   .sigma_pa = result_.yield_points.back().sigma_pa,
                   .tau_pa = result_.yield_points.back().tau_pa});
      }
    }
    if (phase_end_) phase_end_(world_, "failure");
  }

  CaseResult finish() {
    result_.final_packing = capture_packing(world_);
    result_.steps = result_.settle_timing.steps + result_.consolidation_timing.steps + result_.shear_timing.steps +
                    result_.failure_timing.steps;
    result_.wall_s = wall_before_ + since(start_);
    return std::move(result_);
  }

 private:
  // A phase's run so far: its body's next step index and its timing before run_phase
  // adds it up (a checkpoint inside the shear carries it; a run continued from one
  // starts from it).
  struct PhaseRun {
    std::uint64_t k = 0, steps = 0;
    double particle_steps = 0, wall_s = 0;
  };
  static constexpr std::uint64_t kCheckEvery = 100;  // steps between the failure checks

  static double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
  // The next multiple of `every` past the displacement d (a schedule continued from a
  // checkpoint that did not keep it).
  static double next_multiple(double every, double d) { return every * (std::floor(d / every * (1.0 + 1e-9)) + 1.0); }
  static double last_four_mean(const std::vector<double>& v) {
    return (v[v.size() - 1] + v[v.size() - 2] + v[v.size() - 3] + v[v.size() - 4]) / 4.0;
  }
  [[nodiscard]] bool watching() const { return during_shear_.at && during_shear_.every_m > 0; }

  // body(k, so_far) after each step; so_far() is the PhaseRun after step k. The timing
  // is added up: the shear-to-failure stages run one phase body after the other.
  template <class Body>
  void run_phase(PhaseTiming& timing, Body&& body, const PhaseRun& from = {}) {
    const auto t0 = Clock::now();
    const std::uint64_t s0 = world_.step_count() - from.steps;
    double particle_steps = from.particle_steps;
    for (std::uint64_t k = from.k;; ++k) {
      world_.step();
      observe_.accumulate();
      particle_steps += static_cast<double>(world_.particles().size());
      const auto so_far = [&] {
        return PhaseRun{.k = k + 1,
                        .steps = world_.step_count() - s0,
                        .particle_steps = particle_steps,
                        .wall_s = from.wall_s + since(t0)};
      };
      if (!body(k, so_far)) break;
    }
    timing.steps += world_.step_count() - s0;
    timing.wall_s += from.wall_s + since(t0);
    timing.particle_steps += particle_steps;
  }

  // Checkpoints (CheckpointOptions): the triggers and the writing.
  bool requested() {
    if (request_served_ || !checkpoint_.requested || !checkpoint_.requested()) return false;
    request_served_ = true;
    return true;
  }
  [[nodiscard]] bool clock_due() const {
    return checkpoint_.every_s > 0 && since(last_checkpoint_) >= checkpoint_.every_s;
  }
  void write_checkpoint_now(const LoopState& loop, const servo::ServoWall& servo_state,
                            const std::string& world_state) {
    checkpoint_.write({write_checkpoint(result_, loop, servo_state, world_state, wall_before_ + since(start_))});
    last_checkpoint_ = Clock::now();
  }

  // A stage's unload: the ring stands while the lid settles at the lower set point.
  void unload_to(double sigma_set, const std::string& phase) {
    TriangleMesh& ring = world_.mesh(cell_.bottom);
    const double lid_area = std::numbers::pi * r_cell_ * r_cell_;
    servo_.set_target_force(sigma_set * lid_area);
    ring.velocity = {};
    PhaseSeries unload;
    const double t_unload0 = world_.time_s();
    bool settled_at_set_point = false;
    observe_.restart();
    run_phase(result_.failure_timing, [&](std::uint64_t k, auto&&) {
      servo_.update(world_, dt_);
      watch_->check_servo(servo_, world_, phase.c_str());
      const double t = world_.time_s() - t_unload0;
      if (k % kCheckEvery == 0) watch_->check(world_, phase.c_str());
      if ((k + 1) % consolidate_sample_ != 0) return t < p_.failure_unload_max_time_s;
      observe_.record(unload, t, ring.displacement().x - loop_.x0);
      const auto& sigma = unload.normal_stress_pa;
      if (t >= p_.failure_unload_min_time_s && sigma.size() >= 4) {
        settled_at_set_point = std::abs(last_four_mean(sigma) - sigma_set) < p_.consolidate_tolerance * sigma_set;
      }
      return !settled_at_set_point && t < p_.failure_unload_max_time_s;
    });
    if (!settled_at_set_point) {
      throw CaseFailure("the lid did not settle at the " + phase +
                        " within failure.unload_max_time_s = " + format(p_.failure_unload_max_time_s) + " s (sigma " +
                        format(unload.normal_stress_pa.back()) + " Pa); raise failure.unload_max_time_s");
    }
  }

  // A stage's shear: until tau has passed its peak (three samples in a row failure.peak_drop
  // below it) or the stage's displacement limit; its yield point is the peak sample.
  void shear_to_peak(double sigma_set, const std::string& phase) {
    TriangleMesh& ring = world_.mesh(cell_.bottom);
    const double x0 = loop_.x0;
    PhaseSeries& s_stage = result_.failure.emplace_back();
    const double x_stage0 = ring.displacement().x;
    const double t_stage0 = world_.time_s();
    observe_.restart();
    observe_.record(s_stage, 0.0, x_stage0 - x0);
    double next = p_.sample_interval_m;
    std::size_t peak = 0, below = 0;
    bool passed = false;
    run_phase(result_.failure_timing, [&](std::uint64_t k, auto&&) {
      servo_.update(world_, dt_);
      watch_->check_servo(servo_, world_, phase.c_str());
      const double t = world_.time_s() - t_stage0;
      const double ramp = p_.shear_ramp_time_s > 0 ? std::min(1.0, (t + dt_) / p_.shear_ramp_time_s) : 1.0;
      ring.velocity = {p_.v_ring_m_s * ramp, 0.0, 0.0};
      if (k % kCheckEvery == 0) watch_->check(world_, phase.c_str());
      const double d = ring.displacement().x - x_stage0;
      const bool at_limit = d >= p_.failure_max_displacement_m * (1.0 - 1e-9);
      if (d >= next * (1.0 - 1e-9) || at_limit) {
        observe_.record(s_stage, t, ring.displacement().x - x0);
        next += p_.sample_interval_m;
        const auto& tau = s_stage.shear_stress_pa;
        if (tau.back() > tau[peak]) peak = tau.size() - 1;
        below = tau.back() < (1.0 - p_.failure_peak_drop) * tau[peak] ? below + 1 : 0;
        passed = below >= 3;
      }
      return !passed && !at_limit;
    });
    ring.velocity = {};
    watch_->check(world_, phase.c_str());
    result_.yield_points.push_back({.sigma_set_pa = sigma_set,
                                    .sigma_pa = s_stage.normal_stress_pa[peak],
                                    .tau_pa = s_stage.shear_stress_pa[peak],
                                    .force_ratio = s_stage.shear_force_n[peak] / s_stage.normal_force_n[peak],
                                    .displacement_m = s_stage.displacement_m[peak] - s_stage.displacement_m.front(),
                                    .peak_passed = passed});
  }

  const CaseParameters& p_;
  const ProgressCallback& progress_;
  const PhaseHook& phase_end_;
  const ShearWatch& during_shear_;
  const CheckpointOptions& checkpoint_;
  const Clock::time_point start_;
  const double dp_, r_cell_, dt_;
  ShearCell cell_;
  World& world_;
  const std::uint64_t n_target_;
  CaseResult result_;
  Observer observe_;
  const double energy_scale_;
  const std::uint64_t progress_every_;
  servo::ServoWall servo_;
  const std::uint64_t consolidate_sample_;  // steps between consolidation (and unload) samples
  double wall_before_ = 0;                  // of a case continued from its checkpoint
  LoopState resumed_;                       // where it continues (Consolidated when it runs from the start)
  LoopState loop_;                          // the shear loop's bookkeeping
  std::optional<FailureWatch> watch_;
  Clock::time_point last_checkpoint_ = Clock::now();
  bool request_served_ = false;
};

}  // namespace

CaseResult run_shear_test(const CaseParameters& p, const ProgressCallback& progress, const PhaseHook& phase_end,
                          const ShearWatch& during_shear, const CheckpointOptions& checkpoint) {
  validate(p);
  ShearTestRun run(p, progress, phase_end, during_shear, checkpoint);
  if (run.from_scratch()) {
    run.settle();
    run.consolidate();
  }
  run.begin_shear();
  if (run.resumed_stage() != Stage::FailureStages) run.shear();
  run.evaluate_steady_state();
  run.shear_to_failure();
  return run.finish();
}

}  // namespace cofsweep::shear
