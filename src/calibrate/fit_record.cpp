#include "calibrate/fit_record.h"

#include <cmath>
#include <stdexcept>

#include "calibrate/fit_source.h"

namespace cofsweep::calibrate {

namespace {

using Dataset = store::ResultGroup::Dataset;

const Dataset* find_dataset(const store::ResultGroup& g, const std::string& name) {
  for (const auto& d : g.datasets) {
    if (d.name == name) return &d;
  }
  return nullptr;
}
std::vector<double> dataset_values(const store::ResultGroup& g, const std::string& name) {
  const Dataset* d = find_dataset(g, name);
  return d ? d->values : std::vector<double>{};
}
const store::ResultGroup* find_group(const store::ResultGroup& g, const std::string& name) {
  for (const auto& s : g.groups) {
    if (s.name == name) return &s;
  }
  return nullptr;
}
double find_number(const store::ResultGroup& g, const std::string& name) {
  for (const auto& [n, v] : g.numbers) {
    if (n == name) return v;
  }
  return std::nan("");
}
std::string find_text(const store::ResultGroup& g, const std::string& name) {
  for (const auto& [n, v] : g.texts) {
    if (n == name) return v;
  }
  return {};
}
std::size_t count_of(double v) { return std::isfinite(v) && v >= 0 ? static_cast<std::size_t>(v) : 0; }

const char* stop_reason_name(fit::StopReason r) {
  return r == fit::StopReason::converged ? "converged" : r == fit::StopReason::budget ? "budget" : "running";
}

}  // namespace

FitRecord make_fit_record(const FitSource& source, const fit::Result& r, const std::vector<std::string>& notes) {
  FitRecord rec;
  rec.confidence = r.confidence;
  rec.n_simulations = r.n_simulations;
  rec.n_points = r.n_points;
  rec.seed_scatter_dof = r.seed_scatter_dof;
  rec.objective = objective_name(source.objective());
  rec.stop_reason = stop_reason_name(r.stop_reason);
  rec.text = r.text;
  for (const std::string& note : notes) rec.text += "\nnote: " + note;
  rec.feature_names = source.feature_names();
  rec.measured_features = source.measured().value;
  rec.measured_variance = source.measured().variance;
  rec.seed_scatter_sd = r.seed_scatter_sd;
  const std::size_t k = rec.features();
  for (const auto& level : source.levels()) {
    switch (source.objective()) {
      case FitObjective::Curve:
        for (std::size_t b = 0; b + 1 < level.curve_edges_m.size(); ++b) {
          rec.feature_normal_stress_pa.push_back(level.sigma_pre_pa);
          rec.feature_displacement_m.push_back(0.5 * (level.curve_edges_m[b] + level.curve_edges_m[b + 1]));
        }
        break;
      case FitObjective::Peak:
        rec.feature_normal_stress_pa.insert(rec.feature_normal_stress_pa.end(), 2, level.sigma_pre_pa);
        break;
      case FitObjective::Steady:
        rec.feature_normal_stress_pa.push_back(level.sigma_pre_pa);
        break;
      case FitObjective::YieldLocus:
        rec.feature_normal_stress_pa.push_back(level.sigma_pre_pa);
        rec.feature_normal_stress_pa.insert(rec.feature_normal_stress_pa.end(), level.failure_sigma_pa.begin(),
                                            level.failure_sigma_pa.end());
        break;
    }
    // The bed's features (dilation, bulk density) are not stress ratios: no normal stress.
    if (source.objective() != FitObjective::Curve) {
      const std::size_t bed = (source.bed_features().dilation ? 1 : 0) + (source.bed_features().bulk_density ? 1 : 0);
      rec.feature_normal_stress_pa.insert(rec.feature_normal_stress_pa.end(), bed, std::nan(""));
    }
  }
  if (rec.feature_normal_stress_pa.size() != k) rec.feature_normal_stress_pa.clear();
  if (rec.feature_displacement_m.size() != k) rec.feature_displacement_m.clear();
  const std::size_t d = source.parameters().size();
  rec.simulated_columns = d + k;
  for (const auto& t : source.told()) {
    rec.simulated.insert(rec.simulated.end(), t.theta.begin(), t.theta.end());
    rec.simulated.insert(rec.simulated.end(), t.features.begin(), t.features.end());
  }
  if (r.parameters.empty()) return rec;
  std::vector<double> estimate;
  for (const auto& p : r.parameters) estimate.push_back(p.estimate);
  const fit::SurrogateValue best = source.calibration().surrogate(estimate);
  rec.best_fit_mean = best.mean;
  rec.best_fit_sd = best.sd;
  for (std::size_t j = 0; j < d; ++j) {
    const fit::ParameterResult& p = r.parameters[j];
    const fit::Marginal m = source.calibration().marginal(j);
    rec.parameters.push_back({.name = p.name,
                              .unit = source.parameters()[j].spec->unit,
                              .estimate = p.estimate,
                              .ci_low = p.ci_low,
                              .ci_high = p.ci_high,
                              .credible_low = p.credible_low,
                              .credible_high = p.credible_high,
                              .likelihood_low = p.likelihood_low,
                              .likelihood_high = p.likelihood_high,
                              .identifiable = p.identifiable,
                              .posterior_theta = m.theta,
                              .posterior_probability = m.probability});
  }
  if (d == 1) {  // the surrogate of every feature along the parameter
    const fit::Parameter& prior = source.parameters()[0].prior;
    FitRecord::Surrogate s{.unit = source.parameters()[0].spec->unit};
    for (int i = 0; i <= 200; ++i) {
      const double x = prior.lo + (prior.hi - prior.lo) * i / 200.0;
      const fit::SurrogateValue v = source.calibration().surrogate({x});
      s.theta.push_back(x);
      s.mean.insert(s.mean.end(), v.mean.begin(), v.mean.end());
      s.sd.insert(s.sd.end(), v.sd.begin(), v.sd.end());
    }
    rec.surrogate = std::move(s);
  }
  return rec;
}

store::ResultGroup to_result_group(const FitRecord& rec, const std::string& name) {
  store::ResultGroup g{.name = name};
  g.numbers = {{"confidence", rec.confidence},
               {"n_simulations", static_cast<double>(rec.n_simulations)},
               {"n_points", static_cast<double>(rec.n_points)},
               {"seed_scatter_dof", rec.seed_scatter_dof}};
  g.texts = {{"objective", rec.objective}, {"stop_reason", rec.stop_reason}, {"text", rec.text}};
  for (const auto& p : rec.parameters) {
    g.numbers.emplace_back(p.name, p.estimate);
    g.numbers.emplace_back(p.name + "_ci_low", p.ci_low);
    g.numbers.emplace_back(p.name + "_ci_high", p.ci_high);
    g.numbers.emplace_back(p.name + "_identifiable", p.identifiable ? 1.0 : 0.0);
    g.numbers.emplace_back(p.name + "_credible_low", p.credible_low);
    g.numbers.emplace_back(p.name + "_credible_high", p.credible_high);
    g.numbers.emplace_back(p.name + "_likelihood_low", p.likelihood_low);
    g.numbers.emplace_back(p.name + "_likelihood_high", p.likelihood_high);
  }
  std::string order;  // the parameters in the fit's order (the subgroups come back alphabetically)
  for (const auto& p : rec.parameters) order += (order.empty() ? "" : "; ") + p.name;
  if (!order.empty()) g.texts.emplace_back("parameters", order);
  std::string names;
  for (const auto& n : rec.feature_names) names += (names.empty() ? "" : "; ") + n;
  g.texts.emplace_back("features", names);
  g.datasets.push_back({.name = "measured_features", .unit = "1", .values = rec.measured_features});
  g.datasets.push_back({.name = "measured_variance", .unit = "1", .values = rec.measured_variance});
  g.datasets.push_back({.name = "seed_scatter_sd", .unit = "1", .values = rec.seed_scatter_sd});
  if (!rec.feature_normal_stress_pa.empty())
    g.datasets.push_back({.name = "feature_normal_stress_pa", .unit = "Pa", .values = rec.feature_normal_stress_pa});
  if (!rec.feature_displacement_m.empty())
    g.datasets.push_back({.name = "feature_displacement_m", .unit = "m", .values = rec.feature_displacement_m});
  if (!rec.parameters.empty()) {
    g.datasets.push_back({.name = "best_fit_mean", .unit = "1", .values = rec.best_fit_mean});
    g.datasets.push_back({.name = "best_fit_sd", .unit = "1", .values = rec.best_fit_sd});
  }
  g.datasets.push_back({.name = "simulated", .unit = "1", .values = rec.simulated, .columns = rec.simulated_columns});
  for (const auto& p : rec.parameters) {
    store::ResultGroup posterior{.name = "posterior_" + p.name};
    posterior.datasets.push_back({.name = "theta", .unit = p.unit, .values = p.posterior_theta});
    posterior.datasets.push_back({.name = "probability", .unit = "1", .values = p.posterior_probability});
    g.groups.push_back(std::move(posterior));
  }
  if (rec.surrogate) {
    const std::size_t k = rec.features();
    store::ResultGroup surrogate{.name = "surrogate"};
    surrogate.datasets = {{.name = "theta", .unit = rec.surrogate->unit, .values = rec.surrogate->theta},
                          {.name = "mean", .unit = "1", .values = rec.surrogate->mean, .columns = k},
                          {.name = "sd", .unit = "1", .values = rec.surrogate->sd, .columns = k}};
    g.groups.push_back(std::move(surrogate));
  }
  return g;
}

FitRecord from_result_group(const store::ResultGroup& g) {
  FitRecord rec;
  const std::string where = "group /" + g.name + ": ";
  rec.confidence = find_number(g, "confidence");
  if (!(rec.confidence > 0 && rec.confidence < 1)) throw std::runtime_error(where + "no confidence in (0, 1)");
  rec.n_simulations = count_of(find_number(g, "n_simulations"));
  rec.n_points = count_of(find_number(g, "n_points"));
  rec.seed_scatter_dof = find_number(g, "seed_scatter_dof");
  rec.objective = find_text(g, "objective");
  rec.stop_reason = find_text(g, "stop_reason");
  rec.text = find_text(g, "text");
  const std::string names = find_text(g, "features");
  for (std::size_t at = 0; !names.empty() && at <= names.size();) {
    const std::size_t end = std::min(names.find("; ", at), names.size());
    rec.feature_names.push_back(names.substr(at, end - at));
    at = end + 2;
  }
  rec.measured_features = dataset_values(g, "measured_features");
  rec.measured_variance = dataset_values(g, "measured_variance");
  rec.seed_scatter_sd = dataset_values(g, "seed_scatter_sd");
  rec.feature_normal_stress_pa = dataset_values(g, "feature_normal_stress_pa");
  rec.feature_displacement_m = dataset_values(g, "feature_displacement_m");
  rec.best_fit_mean = dataset_values(g, "best_fit_mean");
  rec.best_fit_sd = dataset_values(g, "best_fit_sd");
  if (const Dataset* s = find_dataset(g, "simulated")) rec.simulated = s->values, rec.simulated_columns = s->columns;
  const std::size_t k = rec.features();
  if (rec.measured_variance.size() != k) throw std::runtime_error(where + "measured_variance is not one per feature");
  for (const auto& sub : g.groups) {
    if (sub.name.rfind("posterior_", 0) != 0) continue;
    FitRecord::Parameter p{.name = sub.name.substr(10)};
    if (const Dataset* t = find_dataset(sub, "theta")) p.posterior_theta = t->values, p.unit = t->unit;
    p.posterior_probability = dataset_values(sub, "probability");
    p.estimate = find_number(g, p.name);
    p.ci_low = find_number(g, p.name + "_ci_low");
    p.ci_high = find_number(g, p.name + "_ci_high");
    p.identifiable = find_number(g, p.name + "_identifiable") != 0;
    p.credible_low = find_number(g, p.name + "_credible_low");
    p.credible_high = find_number(g, p.name + "_credible_high");
    p.likelihood_low = find_number(g, p.name + "_likelihood_low");
    p.likelihood_high = find_number(g, p.name + "_likelihood_high");
    rec.parameters.push_back(std::move(p));
  }
  // The subgroups come back alphabetically; "parameters" gives the fit's order (the order
  // of the columns of `simulated`). Groups written before it had that text keep theirs.
  const std::string order = find_text(g, "parameters");
  for (std::size_t at = 0, rank = 0; !order.empty() && at <= order.size(); ++rank) {
    const std::size_t end = std::min(order.find("; ", at), order.size());
    const std::string name = order.substr(at, end - at);
    for (std::size_t j = rank; j < rec.parameters.size(); ++j) {
      if (rec.parameters[j].name == name) std::swap(rec.parameters[j], rec.parameters[rank]);
    }
    at = end + 2;
  }
  if (const store::ResultGroup* s = find_group(g, "surrogate")) {
    FitRecord::Surrogate sur;
    if (const Dataset* t = find_dataset(*s, "theta")) sur.theta = t->values, sur.unit = t->unit;
    sur.mean = dataset_values(*s, "mean");
    sur.sd = dataset_values(*s, "sd");
    if (sur.mean.size() == sur.theta.size() * k && sur.sd.size() == sur.mean.size()) rec.surrogate = std::move(sur);
  }
  return rec;
}

std::optional<FitRecord> read_fit_record(const std::string& archive_path, const std::string& name) {
  const std::optional<store::ResultGroup> g = store::read_result_group(archive_path, name);
  if (!g) return std::nullopt;
  return from_result_group(*g);
}

}  // namespace cofsweep::calibrate
