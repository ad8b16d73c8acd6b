#include "app/plot_fit.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "common/input_error.h"

namespace cofsweep::app {

namespace {

const store::ResultGroup::Dataset* find_dataset(const store::ResultGroup& g, const std::string& name) {
  for (const auto& d : g.datasets) {
    if (d.name == name) return &d;
  }
  return nullptr;
}
const store::ResultGroup* find_group(const store::ResultGroup& g, const std::string& name) {
  for (const auto& sub : g.groups) {
    if (sub.name == name) return &sub;
  }
  return nullptr;
}
double number(const store::ResultGroup& g, const std::string& name, double fallback = NAN) {
  for (const auto& [key, value] : g.numbers) {
    if (key == name) return value;
  }
  return fallback;
}
std::string text(const store::ResultGroup& g, const std::string& name) {
  for (const auto& [key, value] : g.texts) {
    if (key == name) return value;
  }
  return {};
}

// The feature names of the group's "features" text ("a; b; c").
std::vector<std::string> feature_names(const store::ResultGroup& g) {
  std::vector<std::string> names;
  const std::string all = text(g, "features");
  std::size_t start = 0;
  while (start <= all.size() && !all.empty()) {
    const std::size_t end = all.find("; ", start);
    names.push_back(all.substr(start, end == std::string::npos ? std::string::npos : end - start));
    if (end == std::string::npos) break;
    start = end + 2;
  }
  return names;
}

plot::PlotSeries vertical(const std::string& label, double x, double lo, double hi, const std::string& color,
                          bool dashed) {
  return {.label = label, .x = {x, x}, .y = {lo, hi}, .color = color, .dashed = dashed};
}

std::string format(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

}  // namespace

std::vector<plot::PlotPanel> fit_panels(const store::ResultGroup& fit, const std::string& source) {
  const auto* measured = find_dataset(fit, "measured_features");
  const auto* variance = find_dataset(fit, "measured_variance");
  const auto* simulated = find_dataset(fit, "simulated");
  if (!measured || !variance || !simulated || simulated->columns <= measured->values.size()) {
    throw InputError(source, 0, "its /fit group lacks measured_features, measured_variance or simulated");
  }
  const std::size_t k = measured->values.size(), d = simulated->columns - k;
  const std::vector<std::string> names = feature_names(fit);
  const auto* scatter = find_dataset(fit, "seed_scatter_sd");
  const double confidence = number(fit, "confidence", 0.9);
  // The parameters, in the column order of `simulated`: the posterior groups' names.
  std::vector<std::string> parameters;
  for (const auto& g : fit.groups) {
    if (g.name.rfind("posterior_", 0) == 0) parameters.push_back(g.name.substr(10));
  }
  std::vector<plot::PlotPanel> panels;
  const std::string interval = format("%.0f %% interval", 100 * confidence);

  // 1. The surrogate of each level's preshear ratio along the parameter (one parameter).
  const store::ResultGroup* surrogate = find_group(fit, "surrogate");
  if (surrogate && d == 1 && parameters.size() == 1) {
    const auto* theta = find_dataset(*surrogate, "theta");
    const auto* mean = find_dataset(*surrogate, "mean");
    const auto* sd = find_dataset(*surrogate, "sd");
    const std::string& p = parameters.front();
    const double estimate = number(fit, p), lo = number(fit, p + "_ci_low"), hi = number(fit, p + "_ci_high");
    std::size_t shown = 0;
    for (std::size_t f = 0; f < k && theta && mean && sd && shown < 4; ++f) {
      const std::string name = f < names.size() ? names[f] : "feature " + std::to_string(f + 1);
      if (name.find("preshear") == std::string::npos && k > 1) continue;
      ++shown;
      plot::PlotSeries m{.label = "surrogate mean", .color = "#1f77b4"};
      plot::PlotSeries up{.label = "+- 1.645 sd (surrogate)", .color = "#1f77b4", .dashed = true}, down = up;
      down.label.clear();
      for (std::size_t i = 0; i < theta->values.size(); ++i) {
        m.x.push_back(theta->values[i]);
        m.y.push_back(mean->values[i * k + f]);
        up.x.push_back(theta->values[i]);
        down.x.push_back(theta->values[i]);
        up.y.push_back(mean->values[i * k + f] + 1.645 * sd->values[i * k + f]);
        down.y.push_back(mean->values[i * k + f] - 1.645 * sd->values[i * k + f]);
      }
      plot::PlotSeries runs{.label = "simulations (F_s/F_n)", .color = "#d62728", .markers = true, .line = false};
      for (std::size_t r = 0; r * simulated->columns < simulated->values.size(); ++r) {
        runs.x.push_back(simulated->values[r * simulated->columns]);
        runs.y.push_back(simulated->values[r * simulated->columns + d + f]);
      }
      double y_lo = *std::min_element(m.y.begin(), m.y.end()), y_hi = *std::max_element(m.y.begin(), m.y.end());
      for (double y : runs.y) y_lo = std::min(y_lo, y), y_hi = std::max(y_hi, y);
      const double x_lo = theta->values.front(), x_hi = theta->values.back();
      const double value = measured->values[f], band = std::sqrt(std::max(0.0, variance->values[f]));
      plot::PlotSeries meas{.label = "measured +- sd", .x = {x_lo, x_hi}, .y = {value, value}, .color = "#000000"};
      plot::PlotSeries meas_up{.x = {x_lo, x_hi}, .y = {value + band, value + band}, .color = "#7f7f7f", .dashed = true};
      plot::PlotSeries meas_down{.x = {x_lo, x_hi}, .y = {value - band, value - band}, .color = "#7f7f7f", .dashed = true};
      y_lo = std::min(y_lo, value - band), y_hi = std::max(y_hi, value + band);
      std::vector<plot::PlotSeries> series{m, up, down, runs, meas, meas_up, meas_down};
      if (std::isfinite(estimate)) {
        series.push_back(vertical(p + " = " + format("%.3g", estimate), estimate, y_lo, y_hi, "#2ca02c", false));
      }
      if (std::isfinite(lo) && std::isfinite(hi)) {
        series.push_back(vertical(interval + " [" + format("%.3g", lo) + ", " + format("%.3g", hi) + "]", lo, y_lo,
                                  y_hi, "#2ca02c", true));
        series.push_back(vertical("", hi, y_lo, y_hi, "#2ca02c", true));
      }
      panels.push_back({.title = "fit: " + name + " against " + p, .x_label = p, .y_label = "tau / sigma (measured), F_s / F_n",
                        .series = std::move(series)});
    }
  }

  // 2. The posterior of each parameter with its interval.
  for (const auto& p : parameters) {
    const store::ResultGroup* posterior = find_group(fit, "posterior_" + p);
    const auto* theta = posterior ? find_dataset(*posterior, "theta") : nullptr;
    const auto* probability = posterior ? find_dataset(*posterior, "probability") : nullptr;
    if (!theta || !probability || theta->values.empty()) continue;
    plot::PlotSeries s{.label = "posterior", .x = theta->values, .y = probability->values, .color = "#1f77b4"};
    const double top = *std::max_element(s.y.begin(), s.y.end());
    std::vector<plot::PlotSeries> series{s};
    const double estimate = number(fit, p), lo = number(fit, p + "_ci_low"), hi = number(fit, p + "_ci_high");
    const bool identifiable = number(fit, p + "_identifiable", 1.0) != 0.0;
    if (std::isfinite(estimate)) {
      series.push_back(vertical(p + " = " + format("%.3g", estimate) + (identifiable ? "" : " (not identifiable)"),
                                estimate, 0, top, "#2ca02c", false));
    }
    if (std::isfinite(lo) && std::isfinite(hi)) {
      series.push_back(vertical(interval, lo, 0, top, "#2ca02c", true));
      series.push_back(vertical("", hi, 0, top, "#2ca02c", true));
    }
    panels.push_back({.title = "posterior of " + p + " (" + text(fit, "objective") + ")", .x_label = p,
                      .y_label = "probability (per grid point)", .series = std::move(series)});
  }

  // 3. Measured against best fit, as stresses: tau = ratio x sigma at each feature's normal
  // stress (a yield locus for --objective yield-locus), with their bands.
  const auto* stress = find_dataset(fit, "feature_normal_stress_pa");
  const auto* best = find_dataset(fit, "best_fit_mean");
  const auto* best_sd = find_dataset(fit, "best_fit_sd");
  if (stress && best && best_sd && stress->values.size() == k && best->values.size() == k) {
    plot::PlotSeries meas{.label = "measured +- sd", .color = "#000000", .markers = true, .line = false};
    plot::PlotSeries sim{.label = "best fit +- sd (surrogate and seed scatter)", .color = "#d62728", .markers = true,
                         .line = false};
    for (std::size_t f = 0; f < k; ++f) {
      const double sigma = stress->values[f];
      const double seed = scatter && f < scatter->values.size() ? scatter->values[f] : 0.0;
      meas.x.push_back(sigma);
      meas.y.push_back(measured->values[f] * sigma);
      meas.y_error.push_back(std::sqrt(std::max(0.0, variance->values[f])) * sigma);
      // The simulated points a hair to the right, so that both error bars show.
      sim.x.push_back(sigma * 1.01);
      sim.y.push_back(best->values[f] * sigma);
      sim.y_error.push_back(std::hypot(best_sd->values[f], seed) * sigma);
    }
    panels.push_back({.title = k > 1 ? "measured and best-fit yield points" : "measured and best-fit preshear",
                      .x_label = "sigma (Pa)", .y_label = "tau (Pa)", .series = {meas, sim}});
  }
  if (panels.empty()) throw InputError(source, 0, "its /fit group has nothing to plot (no posterior, no surrogate)");
  return panels;
}

}  // namespace cofsweep::app
