// `cofsweep export-measured`: simulated cases as a measured file, in the stresses a
// rotational tester would read (docs/fit.md, "Features"): for code-to-code comparisons
// and for calibrations against a known truth (with --noise).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <numbers>
#include <optional>
#include <random>

#include "app/commands.h"
#include "common/input_error.h"
#include "config/schema.h"
#include "measured/measured_csv.h"
#include "store/archive.h"
#include "store/output_path.h"

namespace cofsweep::app {

namespace {

struct ExportOptions {
  std::string archive;
  std::vector<std::string> cases;
  std::string output;
  double noise = 0;
  std::uint64_t noise_seed = 1;
  bool force = false;
  bool report = false;  // --report: an analysis report's shape, one reading per point
};

// One reading: what an analysis report keeps of an interval (its preshear point or its
// yield point), with the noise of one reading.
measured::MeasuredTest reading_of(const std::string& test, const std::string& phase, long interval, double sigma_pa,
                                  double force_ratio, double noise, std::mt19937_64& rng) {
  std::normal_distribution<double> gauss(0.0, 1.0);
  measured::MeasuredTest run{.id = test, .phase = phase, .interval = interval};
  run.samples.push_back({.normal_stress_pa = sigma_pa * (1 + noise * gauss(rng)),
                         .shear_stress_pa = force_ratio * sigma_pa * (1 + noise * gauss(rng))});
  return run;
}

// One run of the measured file from a series: sigma as simulated, tau the annular
// equivalent F_s/F_n x sigma (the force ratio on a constant area), plus noise.
measured::MeasuredTest run_of(const std::string& test, const std::string& phase, long interval,
                              const store::SeriesData& s, double noise, std::mt19937_64& rng) {
  const auto* d = s.find("displacement_m");
  const auto* fs = s.find("shear_force_n");
  const auto* fn = s.find("normal_force_n");
  const auto* sigma = s.find("normal_stress_pa");
  const auto* lid = s.find("lid_position_m");
  if (!d || !fs || !fn || !sigma) throw InputError(test, 0, "the case has no shear series");
  std::normal_distribution<double> gauss(0.0, 1.0);
  measured::MeasuredTest run{.id = test, .phase = phase, .interval = interval};
  for (std::size_t k = 0; k < d->size(); ++k) {
    const double ratio = (*fn)[k] != 0 ? (*fs)[k] / (*fn)[k] : 0.0;
    const double tau = ratio * (*sigma)[k];
    run.samples.push_back({.normal_stress_pa = (*sigma)[k] * (1 + noise * gauss(rng)),
                           .shear_stress_pa = tau * (1 + noise * gauss(rng)),
                           .displacement_m = (*d)[k] - d->front(),
                           .lid_height_m = lid && k < lid->size() ? (*lid)[k] : std::nan("")});
  }
  return run;
}

// The apparatus of a case as a measured file states it (the same for every case of one
// file: one instrument), and the bed it consolidated: the sample height at the end of
// the consolidation and the bulk density of its particles in the cell below it.
struct Apparatus {
  double cell_diameter_m = 0, ring_height_m = 0, flange_width_m = 0, shear_velocity_m_s = 0, particle_diameter_m = 0;
  bool operator==(const Apparatus&) const = default;
};

Apparatus apparatus_of(const shear::CaseParameters& p) {
  return {.cell_diameter_m = p.cell.cell_diameter_m,
          .ring_height_m = p.cell.ring_height_m,
          .flange_width_m = p.cell.flange_width_m,
          .shear_velocity_m_s = p.v_ring_m_s,
          .particle_diameter_m = p.particle_diameter_m};
}

// "rho_b_kg_m3=... sample_height_m=...", the instrument_level_<test> keys of the bed.
std::string bed_of(const store::ArchiveReader& reader, const store::CaseRow& row, const shear::CaseParameters& p) {
  const store::SeriesData consolidation = reader.read_series(row.case_id, "consolidation");
  const auto* lid = consolidation.find("lid_position_m");
  if (!lid || lid->empty()) return {};
  const double height = lid->back();
  double volume = 0;  // of the particles
  if (const auto packing = reader.read_final_packing(row.case_id)) {
    for (const double r : packing->radius_m) volume += 4.0 / 3.0 * std::numbers::pi * r * r * r;
  } else {
    const double r = 0.5 * p.particle_diameter_m;
    volume = static_cast<double>(row.n_particles) * 4.0 / 3.0 * std::numbers::pi * r * r * r;
  }
  const double radius = 0.5 * p.cell.cell_diameter_m;
  const double density = p.particle_density_kg_m3 * volume / (std::numbers::pi * radius * radius * height);
  return "rho_b_kg_m3=" + config::format_value(density) + " sample_height_m=" + config::format_value(height);
}

int run_export(const ExportOptions& o) {
  store::check_output_path(o.output);
  if (std::filesystem::exists(o.output) && !o.force) throw InputError(o.output, 0, "exists already; use --force");
  if (!(o.noise >= 0 && o.noise < 0.5)) throw InputError("--noise", 0, "must be in [0, 0.5)");
  const store::ArchiveReader reader(o.archive);
  // Nothing of the truth goes into the file: no archive path, no case id, no seed, no
  // parameter value; tests are numbered in the archive's case order (a blind measurement
  // for the diagnosis' hidden-effect panels).
  measured::MeasuredData data;
  data.metadata["name"] = "synthetic shear tests";
  data.metadata["source"] = "synthetic: cofsweep DEM (" + reader.creator() + "), cofsweep export-measured" +
                            (o.noise > 0 ? ", Gaussian noise of relative sd " + config::format_value(o.noise) +
                                               " on every stress"
                                         : "");
  data.metadata["instrument"] =
      "simulated translational shear cell; tau = F_s/F_n x sigma (a rotational tester's reading)";
  std::mt19937_64 rng(o.noise_seed);
  std::size_t exported = 0;
  std::optional<Apparatus> apparatus;
  for (const auto& row : reader.rows()) {
    if (row.status != store::CaseStatus::Done) continue;
    if (!o.cases.empty() && std::find(o.cases.begin(), o.cases.end(), row.case_id) == o.cases.end()) continue;
    const shear::CaseParameters p = store::case_parameters(reader, row);
    if (!apparatus) {
      apparatus = apparatus_of(p);
    } else if (!(apparatus_of(p) == *apparatus)) {
      throw InputError(o.archive, 0,
                       "case " + row.case_id +
                           " ran in another cell, ring speed or particle diameter than the first: a measured file "
                           "is one apparatus and one material; export them separately (--case)");
    }
    const std::string test = std::to_string(exported + 1);
    const std::string bed = bed_of(reader, row, p);
    if (!bed.empty()) data.metadata["instrument_level_" + test] = bed;
    const auto points = reader.read_yield_points(row.case_id);
    if (o.report) {
      if (points.empty()) {
        throw InputError(o.archive, 0, "case " + row.case_id + " has no shear-to-failure points for --report");
      }
      data.tests.push_back(reading_of(test, "preshear", 1, row.sigma_steady_pa, row.force_ratio_steady, o.noise, rng));
      for (std::size_t k = 0; k < points.size(); ++k) {
        data.tests.push_back(reading_of(test, "shear", static_cast<long>(k) + 2, points[k].sigma_pa,
                                        points[k].force_ratio, o.noise, rng));
      }
      ++exported;
      continue;
    }
    data.tests.push_back(run_of(test, "preshear", 1, reader.read_series(row.case_id), o.noise, rng));
    for (std::size_t k = 0; k < points.size(); ++k) {
      data.tests.push_back(run_of(test, "shear", static_cast<long>(k) + 2,
                                  reader.read_series(row.case_id, "failure/" + store::failure_stage_name(k)), o.noise,
                                  rng));
    }
    ++exported;
  }
  if (exported == 0) throw InputError(o.archive, 0, "no done case to export");
  data.particle_diameter_m = apparatus->particle_diameter_m;
  data.metadata["particle_diameter_m"] = config::format_value(apparatus->particle_diameter_m);
  data.metadata["cell_diameter_m"] = config::format_value(apparatus->cell_diameter_m);
  data.metadata["ring_height_m"] = config::format_value(apparatus->ring_height_m);
  data.metadata["flange_width_m"] = config::format_value(apparatus->flange_width_m);
  data.metadata["shear_velocity_m_s"] = config::format_value(apparatus->shear_velocity_m_s);
  measured::write_measured_csv(o.output, data);
  std::cout << "written " << o.output << " (" << exported << " cases as tests)\n";
  return 0;
}

}  // namespace

Runner add_export_measured_command(CLI::App& app) {
  auto o = std::make_shared<ExportOptions>();
  CLI::App* c = app.add_subcommand(
      "export-measured",
      "Write the done cases of an archive as a measured file (cofsweep-measured CSV), one test per case: its\n"
      "shear phase as the preshear interval, its shear-to-failure stages as intervals, sigma as simulated and\n"
      "tau = F_s/F_n x sigma, what a rotational tester reads, and the lid height; per test the bed (bulk density\n"
      "and sample height at the end of consolidation) and for the file the apparatus (cell, ring height and\n"
      "speed, particle diameter: the same for every case). Tests are numbered 1, 2, ... in case order; nothing\n"
      "of the truth (archive, case ids, seeds, parameters) is written. With --noise, Gaussian noise of that\n"
      "relative sd on every stress: a blind synthetic measurement of known truth for cofsweep fit.\n"
      "  Example: cofsweep export-measured truth.h5 --noise 0.02 -o synthetic.csv");
  c->add_option("archive", o->archive, "archive")->required()->check(CLI::ExistingFile);
  c->add_option("--case", o->cases, "only these case ids (default: every done case)");
  c->add_option("-o,--output", o->output, "measured CSV to write")->required();
  c->add_option("--noise", o->noise, "relative sd of the noise on every stress")->capture_default_str();
  c->add_option("--noise-seed", o->noise_seed, "seed of the noise")->capture_default_str();
  c->add_flag("--report", o->report,
              "the shape of an analysis report: per case one preshear reading (the steady point) and one reading\n"
              "per shear-to-failure point (its yield point), no interval samples; --noise is then each reading's");
  c->add_flag("--force", o->force, "replace an existing output file");
  return [o] { return run_export(*o); };
}

}  // namespace cofsweep::app
