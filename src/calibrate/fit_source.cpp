#include "calibrate/fit_source.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>

#include "common/input_error.h"
#include "config/sweep_config.h"
#include "store/archive.h"

namespace cofsweep::calibrate {

FitSource::FitSource(shear::CaseParameters base, std::vector<FittedParameter> parameters,
                     std::vector<observe::LevelTarget> levels, FitObjective objective, const fit::Options& options,
                     std::string model, BedFeatures bed)
    : base_(std::move(base)),
      parameters_(std::move(parameters)),
      levels_(std::move(levels)),
      objective_(objective),
      model_(std::move(model)),
      bed_(bed),
      measured_([&] {
        fit::Measured m;
        for (std::size_t l = 0; l < levels_.size(); ++l) {
          const auto& t = levels_[l];
          if (objective_ == FitObjective::Curve) {
            for (std::size_t k = 0; k < t.curve_ratio.size(); ++k) {
              m.value.push_back(t.curve_ratio[k]);
              m.variance.push_back(t.curve_ratio_variance[k]);
              char bin[64];
              std::snprintf(bin, sizeof bin, " curve %.3g-%.3g mm", 1e3 * t.curve_edges_m[k],
                            1e3 * t.curve_edges_m[k + 1]);
              feature_names_.push_back("test " + t.test + bin);
            }
            continue;
          }
          m.value.push_back(t.preshear_ratio);
          m.variance.push_back(t.preshear_ratio_variance);
          feature_names_.push_back("test " + t.test + " preshear");
          if (objective_ == FitObjective::Peak) {
            m.value.push_back(t.preshear_peak_ratio);
            m.variance.push_back(t.preshear_peak_variance);
            feature_names_.push_back("test " + t.test + " preshear peak");
          }
          if (objective_ == FitObjective::YieldLocus) {
            for (std::size_t k = 0; k < t.failure_ratio.size(); ++k) {
              m.value.push_back(t.failure_ratio[k]);
              m.variance.push_back(t.failure_ratio_variance[k]);
              char at[64];
              std::snprintf(at, sizeof at, " failure at %.1f Pa", t.failure_sigma_pa[k]);
              feature_names_.push_back("test " + t.test + at);
            }
          }
          if (bed_.dilation) {
            if (!std::isfinite(t.dilation_m)) throw InputError(t.test, 0, "test " + t.test + " has no lid heights");
            m.value.push_back(t.dilation_m);
            m.variance.push_back(t.dilation_variance);
            feature_names_.push_back("test " + t.test + " dilation");
          }
          if (bed_.bulk_density) {
            if (!std::isfinite(t.bulk_density_kg_m3)) throw InputError(t.test, 0, "test " + t.test + " has no bulk density");
            m.value.push_back(t.bulk_density_kg_m3);
            m.variance.push_back(t.bulk_density_variance);
            feature_names_.push_back("test " + t.test + " bulk density");
          }
        }
        return m;
      }()),
      calibration_(
          [&] {
            std::vector<fit::Parameter> priors;
            for (const auto& p : parameters_) priors.push_back(p.prior);
            return priors;
          }(),
          measured_, options) {}

shear::CaseParameters FitSource::case_parameters(const std::vector<double>& theta, std::size_t level,
                                                 std::uint64_t seed) const {
  shear::CaseParameters p = base_;
  for (std::size_t k = 0; k < parameters_.size(); ++k) parameters_[k].spec->set(p, theta[k]);
  p.sigma_pre_pa = levels_[level].sigma_pre_pa;
  p.failure_normal_stresses_pa.clear();
  if (objective_ == FitObjective::YieldLocus) p.failure_normal_stresses_pa = levels_[level].failure_sigma_pa;
  // The whole curve: sheared as far as the measured one, binned as it is.
  if (objective_ == FitObjective::Curve) p.shear_displacement_m = levels_[level].curve_edges_m.back() / (1 + 1e-9);
  p.seed = seed;
  p.label = model_;
  return p;
}

std::vector<config::SweepCase> FitSource::more_cases(std::size_t first_index, std::size_t idle_workers) {
  const std::size_t per_point = levels_.size();
  const std::size_t wanted = std::max<std::size_t>(1, (idle_workers + per_point - 1) / per_point);
  std::vector<config::SweepCase> cases;
  for (const auto& theta : calibration_.propose(wanted)) {
    const std::size_t point = points_.size();
    points_.push_back(
        {.theta = theta, .level_features = std::vector<std::vector<double>>(per_point), .missing = per_point});
    for (auto& c : point_cases(point, first_index + cases.size())) cases.push_back(std::move(c));
  }
  return cases;
}

std::vector<config::SweepCase> FitSource::point_cases(std::size_t point, std::size_t first_index) {
  std::vector<config::SweepCase> cases;
  const Point& p = points_[point];
  for (std::size_t level = 0; level < levels_.size(); ++level) {
    if (!p.level_features[level].empty()) continue;
    config::SweepCase c;
    c.index = first_index + cases.size();
    c.case_id = config::case_id(c.index);
    c.parameters = case_parameters(p.theta, level, base_.seed + point);
    shear::validate(c.parameters);
    case_point_[c.index] = {point, level};
    cases.push_back(std::move(c));
  }
  return cases;
}

std::vector<config::SweepCase> FitSource::cases_at(std::size_t point, const std::vector<double>& theta,
                                                   std::size_t first_index) {
  if (theta.size() != parameters_.size()) throw std::invalid_argument("cases_at: one value per fitted parameter");
  while (points_.size() <= point) points_.push_back({.abandoned = true, .extra = true});
  Point& p = points_[point];
  if (p.missing == 0 && !p.abandoned) return {};  // done
  if (p.abandoned) {
    p = {.theta = theta,
         .level_features = std::vector<std::vector<double>>(levels_.size()),
         .missing = levels_.size(),
         .extra = true};
  }
  return point_cases(point, first_index);
}

std::vector<double> FitSource::point_features(std::size_t point) const {
  if (point >= points_.size() || points_[point].abandoned || points_[point].missing > 0) return {};
  std::vector<double> all;
  for (const auto& f : points_[point].level_features) all.insert(all.end(), f.begin(), f.end());
  return all;
}

std::vector<double> FitSource::point_theta(std::size_t point) const {
  return point < points_.size() ? points_[point].theta : std::vector<double>{};
}

std::vector<double> FitSource::level_features(std::size_t level, const CaseOutcome& outcome) const {
  const auto& failure_ratios = outcome.failure_ratios;
  if (objective_ == FitObjective::Curve) {
    std::vector<double> bins = observe::binned_ratios(outcome.displacement_m, outcome.shear_force_n,
                                                      outcome.normal_force_n, levels_[level].curve_edges_m);
    for (const double b : bins) {
      if (!std::isfinite(b)) throw std::runtime_error("a fit case has no shear sample in a bin of the measured curve");
    }
    return bins;
  }
  std::vector<double> f{outcome.steady_ratio};
  if (objective_ == FitObjective::Peak) f.push_back(observe::peak_ratio(outcome.shear_force_n, outcome.normal_force_n));
  if (objective_ == FitObjective::YieldLocus) {
    if (failure_ratios.size() != levels_[level].failure_ratio.size()) {
      throw std::runtime_error("a fit case has " + std::to_string(failure_ratios.size()) +
                               " shear-to-failure points, its level " +
                               std::to_string(levels_[level].failure_ratio.size()));
    }
    f.insert(f.end(), failure_ratios.begin(), failure_ratios.end());
  }
  if (bed_.dilation) f.push_back(outcome.dilation_m);
  if (bed_.bulk_density) f.push_back(outcome.bulk_density_kg_m3);
  return f;
}

double FitSource::bulk_density(std::span<const double> consolidation_lid_m, std::span<const double> radii,
                               std::uint64_t n_particles) const {
  if (consolidation_lid_m.empty()) throw std::runtime_error("a fit case has no consolidation series");
  double volume = 0;
  for (const double r : radii) volume += r * r * r;
  if (radii.empty()) volume = static_cast<double>(n_particles) * std::pow(0.5 * base_.particle_diameter_m, 3);
  volume *= 4.0 / 3.0 * std::numbers::pi;
  const double r_cell = base_.cell.radius_m();
  return base_.particle_density_kg_m3 * volume / (std::numbers::pi * r_cell * r_cell * consolidation_lid_m.back());
}

void FitSource::level_done(std::size_t point, std::size_t level, std::vector<double> features) {
  Point& p = points_[point];
  if (p.abandoned || !p.level_features[level].empty()) return;
  p.level_features[level] = std::move(features);
  if (--p.missing > 0) return;
  fit::Features all;
  for (const auto& f : p.level_features) all.value.insert(all.value.end(), f.begin(), f.end());
  calibration_.tell(p.theta, all);
  told_.push_back({p.theta, all.value});
}

void FitSource::on_done(const config::SweepCase& c, const shear::CaseResult& result) {
  const auto it = case_point_.find(c.index);
  if (it == case_point_.end()) return;
  const auto [point, level] = it->second;
  CaseOutcome outcome{.steady_ratio = result.force_ratio_steady,
                      .displacement_m = result.shear.displacement_m,
                      .shear_force_n = result.shear.shear_force_n,
                      .normal_force_n = result.shear.normal_force_n};
  for (const auto& y : result.yield_points) outcome.failure_ratios.push_back(y.force_ratio);
  if (bed_.dilation) {
    const auto& lid = result.shear.lid_position_m;
    if (lid.empty()) throw std::runtime_error("a fit case has no lid positions");
    outcome.dilation_m = lid.back() - lid.front();
  }
  if (bed_.bulk_density)
    outcome.bulk_density_kg_m3 =
        bulk_density(result.consolidation.lid_position_m, result.final_packing.radius_m, result.n_particles);
  level_done(point, level, level_features(level, outcome));
}

void FitSource::on_failed(const config::SweepCase& c, const std::string& /*message*/) {
  const auto it = case_point_.find(c.index);
  if (it == case_point_.end()) return;
  Point& p = points_[it->second.first];
  if (p.abandoned || p.missing == 0) return;
  p.abandoned = true;
  if (!p.extra) calibration_.abandon(p.theta);
}

void FitSource::add_point(const std::vector<double>& theta, const std::vector<double>& features) {
  calibration_.tell(theta, {features});
  told_.push_back({theta, features});
}

bool FitSource::finished() const { return calibration_.done() && calibration_.in_flight() == 0; }

void FitSource::replay(const store::ArchiveReader& archive) {
  const auto& columns = archive.layout().parameter_columns;
  auto column_of = [&](const std::string& name) {
    const auto it = std::find(columns.begin(), columns.end(), name);
    if (it == columns.end())
      throw InputError(archive.path(), 0, "the archive has no column '" + name + "': not this fit's");
    return static_cast<std::size_t>(it - columns.begin());
  };
  std::vector<std::size_t> theta_columns;
  for (const auto& p : parameters_) theta_columns.push_back(column_of(p.column));
  const std::size_t seed_column = column_of("seed"), sigma_column = column_of("sigma_pre_pa");
  const auto label = std::find(columns.begin(), columns.end(), "label");
  const std::size_t label_column = static_cast<std::size_t>(label - columns.begin());
  if (!model_.empty() && label == columns.end())
    throw InputError(archive.path(), 0, "the archive has no column 'label': not a diagnosis' archive");
  for (const auto& row : archive.rows()) {
    if (row.status != store::CaseStatus::Done) continue;
    const std::string row_model = label_column < row.texts.size() ? row.texts[label_column] : "";
    if (row_model != model_) continue;  // another candidate model's case
    const double seed = row.parameters[seed_column];
    std::size_t level = levels_.size();
    for (std::size_t l = 0; l < levels_.size(); ++l) {
      if (row.parameters[sigma_column] == levels_[l].sigma_pre_pa) level = l;
    }
    if (level == levels_.size() || seed < static_cast<double>(base_.seed)) continue;  // not a case of this fit
    // Point k ran with seed base + k (more_cases); earlier points not seen stay abandoned.
    const auto point = static_cast<std::size_t>(seed - static_cast<double>(base_.seed));
    while (points_.size() <= point) points_.push_back({.abandoned = true, .extra = true});
    if (points_[point].abandoned && points_[point].level_features.empty()) {
      std::vector<double> theta;
      for (const std::size_t c : theta_columns) theta.push_back(row.parameters[c]);
      // Told as extra data: the calibration of this run never proposed it.
      points_[point] = {.theta = theta,
                        .level_features = std::vector<std::vector<double>>(levels_.size()),
                        .missing = levels_.size(),
                        .extra = true};
    }
    CaseOutcome outcome{.steady_ratio = row.force_ratio_steady};
    store::SeriesData shear;
    if (objective_ == FitObjective::Peak || objective_ == FitObjective::Curve) {
      shear = archive.read_series(row.case_id, "shear");
      const auto* x = shear.find("displacement_m");
      const auto* fs = shear.find("shear_force_n");
      const auto* fn = shear.find("normal_force_n");
      if (!x || !fs || !fn) throw InputError(archive.path(), 0, "case " + row.case_id + " has no shear forces");
      outcome.displacement_m = *x, outcome.shear_force_n = *fs, outcome.normal_force_n = *fn;
    }
    for (const auto& y : archive.read_yield_points(row.case_id)) outcome.failure_ratios.push_back(y.force_ratio);
    if (bed_.dilation) {
      const store::SeriesData s = archive.read_series(row.case_id, "shear");
      const auto* lid = s.find("lid_position_m");
      if (!lid || lid->empty()) throw InputError(archive.path(), 0, "case " + row.case_id + " has no lid positions");
      outcome.dilation_m = lid->back() - lid->front();
    }
    if (bed_.bulk_density) {
      const store::SeriesData s = archive.read_series(row.case_id, "consolidation");
      const auto* lid = s.find("lid_position_m");
      if (!lid) throw InputError(archive.path(), 0, "case " + row.case_id + " has no consolidation series");
      const auto packing = archive.read_final_packing(row.case_id);
      outcome.bulk_density_kg_m3 = bulk_density(*lid, packing ? std::span<const double>(packing->radius_m)
                                                              : std::span<const double>(),
                                                static_cast<std::uint64_t>(row.n_particles));
    }
    level_done(point, level, level_features(level, outcome));
  }
}

}  // namespace cofsweep::calibrate
