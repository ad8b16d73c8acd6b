// `cofsweep plot`: pictures of archives (and of measured data beside them), as SVG.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>

#include "app/commands.h"
#include "calibrate/fit_record.h"
#include "common/input_error.h"
#include "common/text_file.h"
#include "measured/measured_csv.h"
#include "observe/calibration_targets.h"
#include "observe/grouping.h"
#include "observe/shear_curve.h"
#include "observe/statistics.h"
#include "plot/svg_plot.h"
#include "store/archive.h"
#include "store/output_path.h"

namespace cofsweep::app {

namespace {

struct PlotOptions {
  std::vector<std::string> archives;
  std::vector<std::string> measured;
  std::vector<std::string> cases;
  std::string output = "plot.svg";
  std::string measured_label = "measured";
  bool mean = false;
  std::size_t max_cases = 12;
};

struct Curve {
  std::string label, key;
  std::string parameters;  // " mu=0.2 ..." of the swept columns
  bool measured = false;
  // Measured runs without a displacement (a RheoCompass export: point numbers only) are
  // drawn against what they have instead, never on the millimetre axis.
  bool has_displacement = true;
  std::string x_label = "displacement (mm)";
  std::vector<double> x, ratio, tau_pa, sigma_pa, lid_rise_mm;
};

std::string format(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

// Sample-by-sample mean of curves of equal length (cases of one config sample at the
// same displacements).
Curve mean_curve(const std::vector<Curve>& curves, const std::string& label, const std::string& key) {
  Curve m = curves.front();
  m.label = label;
  m.key = key;
  std::size_t n = m.x.size();
  for (const auto& c : curves) n = std::min(n, c.x.size());
  for (auto* v : {&m.x, &m.ratio, &m.tau_pa, &m.sigma_pa, &m.lid_rise_mm}) v->resize(std::min(v->size(), n));
  for (std::size_t k = 0; k < n; ++k) {
    double r = 0, t = 0, s = 0, l = 0;
    for (const auto& c : curves) {
      r += c.ratio[k];
      t += c.tau_pa[k];
      s += c.sigma_pa[k];
      l += k < c.lid_rise_mm.size() ? c.lid_rise_mm[k] : 0.0;
    }
    const double count = static_cast<double>(curves.size());
    m.ratio[k] = r / count;
    m.tau_pa[k] = t / count;
    m.sigma_pa[k] = s / count;
    if (k < m.lid_rise_mm.size()) m.lid_rise_mm[k] = l / count;
  }
  return m;
}

// The steady ratios of one series of parameter sets (one value of everything that varies
// except the swept axis and the seed): axis value -> the seeds' values. F_s/F_n is what a
// measured (rotational) tau/sigma compares with (observe/calibration_targets.h, as the fit
// does); the area-corrected tau/sigma is drawn beside it.
struct SteadySeries {
  std::string name;  // the archive and the other swept values ("" for the only series)
  double sigma_pre_pa = std::nan("");
  std::map<double, std::vector<double>> force_ratios, stress_ratios;
};

// The measured steady tau/sigma of the preshear levels at about one sigma_pre
// (observe::calibration_targets: the steady part of each level's preshear intervals).
struct MeasuredLevelGroup {
  double sigma_pre_pa = 0;  // mean over the levels
  std::vector<double> ratios, variances;
  double mean = 0, sd = 0;
};

// Where the piecewise-linear curve (x ascending) crosses y = v: linear interpolation
// between neighbouring points; a point exactly on v counts once.
std::vector<double> crossings(const std::vector<double>& x, const std::vector<double>& y, double v) {
  std::vector<double> out;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double d = y[i] - v;
    if (d == 0) {
      out.push_back(x[i]);
      continue;
    }
    if (i + 1 < x.size()) {
      const double e = y[i + 1] - v;
      if (e != 0 && (d < 0) != (e < 0)) out.push_back(x[i] + (x[i + 1] - x[i]) * d / (d - e));
    }
  }
  return out;
}

// The panels of a fit archive's /fit group (calibrate/fit_record.h, docs/fit.md): per
// fitted parameter its posterior with the estimate and the interval; for one parameter, per
// feature (at most four), the surrogate's mean +- sd against it with the measured target
// (+- its sd) as a band and the simulated points.
std::vector<plot::PlotPanel> fit_panels(const std::string& path, const std::string& prefix) {
  std::vector<plot::PlotPanel> panels;
  const std::optional<calibrate::FitRecord> fit = calibrate::read_fit_record(path);
  if (!fit) return panels;
  for (const auto& q : fit->parameters) {
    if (q.posterior_theta.empty() || q.posterior_theta.size() != q.posterior_probability.size()) continue;
    const std::string& name = q.name;
    plot::PlotPanel p{.title = prefix + "posterior of " + name, .x_label = name, .y_label = "posterior (on its grid)"};
    p.series.push_back({.label = "posterior of " + name,
                        .key = "posterior " + prefix + name,
                        .x = q.posterior_theta,
                        .y = q.posterior_probability,
                        .color = "#3f007d"});
    if (std::isfinite(q.estimate)) {
      p.markers.push_back({.kind = plot::PlotMarker::Kind::VerticalLine,
                           .value = q.estimate,
                           .label = "estimate " + name + " = " + format("%.3g", q.estimate),
                           .text = name + " = " + format("%.2f", q.estimate),
                           .color = "#d62728",
                           .css_class = "fit-estimate"});
    }
    for (const double v : {q.ci_low, q.ci_high}) {
      if (!std::isfinite(v)) continue;
      p.markers.push_back({.kind = plot::PlotMarker::Kind::VerticalLine,
                           .value = v,
                           .label = format("%.0f", 100 * fit->confidence) + " % interval [" +
                                    format("%.3g", q.ci_low) + ", " + format("%.3g", q.ci_high) + "]",
                           .color = "#d62728",
                           .dash = "4,3",
                           .css_class = "fit-interval"});
    }
    if (!q.identifiable) p.note = name + " is not identifiable from these data";
    panels.push_back(std::move(p));
  }
  const std::vector<double>& measured = fit->measured_features;
  const std::vector<double>& variance = fit->measured_variance;
  if (measured.empty()) return panels;
  const std::size_t k = measured.size();
  const auto sd_of = [&](const std::vector<double>& v, std::size_t f) { return f < v.size() ? v[f] : 0.0; };
  // The surrogate along the parameter: for one parameter only.
  const bool has_surrogate = fit->surrogate && fit->parameters.size() == 1;
  const std::vector<std::string>& names = fit->feature_names;
  const std::string name = fit->parameters.empty() ? std::string() : fit->parameters.front().name;
  for (std::size_t j = 0; has_surrogate && j < k && j < 4; ++j) {
    const auto& sur = *fit->surrogate;
    plot::PlotPanel p{
        .title = prefix + "surrogate: " + (j < names.size() ? names[j] : "feature " + std::to_string(j + 1)),
        .x_label = name,
        .y_label = "feature (ratio)"};
    plot::PlotSeries s{.label = "surrogate mean +- sd", .key = "surrogate " + prefix, .x = sur.theta, .color = "#00441b"};
    for (std::size_t i = 0; i < sur.theta.size(); ++i) {
      const double m = sur.mean[i * k + j], e = sur.sd[i * k + j];
      s.y.push_back(m);
      s.band_lo.push_back(m - e);
      s.band_hi.push_back(m + e);
    }
    p.series.push_back(std::move(s));
    const double target = measured[j];
    const double target_sd = std::sqrt(sd_of(variance, j));
    p.markers.push_back({.kind = plot::PlotMarker::Kind::HorizontalBand,
                         .value = target,
                         .lo = target - target_sd,
                         .hi = target + target_sd,
                         .label = "measured target +- sd",
                         .color = "#555555",
                         .css_class = "measured-band"});
    if (fit->simulated_columns == 1 + k) {
      plot::PlotSeries points{
          .label = "simulations", .key = "simulations " + prefix, .color = "#000000", .markers = true, .line = false};
      for (std::size_t r = 0; r * fit->simulated_columns < fit->simulated.size(); ++r) {
        points.x.push_back(fit->simulated[r * fit->simulated_columns]);
        points.y.push_back(fit->simulated[r * fit->simulated_columns + 1 + j]);
      }
      p.series.push_back(std::move(points));
    }
    panels.push_back(std::move(p));
  }
  // Measured against best fit as stresses: tau = ratio x sigma at each feature's normal
  // stress (the yield locus for --objective yield-locus), the measured sd and the best
  // fit's (surrogate and seed scatter), a hair apart so that both error bars show.
  const std::vector<double>& best = fit->best_fit_mean;
  const std::vector<double>& best_sd = fit->best_fit_sd;
  const std::vector<double>& scatter = fit->seed_scatter_sd;
  const std::string& objective = fit->objective;
  const bool has_best = best.size() == k && best_sd.size() == k;
  // The curve objective: the measured and the best-fit tau/sigma along the displacement.
  if (has_best && fit->feature_displacement_m.size() == k) {
    plot::PlotPanel p{.title = prefix + "measured and best-fit preshear curve",
                      .x_label = "displacement (mm)",
                      .y_label = "tau/sigma (F_s/F_n simulated), bin means"};
    plot::PlotSeries meas{
        .label = "measured +- sd", .key = "measured curve " + prefix, .color = "#000000", .markers = true};
    plot::PlotSeries sim{.label = "best fit +- sd (surrogate and seed scatter)",
                         .key = "best fit curve " + prefix,
                         .color = "#d62728",
                         .markers = true};
    for (std::size_t f = 0; f < k; ++f) {
      const double x = 1e3 * fit->feature_displacement_m[f];
      meas.x.push_back(x);
      meas.y.push_back(measured[f]);
      meas.y_error.push_back(std::sqrt(sd_of(variance, f)));
      sim.x.push_back(x);
      sim.y.push_back(best[f]);
      sim.y_error.push_back(std::hypot(best_sd[f], sd_of(scatter, f)));
    }
    p.series = {std::move(meas), std::move(sim)};
    panels.push_back(std::move(p));
    return panels;
  }
  if (has_best && fit->feature_normal_stress_pa.size() == k) {
    plot::PlotPanel p{.title = prefix + (objective == "yield-locus" ? "measured and best-fit yield points"
                                         : objective == "peak"      ? "measured and best-fit preshear, steady and peak"
                                                                    : "measured and best-fit preshear"),
                      .x_label = "sigma (Pa)",
                      .y_label = "tau (Pa)"};
    plot::PlotSeries meas{.label = "measured +- sd",
                          .key = "measured points " + prefix,
                          .color = "#000000",
                          .markers = true,
                          .line = false};
    plot::PlotSeries sim{.label = "best fit +- sd (surrogate and seed scatter)",
                         .key = "best fit " + prefix,
                         .color = "#d62728",
                         .markers = true,
                         .line = false};
    for (std::size_t f = 0; f < k; ++f) {
      const double sigma = fit->feature_normal_stress_pa[f];
      if (!std::isfinite(sigma)) continue;  // a feature of the bed (dilation, density), not a stress ratio
      meas.x.push_back(sigma);
      meas.y.push_back(measured[f] * sigma);
      meas.y_error.push_back(std::sqrt(sd_of(variance, f)) * sigma);
      sim.x.push_back(sigma * 1.01);
      sim.y.push_back(best[f] * sigma);
      sim.y_error.push_back(std::hypot(best_sd[f], sd_of(scatter, f)) * sigma);
    }
    p.series = {std::move(meas), std::move(sim)};
    panels.push_back(std::move(p));
  }
  return panels;
}

}  // namespace

std::vector<plot::PlotPanel> diagnosis_panels(const std::string& archive, const std::string& prefix) {
  std::vector<plot::PlotPanel> panels;
  const std::optional<store::ResultGroup> g = store::read_result_group(archive, "diagnosis");
  if (!g) return panels;
  auto text = [&](const std::string& key) {
    for (const auto& [k, v] : g->texts) {
      if (k == key) return v;
    }
    return std::string();
  };
  auto dataset = [&](const std::string& name) -> const std::vector<double>* {
    for (const auto& d : g->datasets) {
      if (d.name == name) return &d.values;
    }
    return nullptr;
  };
  std::optional<calibrate::FitRecord> base, chosen;
  const std::string chosen_name = text("chosen_model");
  for (const auto& sub : g->groups) {
    if (sub.name == "base") base = calibrate::from_result_group(sub);
    if (sub.name == chosen_name) chosen = calibrate::from_result_group(sub);
  }
  if (!base) return panels;
  const std::string cause = text("cause");
  std::vector<std::string> names;
  {
    std::istringstream in(text("feature_names"));
    for (std::string line; std::getline(in, line);) names.push_back(line);
  }
  std::string legend;
  for (std::size_t f = 0; f < names.size(); ++f) legend += (f ? "; " : "") + std::to_string(f + 1) + " " + names[f];
  // z per feature of a fitted model: (measured - best fit) / sd, the sd the likelihood's
  // at the best fit (measurement, seed scatter, surrogate).
  auto z_of = [](const calibrate::FitRecord& r) {
    std::vector<double> z;
    const std::size_t k = r.measured_features.size();
    if (r.best_fit_mean.size() != k || r.best_fit_sd.size() != k) return z;
    for (std::size_t f = 0; f < k; ++f) {
      const double var = (f < r.measured_variance.size() ? r.measured_variance[f] : 0.0) + r.best_fit_sd[f] * r.best_fit_sd[f] +
                         (f < r.seed_scatter_sd.size() ? r.seed_scatter_sd[f] * r.seed_scatter_sd[f] : 0.0);
      z.push_back(var > 0 ? (r.measured_features[f] - r.best_fit_mean[f]) / std::sqrt(var) : 0.0);
    }
    return z;
  };
  auto index_series = [](const std::string& label, const std::string& key, const std::vector<double>& y,
                          const std::string& color, double offset) {
    plot::PlotSeries s{.label = label, .key = key, .color = color, .markers = true, .line = false};
    for (std::size_t f = 0; f < y.size(); ++f) {
      s.x.push_back(static_cast<double>(f + 1) + offset);
      s.y.push_back(y[f]);
    }
    return s;
  };
  {
    plot::PlotPanel p{.title = prefix + "diagnosis (" + cause + "): standardized residuals per feature",
                      .note = legend,
                      .x_label = "feature",
                      .y_label = "z = (measured - fit) / sd"};
    p.series.push_back(index_series("base model (mu)", "z base " + prefix, z_of(*base), "#000000", -0.05));
    if (chosen && chosen_name != "base")
      p.series.push_back(index_series("chosen: " + chosen_name, "z chosen " + prefix, z_of(*chosen), "#d62728", 0.05));
    p.markers.push_back({.kind = plot::PlotMarker::Kind::HorizontalBand, .value = 0, .lo = -2, .hi = 2,
                         .label = "|z| < 2", .color = "#999999", .css_class = "z-band"});
    panels.push_back(std::move(p));
  }
  {
    plot::PlotPanel p{.title = prefix + "diagnosis: measured, base and chosen stresses",
                      .x_label = "sigma (Pa)",
                      .y_label = "tau (Pa)"};
    auto stresses = [](const calibrate::FitRecord& r, bool best, const std::string& label, const std::string& key,
                       const std::string& color, double shift) {
      plot::PlotSeries s{.label = label, .key = key, .color = color, .markers = true, .line = false};
      const std::size_t k = r.measured_features.size();
      for (std::size_t f = 0; f < k && f < r.feature_normal_stress_pa.size(); ++f) {
        const double sigma = r.feature_normal_stress_pa[f];
        if (!std::isfinite(sigma)) continue;
        if (best && r.best_fit_mean.size() != k) continue;
        s.x.push_back(sigma * shift);
        s.y.push_back((best ? r.best_fit_mean[f] : r.measured_features[f]) * sigma);
        const double sd = best ? std::hypot(r.best_fit_sd[f], f < r.seed_scatter_sd.size() ? r.seed_scatter_sd[f] : 0.0)
                               : std::sqrt(f < r.measured_variance.size() ? r.measured_variance[f] : 0.0);
        s.y_error.push_back(sd * sigma);
      }
      return s;
    };
    p.series.push_back(stresses(*base, false, "measured +- sd", "measured " + prefix, "#000000", 1.0));
    p.series.push_back(stresses(*base, true, "base model (mu)", "base " + prefix, "#1f77b4", 0.99));
    if (chosen && chosen_name != "base")
      p.series.push_back(stresses(*chosen, true, "chosen: " + chosen_name, "chosen " + prefix, "#d62728", 1.01));
    if (!p.series.front().x.empty()) panels.push_back(std::move(p));
  }
  const std::vector<double>* z = dataset("base_z");
  if (z && !z->empty()) {
    plot::PlotPanel p{.title = prefix + "diagnosis: each candidate's step against the base model's misfit",
                      .note = "the step's shift of the features, scaled to fit the residuals best (a >= 0)",
                      .x_label = "feature",
                      .y_label = "noise units"};
    p.series.push_back(index_series("base residual z", "screen z " + prefix, *z, "#000000", 0));
    static const char* colors[] = {"#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf"};
    std::size_t c = 0;
    for (const auto& d : g->datasets) {
      if (d.name.rfind("screen_shift_", 0) != 0 || d.values.size() != z->size()) continue;
      double zd = 0, dd = 0;
      for (std::size_t f = 0; f < z->size(); ++f) zd += (*z)[f] * d.values[f], dd += d.values[f] * d.values[f];
      const double a = dd > 0 ? std::max(0.0, zd / dd) : 0.0;
      plot::PlotSeries s{.label = d.name.substr(13) + " (x " + format("%.2g", a) + ")",
                         .key = "shift " + d.name + " " + prefix,
                         .color = colors[c++ % 5],
                         .markers = true};
      for (std::size_t f = 0; f < z->size(); ++f) {
        s.x.push_back(static_cast<double>(f + 1));
        s.y.push_back(a * d.values[f]);
      }
      p.series.push_back(std::move(s));
    }
    panels.push_back(std::move(p));
  }
  return panels;
}

namespace {

// What the archives give the plot: every curve drawn (in the order of their styles), the
// servo set points, and the steady series with their axis and notes.
struct ArchiveCurves {
  std::vector<Curve> curves;
  std::set<double> set_points, failure_set_points;
  std::string steady_axis;
  std::vector<SteadySeries> steady;
  std::vector<std::string> steady_notes;
  std::size_t shown = 0;
};

// One archive's done cases: their curves (or seed means) grouped by every swept
// parameter but the seed, and its steady series against its swept axis.
void add_archive(ArchiveCurves& in, const std::string& path, const PlotOptions& o) {
  auto& curves = in.curves;
  auto& set_points = in.set_points;
  auto& failure_set_points = in.failure_set_points;
  auto& steady_axis = in.steady_axis;
  auto& steady = in.steady;
  auto& steady_notes = in.steady_notes;
  auto& shown = in.shown;
  const store::ArchiveReader reader(path);
  const auto& columns = reader.layout().parameter_columns;
  const std::string prefix = o.archives.size() > 1 ? path + ": " : "";
  std::vector<const store::CaseRow*> done;
  std::vector<store::CaseRow> done_rows;
  for (const auto& r : reader.rows()) {
    if (r.status != store::CaseStatus::Done) continue;
    done.push_back(&r);
    done_rows.push_back(r);
  }
  // Text columns (a rolling model, ...) grouped by their names.
  const std::vector<std::vector<double>> values = store::parameter_keys(reader.layout(), done_rows);
  std::size_t sigma_column = columns.size();
  for (std::size_t c = 0; c < columns.size(); ++c) {
    if (columns[c] == "sigma_pre_pa") sigma_column = c;
  }
  // Everything that varies except the seed (observe/grouping.h): nothing of two
  // parameter sets, two normal stresses say, is averaged together.
  const std::vector<std::size_t> varying = observe::varying_columns(columns, values);
  const std::vector<observe::Group> groups = observe::group_rows(values, varying);
  for (const observe::Group& group : groups) {
    if (o.mean && shown >= o.max_cases) break;  // no more curves: their series are not read
    std::string parameters;
    for (std::size_t v : varying) {
      parameters += " " + columns[v] + "=" + store::parameter_text(reader.layout(), *done[group.members.front()], v);
    }
    std::vector<Curve> members;
    for (const std::size_t m : group.members) {
      const store::CaseRow& row = *done[m];
      if (!o.cases.empty() && std::find(o.cases.begin(), o.cases.end(), row.case_id) == o.cases.end()) continue;
      if (!o.mean && shown >= o.max_cases) continue;
      const store::SeriesData s = reader.read_series(row.case_id);
      Curve c;
      c.parameters = parameters;
      // A case whose steady window is not steady says so where it is drawn.
      c.label = prefix + row.case_id + parameters + (row.steady ? "" : " (not steady)");
      c.key = "case " + prefix + row.case_id;
      for (double d : *s.find("displacement_m")) c.x.push_back(1e3 * d);
      c.tau_pa = *s.find("shear_stress_pa");
      c.sigma_pa = *s.find("normal_stress_pa");
      c.ratio = observe::stress_ratios(c.tau_pa, c.sigma_pa);
      const auto& lid_position = *s.find("lid_position_m");
      for (double z : lid_position) c.lid_rise_mm.push_back(1e3 * (z - lid_position.front()));
      if (sigma_column < columns.size()) set_points.insert(row.parameters[sigma_column]);
      for (const auto& y : reader.read_yield_points(row.case_id)) failure_set_points.insert(y.sigma_set_pa);
      if (!o.mean) ++shown;
      members.push_back(std::move(c));
    }
    if (members.empty()) continue;
    if (o.mean) {
      ++shown;
      curves.push_back(mean_curve(members,
                                  prefix + "mean of " + std::to_string(members.size()) +
                                      (members.size() == 1 ? " seed" : " seeds") + parameters,
                                  "mean " + prefix + parameters));
    } else {
      for (auto& c : members) curves.push_back(std::move(c));
    }
  }

  // Steady tau/sigma against the swept column with the most values (the first of
  // equals); one series per value of the other swept columns, except those that follow
  // the axis one to one (mu_wall inheriting mu).
  std::size_t axis = columns.size(), most = 1;
  for (std::size_t c : varying) {
    if (reader.layout().is_text(c)) continue;  // a model's name is a series, never the x axis
    std::set<double> distinct;
    for (const auto& v : values) distinct.insert(v[c]);
    if (distinct.size() > most) most = distinct.size(), axis = c;
  }
  if (axis == columns.size()) return;
  if (steady_axis.empty()) steady_axis = columns[axis];
  if (columns[axis] != steady_axis) {
    steady_notes.push_back(path + " sweeps " + columns[axis] + ", not " + steady_axis + ": not shown");
    return;
  }
  std::vector<std::size_t> series_columns;
  for (std::size_t c : varying) {
    if (c == axis) continue;
    std::map<double, std::set<double>> per_axis_value;
    for (const auto& v : values) per_axis_value[v[axis]].insert(v[c]);
    const bool one_to_one =
        std::all_of(per_axis_value.begin(), per_axis_value.end(), [](const auto& p) { return p.second.size() == 1; });
    // ... and monotone along it (an inherited or zipped axis); a second fitted
    // parameter is one to one by chance, in no order.
    bool rising = true, falling = true;
    for (auto it = per_axis_value.begin(); one_to_one && std::next(it) != per_axis_value.end(); ++it) {
      rising = rising && *std::next(it)->second.begin() >= *it->second.begin();
      falling = falling && *std::next(it)->second.begin() <= *it->second.begin();
    }
    if (!(one_to_one && (rising || falling))) series_columns.push_back(c);
  }
  std::map<std::vector<double>, SteadySeries> by_series;
  for (const observe::Group& group : groups) {
    const std::vector<double>& first = values[group.members.front()];
    std::vector<double> key;
    std::string name = prefix;
    for (std::size_t c : series_columns) {
      key.push_back(first[c]);
      name += (name.empty() ? "" : " ") + columns[c] + "=" +
              store::parameter_text(reader.layout(), *done[group.members.front()], c);
    }
    SteadySeries& series = by_series[key];
    series.name = name;
    if (sigma_column < columns.size()) series.sigma_pre_pa = first[sigma_column];
    for (const std::size_t m : group.members) {
      if (done[m]->sigma_steady_pa == 0) continue;
      series.force_ratios[first[axis]].push_back(done[m]->force_ratio_steady);
      series.stress_ratios[first[axis]].push_back(
          observe::stress_ratio(done[m]->tau_steady_pa, done[m]->sigma_steady_pa));
    }
  }
  // Points that vary several parameters at once (a fit over two or more): every series
  // a single point, no line to draw through them.
  const bool scattered = by_series.size() > 1 && std::all_of(by_series.begin(), by_series.end(), [](const auto& kv) {
                           return kv.second.force_ratios.size() <= 1;
                         });
  if (scattered) {
    std::string names;
    for (std::size_t c : varying) names += (names.empty() ? "" : ", ") + columns[c];
    steady_notes.push_back(path + " varies " + names +
                           " together: no steady line against one of them (a fit: see its posterior panels)");
    return;
  }
  for (auto& [key, series] : by_series) steady.push_back(std::move(series));
}

// Measured files: their preshear runs as curves (what the simulated shear at sigma_pre
// compares with), their levels' steady ratios for the band.
struct MeasuredCurves {
  std::vector<Curve> curves;
  std::vector<observe::LevelTarget> levels;
};

MeasuredCurves read_measured_curves(const PlotOptions& o) {
  MeasuredCurves out;
  auto& measured = out.curves;
  auto& levels = out.levels;
  for (const auto& path : o.measured) {
    const measured::MeasuredData data = measured::read_measured_csv(path);
    try {
      for (auto& level : observe::calibration_targets(data)) levels.push_back(std::move(level));
    } catch (const std::invalid_argument& e) {
      std::cerr << "warning: " << path << ": " << e.what() << ": no steady value from it\n";
    }
    const std::string name = data.metadata.count("name") ? data.metadata.at("name") : path;
    std::size_t runs = 0;
    for (const auto& test : data.tests) runs += test.phase != "shear";
    for (std::size_t t = 0; t < data.tests.size(); ++t) {
      const auto& test = data.tests[t];
      if (test.phase == "shear" || test.samples.empty()) continue;  // shear to failure: another normal stress
      Curve c;
      c.measured = true;
      c.label = name;
      if (runs > 1)
        c.label += " test " + test.id + (test.interval >= 0 ? " interval " + std::to_string(test.interval) : "");
      c.key = "measured " + path + " run " + std::to_string(t);
      bool displacement = true, time = true, point = true;
      for (const auto& s : test.samples) {
        displacement = displacement && std::isfinite(s.displacement_m);
        time = time && std::isfinite(s.time_s);
        point = point && s.point >= 0;
      }
      c.has_displacement = displacement;
      c.x_label = displacement ? "displacement (mm)" : time ? "time (s)" : point ? "point no." : "sample no.";
      for (std::size_t k = 0; k < test.samples.size(); ++k) {
        const auto& s = test.samples[k];
        c.x.push_back(displacement ? 1e3 * s.displacement_m
                      : time       ? s.time_s
                      : point      ? static_cast<double>(s.point)
                                   : static_cast<double>(k + 1));
        c.ratio.push_back(observe::stress_ratio(s.shear_stress_pa, s.normal_stress_pa));
        c.tau_pa.push_back(s.shear_stress_pa);
        c.sigma_pa.push_back(s.normal_stress_pa);
      }
      measured.push_back(std::move(c));
    }
  }
  return out;
}

// The curve panels: tau/sigma, tau, sigma with the set points, the lid rise, and a panel
// per x label of the measured runs without a displacement; one look per curve in all.
std::vector<plot::PlotPanel> curve_panels(const ArchiveCurves& in, const std::vector<Curve>& on_mm,
                                          const std::vector<Curve>& without_mm, const PlotOptions& o) {
  const auto& curves = in.curves;
  const auto& set_points = in.set_points;
  const auto& failure_set_points = in.failure_set_points;
  // One look per curve, the same in every panel.
  struct Styled {
    const Curve* curve;
    plot::SeriesStyle style;
  };
  std::vector<Styled> styled;
  std::size_t index = 0;
  for (const auto& c : curves) styled.push_back({&c, plot::series_style(index++)});
  for (const auto& c : on_mm)
    styled.push_back({&c, o.mean ? plot::SeriesStyle{"#000000", "6,4"} : plot::series_style(index++, true)});
  for (const auto& c : without_mm) styled.push_back({&c, plot::series_style(index++, true)});
  auto series = [](const Styled& s, const std::vector<double>& y) {
    return plot::PlotSeries{.label = s.curve->label,
                            .key = s.curve->key,
                            .x = s.curve->x,
                            .y = y,
                            .color = s.style.color,
                            .dash = s.style.dash};
  };

  plot::PlotPanel ratio{.title = "shear / normal stress", .x_label = "displacement (mm)", .y_label = "tau / sigma"};
  plot::PlotPanel tau{.title = "shear stress", .x_label = "displacement (mm)", .y_label = "tau (Pa)"};
  plot::PlotPanel sigma{.title = "normal stress (servo lid)", .x_label = "displacement (mm)", .y_label = "sigma (Pa)"};
  plot::PlotPanel lid{.title = "lid rise (dilation)", .x_label = "displacement (mm)", .y_label = "lid rise (mm)"};
  std::map<std::string, plot::PlotPanel> by_point;  // x label -> panel of the runs without displacement
  for (const auto& s : styled) {
    if (!s.curve->has_displacement) {
      plot::PlotPanel& p = by_point[s.curve->x_label];
      p.title = "measured without displacement: tau / sigma";
      p.x_label = s.curve->x_label;
      p.y_label = "tau / sigma";
      p.series.push_back(series(s, s.curve->ratio));
      continue;
    }
    ratio.series.push_back(series(s, s.curve->ratio));
    tau.series.push_back(series(s, s.curve->tau_pa));
    sigma.series.push_back(series(s, s.curve->sigma_pa));
    if (!s.curve->lid_rise_mm.empty()) lid.series.push_back(series(s, s.curve->lid_rise_mm));
  }
  for (double sp : set_points) {
    sigma.markers.push_back({.kind = plot::PlotMarker::Kind::HorizontalLine,
                             .value = sp,
                             .label = "servo set point (sigma_pre)",
                             .color = "#000000",
                             .dash = "3,3",
                             .css_class = "setpoint"});
  }
  for (double sp : failure_set_points) {
    sigma.markers.push_back({.kind = plot::PlotMarker::Kind::HorizontalLine,
                             .value = sp,
                             .label = "shear-to-failure set point",
                             .color = "#888888",
                             .dash = "1,3",
                             .css_class = "failure-setpoint"});
  }
  if (!on_mm.empty()) {
    ratio.note = "measured tau/sigma compares with the simulated F_s/F_n (steady panel), not this one";
  }
  std::vector<plot::PlotPanel> panels{ratio, tau, sigma};
  if (!lid.series.empty()) panels.push_back(lid);
  for (auto& [label, panel] : by_point) panels.push_back(std::move(panel));

  return panels;
}

// The steady ratios against the swept axis, with a band per measured sigma_pre and where
// the simulated F_s/F_n crosses it.
plot::PlotPanel steady_panel(const ArchiveCurves& in, const std::vector<observe::LevelTarget>& levels,
                             const PlotOptions& o) {
  const auto& steady_axis = in.steady_axis;
  const auto& steady = in.steady;
  const auto& steady_notes = in.steady_notes;
  plot::PlotPanel p{
      .title = "steady ratios (second half of the shear)", .x_label = steady_axis, .y_label = "F_s / F_n, tau / sigma"};
  std::vector<std::string> notes = steady_notes;
  // The measured levels grouped by sigma_pre (within 25 %): one band each.
  std::vector<MeasuredLevelGroup> bands;
  std::vector<const observe::LevelTarget*> sorted;
  for (const auto& l : levels) sorted.push_back(&l);
  std::sort(sorted.begin(), sorted.end(), [](auto* a, auto* b) { return a->sigma_pre_pa < b->sigma_pre_pa; });
  std::vector<double> first_sigma;
  std::vector<std::vector<double>> band_sigmas;
  for (const auto* l : sorted) {
    if (bands.empty() || l->sigma_pre_pa > 1.25 * first_sigma.back()) {
      bands.emplace_back();
      first_sigma.push_back(l->sigma_pre_pa);
      band_sigmas.emplace_back();
    }
    bands.back().ratios.push_back(l->preshear_ratio);
    bands.back().variances.push_back(l->preshear_ratio_variance);
    band_sigmas.back().push_back(l->sigma_pre_pa);
  }
  const char* const band_colors[] = {"#555555", "#b8860b", "#8b008b", "#2f4f4f"};
  for (std::size_t b = 0; b < bands.size(); ++b) {
    MeasuredLevelGroup& g = bands[b];
    g.sigma_pre_pa = observe::mean(band_sigmas[b]);
    const observe::SampleStatistics stats = observe::sample_statistics(g.ratios);
    g.mean = stats.mean;
    // Over the levels when there are several; one level's own (batch-means) sd else.
    g.sd = g.ratios.size() > 1 ? stats.sd : std::sqrt(g.variances.front());
    const std::string what =
        g.ratios.size() > 1 ? "sd over " + std::to_string(g.ratios.size()) + " levels" : "sd of 1 level";
    p.markers.push_back({.kind = plot::PlotMarker::Kind::HorizontalBand,
                         .value = g.mean,
                         .lo = g.mean - g.sd,
                         .hi = g.mean + g.sd,
                         .label = o.measured_label + " steady " + format("%.3f", g.mean) + " +- " +
                                  format("%.3f", g.sd) + " (" + what + " at " + format("%.0f", g.sigma_pre_pa) + " Pa)",
                         .color = band_colors[b % 4],
                         .css_class = "measured-band"});
  }
  for (std::size_t k = 0; k < steady.size(); ++k) {
    const SteadySeries& st = steady[k];
    const std::string suffix = st.name.empty() ? "" : " " + st.name;
    // Dark colours of their own (a steady series is no case of the curve panels); F_s/F_n
    // solid, tau/sigma dashed in the same colour.
    const char* const steady_colors[] = {"#222222", "#b15928", "#6a3d9a", "#01665e", "#8c2d04", "#2b3a67"};
    auto points = [&](const std::map<double, std::vector<double>>& by_value, const std::string& what,
                      const std::string& dash) {
      plot::PlotSeries s{.label = what + ", mean +- sd over seeds" + suffix,
                         .key = "steady " + what + suffix,
                         .color = steady_colors[k % 6],
                         .dash = dash,
                         .markers = true};
      for (const auto& [value, ratios] : by_value) {
        if (ratios.empty()) continue;
        const observe::SampleStatistics stats = observe::sample_statistics(ratios);
        s.x.push_back(value);
        s.y.push_back(stats.mean);
        s.y_error.push_back(ratios.size() > 1 ? stats.sd : 0.0);
      }
      return s;
    };
    const plot::PlotSeries s = points(st.force_ratios, "F_s/F_n", k < 6 ? "" : "9,3,2,3");
    p.series.push_back(s);
    p.series.push_back(points(st.stress_ratios, "tau/sigma (area-corrected)", k < 6 ? "5,3" : "2,3"));
    if (bands.empty() || s.x.empty()) continue;
    // The band of the nearest sigma_pre (the only one if the series' is unknown).
    std::size_t nearest = 0;
    if (std::isfinite(st.sigma_pre_pa) && st.sigma_pre_pa > 0) {
      for (std::size_t b = 1; b < bands.size(); ++b) {
        if (std::abs(std::log(bands[b].sigma_pre_pa / st.sigma_pre_pa)) <
            std::abs(std::log(bands[nearest].sigma_pre_pa / st.sigma_pre_pa))) {
          nearest = b;
        }
      }
    }
    const MeasuredLevelGroup& band = bands[nearest];
    const std::string who = st.name.empty() ? "" : " (" + st.name + ")";
    if (std::isfinite(st.sigma_pre_pa) && st.sigma_pre_pa > 0 &&
        std::abs(std::log(band.sigma_pre_pa / st.sigma_pre_pa)) > std::log(1.25)) {
      notes.push_back("measured at sigma_pre " + format("%.0f", band.sigma_pre_pa) + " Pa, simulated at " +
                      format("%.0f", st.sigma_pre_pa) + " Pa");
    }
    const std::vector<double> at = crossings(s.x, s.y, band.mean);
    if (at.size() == 1) {
      const std::string text = steady_axis + " = " + format("%.2f", at.front());
      p.markers.push_back(
          {.kind = plot::PlotMarker::Kind::VerticalLine,
           .value = at.front(),
           .label = "F_s/F_n crosses the measured mean at " + steady_axis + " = " + format("%.3f", at.front()) + who,
           .text = text,
           .color = s.color,
           .dash = "1,2",
           .css_class = "crossing"});
    } else if (at.empty()) {
      const auto [lo, hi] = std::minmax_element(s.y.begin(), s.y.end());
      notes.insert(notes.begin(), "F_s/F_n never crosses the measured " + format("%.3f", band.mean) + " (simulated " +
                                      format("%.3f", *lo) + " .. " + format("%.3f", *hi) + ")" + who);
    } else {
      std::string list;
      for (double x : at) list += (list.empty() ? "" : ", ") + format("%.2f", x);
      notes.insert(notes.begin(), "F_s/F_n crosses the measured " + format("%.3f", band.mean) + " " +
                                      std::to_string(at.size()) + " times (" + steady_axis + " = " + list +
                                      "): no single " + steady_axis + who);
    }
  }
  for (const auto& n : notes) p.note += (p.note.empty() ? "" : "; ") + n;
  return p;
}

int run_plot(const PlotOptions& o) {
  store::check_output_path(o.output);
  ArchiveCurves in;
  for (const auto& path : o.archives) add_archive(in, path, o);
  MeasuredCurves measured_files = read_measured_curves(o);
  auto& measured = measured_files.curves;
  const auto& curves = in.curves;
  if (curves.empty())
    throw InputError(o.archives.empty() ? "plot" : o.archives.front(), 0, "nothing to plot (no done cases)");
  std::vector<Curve> on_mm, without_mm;
  for (auto& c : measured) (c.has_displacement ? on_mm : without_mm).push_back(std::move(c));
  if (o.mean && on_mm.size() > 1) {
    Curve m =
        mean_curve(on_mm, o.measured_label + ": mean of " + std::to_string(on_mm.size()) + " files", "measured mean");
    on_mm = {std::move(m)};
  }

  std::vector<plot::PlotPanel> panels = curve_panels(in, on_mm, without_mm, o);
  if (!in.steady.empty()) panels.push_back(steady_panel(in, measured_files.levels, o));
  for (const auto& path : o.archives) {
    for (auto& p : fit_panels(path, o.archives.size() > 1 ? path + ": " : "")) panels.push_back(std::move(p));
    for (auto& p : diagnosis_panels(path, o.archives.size() > 1 ? path + ": " : "")) panels.push_back(std::move(p));
  }
  write_text_atomically(o.output, plot::render_svg(panels, 2));
  std::cout << "written " << o.output << " (" << panels.size() << " panels)\n";
  return 0;
}

}  // namespace

Runner add_plot_command(CLI::App& app) {
  auto o = std::make_shared<PlotOptions>();
  CLI::App* c = app.add_subcommand(
      "plot",
      "Draw archives as SVG: tau/sigma, tau (Pa), sigma with the servo set points, and the lid rise against the\n"
      "displacement for each case (or the seed mean with --mean), one look per case in every panel; measured\n"
      "preshear runs (dashed) from cofsweep-measured CSV files beside them (runs without a displacement, as from\n"
      "RheoCompass, in a panel of their own against the point number or time); and the steady F_s/F_n and\n"
      "tau/sigma against the swept parameter, one series per value of the other swept parameters (never averaged\n"
      "across normal stresses), with the measured steady tau/sigma as a band (mean +- sd over the levels) and\n"
      "the parameter where the simulated F_s/F_n crosses it (or a note that it never does, or more than once).\n"
      "A fit archive (cofsweep fit) also gets the posterior of each fitted parameter and, for one parameter,\n"
      "the surrogate's mean +- sd of each feature with the measured target band and the simulated points, and\n"
      "the measured against the best-fit stresses (the yield locus with --objective yield-locus; the\n"
      "curve along the displacement with --objective curve). A diagnosis archive (cofsweep diagnose) also gets\n"
      "the standardized residuals of the base and the chosen model per feature, their stresses against the\n"
      "measured ones, and each candidate's screening step against the base model's misfit.\n"
      "The legend is outside the plot areas (beside the last panel or below the panels).\n"
      "Example: cofsweep plot sweep.h5 --mean --measured lab.csv -o sweep.svg");
  c->add_option("archives", o->archives, "archives (HDF5)")->check(CLI::ExistingFile);
  c->add_option("--measured", o->measured, "measured data to show beside the simulation (CSV)")
      ->check(CLI::ExistingFile);
  c->add_option("--case", o->cases, "only these case ids (default: all, at most --max-cases curves)");
  c->add_option("--max-cases", o->max_cases, "at most this many simulated curves")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  c->add_option("--measured-label", o->measured_label, "legend name of the measured data")->capture_default_str();
  c->add_flag("--mean", o->mean, "one curve per parameter set: the mean over seeds (and over the measured files)");
  c->add_option("-o,--output", o->output, "SVG file to write")->capture_default_str();
  return [o] { return run_plot(*o); };
}

}  // namespace cofsweep::app
