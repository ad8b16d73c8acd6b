#include "calibrate/candidates.h"

#include <cmath>
#include <exception>

#include "common/edit_distance.h"
#include "common/input_error.h"
#include "config/case_config.h"
#include "config/schema.h"
#include "shear/protocol.h"

namespace cofsweep::calibrate {

namespace {

// The SJKR prior's upper end as a share of the particles' reduced Young's modulus Y*:
// SJKR's force is k_c times the contact area, and the area at a given load shrinks as Y*
// grows, so the k_c that gives one cohesive force-to-load ratio grows with Y* (k_c is this
// model's value, not the material's). 0.1 Y* is 3.1e5 J/m^3 for the soft cells (Y 5 MPa),
// where k_c = 2e5 already lifts the small cell's F_s/F_n at 2 kPa from 0.75 to 2.1.
constexpr double kCohesionPriorShareOfY = 0.1;

double reduced_modulus(const shear::CaseParameters& p) {
  const double y = p.particle_material.youngs_modulus_pa, nu = p.particle_material.poisson_ratio;
  return y / (2 * (1 - nu * nu));
}

}  // namespace

const std::vector<Candidate>& candidate_catalogue() {
  static const std::vector<Candidate> catalogue{
      {.name = "cohesion",
       .key = "contact.cohesion_energy_density_j_m3",
       .meaning = "SJKR cohesion energy density k_c: an attraction k_c times the contact area (van der Waals, "
                  "adhesion, a solid bridge); this model's value, which depends on the case's Y*, not the material's",
       .signature = "lifts the yield ratios at low sigma_S and the steady ratio at low sigma_pre (a cohesion "
                    "intercept of the yield locus); little dilation change",
       .separating_measurement = "shear-to-failure points at low normal stress (the locus' intercept)",
       .settings = {{"contact.cohesion_model", "\"sjkr\""}, {"settle.cohesion", "\"off\""}}},
      {.name = "capillary_cohesion",
       .key = "contact.surface_tension_n_m",
       .meaning = "surface tension gamma of liquid bridges (the bridge volume and contact angle of the base): "
                  "2 pi R gamma cos(theta) at contact for any bridge volume, so the strength is gamma, not the "
                  "volume",
       .signature = "as cohesion at contact, plus an attraction across small gaps (the bridge's reach): lifts "
                    "the ratios at low stress, more in a loose bed",
       .separating_measurement = "shear-to-failure points at low normal stress, and the bulk density (bridges "
                                 "hold a looser bed than SJKR at the same strength)",
       .settings = {{"contact.cohesion_model", "\"capillary\""}, {"settle.cohesion", "\"off\""}}},
      {.name = "rolling_resistance",
       .key = "contact.rolling_friction",
       .meaning = "rolling friction mu_r (epsd2 unless the base chooses a rolling model): the shape and "
                  "roughness of real grains resisting their rolling",
       .signature = "lifts the steady and the yield ratios at every stress about equally, and the dilation",
       .separating_measurement = "the lid rise (dilation) and the peak, which rolling resistance raises more "
                                 "than sliding friction does"},
      {.name = "wall_friction",
       .key = "wall.sliding_friction",
       .meaning = "sliding friction mu_wall of particle-wall contacts, apart from mu: the rings' and lid's "
                  "surface",
       .signature = "moves the ratio through the wall's share of the shear force: more in a shallow or narrow "
                    "cell, little in a wide one",
       .separating_measurement = "a test in a cell of another ring height or diameter (the wall's share changes, "
                                 "the bulk's does not)"},
      {.name = "polydispersity",
       .key = "particles.diameter_spread",
       .meaning = "relative half-width of a uniform size distribution: a real sample's spread of diameters",
       .signature = "moves the bulk density and the dilation more than the ratio",
       .separating_measurement = "the bulk density and the lid rise"},
  };
  return catalogue;
}

std::vector<const Candidate*> parse_candidates(const std::string& list) {
  const auto& catalogue = candidate_catalogue();
  std::vector<const Candidate*> out;
  if (list == "all") {
    for (const auto& c : catalogue) out.push_back(&c);
    return out;
  }
  std::vector<std::string> names;
  for (const auto& c : catalogue) names.push_back(c.name);
  for (std::size_t at = 0; at <= list.size();) {
    const std::size_t end = std::min(list.find(',', at), list.size());
    const std::string name = list.substr(at, end - at);
    at = end + 1;
    const Candidate* found = nullptr;
    for (const auto& c : catalogue) {
      if (c.name == name) found = &c;
    }
    if (!found) {
      std::string message = "'" + name + "' is not a candidate (all, or a list of: ";
      for (std::size_t k = 0; k < names.size(); ++k) message += (k ? ", " : "") + names[k];
      message += ")";
      std::string near;
      std::size_t best = 4;  // at most 3 edits away
      for (const std::string& n : names) {
        const std::size_t d = edit_distance(name, n);
        if (d < best) best = d, near = n;
      }
      if (!near.empty()) message += "; did you mean '" + near + "'?";
      throw InputError("--candidates", 0, message);
    }
    for (const Candidate* c : out) {
      if (c == found) throw InputError("--candidates", 0, "'" + name + "' is given twice");
    }
    out.push_back(found);
  }
  return out;
}

CandidateModel candidate_model(const Candidate& candidate, const shear::CaseParameters& base) {
  CandidateModel m{.candidate = &candidate, .base = base};
  const std::string where = "candidate " + candidate.name;
  if (candidate.name == "capillary_cohesion" && base.cohesion_model == "sjkr")
    throw InputError("--candidates", 0, where + ": the base case runs SJKR cohesion; one cohesion model at a time");
  if (candidate.name == "cohesion" && base.cohesion_model == "capillary")
    throw InputError("--candidates", 0, where + ": the base case runs capillary cohesion; one cohesion model at a time");
  for (const auto& [key, value] : candidate.settings) config::apply_override(m.base, key + "=" + value);
  const config::ParamSpec* spec = config::find_param(candidate.key);
  if (!spec) throw std::logic_error(where + ": no config key " + candidate.key);
  m.parameter = {.spec = spec, .column = spec->alias.empty() ? spec->key : spec->alias};
  m.parameter.prior.name = m.parameter.column;
  if (candidate.name == "cohesion") {
    m.parameter.prior.lo = 0;
    m.parameter.prior.hi = kCohesionPriorShareOfY * reduced_modulus(base);
  } else if (candidate.name == "capillary_cohesion") {
    m.parameter.prior.lo = 0, m.parameter.prior.hi = 0.1;  // water 0.072, oils 0.02-0.035 N/m
  } else if (candidate.name == "polydispersity") {
    m.parameter.prior.lo = 0, m.parameter.prior.hi = 0.4;
  } else {
    const auto range = default_prior(candidate.key);
    if (!range) throw std::logic_error(where + ": no prior for " + candidate.key);
    m.parameter.prior.lo = range->lo, m.parameter.prior.hi = range->hi;
  }
  // The base model's value: the base case's (a cohesion model the base did not run has
  // strength 0 in it).
  const config::ParamValue v = spec->get(base);
  m.base_value = std::get<double>(v);
  if (candidate.name == "cohesion" && base.cohesion_model != "sjkr") m.base_value = 0;
  if (candidate.name == "capillary_cohesion" && base.cohesion_model != "capillary") m.base_value = 0;
  if (!(m.base_value >= m.parameter.prior.lo && m.base_value <= m.parameter.prior.hi)) {
    throw InputError("--candidates", 0,
                     where + ": the base value " + candidate.key + " = " + config::format_value(m.base_value) +
                         " lies outside its prior range " + config::format_value(m.parameter.prior.lo) + " .. " +
                         config::format_value(m.parameter.prior.hi));
  }
  m.base_on_boundary = m.base_value == m.parameter.prior.lo || m.base_value == m.parameter.prior.hi;
  // The prior stops where the base case stops being a valid case (a diameter spread whose
  // smallest particles pass the lid's clearance): the largest valid value by bisection.
  auto valid = [&](double value) {
    shear::CaseParameters p = m.base;
    spec->set(p, value);
    try {
      shear::validate(p);
      return true;
    } catch (const std::exception&) {
      return false;
    }
  };
  for (double* end : {&m.parameter.prior.hi, &m.parameter.prior.lo}) {
    if (valid(*end)) continue;
    double good = m.base_value, bad = *end;
    if (!valid(good)) break;  // the base itself is refused where it runs
    for (int k = 0; k < 60; ++k) {
      const double mid = 0.5 * (good + bad);
      (valid(mid) ? good : bad) = mid;
    }
    *end = good;
    m.prior_note += where + ": the prior's " + (end == &m.parameter.prior.hi ? "upper" : "lower") +
                    " end is cut to " + config::format_value(good) + ", the last value the base case allows (" +
                    candidate.key + ")";
  }
  if (!(m.parameter.prior.hi > m.parameter.prior.lo)) {
    throw InputError("--candidates", 0, where + ": an empty prior range for this base case (" + candidate.key + ")");
  }
  return m;
}

}  // namespace cofsweep::calibrate
