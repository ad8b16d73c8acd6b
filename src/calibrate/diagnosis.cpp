#include "calibrate/diagnosis.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "common/input_error.h"
#include "config/schema.h"
#include "fit/distributions.h"
#include "observe/shear_curve.h"
#include "shear/case_result.h"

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

double screen_improvement(const std::vector<double>& z, const std::vector<double>& d, const std::vector<double>& g,
                          bool one_sided, double mu_lo, double mu_hi) {
  if (z.size() != d.size() || z.size() != g.size()) throw std::invalid_argument("screen_improvement: sizes differ");
  auto dot = [](const std::vector<double>& a, const std::vector<double>& b) {
    return std::inner_product(a.begin(), a.end(), b.begin(), 0.0);
  };
  const double dd = dot(d, d), gg = dot(g, g), dg = dot(d, g), zd = dot(z, d), zg = dot(z, g), zz = dot(z, z);
  // |z - a d - b g|^2 for a step a along d and b along mu's direction g, both bounded:
  // a >= 0 when one-sided, b in [mu_lo, mu_hi]. A convex quadratic in two variables: its
  // minimum is the free one if feasible, else on an edge (one variable at its bound, the
  // other's optimum clamped); every candidate is evaluated and the least kept.
  auto rest = [&](double a, double b) { return zz - 2 * a * zd - 2 * b * zg + a * a * dd + 2 * a * b * dg + b * b * gg; };
  const double a_lo = one_sided ? 0.0 : -std::numeric_limits<double>::infinity();
  auto clamp_b = [&](double b) { return std::clamp(b, mu_lo, mu_hi); };
  auto clamp_a = [&](double a) { return std::max(a, a_lo); };
  // What mu alone achieves (a = 0) is the base fit's: the drop is counted from there, and
  // it is the first candidate of the least.
  const double mu_alone = gg > 0 ? rest(0, clamp_b(zg / gg)) : zz;
  double best = mu_alone;
  auto consider = [&](double a, double b) {
    if (std::isfinite(a) && std::isfinite(b) && a >= a_lo && b >= mu_lo && b <= mu_hi) best = std::min(best, rest(a, b));
  };
  const double det = dd * gg - dg * dg;
  if (det > 1e-12 * dd * gg) consider((zd * gg - zg * dg) / det, (zg * dd - zd * dg) / det);
  // Edges: b at a bound, or b = 0, with a's optimum there.
  for (const double b : {mu_lo, mu_hi}) {
    if (std::isfinite(b) && dd > 0) consider(clamp_a((zd - b * dg) / dd), b);
  }
  if (dd > 0) consider(clamp_a(zd / dd), 0.0);
  return std::max(0.0, mu_alone - best);
}

DiagnosisSource::DiagnosisSource(const shear::CaseParameters& base, std::vector<CandidateModel> candidates,
                                 const std::vector<observe::LevelTarget>& levels, FitObjective objective,
                                 const fit::Options& options, std::size_t candidate_budget, BedFeatures bed,
                                 ScreenOptions screen, SelectionOptions selection)
    : base_case_(base),
      levels_(levels),
      objective_(objective),
      options_(options),
      candidate_budget_(candidate_budget),
      bed_(bed),
      models_(std::move(candidates)),
      screen_(screen),
      screening_(models_.size()),
      selection_(std::move(selection)) {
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

namespace {

// The wall's friction is the particles' unless the base sets it: there the base fit's
// points lie on the diagonal mu_wall = mu.
bool follows_mu(const CandidateModel& m) {
  const config::ParamSpec& spec = *m.parameter.spec;
  return spec.key == "wall.sliding_friction" && spec.is_set && !spec.is_set(m.base);
}

}  // namespace

void DiagnosisSource::share_base_points() {
  if (shared_) return;
  shared_ = true;
  shared_at_.assign(models_.size(), 0);
  for (std::size_t k = 0; k < models_.size(); ++k) {
    const CandidateModel& m = models_[k];
    const bool on_diagonal = follows_mu(m);
    shared_at_[k] = fits_[k]->told().size();
    for (const auto& t : base_->told()) {
      const double extension = on_diagonal ? t.theta[0] : m.base_value;
      fits_[k]->add_point({t.theta[0], extension}, t.features);
    }
  }
}


namespace {

fit::SurrogateValue base_surrogate(const fit::Calibration& cal, double mu) {
  const std::vector<double> theta{mu};
  return cal.surrogate(theta);
}

}  // namespace

void DiagnosisSource::start_screening() {
  screen_started_ = true;
  if (base_->calibration().result().parameters.empty()) {  // no base fit to screen against: fit every candidate
    screened_ = true;
    return;
  }
  const fit::Evidence e = base_->calibration().evidence();
  const double mu = e.theta_max.at(0);
  for (std::size_t k = 0; k < models_.size(); ++k) {
    const CandidateModel& m = models_[k];
    const double base_value = follows_mu(m) ? mu : m.base_value;
    const double lo = m.parameter.prior.lo, hi = m.parameter.prior.hi;
    // To the farther end of the prior: the strongest effect the prior allows. Its
    // direction is what the screening compares, and effects with a threshold (a liquid
    // bridge's strength against the contact forces) can do nothing half way: in the panel
    // a capillary step to gamma = 0.05 N/m moved no feature beyond its noise where the
    // truth's 0.089 moved the ratios by 3 noise sd.
    Screening& sc = screening_[k];
    sc.step_value = hi - base_value >= base_value - lo ? hi : lo;
    sc.theta = {mu, sc.step_value};
  }
}

void DiagnosisSource::decide_screening() {
  screened_ = true;
  const fit::Calibration& cal = base_->calibration();
  const fit::Misfit misfit = cal.misfit();
  const std::vector<double> seed_sd = cal.result().seed_scatter_sd;
  const fit::Parameter prior = base_->parameters().front().prior;
  const std::size_t n = misfit.sd.size();
  std::vector<double> z(n);
  for (std::size_t f = 0; f < n; ++f) z[f] = misfit.residual[f] / misfit.sd[f];
  for (std::size_t k = 0; k < models_.size(); ++k) {
    Screening& sc = screening_[k];
    std::vector<double> d = z, g = z, noise = z;  // sized as z; sums from zero below
    std::fill(d.begin(), d.end(), 0.0);
    std::fill(g.begin(), g.end(), 0.0);
    std::fill(noise.begin(), noise.end(), 0.0);
    sc.replicas = 0;
    for (std::size_t j = sc.first_point; j < sc.first_point + screen_.replicas; ++j) {
      const std::vector<double> f = fits_[k]->point_features(j);
      if (f.size() != n) continue;
      const std::vector<double> theta = fits_[k]->point_theta(j);
      const fit::SurrogateValue at = base_surrogate(cal, theta.front());
      // mu's own direction at the step's mu, over 5 % of its range, inside the range.
      const double h = 0.05 * (prior.hi - prior.lo);
      const double a = std::max(prior.lo, theta.front() - h), b = std::min(prior.hi, theta.front() + h);
      const fit::SurrogateValue lo = base_surrogate(cal, a), hi = base_surrogate(cal, b);
      for (std::size_t i = 0; i < n; ++i) {
        d[i] += (f[i] - at.mean[i]) / misfit.sd[i];
        g[i] += (hi.mean[i] - lo.mean[i]) / (b - a) / misfit.sd[i];
        noise[i] += at.sd[i] * at.sd[i] / (misfit.sd[i] * misfit.sd[i]);
      }
      ++sc.replicas;
    }
    if (sc.replicas == 0) continue;  // not screened: fitted
    const auto r = static_cast<double>(sc.replicas);
    // The shift's own noise, per feature in the same units: the seed scatter of the mean of
    // the replicas and the base surrogate's sd.
    for (std::size_t i = 0; i < n; ++i) {
      d[i] /= r;
      const double seed = i < seed_sd.size() ? seed_sd[i] / misfit.sd[i] : 0.0;
      noise[i] = std::sqrt(noise[i] / r + seed * seed / r);
    }
    // mu may move only within its prior: a base fit at the prior's bound cannot absorb a
    // shift along its own direction beyond it.
    const double b_lo = prior.lo - sc.theta[0], b_hi = prior.hi - sc.theta[0];
    sc.shift_z = d;
    sc.improvement = screen_improvement(z, d, g, models_[k].base_on_boundary, b_lo, b_hi);
    sc.shift = std::sqrt(screen_improvement(d, d, g, false, b_lo, b_hi));
    // Is the shift more than its noise? Whitened by that noise, |d|^2 with mu's direction
    // removed is chi^2 with n - 1 degrees of freedom when the step moves nothing (fewer
    // removed where mu is at its bound: then the test is conservative).
    std::vector<double> dw = d, gw = g;
    for (std::size_t i = 0; i < n; ++i) {
      const double s = std::max(noise[i], 1e-9);
      dw[i] /= s;
      gw[i] /= s;
    }
    const double t = screen_improvement(dw, dw, gw, false, b_lo, b_hi);
    sc.shift_p_value = n > 1 ? fit::chi_square_upper_tail(t, static_cast<double>(n - 1)) : 0.0;
    sc.fitted = sc.shift_p_value < screen_.shift_alpha && sc.improvement >= screen_.threshold;
  }
}

FitSource& DiagnosisSource::owner(std::size_t case_index) {
  const auto it = owner_.find(case_index);
  if (it == owner_.end()) throw std::logic_error("diagnosis: a case that no model made");
  if (it->second == 0) return *base_;
  if (it->second <= fits_.size()) return *fits_[it->second - 1];
  return *pairs_.at(it->second - 1 - fits_.size()).fit;
}

DiagnosisSource::Pair& DiagnosisSource::pair(std::size_t a, std::size_t b) {
  for (Pair& p : pairs_) {
    if (p.first == a && p.second == b) return p;
  }
  const CandidateModel& m1 = models_[a];
  const CandidateModel m2 = candidate_model(*models_[b].candidate, m1.base);  // InputError if they exclude each other
  std::vector<FittedParameter> parameters = parse_fitted_parameters({"mu"});
  parameters.push_back(m1.parameter);
  parameters.push_back(m2.parameter);
  // Every simulation of the models nested in this one, as its points: the base fit's at
  // both base values, each single cause's own at the other's base value.
  auto own = [&](std::size_t k) {
    std::vector<FitSource::Told> out;
    const auto& told = fits_[k]->told();
    const std::size_t from = k < shared_at_.size() ? shared_at_[k] : 0, n = base_->told().size();
    for (std::size_t i = 0; i < told.size(); ++i) {
      if (i < from || i >= from + n) out.push_back(told[i]);
    }
    return out;
  };
  const std::vector<FitSource::Told> first = own(a), second = own(b);
  const std::size_t nested = base_->told().size() + first.size() + second.size();
  fit::Options o = options_;
  o.max_simulations = nested + selection_.pair_budget;
  auto f = std::make_unique<FitSource>(m2.base, std::move(parameters), levels_, objective_, o,
                                       m1.candidate->name + "+" + m2.candidate->name, bed_);
  auto value = [](const CandidateModel& m, double mu) { return follows_mu(m) ? mu : m.base_value; };
  for (const auto& t : base_->told()) f->add_point({t.theta[0], value(m1, t.theta[0]), value(m2, t.theta[0])}, t.features);
  for (const auto& t : first) f->add_point({t.theta[0], t.theta[1], value(m2, t.theta[0])}, t.features);
  for (const auto& t : second) f->add_point({t.theta[0], value(m1, t.theta[0]), t.theta[1]}, t.features);
  pairs_.push_back({.first = a, .second = b, .fit = std::move(f)});
  return pairs_.back();
}

void DiagnosisSource::start_pairs() {
  paired_ = true;
  std::vector<Pair> replayed = std::move(pairs_);
  pairs_.clear();
  if (!selection_.forward || selection_.folds.empty()) return;
  std::vector<ModelScore> scores;
  ModelScore base_score;
  try {
    base_score = score_model("base", *base_, selection_.folds);
    for (std::size_t k = 0; k < models_.size(); ++k) {
      if (screening_[k].fitted) scores.push_back(score_model(models_[k].candidate->name, *fits_[k], selection_.folds));
    }
  } catch (const std::exception&) {
    return;  // a model without a fit: no selection (the command reports why)
  }
  const Diagnosis d = decide(base_score, scores, models_, selection_.threshold, selection_.misfit_alpha);
  if (d.chosen_index < 0) return;
  std::size_t a = 0;
  while (models_[a].candidate->name != d.cause) ++a;
  for (std::size_t b = 0; b < models_.size(); ++b) {
    if (b == a || !screening_[b].fitted) continue;
    bool have = false;
    for (Pair& p : replayed) {
      if (p.first == a && p.second == b && p.fit) {
        pairs_.push_back(std::move(p));
        have = true;
      }
    }
    if (have) continue;
    try {
      pair(a, b);
    } catch (const InputError&) {
      // Two causes that exclude each other (SJKR and capillary cohesion): not combined.
    }
  }
}

std::vector<config::SweepCase> DiagnosisSource::more_cases(std::size_t first_index, std::size_t idle_workers) {
  std::vector<config::SweepCase> out;
  if (!base_->finished()) {
    out = base_->more_cases(first_index, idle_workers);
    for (const auto& c : out) owner_[c.index] = 0;
    return out;
  }
  share_base_points();
  if (screen_.replicas > 0 && !screen_started_) start_screening();
  if (screen_.replicas > 0 && !screened_) {
    // Every candidate's step at once (on resume, only the runs not yet done).
    // A step whose runs all failed (the DEM diverged: cohesion at the prior's end can pull
    // soft particles into overlaps beyond the limit) is halved toward the base value, twice
    // at most, with new runs (their points follow the failed ones).
    if (screen_in_flight_ == 0 && screen_started_round_) {
      for (std::size_t k = 0; k < fits_.size(); ++k) {
        Screening& sc = screening_[k];
        bool any = false;
        for (std::size_t j = sc.first_point; j < sc.first_point + screen_.replicas; ++j)
          any = any || !fits_[k]->point_features(j).empty();
        if (any || sc.halvings >= 2) continue;
        const double base_value = follows_mu(models_[k]) ? sc.theta[0] : models_[k].base_value;
        sc.step_value = base_value + 0.5 * (sc.step_value - base_value);
        sc.theta[1] = sc.step_value;
        sc.first_point += screen_.replicas;
        ++sc.halvings;
      }
    }
    if (screen_in_flight_ == 0) {
      screen_started_round_ = true;
      for (std::size_t k = 0; k < fits_.size(); ++k) {
        for (std::size_t j = screening_[k].first_point; j < screening_[k].first_point + screen_.replicas; ++j) {
          if (!fits_[k]->point_features(j).empty() || screen_issued_.count({k, j})) continue;
          screen_issued_.insert({k, j});
          for (auto& c : fits_[k]->cases_at(j, screening_[k].theta, first_index + out.size())) {
            owner_[c.index] = k + 1;
            screen_cases_.insert(c.index);
            ++screen_in_flight_;
            out.push_back(std::move(c));
          }
        }
      }
    }
    if (screen_in_flight_ > 0) return out;
    decide_screening();
  }
  // One candidate at a time, in the catalogue's order: each is then asked as a fit is,
  // and what it proposes depends on the arrival of its own results only, not on the other
  // candidates'. (As in a fit, a proposal made while some results are still in flight
  // depends on which came back first: the design, not the posterior for a given set of
  // results, follows the timing; docs/diagnosis.md.)
  for (std::size_t k = 0; k < fits_.size(); ++k) {
    if (!screening_[k].fitted || fits_[k]->finished()) continue;
    out = fits_[k]->more_cases(first_index, idle_workers);
    for (const auto& c : out) owner_[c.index] = k + 1;
    return out;
  }
  // Every single cause fitted: the forward step, one pair after the other.
  if (!paired_) start_pairs();
  for (std::size_t j = 0; j < pairs_.size(); ++j) {
    if (pairs_[j].fit->finished()) continue;
    out = pairs_[j].fit->more_cases(first_index, idle_workers);
    for (const auto& c : out) owner_[c.index] = 1 + fits_.size() + j;
    return out;
  }
  return out;
}

void DiagnosisSource::on_done(const config::SweepCase& c, const shear::CaseResult& result) {
  owner(c.index).on_done(c, result);
  if (screen_cases_.erase(c.index)) --screen_in_flight_;
}

void DiagnosisSource::on_failed(const config::SweepCase& c, const std::string& message) {
  owner(c.index).on_failed(c, message);
  if (screen_cases_.erase(c.index)) --screen_in_flight_;
}

bool DiagnosisSource::finished() const {
  if (!base_->finished()) return false;
  if (screen_.replicas > 0 && !screened_) return false;
  for (std::size_t k = 0; k < fits_.size(); ++k) {
    if (screening_[k].fitted && !fits_[k]->finished()) return false;
  }
  if (selection_.forward && !paired_) return false;
  return std::all_of(pairs_.begin(), pairs_.end(), [](const Pair& p) { return p.fit->finished(); });
}

void DiagnosisSource::replay(const store::ArchiveReader& archive) {
  base_->replay(archive);
  if (base_->finished()) share_base_points();
  for (auto& f : fits_) f->replay(archive);
  // The two-cause models the archive holds ("<first>+<second>"), built from the nested
  // models' points as when they were made, then their own cases told.
  const auto& columns = archive.layout().parameter_columns;
  const auto label = std::find(columns.begin(), columns.end(), "label");
  if (!shared_ || label == columns.end()) return;
  const auto column = static_cast<std::size_t>(label - columns.begin());
  std::set<std::string> labels;
  for (const auto& row : archive.rows()) {
    if (column < row.texts.size() && row.texts[column].find('+') != std::string::npos) labels.insert(row.texts[column]);
  }
  auto index_of = [&](const std::string& name) {
    for (std::size_t k = 0; k < models_.size(); ++k) {
      if (models_[k].candidate->name == name) return k;
    }
    return models_.size();
  };
  for (const std::string& l : labels) {
    const std::size_t a = index_of(l.substr(0, l.find('+'))), b = index_of(l.substr(l.find('+') + 1));
    if (a == models_.size() || b == models_.size()) continue;
    try {
      pair(a, b).fit->replay(archive);
    } catch (const InputError&) {
    }
  }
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
  s.feature_names = source.feature_names();
  s.measured = source.measured().value;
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
    d.causes = {best.model};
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

void add_second_cause(Diagnosis& d, std::vector<ModelScore> pairs) {
  std::sort(pairs.begin(), pairs.end(), [](const ModelScore& a, const ModelScore& b) { return a.score > b.score; });
  d.pairs = std::move(pairs);
  d.combined_index = -1;
  if (d.chosen_index < 0 || d.pairs.empty()) return;
  const ModelScore& single = d.ranked[static_cast<std::size_t>(d.chosen_index)];
  const ModelScore& best = d.pairs.front();
  if (best.score - single.score > d.threshold && best.log_evidence > single.log_evidence) {
    d.combined_index = 0;
    d.causes = {single.model, best.model.substr(best.model.find('+') + 1)};
  }
  const double chosen_error = d.chosen().held_out_error_pa;
  d.gain = chosen_error > 0 ? d.base.held_out_error_pa / chosen_error : 1.0;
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

std::vector<SetUpCorrection> set_up_corrections(const shear::CaseParameters& base,
                                                const std::vector<observe::LevelTarget>& levels,
                                                double lab_cell_diameter_m) {
  std::vector<SetUpCorrection> out;
  const double dp = base.particle_diameter_m, d_sim = base.cell.cell_diameter_m;
  {
    SetUpCorrection c{.name = "cell_size"};
    c.figures = {{"simulated_cell_dp", d_sim / dp}, {"lab_cell_dp", lab_cell_diameter_m / dp}};
    constexpr double b = 7.8;  // docs/sensitivity.md: F_s/F_n = 0.197 + 7.8 d_p/D
    if (std::isfinite(lab_cell_diameter_m)) {
      const double shift = b * dp * (1 / lab_cell_diameter_m - 1 / d_sim);
      c.figures.emplace_back("possible_ratio_shift", shift);
      c.note = std::abs(shift) < 1e-3
                   ? "the lab cell is the simulated one: nothing to correct"
                   : "not applied: the lab cell is " + number(lab_cell_diameter_m / dp, "%.0f") + " d_p, the simulated " +
                         number(d_sim / dp, "%.0f") + " d_p; the cell-size law of docs/sensitivity.md (b = 7.8) puts the "
                         "lab's F_s/F_n " + number(shift, "%+.3f") + " from the simulated cell's (measured for another "
                         "cell at 2 kPa: an order of magnitude, not a correction); the fitted values are this cell's";
    } else {
      c.figures.emplace_back("possible_ratio_shift_200dp", b * dp * (1 / (200 * dp) - 1 / d_sim));
      c.note = "not applied: the measured file does not state the lab cell's diameter (--lab-cell-diameter); for a "
               "lab cell of 200 d_p the cell-size law of docs/sensitivity.md would put the lab's F_s/F_n " +
               number(b * dp * (1 / (200 * dp) - 1 / d_sim), "%+.3f") + " from this " + number(d_sim / dp, "%.0f") +
               " d_p cell's; the fitted values are this cell's";
    }
    out.push_back(std::move(c));
  }
  {
    SetUpCorrection c{.name = "stiffness"};
    const double y = base.particle_material.youngs_modulus_pa, nu = base.particle_material.poisson_ratio;
    const double y_star = y / (2 * (1 - nu * nu));
    double sigma = 0;
    for (const auto& l : levels) sigma = std::max(sigma, l.sigma_pre_pa);
    c.figures = {{"youngs_modulus_pa", y}, {"largest_sigma_over_y_star", sigma / y_star}};
    c.note = "not applied: the particles' Y = " + number(y, "%.3g") + " Pa, sigma / Y* up to " +
             number(sigma / y_star, "%.2g") + "; docs/sensitivity.md found Y lowered tenfold (5 to 0.5 MPa) to move "
             "F_s/F_n by -0.05 at 2 kPa: a trend of the ratio with sigma at these sigma / Y* can be the softness's, "
             "not the material's";
    out.push_back(std::move(c));
  }
  {
    SetUpCorrection c{.name = "rate"};
    double lo = std::numeric_limits<double>::infinity(), hi = 0;
    for (const auto& l : levels) {
      const double i = observe::inertial_number(base.v_ring_m_s / (shear::kShearBandWidthDp * dp), dp, l.sigma_pre_pa,
                                                base.particle_density_kg_m3);
      lo = std::min(lo, i), hi = std::max(hi, i);
    }
    c.figures = {{"ring_velocity_m_s", base.v_ring_m_s}, {"inertial_number_min", lo}, {"inertial_number_max", hi}};
    c.note = "not applied: the ring moves at " + number(base.v_ring_m_s, "%.3g") + " m/s, inertial number " +
             number(lo, "%.2g") + (hi > lo * 1.01 ? " .. " + number(hi, "%.2g") : std::string()) +
             (hi < 1e-3 ? std::string(" (quasi-static, below 1e-3)")
                        : " (above the quasi-static 1e-3: by mu(I) with GDR MiDi's glass-bead constants, (mu_2 - "
                          "mu_s) I / I_0 = 0.9 I, the lab's slow shear would read up to " +
                              number(0.9 * hi, "%.2g") + " lower in tau/sigma)");
    out.push_back(std::move(c));
  }
  return out;
}

std::string diagnosis_json(const Diagnosis& d, std::size_t n_simulations, const std::vector<SetUpCorrection>& corrections) {
  std::string out = "{\n";
  out += "  \"cause\": " + json_string(d.cause) + ",\n";
  out += "  \"causes\": [";
  for (std::size_t k = 0; k < d.causes.size(); ++k) out += (k ? ", " : "") + json_string(d.causes[k]);
  out += "],\n";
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
           ", \"score_se\": " + json_number(se) + ", \"log_evidence\": " + json_number(c.log_evidence) +
           ", \"held_out_error_pa\": " + json_number(c.held_out_error_pa) +
           ", \"n_simulations\": " + std::to_string(c.n_simulations) + "}";
  }
  // The candidates the screening left out: not fitted, no score.
  bool first = d.ranked.empty();
  for (const auto& [name, sc] : d.screening) {
    if (sc.fitted) continue;
    out += std::string(first ? "" : ",") + "\n    {\"cause\": " + json_string(name) +
           ", \"parameters\": {}, \"score\": null, \"score_se\": null, \"held_out_error_pa\": null, "
           "\"n_simulations\": " + std::to_string(d.base.n_simulations + sc.replicas) + ", \"screened_out\": true}";
    first = false;
  }
  out += "\n  ],\n";
  out += "  \"two_cause_models\": [";
  for (std::size_t k = 0; k < d.pairs.size(); ++k) {
    const ModelScore& c = d.pairs[k];
    out += std::string(k ? "," : "") + "\n    {\"causes\": " + json_string(c.model) +
           ", \"parameters\": " + parameters_json(c.parameters) + ", \"score\": " + json_number(c.score) +
           ", \"log_evidence\": " + json_number(c.log_evidence) +
           ", \"held_out_error_pa\": " + json_number(c.held_out_error_pa) +
           ", \"n_simulations\": " + std::to_string(c.n_simulations) + "}";
  }
  out += std::string(d.pairs.empty() ? "" : "\n  ") + "],\n";
  out += "  \"screening\": [";
  for (std::size_t k = 0; k < d.screening.size(); ++k) {
    const auto& [name, sc] = d.screening[k];
    out += std::string(k ? "," : "") + "\n    {\"cause\": " + json_string(name) + ", \"step\": " +
           json_number(sc.step_value) + ", \"replicas\": " + std::to_string(sc.replicas) +
           ", \"shift\": " + json_number(sc.shift) + ", \"shift_p_value\": " + json_number(sc.shift_p_value) +
           ", \"improvement_chi2\": " + json_number(sc.improvement) +
           ", \"halvings\": " + std::to_string(sc.halvings) + ", \"fitted\": " + (sc.fitted ? "true" : "false") + "}";
  }
  out += std::string(d.screening.empty() ? "" : "\n  ") + "],\n";
  out += "  \"residuals\": [";
  const ModelScore& c = d.chosen();
  for (std::size_t f = 0; f < d.base.feature_names.size(); ++f) {
    auto fitted = [&](const ModelScore& m) { return f < m.misfit.residual.size() ? m.measured[f] - m.misfit.residual[f] : std::nan(""); };
    auto z = [&](const ModelScore& m) { return f < m.misfit.standardized.size() ? m.misfit.standardized[f] : std::nan(""); };
    out += std::string(f ? "," : "") + "\n    {\"feature\": " + json_string(d.base.feature_names[f]) +
           ", \"measured\": " + json_number(d.base.measured[f]) + ", \"base\": " + json_number(fitted(d.base)) +
           ", \"chosen\": " + json_number(fitted(c)) + ", \"z_base\": " + json_number(z(d.base)) +
           ", \"z_chosen\": " + json_number(z(c)) + "}";
  }
  out += std::string(d.base.feature_names.empty() ? "" : "\n  ") + "],\n";
  out += "  \"base\": " + model_json(d.base, "  ") + ",\n";
  out += "  \"chosen\": " + model_json(d.chosen(), "  ") + ",\n";
  out += "  \"corrections\": {";
  for (std::size_t k = 0; k < corrections.size(); ++k) {
    const SetUpCorrection& c = corrections[k];
    out += std::string(k ? "," : "") + "\n    " + json_string(c.name) + ": {\"applied\": " + (c.applied ? "true" : "false");
    for (const auto& [name, v] : c.figures) out += ", " + json_string(name) + ": " + json_number(v);
    out += ", \"note\": " + json_string(c.note) + "}";
  }
  out += std::string(corrections.empty() ? "" : "\n  ") + "},\n";
  out += "  \"gain\": " + json_number(d.gain) + ",\n";
  out += "  \"n_simulations\": " + std::to_string(n_simulations) + "\n}\n";
  return out;
}

std::string diagnosis_line(const Diagnosis& d, std::size_t n_simulations) {
  std::string line = "cause: " + d.cause;
  if (d.causes.size() > 1) {
    line = "causes: ";
    for (std::size_t k = 0; k < d.causes.size(); ++k) line += (k ? " + " : "") + d.causes[k];
  }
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
