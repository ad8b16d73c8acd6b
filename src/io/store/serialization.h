// Boost.Serialization of what crosses process boundaries: a case's parameters out to a
// worker, its result back to the master (MPI messages) and into the result journal.
// The parameters go through the config schema (every key, by name), so adding a
// parameter to the schema is all it takes to ship it; user meshes go as triangles.
#pragma once

#include <boost/serialization/split_free.hpp>
#include <boost/serialization/string.hpp>
#include <boost/serialization/vector.hpp>
#include <boost/serialization/version.hpp>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "config/schema.h"
#include "shear/protocol.h"
#include "store/archive.h"

namespace boost::serialization {

template <class Archive>
void serialize(Archive& ar, cofsweep::shear::PhaseSeries& s, unsigned /*version*/) {
  ar& s.time_s& s.displacement_m& s.shear_force_n& s.shear_stress_pa& s.contact_area_m2& s.normal_force_n& s
      .normal_stress_pa& s.lid_position_m& s.kinetic_energy_j& s.particle_count;
}

template <class Archive>
void serialize(Archive& ar, cofsweep::shear::PhaseTiming& t, unsigned /*version*/) {
  ar& t.steps& t.wall_s& t.particle_steps;
}

template <class Archive>
void serialize(Archive& ar, cofsweep::shear::YieldPoint& y, unsigned /*version*/) {
  ar& y.sigma_set_pa& y.sigma_pa& y.tau_pa& y.force_ratio& y.displacement_m& y.peak_passed;
}

template <class Archive>
void serialize(Archive& ar, cofsweep::shear::ParticlePacking& f, unsigned /*version*/) {
  ar& f.time_s& f.id& f.position_m& f.radius_m& f.velocity_m_s& f.angular_velocity_rad_s;
}

// Version 1 added the final packing, version 2 the drift's standard error; a journal
// record of an older version reads without them (the error then NaN: not known).
template <class Archive>
void serialize(Archive& ar, cofsweep::shear::CaseResult& r, unsigned version) {
  ar& r.settle& r.consolidation& r.shear& r.settle_timing& r.consolidation_timing& r.shear_timing;
  ar& r.n_particles& r.steps& r.wall_s& r.time_step_s& r.rayleigh_time_s& r.settled& r.consolidated;
  ar& r.failure& r.yield_points& r.failure_timing;
  ar& r.tau_peak_pa& r.tau_steady_pa& r.sigma_steady_pa& r.force_ratio_steady& r.lid_rise_m;
  ar& r.lid_force_jitter& r.steady& r.force_ratio_drift& r.lid_drift_dp& r.peak_at_end& r.inertial_number;
  if (version >= 1) ar& r.final_packing;
  if (version >= 2) {
    ar& r.force_ratio_drift_se;
  } else if constexpr (Archive::is_loading::value) {
    r.force_ratio_drift_se = std::numeric_limits<double>::quiet_NaN();
  }
}

// Version 1 added the drift's standard error (archive format 3), version 2 the text
// parameters (format 4).
template <class Archive>
void serialize(Archive& ar, cofsweep::store::CaseRow& r, unsigned version) {
  ar& r.case_id& r.status& r.parameters& r.n_particles& r.steps& r.tau_peak_pa& r.tau_steady_pa& r.sigma_steady_pa& r
      .force_ratio_steady& r.wall_s& r.message;
  ar& r.steady& r.force_ratio_drift& r.lid_drift_dp& r.inertial_number;
  if (version >= 1) {
    ar& r.force_ratio_drift_se;
  } else if constexpr (Archive::is_loading::value) {
    r.force_ratio_drift_se = std::numeric_limits<double>::quiet_NaN();
  }
  if (version >= 2) {
    ar& r.texts;
  } else if constexpr (Archive::is_loading::value) {
    r.texts.assign(r.parameters.size(), std::string());
  }
}

namespace detail {

// A triangle soup as a flat list of coordinates (9 per triangle).
inline std::vector<double> flatten(const std::optional<cofsweep::dem::TriangleSoup>& soup) {
  std::vector<double> v;
  if (!soup) return v;
  for (const auto& t : *soup)
    for (const auto& p : t) v.insert(v.end(), {p.x, p.y, p.z});
  return v;
}

inline std::optional<cofsweep::dem::TriangleSoup> unflatten(const std::vector<double>& v, bool present) {
  if (!present) return std::nullopt;
  cofsweep::dem::TriangleSoup soup(v.size() / 9);
  for (std::size_t t = 0; t < soup.size(); ++t)
    for (int k = 0; k < 3; ++k) soup[t][k] = {v[9 * t + 3 * k], v[9 * t + 3 * k + 1], v[9 * t + 3 * k + 2]};
  return soup;
}

}  // namespace detail

// CaseParameters: every schema value by key (unset inheriting values stay unset), then
// the meshes.
template <class Archive>
void save(Archive& ar, const cofsweep::shear::CaseParameters& p, unsigned /*version*/) {
  using namespace cofsweep::config;
  std::vector<std::string> keys, texts;
  std::vector<int> kinds;
  std::vector<double> reals;
  std::vector<std::int64_t> integers;
  std::vector<std::vector<double>> lists;
  for (const auto& spec : case_schema()) {
    if (spec.is_set && !spec.is_set(p)) continue;
    const ParamValue v = spec.get(p);
    keys.push_back(spec.key);
    kinds.push_back(static_cast<int>(v.index()));
    if (const auto* d = std::get_if<double>(&v))
      reals.push_back(*d);
    else if (const auto* i = std::get_if<std::int64_t>(&v))
      integers.push_back(*i);
    else if (const auto* b = std::get_if<bool>(&v))
      integers.push_back(*b);
    else if (const auto* l = std::get_if<std::vector<double>>(&v))
      lists.push_back(*l);
    else
      texts.push_back(std::get<std::string>(v));
  }
  ar& keys& kinds& reals& integers& texts& lists;
  for (const auto* soup : {&p.bottom_mesh, &p.top_mesh, &p.lid_mesh}) {
    const bool present = soup->has_value();
    std::vector<double> flat = detail::flatten(*soup);
    ar& present& flat;
  }
}

template <class Archive>
void load(Archive& ar, cofsweep::shear::CaseParameters& p, unsigned /*version*/) {
  using namespace cofsweep::config;
  std::vector<std::string> keys, texts;
  std::vector<int> kinds;
  std::vector<double> reals;
  std::vector<std::int64_t> integers;
  std::vector<std::vector<double>> lists;
  ar& keys& kinds& reals& integers& texts& lists;
  std::size_t r = 0, i = 0, t = 0, l = 0;
  for (std::size_t k = 0; k < keys.size(); ++k) {
    const ParamSpec* spec = find_param(keys[k]);
    ParamValue v;
    switch (kinds[k]) {
      case 0:
        v = reals.at(r++);
        break;
      case 1:
        v = integers.at(i++);
        break;
      case 2:
        v = integers.at(i++) != 0;
        break;
      case 4:
        v = lists.at(l++);
        break;
      default:
        v = texts.at(t++);
        break;
    }
    if (spec) spec->set(p, v);
  }
  for (auto* soup : {&p.bottom_mesh, &p.top_mesh, &p.lid_mesh}) {
    bool present = false;
    std::vector<double> flat;
    ar& present& flat;
    *soup = detail::unflatten(flat, present);
  }
}

}  // namespace boost::serialization

BOOST_SERIALIZATION_SPLIT_FREE(cofsweep::shear::CaseParameters)
BOOST_CLASS_VERSION(cofsweep::shear::CaseResult, 2)
BOOST_CLASS_VERSION(cofsweep::store::CaseRow, 2)
