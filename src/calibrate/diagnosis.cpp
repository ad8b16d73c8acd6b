#include "calibrate/diagnosis.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <stdexcept>

#include "common/input_error.h"
#include "config/schema.h"

namespace cofsweep::calibrate {

namespace {

fit::Options with_budget(fit::Options o, std::size_t budget) {
  o.max_simulations = budget;
  return o;
}

std::size_t base_budget(const fit::Options& o) { return o.max_simulations > 0 ? o.max_simulations : 20; }

std::string number(double v, const char* fmt = "%.4g") {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, v);
  return buf;
}

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') out += '\\', out += c;
    else if (c == '\n') out += "\\n";
    else if (static_cast<unsigned char>(c) < 0x20) out += ' ';
    else out += c;
  }
  return out + "\"";
}

std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";
  return number(v, "%.6g");
}

}  // namespace

DiagnosisSource::DiagnosisSource(const shear::CaseParameters& base, std::vector<CandidateModel> candidates,
                                 const std::vector<observe::LevelTarget>& levels, FitObjective objective,
                                 const fit::Options& options, std::size_t candidate_budget, BedFeatures bed)
    : models_(std::move(candidates)) {
  base_ = std::make_unique<FitSource>(base, parse_fitted_parameters({"mu"}), levels, objective,
                                      with_budget(options, base_budget(options)), "base", bed);
  const std::size_t budget = base_budget(options) + candidate_budget;
  for (const CandidateModel& m : models_) {
    std::vector<FittedParameter> parameters = parse_fitted_parameters({"mu"});
    parameters.push_back(m.parameter);
    fits_.push_back(std::make_unique<FitSource>(m.base, std::move(parameters), levels, objective,
                                                with_budget(options, budget), m.candidate->name, bed));
  }
}

void DiagnosisSource::share_base_points() {
  if (shared_) return;
  shared_ = true;
  for (std::size_t k = 0; k < models_.size(); ++k) {
    const CandidateModel& m = models_[k];
    // The wall's friction is the particles' unless the base sets it: there the base fit's
    // points lie on the diagonal mu_wall = mu.
    const config::ParamSpec& spec = *m.parameter.spec;
    const bool follows_mu = spec.key == "wall.sliding_friction" && spec.is_set && !spec.is_set(m.base);
    for (const auto& t : base_->told()) {
      const double extension = follows_mu ? t.theta[0] : m.base_value;
      fits_[k]->add_point({t.theta[0], extension}, t.features);
    }
  }
}

FitSource& DiagnosisSource::owner(std::size_t case_index) {
  const auto it = owner_.find(case_index);
  if (it == owner_.end()) throw std::logic_error("diagnosis: a case that no model made");
  return it->second == 0 ? *base_ : *fits_[it->second - 1];
}

std::vector<config::SweepCase> DiagnosisSource::more_cases(std::size_t first_index, std::size_t idle_workers) {
  std::vector<config::SweepCase> out;
  if (!base_->finished()) {
    out = base_->more_cases(first_index, idle_workers);
    for (const auto& c : out) owner_[c.index] = 0;
    return out;
  }
  share_base_points();
  // One candidate at a time, in the catalogue's order: each is then asked as a fit is,
  // and what it proposes depends on the arrival of its own results only, not on the other
  // candidates'. (As in a fit, a proposal made while some results are still in flight
  // depends on which came back first: the design, not the posterior for a given set of
  // results, follows the timing; docs/diagnosis.md.)
  for (std::size_t k = 0; k < fits_.size(); ++k) {
    if (fits_[k]->finished()) continue;
    out = fits_[k]->more_cases(first_index, idle_workers);
    for (const auto& c : out) owner_[c.index] = k + 1;
    return out;
  }
  return out;
}

void DiagnosisSource::on_done(const config::SweepCase& c, const shear::CaseResult& result) {
  owner(c.index).on_done(c, result);
}

void DiagnosisSource::on_failed(const config::SweepCase& c, const std::string& message) {
  owner(c.index).on_failed(c, message);
}

bool DiagnosisSource::finished() const {
  if (!base_->finished()) return false;
  return std::all_of(fits_.begin(), fits_.end(), [](const auto& f) { return f->finished(); });
}

void DiagnosisSource::replay(const store::ArchiveReader& archive) {
  base_->replay(archive);
  if (base_->finished()) share_base_points();
  for (auto& f : fits_) f->replay(archive);
}

std::vector<std::vector<std::size_t>> held_out_folds(const std::vector<observe::LevelTarget>& levels,
                                                     FitObjective objective, BedFeatures bed) {
  std::vector<std::vector<std::size_t>> folds;
  std::size_t at = 0;
  std::vector<std::vector<std::size_t>> per_level;
  for (const auto& l : levels) {
    std::size_t n = 1;
    if (objective == FitObjective::Peak) n = 2;
    if (objective == FitObjective::YieldLocus) n = 1 + l.failure_ratio.size();
    if (objective == FitObjective::Curve) n = l.curve_ratio.size();
    if (objective != FitObjective::Curve) n += (bed.dilation ? 1 : 0) + (bed.bulk_density ? 1 : 0);
    std::vector<std::size_t> f(n);
    std::iota(f.begin(), f.end(), at);
    at += n;
    per_level.push_back(std::move(f));
  }
  if (per_level.size() >= 2) return per_level;
  if (per_level.size() == 1 && objective == FitObjective::YieldLocus) {
    for (std::size_t k = 1; k <= levels[0].failure_ratio.size(); ++k) folds.push_back({per_level[0][k]});
  }
  return folds;
}

ModelScore score_model(const std::string& model, const FitSource& source,
                       const std::vector<std::vector<std::size_t>>& folds) {
  const fit::Calibration& cal = source.calibration();
  const fit::Result r = cal.result();
  if (r.parameters.empty()) throw std::runtime_error("the " + model + " model has no fit (too few simulations)");
  const FitRecord rec = make_fit_record(source, r, {});
  ModelScore s{.model = model, .parameters = rec.parameters, .n_simulations = r.n_simulations};
  const fit::Evidence e = cal.evidence();
  s.log_evidence = e.log_evidence;
  s.bic = e.bic();
  s.misfit = cal.misfit();
  const std::size_t k = rec.features();
  auto sigma = [&](std::size_t f) { return f < rec.feature_normal_stress_pa.size() ? rec.feature_normal_stress_pa[f] : 1.0; };
  // The errors in Pa are over the stress features (tau = ratio x sigma); the bed's
  // features (dilation, density) have no normal stress and count in the scores only.
  double train = 0;  // at the likelihood's largest cell, as the misfit
  std::size_t stresses = 0;
  for (std::size_t f = 0; f < k; ++f) {
    if (!std::isfinite(sigma(f))) continue;
    const double d = s.misfit.residual[f] * sigma(f);
    train += d * d;
    ++stresses;
  }
  s.training_error_pa = std::sqrt(train / static_cast<double>(std::max<std::size_t>(1, stresses)));
  double squared = 0, predictive = 0;
  std::size_t held = 0;
  for (const auto& fold : folds) {
    const fit::Prediction p = cal.predict_held_out(fold);
    s.fold_log_density.push_back(p.log_density);
    s.score += p.log_density;
    for (std::size_t i = 0; i < fold.size(); ++i) {
      if (!std::isfinite(sigma(fold[i]))) continue;
      const double d = (p.measured[i] - p.mean[i]) * sigma(fold[i]);
      squared += d * d;
      predictive += p.sd[i] * sigma(fold[i]) * p.sd[i] * sigma(fold[i]);
      ++held;
    }
  }
  if (held > 0) {
    s.held_out_error_pa = std::sqrt(squared / static_cast<double>(held));
    // The standard error of an RMS of n errors of sd s is about s / sqrt(2 n); s the
    // predictive sd (measurement, seed scatter from the replicas, surrogate).
    s.held_out_error_se_pa = std::sqrt(predictive / static_cast<double>(held)) / std::sqrt(2.0 * static_cast<double>(held));
  }
  return s;
}

Diagnosis decide(ModelScore base, std::vector<ModelScore> candidates, const std::vector<CandidateModel>& models,
                 double threshold, double misfit_alpha) {
  Diagnosis d{.threshold = threshold, .base = std::move(base)};
  std::sort(candidates.begin(), candidates.end(), [](const ModelScore& a, const ModelScore& b) { return a.score > b.score; });
  d.ranked = std::move(candidates);
  auto explains = [&](const ModelScore& c) {
    return c.score - d.base.score > threshold && c.log_evidence > d.base.log_evidence;
  };
  auto model_of = [&](const std::string& name) -> const Candidate* {
    for (const auto& m : models) {
      if (m.candidate->name == name) return m.candidate;
    }
    return nullptr;
  };
  for (std::size_t k = 0; k < d.ranked.size(); ++k) {
    if (!explains(d.ranked[k])) continue;
    d.chosen_index = static_cast<int>(k);
    break;
  }
  if (d.chosen_index < 0) {
    d.cause = d.base.misfit.p_value >= misfit_alpha ? "none" : "unexplained";
  } else {
    const ModelScore& best = d.ranked[static_cast<std::size_t>(d.chosen_index)];
    d.cause = best.model;
    for (std::size_t k = static_cast<std::size_t>(d.chosen_index) + 1; k < d.ranked.size(); ++k) {
      const ModelScore& other = d.ranked[k];
      if (!explains(other)) continue;
      // The fold differences' spread: the score difference's standard error.
      double mean = 0, var = 0;
      const std::size_t n = std::min(best.fold_log_density.size(), other.fold_log_density.size());
      for (std::size_t f = 0; f < n; ++f) mean += best.fold_log_density[f] - other.fold_log_density[f];
      mean /= std::max<std::size_t>(1, n);
      for (std::size_t f = 0; f < n; ++f) {
        const double x = best.fold_log_density[f] - other.fold_log_density[f] - mean;
        var += x * x;
      }
      const double se = n > 1 ? std::sqrt(var / static_cast<double>(n - 1) * static_cast<double>(n)) : 0.0;
      if (best.score - other.score <= std::max(1.0, se)) {
        d.identifiable = false;
        d.confused_with = other.model;
        const Candidate* a = model_of(best.model);
        const Candidate* b = model_of(other.model);
        d.separating_test = (a ? a->separating_measurement : best.model) + " (for " + best.model + ") against " +
                            (b ? b->separating_measurement : other.model) + " (for " + other.model + ")";
        break;
      }
    }
  }
  const double chosen_error = d.chosen().held_out_error_pa;
  d.gain = chosen_error > 0 ? d.base.held_out_error_pa / chosen_error : 1.0;
  return d;
}

namespace {

std::string parameters_json(const std::vector<FitRecord::Parameter>& parameters) {
  std::string out = "{";
  for (std::size_t k = 0; k < parameters.size(); ++k) {
    const auto& p = parameters[k];
    out += (k ? ", " : "") + json_string(p.name) + ": {\"estimate\": " + json_number(p.estimate) +
           ", \"ci_low\": " + json_number(p.ci_low) + ", \"ci_high\": " + json_number(p.ci_high) +
           ", \"identifiable\": " + (p.identifiable ? "true" : "false") + "}";
  }
  return out + "}";
}

std::string model_json(const ModelScore& s, const std::string& indent) {
  return "{\n" + indent + "  \"model\": " + json_string(s.model) + ",\n" + indent +
         "  \"parameters\": " + parameters_json(s.parameters) + ",\n" + indent +
         "  \"training_error_pa\": " + json_number(s.training_error_pa) + ",\n" + indent +
         "  \"held_out_error_pa\": " + json_number(s.held_out_error_pa) + ",\n" + indent +
         "  \"held_out_error_se_pa\": " + json_number(s.held_out_error_se_pa) + ",\n" + indent +
         "  \"misfit\": {\"statistic\": " + json_number(s.misfit.statistic) + ", \"dof\": " + json_number(s.misfit.dof) +
         ", \"p_value\": " + json_number(s.misfit.p_value) + "},\n" + indent +
         "  \"score\": " + json_number(s.score) + ",\n" + indent + "  \"log_evidence\": " + json_number(s.log_evidence) +
         ",\n" + indent + "  \"n_simulations\": " + std::to_string(s.n_simulations) + "\n" + indent + "}";
}

}  // namespace

std::string diagnosis_json(const Diagnosis& d, std::size_t n_simulations, const std::string& corrections_note) {
  std::string out = "{\n";
  out += "  \"cause\": " + json_string(d.cause) + ",\n";
  out += "  \"causes\": [" + (d.chosen_index >= 0 ? json_string(d.cause) : std::string()) + "],\n";
  out += "  \"identifiable\": " + std::string(d.identifiable ? "true" : "false") + ",\n";
  out += "  \"separating_test\": " + (d.separating_test.empty() ? std::string("null") : json_string(d.separating_test)) + ",\n";
  out += "  \"threshold\": " + json_number(d.threshold) + ",\n";
  out += "  \"candidates\": [";
  for (std::size_t k = 0; k < d.ranked.size(); ++k) {
    const ModelScore& c = d.ranked[k];
    double se = 0;  // of the score: the folds' spread
    const std::size_t n = c.fold_log_density.size();
    if (n > 1) {
      const double mean = c.score / static_cast<double>(n);
      for (const double x : c.fold_log_density) se += (x - mean) * (x - mean);
      se = std::sqrt(se / static_cast<double>(n - 1) * static_cast<double>(n));
    }
    out += std::string(k ? "," : "") + "\n    {\"cause\": " + json_string(c.model) +
           ", \"parameters\": " + parameters_json(c.parameters) + ", \"score\": " + json_number(c.score) +
           ", \"score_se\": " + json_number(se) + ", \"held_out_error_pa\": " + json_number(c.held_out_error_pa) +
           ", \"n_simulations\": " + std::to_string(c.n_simulations) + "}";
  }
  out += "\n  ],\n";
  out += "  \"base\": " + model_json(d.base, "  ") + ",\n";
  out += "  \"chosen\": " + model_json(d.chosen(), "  ") + ",\n";
  out += "  \"corrections\": " + json_string(corrections_note) + ",\n";
  out += "  \"gain\": " + json_number(d.gain) + ",\n";
  out += "  \"n_simulations\": " + std::to_string(n_simulations) + "\n}\n";
  return out;
}

std::string diagnosis_line(const Diagnosis& d, std::size_t n_simulations) {
  std::string line = "cause: " + d.cause;
  if (d.chosen_index >= 0) {
    const ModelScore& c = d.chosen();
    std::string what;
    for (std::size_t k = 1; k < c.parameters.size(); ++k) {
      const auto& p = c.parameters[k];
      what += (what.empty() ? "" : ", ") + p.name + " = " + number(p.estimate, "%.3g") + " [" +
              number(p.ci_low, "%.3g") + ", " + number(p.ci_high, "%.3g") + "]";
    }
    line += " (" + what + ")";
    if (!d.identifiable) line += ", not identifiable from " + d.confused_with;
  }
  line += "; held-out error " + number(d.base.held_out_error_pa, "%.0f") + " Pa";
  if (d.chosen_index >= 0) line += " -> " + number(d.chosen().held_out_error_pa, "%.0f") + " Pa";
  return line + "; " + std::to_string(n_simulations) + " simulations";
}

}  // namespace cofsweep::calibrate
