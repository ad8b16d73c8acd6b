#include "config/schema.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "common/edit_distance.h"
#include "dem/contact/registry.h"

namespace cofsweep::config {

using shear::CaseParameters;

namespace {

constexpr Range positive{.lo = 0, .hi = 1e308, .lo_open = true};
constexpr Range non_negative{.lo = 0, .hi = 1e308};

std::string format_real(double v) {
  std::ostringstream s;
  s.precision(15);
  s << v;
  std::string t = s.str();
  // Keep it a TOML float: 3 -> 3.0 (but 1e-05 stays as it is).
  if (t.find_first_of(".eEn") == std::string::npos) t += ".0";
  return t;
}

// Builders. `Ref` returns a reference to the field inside a CaseParameters.
template <class Ref>
ParamSpec real(std::string key, std::string alias, std::string unit, Range range, std::string help, Ref ref) {
  ParamSpec s;
  s.key = std::move(key);
  s.alias = std::move(alias);
  s.unit = std::move(unit);
  s.type = ParamType::Real;
  s.range = range;
  s.help = std::move(help);
  s.get = [ref](const CaseParameters& p) -> ParamValue { return ref(const_cast<CaseParameters&>(p)); };
  s.set = [ref](CaseParameters& p, const ParamValue& v) { ref(p) = std::get<double>(v); };
  return s;
}

template <class Ref>
ParamSpec integer(std::string key, std::string alias, std::string unit, Range range, std::string help, Ref ref) {
  ParamSpec s;
  s.key = std::move(key);
  s.alias = std::move(alias);
  s.unit = std::move(unit);
  s.type = ParamType::Integer;
  s.range = range;
  s.help = std::move(help);
  s.get = [ref](const CaseParameters& p) -> ParamValue {
    return static_cast<std::int64_t>(ref(const_cast<CaseParameters&>(p)));
  };
  s.set = [ref](CaseParameters& p, const ParamValue& v) {
    ref(p) = static_cast<std::remove_reference_t<decltype(ref(p))>>(std::get<std::int64_t>(v));
  };
  return s;
}

template <class Ref>
ParamSpec path(std::string key, std::string help, Ref ref) {
  ParamSpec s;
  s.is_path = true;
  s.key = std::move(key);
  s.unit = "";
  s.type = ParamType::Text;
  s.help = std::move(help);
  s.get = [ref](const CaseParameters& p) -> ParamValue { return ref(const_cast<CaseParameters&>(p)); };
  s.set = [ref](CaseParameters& p, const ParamValue& v) { ref(p) = std::get<std::string>(v); };
  return s;
}

// A wall value that is the particle value until it is set.
template <class Ref, class Fallback>
ParamSpec inheriting(std::string key, std::string alias, std::string unit, Range range, std::string inherits,
                     std::string help, Ref ref, Fallback fallback) {
  ParamSpec s;
  s.key = std::move(key);
  s.alias = std::move(alias);
  s.unit = std::move(unit);
  s.type = ParamType::Real;
  s.range = range;
  s.inherits = std::move(inherits);
  s.help = std::move(help) + " (default: the value of " + s.inherits + ")";
  s.get = [ref, fallback](const CaseParameters& p) -> ParamValue {
    auto& c = const_cast<CaseParameters&>(p);
    return ref(c).value_or(fallback(c));
  };
  s.set = [ref](CaseParameters& p, const ParamValue& v) { ref(p) = std::get<double>(v); };
  s.is_set = [ref](const CaseParameters& p) { return ref(const_cast<CaseParameters&>(p)).has_value(); };
  return s;
}

// A choice among fixed names, held as text in the case.
ParamSpec text_choice(std::string key, std::string alias, std::vector<std::string> choices, std::string help,
                      std::string CaseParameters::*field) {
  ParamSpec c;
  c.key = std::move(key);
  c.alias = std::move(alias);
  c.unit = "";
  c.type = ParamType::Choice;
  c.choices = std::move(choices);
  c.help = std::move(help);
  c.get = [field](const CaseParameters& p) -> ParamValue { return p.*field; };
  c.set = [field](CaseParameters& p, const ParamValue& v) { p.*field = std::get<std::string>(v); };
  return c;
}

// A choice of contact sub-model: one of the names of its list (dem/contact/models.h).
ParamSpec sub_model_choice(std::string key, std::string alias, dem::SubModelKind kind, const std::string& what,
                           std::string CaseParameters::*field) {
  std::vector<std::string> names = dem::model_names(kind);
  std::string help = what + " model:";
  for (std::size_t k = 0; k < names.size(); ++k) {
    help += (k ? "; " : " ") + names[k] + " (" + dem::model_description(kind, names[k]) + ")";
  }
  return text_choice(std::move(key), std::move(alias), std::move(names), std::move(help), field);
}

std::string used_by(const dem::SubModelParameterInfo& info) {
  std::string models;
  for (const auto& m : info.models) models += (models.empty() ? "" : ", ") + m;
  return std::string(info.kind == dem::SubModelKind::Rolling ? "rolling" : "cohesion") + " model " + models;
}

// The coefficients the contact sub-models declare (dem/contact/), as contact.<name> for
// particle-particle contacts, then the two model choices.
void add_sub_model_entries(std::vector<ParamSpec>& s) {
  using P = CaseParameters;
  for (const auto& info : dem::sub_model_parameters()) {
    ParamSpec spec;
    spec.key = "contact." + info.name;
    spec.alias = info.alias;
    spec.unit = info.unit;
    spec.type = ParamType::Real;
    spec.range = {.lo = info.lo, .hi = info.hi, .lo_open = info.lo_open, .hi_open = info.hi_open};
    spec.help = info.help + " of particle-particle contacts (" + used_by(info) + ")";
    spec.get = [name = info.name](const P& p) -> ParamValue {
      return dem::get_sub_model_parameter(p.particle_particle.sub_models, name);
    };
    spec.set = [name = info.name](P& p, const ParamValue& v) {
      dem::set_sub_model_parameter(p.particle_particle.sub_models, name, std::get<double>(v));
    };
    s.push_back(std::move(spec));
  }
  s.push_back(sub_model_choice("contact.rolling_model", "rolling_model", dem::SubModelKind::Rolling,
                               "rolling resistance", &P::rolling_model));
  s.push_back(sub_model_choice("contact.cohesion_model", "cohesion_model", dem::SubModelKind::Cohesion, "cohesion",
                               &P::cohesion_model));
}

// The same coefficients for particle-wall contacts, as wall.<name>: the particle value
// until set.
void add_sub_model_wall_entries(std::vector<ParamSpec>& s) {
  using P = CaseParameters;
  for (const auto& info : dem::sub_model_parameters()) {
    ParamSpec spec;
    spec.key = "wall." + info.name;
    spec.alias = info.alias.empty() ? "" : info.alias + "_wall";
    spec.unit = info.unit;
    spec.type = ParamType::Real;
    spec.range = {.lo = info.lo, .hi = info.hi, .lo_open = info.lo_open, .hi_open = info.hi_open};
    spec.inherits = "contact." + info.name;
    spec.help = info.help + " of particle-wall contacts (default: the value of " + spec.inherits + ")";
    spec.get = [name = info.name](const P& p) -> ParamValue {
      const auto it = p.wall.sub_models.find(name);
      return it != p.wall.sub_models.end() ? it->second
                                           : dem::get_sub_model_parameter(p.particle_particle.sub_models, name);
    };
    spec.set = [name = info.name](P& p, const ParamValue& v) { p.wall.sub_models[name] = std::get<double>(v); };
    spec.is_set = [name = info.name](const P& p) { return p.wall.sub_models.count(name) > 0; };
    s.push_back(std::move(spec));
  }
}

std::vector<ParamSpec> build_schema() {
  using P = CaseParameters;
  std::vector<ParamSpec> s;
  // [particles]
  s.push_back(real("particles.diameter_m", "d_p", "m", {.lo = 0, .hi = 0.1, .lo_open = true}, "mean particle diameter",
                   [](P& p) -> double& { return p.particle_diameter_m; }));
  s.push_back(real("particles.diameter_spread", "", "1", {.lo = 0, .hi = 0.5, .hi_open = true},
                   "relative half-width of a uniform diameter distribution (0: monodisperse)",
                   [](P& p) -> double& { return p.diameter_spread; }));
  s.push_back(real("particles.density_kg_m3", "rho", "kg/m^3", {.lo = 0, .hi = 1e5, .lo_open = true},
                   "particle density", [](P& p) -> double& { return p.particle_density_kg_m3; }));
  s.push_back(
      real("particles.youngs_modulus_pa", "youngs_modulus_pa", "Pa", {.lo = 0, .hi = 1e13, .lo_open = true},
           "Young's modulus of the particles (reduced values make the case cheaper; keep overlaps < 1 % of d_p)",
           [](P& p) -> double& { return p.particle_material.youngs_modulus_pa; }));
  s.push_back(real("particles.poisson_ratio", "nu", "1", {.lo = -1, .hi = 0.5, .lo_open = true, .hi_open = true},
                   "Poisson's ratio of the particles",
                   [](P& p) -> double& { return p.particle_material.poisson_ratio; }));
  // [contact] particle-particle
  s.push_back(real("contact.restitution", "e", "1", {.lo = 0, .hi = 1, .lo_open = true},
                   "coefficient of restitution of particle-particle contacts",
                   [](P& p) -> double& { return p.particle_particle.restitution; }));
  s.push_back(real("contact.sliding_friction", "mu", "1", {.lo = 0, .hi = 10},
                   "sliding friction coefficient mu of particle-particle contacts (the quantity calibrated)",
                   [](P& p) -> double& { return p.particle_particle.sliding_friction; }));
  add_sub_model_entries(s);
  // [wall] particle-wall
  s.push_back(inheriting(
      "wall.youngs_modulus_pa", "", "Pa", {.lo = 0, .hi = 1e13, .lo_open = true}, "particles.youngs_modulus_pa",
      "Young's modulus of the walls", [](P & p) -> auto& { return p.wall.youngs_modulus_pa; },
      [](P& p) { return p.particle_material.youngs_modulus_pa; }));
  s.push_back(inheriting(
      "wall.poisson_ratio", "", "1", {.lo = -1, .hi = 0.5, .lo_open = true, .hi_open = true}, "particles.poisson_ratio",
      "Poisson's ratio of the walls", [](P & p) -> auto& { return p.wall.poisson_ratio; },
      [](P& p) { return p.particle_material.poisson_ratio; }));
  s.push_back(inheriting(
      "wall.restitution", "", "1", {.lo = 0, .hi = 1, .lo_open = true}, "contact.restitution",
      "restitution of particle-wall contacts", [](P & p) -> auto& { return p.wall.restitution; },
      [](P& p) { return p.particle_particle.restitution; }));
  s.push_back(inheriting(
      "wall.sliding_friction", "mu_wall", "1", {.lo = 0, .hi = 10}, "contact.sliding_friction",
      "sliding friction of particle-wall contacts", [](P & p) -> auto& { return p.wall.sliding_friction; },
      [](P& p) { return p.particle_particle.sliding_friction; }));
  add_sub_model_wall_entries(s);
  // [cell]
  s.push_back(real("cell.diameter_m", "cell_diameter_m", "m", {.lo = 0, .hi = 10, .lo_open = true},
                   "inner diameter of the rings (also the radius of the area correction for user meshes)",
                   [](P& p) -> double& { return p.cell.cell_diameter_m; }));
  s.push_back(real("cell.ring_height_m", "ring_height_m", "m", positive,
                   "height of the bottom ring = height of the shear plane above the floor",
                   [](P& p) -> double& { return p.cell.ring_height_m; }));
  s.push_back(real("cell.top_ring_top_m", "", "m", positive, "height of the upper rim of the top ring above the floor",
                   [](P& p) -> double& { return p.cell.top_ring_top_m; }));
  s.push_back(real("cell.flange_width_m", "", "m", non_negative,
                   "radial width of the flanges at the shear plane (keep grains in when the rings are offset)",
                   [](P& p) -> double& { return p.cell.flange_width_m; }));
  s.push_back(real("cell.lid_clearance_m", "", "m", non_negative, "cell radius minus lid radius",
                   [](P& p) -> double& { return p.cell.lid_clearance_m; }));
  s.push_back(real("cell.lid_start_height_m", "", "m", positive, "height of the lid while the bed settles",
                   [](P& p) -> double& { return p.cell.lid_start_height_m; }));
  s.push_back(integer("cell.segments", "", "1", {.lo = 8, .hi = 4096},
                      "facets around the circumference of the generated meshes",
                      [](P& p) -> int& { return p.cell.segments; }));
  s.push_back(path("cell.bottom_stl",
                   "STL file of the bottom ring (cup); with top_stl and lid_stl replaces the generated cell",
                   [](P& p) -> std::string& { return p.bottom_stl; }));
  s.push_back(path("cell.top_stl", "STL file of the top ring", [](P& p) -> std::string& { return p.top_stl; }));
  s.push_back(path("cell.lid_stl", "STL file of the lid (moved along z by the servo)",
                   [](P& p) -> std::string& { return p.lid_stl; }));
  // [fill]
  s.push_back(integer("fill.particle_count", "n_particles", "1", {.lo = 0, .hi = 1e8},
                      "number of particles (0: as many as give fill.bed_height_m at packing fraction 0.6)",
                      [](P& p) -> std::uint64_t& { return p.particle_count; }));
  s.push_back(real("fill.bed_height_m", "bed_height_m", "m", non_negative,
                   "settled bed height that sets the particle count when fill.particle_count is 0",
                   [](P& p) -> double& { return p.bed_height_m; }));
  s.push_back(real("fill.region_radius_m", "", "m", non_negative,
                   "radius of the cylinder the particles are poured into (0: cell radius - 0.6 d_p)",
                   [](P& p) -> double& { return p.fill_region_radius_m; }));
  s.push_back(real("fill.region_bottom_m", "", "m", non_negative, "bottom of the fill cylinder (0: 0.6 d_p)",
                   [](P& p) -> double& { return p.fill_region_bottom_m; }));
  s.push_back(real("fill.region_top_m", "", "m", non_negative, "top of the fill cylinder (0: lid start height - d_p)",
                   [](P& p) -> double& { return p.fill_region_top_m; }));
  s.push_back(integer("fill.seed", "seed", "1", {.lo = 0, .hi = 9.0e18},
                      "seed of the random packing (replicas differ only here)",
                      [](P& p) -> std::uint64_t& { return p.seed; }));
  // [settle]
  s.push_back(real("settle.energy_ratio", "", "1", positive,
                   "settled when kinetic energy / (N m g d_p) falls below this",
                   [](P& p) -> double& { return p.settle_energy_ratio; }));
  s.push_back(real("settle.min_time_s", "", "s", non_negative, "settle at least this long",
                   [](P& p) -> double& { return p.settle_min_time_s; }));
  s.push_back(real("settle.max_time_s", "", "s", positive, "settle at most this long",
                   [](P& p) -> double& { return p.settle_max_time_s; }));
  s.push_back(text_choice(
      "settle.cohesion", "settle_cohesion", {"on", "off"},
      "cohesion while the packing is made (fill and settle): on (the cohesion model throughout) or off (its "
      "strength, k_c of sjkr or the surface tension of capillary, zero until consolidation begins: a sample "
      "poured dry; docs/physics.md section 5)",
      &P::settle_cohesion));
  // [case]
  {
    ParamSpec c;
    c.key = "case.label";
    c.alias = "label";
    c.unit = "";
    c.type = ParamType::Text;
    c.help = "a free label stored with the case (no effect on the simulation); cofsweep diagnose names each "
             "candidate model's cases by it";
    c.get = [](const CaseParameters& p) -> ParamValue { return p.label; };
    c.set = [](CaseParameters& p, const ParamValue& v) { p.label = std::get<std::string>(v); };
    s.push_back(std::move(c));
  }
  // [servo] (consolidation and the lid during shear)
  s.push_back(real("servo.sigma_pre_pa", "sigma_pre_pa", "Pa", {.lo = 0, .hi = 1e9, .lo_open = true},
                   "normal stress the servo lid holds (consolidation and shear)",
                   [](P& p) -> double& { return p.sigma_pre_pa; }));
  {
    ParamSpec c;
    c.key = "servo.mode";
    c.alias = "servo_mode";
    c.unit = "";
    c.type = ParamType::Choice;
    c.choices = {"adaptive", "liggghts"};
    c.help =
        "lid controller: adaptive (gain from the stiffness and damping of the lid's contacts, stable at any "
        "stress and stiffness; docs/servo.md) or liggghts (gain kp max_speed / target force, as LIGGGHTS 3.8; "
        "oscillates at low stress or with stiff particles)";
    c.get = [](const P& p) -> ParamValue {
      return std::string(p.servo_mode == servo::ServoMode::Liggghts ? "liggghts" : "adaptive");
    };
    c.set = [](P& p, const ParamValue& v) {
      p.servo_mode = std::get<std::string>(v) == "liggghts" ? servo::ServoMode::Liggghts : servo::ServoMode::Adaptive;
    };
    s.push_back(c);
  }
  s.push_back(real("servo.loop_gain", "", "1", {0, 1, true, true},
                   "adaptive mode: fraction of the force error the lid removes per time step (below 1: no "
                   "step-to-step oscillation; docs/servo.md)",
                   [](P& p) -> double& { return p.servo_loop_gain; }));
  s.push_back(real("servo.max_speed_m_s", "", "m/s", positive,
                   "output limit of the lid controller (must move less than skin/2 per step)",
                   [](P& p) -> double& { return p.servo_max_speed_m_s; }));
  s.push_back(real("servo.kp", "kp", "1", non_negative,
                   "proportional gain of servo.mode = \"liggghts\" (dimensionless: scaled by max speed / target force)",
                   [](P& p) -> double& { return p.servo_kp; }));
  s.push_back(real("servo.ki_per_s", "ki", "1/s", non_negative,
                   "integral gain: the rate at which the integral of the force error acts (adaptive mode: u = g (e + "
                   "ki int e dt); 0: a pure P-controller as in the LIGGGHTS reference)",
                   [](P& p) -> double& { return p.servo_ki_per_s; }));
  s.push_back(real("servo.kd_s", "kd", "s", non_negative, "derivative gain (on the measurement)",
                   [](P& p) -> double& { return p.servo_kd_s; }));
  // [consolidate]
  s.push_back(real("consolidate.min_time_s", "", "s", non_negative, "consolidate at least this long",
                   [](P& p) -> double& { return p.consolidate_min_time_s; }));
  s.push_back(real("consolidate.max_time_s", "", "s", positive, "consolidate at most this long",
                   [](P& p) -> double& { return p.consolidate_max_time_s; }));
  s.push_back(real("consolidate.tolerance", "", "1", positive,
                   "consolidated when |sigma - sigma_pre| / sigma_pre over the last 1 ms is below this",
                   [](P& p) -> double& { return p.consolidate_tolerance; }));
  // [shear]
  s.push_back(real("shear.v_ring_m_s", "v_ring_m_s", "m/s", {.lo = 0, .hi = 100, .lo_open = true},
                   "speed of the bottom ring", [](P& p) -> double& { return p.v_ring_m_s; }));
  s.push_back(real("shear.displacement_m", "shear_displacement_m", "m", positive, "total ring displacement",
                   [](P& p) -> double& { return p.shear_displacement_m; }));
  s.push_back(real("shear.ramp_time_s", "ramp_time_s", "s", non_negative,
                   "ramp the ring speed up linearly over this time (0: start at full speed, as LIGGGHTS)",
                   [](P& p) -> double& { return p.shear_ramp_time_s; }));
  s.push_back(real("shear.sample_interval_m", "", "m", positive, "ring displacement between two samples",
                   [](P& p) -> double& { return p.sample_interval_m; }));
  // [failure] shear to failure (the yield-locus protocol)
  {
    ParamSpec f;
    f.key = "failure.normal_stresses_pa";
    f.alias = "failure_sigma_pa";
    f.unit = "Pa";
    f.type = ParamType::RealList;
    f.range = {.lo = 0, .hi = 1e9, .lo_open = true};
    f.help =
        "normal stresses of the shear-to-failure stages after the preshear, each from the preshear's end state "
        "(a yield locus; empty: the preshear only)";
    f.get = [](const P& p) -> ParamValue { return p.failure_normal_stresses_pa; };
    f.set = [](P& p, const ParamValue& v) { p.failure_normal_stresses_pa = std::get<std::vector<double>>(v); };
    s.push_back(f);
  }
  s.push_back(real("failure.max_displacement_m", "", "m", positive, "a shear-to-failure stage shears at most this far",
                   [](P& p) -> double& { return p.failure_max_displacement_m; }));
  s.push_back(real("failure.peak_drop", "", "1", {.lo = 0, .hi = 1, .lo_open = true, .hi_open = true},
                   "a stage has passed its peak when tau has fallen this fraction below its maximum",
                   [](P& p) -> double& { return p.failure_peak_drop; }));
  s.push_back(real("failure.unload_min_time_s", "", "s", non_negative,
                   "the lid settles at a stage's lower set point at least this long before the ring moves",
                   [](P& p) -> double& { return p.failure_unload_min_time_s; }));
  s.push_back(real("failure.unload_max_time_s", "", "s", positive,
                   "... and at most this long (a stage whose lid does not settle fails)",
                   [](P& p) -> double& { return p.failure_unload_max_time_s; }));
  // [numerics]
  s.push_back(real("numerics.time_step_s", "dt", "s", non_negative,
                   "time step (0: numerics.rayleigh_fraction of the Rayleigh time of the smallest particle)",
                   [](P& p) -> double& { return p.time_step_s; }));
  s.push_back(real("numerics.rayleigh_fraction", "", "1", {.lo = 0, .hi = 1, .lo_open = true},
                   "the automatic time step as a fraction of the Rayleigh time (0.1 to 0.2 is usual)",
                   [](P& p) -> double& { return p.rayleigh_fraction; }));
  s.push_back(real("numerics.max_rayleigh_fraction", "", "1", {.lo = 0, .hi = 1, .lo_open = true},
                   "largest allowed time step as a fraction of the Rayleigh time",
                   [](P& p) -> double& { return p.max_rayleigh_fraction; }));
  s.push_back(real("numerics.skin_in_diameters", "", "1", {.lo = 0, .hi = 5, .lo_open = true},
                   "Verlet skin in particle diameters", [](P& p) -> double& { return p.skin_in_diameters; }));
  s.push_back(real("numerics.gravity_m_s2", "", "m/s^2", non_negative, "gravitational acceleration (along -z)",
                   [](P& p) -> double& { return p.gravity_m_s2; }));
  // [limits]
  s.push_back(real("limits.max_overlap_fraction", "", "1", positive,
                   "largest overlap / d_p before a case counts as diverged",
                   [](P& p) -> double& { return p.max_overlap_fraction; }));
  s.push_back(real("limits.max_escaped_fraction", "", "1", {.lo = 0, .hi = 1},
                   "fraction of particles that may leave the cell before a case fails",
                   [](P& p) -> double& { return p.max_escaped_fraction; }));
  s.push_back(real("limits.max_rms_speed_m_s", "", "m/s", positive,
                   "energy blow-up limit: sqrt(2 E_kin / total mass) above it fails a case",
                   [](P& p) -> double& { return p.max_rms_speed_m_s; }));
  s.push_back(real("limits.max_lid_force_alternation", "", "1", positive,
                   "a lid force that alternates step to step by more than this fraction of the set point for 20 "
                   "steps in a row (a limit cycle of the servo) fails a case",
                   [](P& p) -> double& { return p.max_lid_force_alternation; }));
  s.push_back(real("limits.wall_time_s", "wall_time_limit_s", "s", non_negative,
                   "wall-clock limit of one case (0: none)", [](P& p) -> double& { return p.wall_time_limit_s; }));
  return s;
}

}  // namespace

std::string Range::describe() const {
  auto bound = [](double v) {
    if (v >= 1e307) return std::string("inf");
    if (v <= -1e307) return std::string("-inf");
    std::ostringstream s;
    s << v;
    return s.str();
  };
  return (lo_open ? "(" : "[") + bound(lo) + ", " + bound(hi) + (hi_open ? ")" : "]");
}

std::string ParamSpec::type_name() const {
  switch (type) {
    case ParamType::Real:
      return "number";
    case ParamType::Integer:
      return "integer";
    case ParamType::Boolean:
      return "boolean";
    case ParamType::Text:
      return "string";
    case ParamType::RealList:
      return "list of numbers";
    case ParamType::Choice:
      break;
  }
  std::string t = "one of";
  for (const auto& c : choices) t += " \"" + c + "\"";
  return t;
}

std::string ParamSpec::default_text() const {
  if (!inherits.empty()) return "= " + inherits;
  return format_value(get(CaseParameters{}));
}

const std::vector<ParamSpec>& case_schema() {
  static const std::vector<ParamSpec> schema = build_schema();
  return schema;
}

const ParamSpec* find_param(std::string_view key_or_alias) {
  for (const auto& s : case_schema()) {
    if (s.key == key_or_alias || (!s.alias.empty() && s.alias == key_or_alias)) return &s;
  }
  return nullptr;
}

std::string suggest_key(std::string_view unknown) {
  std::string best;
  std::size_t best_distance = 4;  // suggest only near misses
  for (const auto& s : case_schema()) {
    for (const std::string* name : {&s.key, &s.alias}) {
      if (name->empty()) continue;
      const std::size_t d = edit_distance(unknown, *name);
      if (d < best_distance) {
        best_distance = d;
        best = *name;
      }
      // "sliding_friction" for "contact.sliding_friction": match the part after the dot.
      const auto dot = name->find('.');
      if (dot != std::string::npos && unknown.find('.') == std::string_view::npos &&
          edit_distance(unknown, std::string_view(*name).substr(dot + 1)) < best_distance) {
        best_distance = edit_distance(unknown, std::string_view(*name).substr(dot + 1));
        best = *name;
      }
    }
  }
  return best;
}

std::string format_value(const ParamValue& v) {
  struct {
    std::string operator()(double d) const { return format_real(d); }
    std::string operator()(std::int64_t i) const { return std::to_string(i); }
    std::string operator()(bool b) const { return b ? "true" : "false"; }
    std::string operator()(const std::vector<double>& list) const {
      std::string s = "[";
      for (std::size_t k = 0; k < list.size(); ++k) s += (k ? ", " : "") + format_real(list[k]);
      return s + "]";
    }
    std::string operator()(const std::string& t) const {
      std::string q = "\"";
      for (char c : t) {
        if (c == '"' || c == '\\') q += '\\';
        q += c;
      }
      return q + "\"";
    }
  } visitor;
  return std::visit(visitor, v);
}

std::string check_value(const ParamSpec& spec, const ParamValue& v) {
  switch (spec.type) {
    case ParamType::Real: {
      const double d = std::get<double>(v);
      if (!std::isfinite(d)) return "must be a finite number";
      if (!spec.range.contains(d))
        return "must be in " + spec.range.describe() + (spec.unit.empty() || spec.unit == "1" ? "" : " " + spec.unit);
      return {};
    }
    case ParamType::Integer: {
      const auto i = static_cast<double>(std::get<std::int64_t>(v));
      if (!spec.range.contains(i)) return "must be an integer in " + spec.range.describe();
      return {};
    }
    case ParamType::Choice: {
      const auto& t = std::get<std::string>(v);
      if (std::find(spec.choices.begin(), spec.choices.end(), t) == spec.choices.end())
        return "must be " + spec.type_name();
      return {};
    }
    case ParamType::RealList: {
      for (const double d : std::get<std::vector<double>>(v)) {
        if (!std::isfinite(d)) return "must hold finite numbers";
        if (!spec.range.contains(d)) {
          return "must hold numbers in " + spec.range.describe() +
                 (spec.unit.empty() || spec.unit == "1" ? "" : " " + spec.unit);
        }
      }
      return {};
    }
    case ParamType::Boolean:
    case ParamType::Text:
      break;
  }
  return {};
}

std::string to_toml(const CaseParameters& p) {
  std::ostringstream out;
  std::string section;
  for (const auto& s : case_schema()) {
    const auto dot = s.key.find('.');
    const std::string table = s.key.substr(0, dot);
    if (table != section) {
      out << (section.empty() ? "" : "\n") << "[" << table << "]\n";
      section = table;
    }
    const std::string name = s.key.substr(dot + 1);
    if (s.is_set && !s.is_set(p)) {
      out << "# " << name << " = " << format_value(s.get(p)) << "  (from " << s.inherits << ")\n";
    } else {
      out << name << " = " << format_value(s.get(p)) << "\n";
    }
  }
  return out.str();
}

}  // namespace cofsweep::config
