// `cofsweep plot`: pictures of archives (and of measured data beside them), as SVG.
#include <CLI/CLI.hpp>

#include <cmath>
#include <iostream>
#include <map>

#include "app/commands.h"
#include "app/plot_fit.h"
#include "store/archive.h"
#include "store/output_path.h"
#include "common/input_error.h"
#include "observe/grouping.h"
#include "observe/measured_csv.h"
#include "observe/shear_curve.h"
#include "observe/statistics.h"
#include "plot/svg_plot.h"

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
  std::string label;
  std::string parameters;  // " mu=0.2 ..." of the swept columns
  std::vector<double> displacement_mm, ratio, sigma_pa, lid_rise_mm;
};

// Sample-by-sample mean of curves of equal length (cases of one config sample at the
// same displacements).
Curve mean_curve(const std::vector<Curve>& curves, const std::string& label) {
  Curve m = curves.front();
  m.label = label;
  std::size_t n = m.displacement_mm.size();
  for (const auto& c : curves) n = std::min(n, c.displacement_mm.size());
  for (auto* v : {&m.displacement_mm, &m.ratio, &m.sigma_pa, &m.lid_rise_mm}) v->resize(std::min(v->size(), n));
  for (std::size_t k = 0; k < n; ++k) {
    double r = 0, s = 0, l = 0;
    for (const auto& c : curves) {
      r += c.ratio[k];
      s += c.sigma_pa[k];
      l += k < c.lid_rise_mm.size() ? c.lid_rise_mm[k] : 0.0;
    }
    const double count = static_cast<double>(curves.size());
    m.ratio[k] = r / count;
    m.sigma_pa[k] = s / count;
    if (k < m.lid_rise_mm.size()) m.lid_rise_mm[k] = l / count;
  }
  return m;
}

int run_plot(const PlotOptions& o) {
  store::check_output_path(o.output);
  std::vector<plot::PlotSeries> ratio, sigma, lid;
  auto add = [&](const Curve& c, bool dashed, const std::string& color) {
    ratio.push_back({.label = c.label, .x = c.displacement_mm, .y = c.ratio, .color = color, .dashed = dashed});
    sigma.push_back({.x = c.displacement_mm, .y = c.sigma_pa, .color = color, .dashed = dashed});
    if (!c.lid_rise_mm.empty()) {
      lid.push_back({.x = c.displacement_mm, .y = c.lid_rise_mm, .color = color, .dashed = dashed});
    }
  };
  // Steady tau/sigma against the parameter that varies most, over all archives.
  std::map<std::string, std::map<double, std::vector<double>>> steady;  // column -> value -> ratios
  std::size_t shown = 0;
  for (const auto& path : o.archives) {
    const store::ArchiveReader reader(path);
    const auto& columns = reader.layout().parameter_columns;
    std::vector<std::vector<double>> values;
    for (const auto& r : reader.rows()) values.push_back(r.parameters);
    const std::vector<std::size_t> varying = observe::varying_columns(columns, values);
    std::map<std::vector<double>, std::vector<Curve>> groups;
    for (const auto& row : reader.rows()) {
      if (row.status != store::CaseStatus::Done) continue;
      for (std::size_t c = 0; c < columns.size(); ++c) {
        if (columns[c] != "seed" && row.sigma_steady_pa != 0) {
          steady[columns[c]][row.parameters[c]].push_back(observe::stress_ratio(row.tau_steady_pa, row.sigma_steady_pa));
        }
      }
      if (!o.cases.empty() && std::find(o.cases.begin(), o.cases.end(), row.case_id) == o.cases.end()) continue;
      const store::SeriesData s = reader.read_series(row.case_id);
      Curve c;
      std::vector<double> key;
      for (std::size_t v : varying) {
        key.push_back(row.parameters[v]);
        char buf[64];
        std::snprintf(buf, sizeof buf, " %s=%g", columns[v].c_str(), row.parameters[v]);
        c.parameters += buf;
      }
      const std::string prefix = o.archives.size() > 1 ? path + ": " : "";
      c.label = prefix + row.case_id + c.parameters;
      for (double d : *s.find("displacement_m")) c.displacement_mm.push_back(1e3 * d);
      c.ratio = observe::stress_ratios(*s.find("shear_stress_pa"), *s.find("normal_stress_pa"));
      c.sigma_pa = *s.find("normal_stress_pa");
      const auto& lid_position = *s.find("lid_position_m");
      for (double z : lid_position) c.lid_rise_mm.push_back(1e3 * (z - lid_position.front()));
      groups[key].push_back(std::move(c));
    }
    for (auto& [key, curves] : groups) {
      if (o.mean) {
        const std::string label = (o.archives.size() > 1 ? path + ": " : "") + "mean of " +
                                  std::to_string(curves.size()) + " seeds" + curves.front().parameters;
        if (shown++ < o.max_cases) add(mean_curve(curves, label), false, "");
      } else {
        for (const auto& c : curves) {
          if (shown++ < o.max_cases) add(c, false, "");
        }
      }
    }
  }
  std::vector<Curve> measured;
  for (const auto& path : o.measured) {
    const observe::MeasuredData data = observe::read_measured_csv(path);
    for (const auto& test : data.tests) {
      if (test.phase == "preshear") continue;
      Curve c;
      c.label = (data.metadata.count("name") ? data.metadata.at("name") : path) + (data.tests.size() > 1 ? " test " + test.id : "");
      for (const auto& s : test.samples) {
        const double x = std::isfinite(s.displacement_m) ? 1e3 * s.displacement_m : static_cast<double>(s.point);
        c.displacement_mm.push_back(x);
        c.ratio.push_back(observe::stress_ratio(s.shear_stress_pa, s.normal_stress_pa));
        c.sigma_pa.push_back(s.normal_stress_pa);
      }
      measured.push_back(std::move(c));
    }
  }
  if (o.mean && measured.size() > 1) {
    add(mean_curve(measured, o.measured_label + ": mean of " + std::to_string(measured.size()) + " files"), true,
        "#000000");
  } else {
    for (const auto& c : measured) add(c, true, "");
  }
  if (ratio.empty()) throw InputError(o.archives.empty() ? "plot" : o.archives.front(), 0, "nothing to plot (no done cases)");

  std::vector<plot::PlotPanel> panels;
  panels.push_back(
      {.title = "shear / normal stress", .x_label = "displacement (mm)", .y_label = "tau / sigma", .series = ratio});
  panels.push_back(
      {.title = "normal stress (servo lid)", .x_label = "displacement (mm)", .y_label = "sigma (Pa)", .series = sigma});
  if (!lid.empty()) {
    panels.push_back(
        {.title = "lid rise (dilation)", .x_label = "displacement (mm)", .y_label = "lid rise (mm)", .series = lid});
  }
  // The swept parameter with the most values, if any.
  std::string axis;
  std::size_t most = 1;
  for (const auto& [column, values] : steady) {
    if (values.size() > most) most = values.size(), axis = column;
  }
  if (!axis.empty()) {
    plot::PlotSeries s{.label = "mean +- sd over seeds", .markers = true};
    for (const auto& [value, ratios] : steady[axis]) {
      const observe::SampleStatistics stats = observe::sample_statistics(ratios);
      s.x.push_back(value);
      s.y.push_back(stats.mean);
      s.y_error.push_back(ratios.size() > 1 ? stats.sd : 0.0);
    }
    panels.push_back(
        {.title = "steady tau/sigma (second half of the shear)", .x_label = axis, .y_label = "tau / sigma", .series = {s}});
  }
  // A fit archive (cofsweep fit) adds its own panels: surrogate, posterior, best fit.
  for (const auto& path : o.archives) {
    const store::ArchiveReader reader(path, store::ArchiveReader::Rows::Skip);
    if (const auto fit = reader.read_result_group("fit")) {
      for (auto& panel : fit_panels(*fit, path)) panels.push_back(std::move(panel));
    }
  }
  observe::write_text_atomically(o.output, plot::render_svg(panels, 2));
  std::cout << "written " << o.output << " (" << panels.size() << " panels)\n";
  return 0;
}

}  // namespace

Runner add_plot_command(CLI::App& app) {
  auto o = std::make_shared<PlotOptions>();
  CLI::App* c = app.add_subcommand(
      "plot",
      "Draw archives as SVG: tau/sigma, sigma and the lid rise against the displacement for each case (or the seed\n"
      "mean with --mean), measured curves (dashed) from cofsweep-measured CSV files beside them, and the steady\n"
      "tau/sigma against the swept parameter. A fit archive (cofsweep fit) adds the surrogate of each measured\n"
      "level's preshear ratio with the simulations, the measured band and the interval, the posterior of each\n"
      "parameter, and the measured against the best-fit stresses (the yield locus with --objective yield-locus).\n"
      "Example: cofsweep plot sweep.h5 --measured lab.csv -o sweep.svg");
  c->add_option("archives", o->archives, "archives (HDF5)")->check(CLI::ExistingFile);
  c->add_option("--measured", o->measured, "measured data to show beside the simulation (CSV)")->check(CLI::ExistingFile);
  c->add_option("--case", o->cases, "only these case ids (default: all, at most 12 curves)");
  c->add_option("--measured-label", o->measured_label, "legend name of the measured data")->capture_default_str();
  c->add_flag("--mean", o->mean, "one curve per parameter set: the mean over seeds (and over the measured files)");
  c->add_option("-o,--output", o->output, "SVG file to write")->capture_default_str();
  return [o] { return run_plot(*o); };
}

}  // namespace cofsweep::app
