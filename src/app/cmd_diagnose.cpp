// `cofsweep diagnose`: where the fitted base model misses the measurement, which material
// cause explains it, and the gain on held-out tests (docs/diagnosis.md).
#include <CLI/CLI.hpp>
#include <boost/mpi/communicator.hpp>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "app/commands.h"
#include "calibrate/candidates.h"
#include "calibrate/diagnosis.h"
#include "calibrate/fit_record.h"
#include "calibrate/measured_levels.h"
#include "common/input_error.h"
#include "common/text_file.h"
#include "config/case_config.h"
#include "config/sweep_config.h"
#include "measured/measured_csv.h"
#include "plot/svg_plot.h"
#include "ensemble/runner.h"
#include "store/archive.h"
#include "store/output_path.h"

namespace cofsweep::app {

namespace {

using namespace calibrate;

struct DiagnoseOptions {
  std::vector<std::string> measured;
  std::string config;
  std::vector<std::string> overrides;
  std::string output = "diagnosis.h5";
  std::string report;
  std::string candidates = "all";
  std::vector<std::string> tests;
  double measurement_sd = 0;
  double confidence = 0.9;
  std::size_t max_simulations = 0;        // of the base fit (0: 20)
  std::size_t candidate_simulations = 30;  // new ones per candidate
  // The null panel's calibration (docs/validation.md, "The diagnosis against hidden
  // effects"): with the evidence cross-check no draw without an effect was extended at
  // any threshold >= 0; one nat of margin beyond that.
  double threshold = 1.0;
  ScreenOptions screen;
  std::size_t max_causes = 2;  // 1: no forward step
  double lab_cell_diameter_m = 0;  // 0: from the measured file's metadata, if it states one
  std::uint64_t design_seed = 1;
  bool resume = false, force = false, quiet = false;
};

// The measured levels with the yield points where every level has them, else the steady
// ratios alone: the diagnosis uses every feature the data carry.
std::vector<observe::LevelTarget> levels_of(const DiagnoseOptions& o, const shear::CaseParameters& base,
                                            FitObjective& objective, std::vector<std::string>& notes) {
  const LevelSelection selection{.files = o.measured, .tests = o.tests, .measurement_sd = o.measurement_sd};
  std::vector<observe::LevelTarget> levels = measured_levels(selection, base, FitObjective::Steady, notes);
  // The yield-locus objective's only further check is that every level has its points.
  const bool all_have_points = std::all_of(levels.begin(), levels.end(), [](const auto& l) { return !l.failure_ratio.empty(); });
  objective = all_have_points ? FitObjective::YieldLocus : FitObjective::Steady;
  return levels;
}

std::string config_text(const DiagnoseOptions& o, const shear::CaseParameters& base, const std::vector<CandidateModel>& models,
                        const std::vector<observe::LevelTarget>& levels, FitObjective objective, BedFeatures bed) {
  std::ostringstream out;
  out << "# cofsweep diagnose\n" << config::to_toml(base) << "\n[diagnose]\n";
  out << "objective = \"" << objective_name(objective) << "\"\ncandidates = [";
  for (std::size_t k = 0; k < models.size(); ++k) {
    const auto& m = models[k];
    out << (k ? ", " : "") << "\"" << m.candidate->name << ":" << m.parameter.spec->key << "="
        << config::format_value(m.parameter.prior.lo) << ":" << config::format_value(m.parameter.prior.hi) << "\"";
  }
  out << "]\nbed_features = [" << (bed.dilation ? "\"dilation\"" : "") << (bed.dilation && bed.bulk_density ? ", " : "")
      << (bed.bulk_density ? "\"bulk_density\"" : "") << "]\nconfidence = " << config::format_value(o.confidence) << "\nmax_simulations = " << o.max_simulations
      << "\ncandidate_simulations = " << o.candidate_simulations << "\nscreen_replicas = " << o.screen.replicas
      << "\nscreen_threshold = " << config::format_value(o.screen.threshold) << "\nmax_causes = " << o.max_causes << "\nthreshold = " << config::format_value(o.threshold) << "\ndesign_seed = " << o.design_seed << "\n";
  if (o.measurement_sd > 0) out << "measurement_sd = " << config::format_value(o.measurement_sd) << "\n";
  out << "measured_sigma_pre_pa = [";
  for (std::size_t k = 0; k < levels.size(); ++k) out << (k ? ", " : "") << config::format_value(levels[k].sigma_pre_pa);
  out << "]\nmeasured_preshear_ratio = [";
  for (std::size_t k = 0; k < levels.size(); ++k) out << (k ? ", " : "") << config::format_value(levels[k].preshear_ratio);
  out << "]\n";
  return out.str();
}

// The report for people: what was found, each model's errors, what was not corrected.
std::string markdown(const Diagnosis& d, std::size_t n_simulations, const std::vector<SetUpCorrection>& corrections) {
  std::ostringstream out;
  out << "# Diagnosis\n\n" << diagnosis_line(d, n_simulations) << "\n\n";
  out << "![residuals, stresses and the candidates' signatures](diagnosis.svg)\n\n";
  out << "| model | parameters | CV score (nats) | held-out error (Pa) | training error (Pa) | misfit p | simulations |\n";
  out << "|---|---|---|---|---|---|---|\n";
  auto row = [&](const ModelScore& s) {
    out << "| " << s.model << " | ";
    for (std::size_t k = 0; k < s.parameters.size(); ++k) {
      const auto& p = s.parameters[k];
      char buf[160];
      std::snprintf(buf, sizeof buf, "%s%s = %.3g [%.3g, %.3g]", k ? ", " : "", p.name.c_str(), p.estimate, p.ci_low,
                    p.ci_high);
      out << buf;
    }
    char buf[200];
    std::snprintf(buf, sizeof buf, " | %.2f | %.0f +- %.0f | %.0f | %.2g | %zu |\n", s.score, s.held_out_error_pa,
                  s.held_out_error_se_pa, s.training_error_pa, s.misfit.p_value, s.n_simulations);
    out << buf;
  };
  row(d.base);
  for (const auto& c : d.ranked) row(c);
  for (const auto& c : d.pairs) row(c);
  if (!d.screening.empty()) {
    out << "\n## Screening\n\nEach extension parameter moved from its base value to the far end of its prior, "
           "at the base fit's mu; the features' shift there (in noise units, mu's own direction removed), the chance that "
           "it is the runs' own noise, and the chi^2 drop of the base model's misfit its direction allows. A candidate "
           "is fitted when its shift is more than noise (p < 0.01) and the drop reaches the screening threshold.\n\n";
    out << "| candidate | step | runs | shift (noise units) | p (shift is noise) | chi^2 drop | fitted |\n"
           "|---|---|---|---|---|---|---|\n";
    for (const auto& [name, sc] : d.screening) {
      char buf[240];
      std::snprintf(buf, sizeof buf, "| %s | %.3g | %zu | %.2f | %.2g | %.2f | %s |\n", name.c_str(), sc.step_value,
                    sc.replicas, sc.shift, sc.shift_p_value, sc.improvement, sc.fitted ? "yes" : "no");
      out << buf;
    }
  }
  out << "\n## Residuals\n\nMeasured against the base model and the chosen one at each likelihood's peak; z = "
         "residual / sd (measurement, seed scatter and surrogate). |z| > 2 marks a miss beyond the noise.\n\n";
  out << "| feature | measured | base | z base | chosen | z chosen |\n|---|---|---|---|---|---|\n";
  const ModelScore& c = d.chosen();
  for (std::size_t f = 0; f < d.base.feature_names.size() && f < d.base.misfit.residual.size(); ++f) {
    char buf[300];
    std::snprintf(buf, sizeof buf, "| %s | %.4g | %.4g | %+.2f%s | %.4g | %+.2f |\n", d.base.feature_names[f].c_str(),
                  d.base.measured[f], d.base.measured[f] - d.base.misfit.residual[f], d.base.misfit.standardized[f],
                  std::abs(d.base.misfit.standardized[f]) > 2 ? " **" : "", c.measured[f] - c.misfit.residual[f],
                  c.misfit.standardized[f]);
    out << buf;
  }
  if (d.causes.size() > 1)
    out << "\nTwo causes: the model with both beats the first cause alone by more than the threshold.\n";
  out << "\nA candidate explains the data when its cross-validation score beats the base model's by more than "
      << d.threshold << " nats and its evidence is higher.\n";
  if (!d.identifiable) out << "\nNot identifiable: " << d.separating_test << ".\n";
  if (d.cause == "cohesion")
    out << "\nk_c is SJKR's value for this case's Young's modulus (the contact area depends on it), not the "
           "material's.\n";
  out << "\n## Corrections of the set-up\n\nThe simulated cell, particles and ring speed are not the lab's; none of "
         "these is named as a material cause.\n\n";
  for (const auto& c : corrections) out << "- **" << c.name << "**: " << c.note << "\n";
  return out.str();
}

int run_diagnose(const DiagnoseOptions& o, const RunHooks& hooks, const boost::mpi::communicator& world) {
  const bool root = world.rank() == 0;
  if (o.resume && o.force) throw InputError("--resume", 0, "--resume and --force exclude each other");
  if (root) store::check_output_path(o.output);
  const config::CaseConfig base = config::load_case_config(o.config, o.overrides);
  std::vector<CandidateModel> models;
  for (const Candidate* c : parse_candidates(o.candidates)) models.push_back(candidate_model(*c, base.parameters));
  FitObjective objective = FitObjective::Steady;
  std::vector<std::string> notes;
  for (const auto& m : models) {
    if (!m.prior_note.empty()) notes.push_back(m.prior_note);
  }
  const std::vector<observe::LevelTarget> levels = levels_of(o, base.parameters, objective, notes);
  // The bed's features where every level has them: they tell apart the causes that move
  // the ratios alike (rolling resistance, polydispersity and mu).
  const BedFeatures bed{
      .dilation = std::all_of(levels.begin(), levels.end(), [](const auto& l) { return std::isfinite(l.dilation_m); }),
      .bulk_density =
          std::all_of(levels.begin(), levels.end(), [](const auto& l) { return std::isfinite(l.bulk_density_kg_m3); })};
  std::size_t features = 0;
  for (const auto& l : levels)
    features += 1 + (objective == FitObjective::YieldLocus ? l.failure_ratio.size() : 0) + (bed.dilation ? 1 : 0) +
                (bed.bulk_density ? 1 : 0);
  if (features < 4) {
    throw InputError(o.measured.front(), 0,
                     std::to_string(features) + " measured features for the candidates' 2 parameters: the diagnosis "
                     "needs at least two features per fitted parameter (more levels, or shear-to-failure points)");
  }
  // The lab cell's diameter: --lab-cell-diameter, else the first measured file's metadata.
  double lab_cell_diameter_m = o.lab_cell_diameter_m;
  if (!(lab_cell_diameter_m > 0)) {
    lab_cell_diameter_m = std::nan("");
    const auto meta = measured::read_measured_csv(o.measured.front()).metadata;
    if (const auto it = meta.find("cell_diameter_m"); it != meta.end()) {
      try {
        lab_cell_diameter_m = std::stod(it->second);
      } catch (const std::exception&) {
        throw InputError(o.measured.front(), 0, "cell_diameter_m '" + it->second + "' is not a number");
      }
    }
  }
  const auto folds = held_out_folds(levels, objective, bed);
  if (folds.empty()) {
    throw InputError(o.measured.front(), 0, "one test without shear-to-failure points: no feature to hold out");
  }
  if (root && !o.quiet) {
    for (const std::string& note : notes) std::cerr << "cofsweep: " << note << "\n";
    std::cerr << "cofsweep: diagnosing with the " << objective_name(objective) << " features"
              << (bed.dilation ? ", the dilation" : "") << (bed.bulk_density ? ", the bulk density" : "") << " of "
              << levels.size() << " tests (" << features << " features), " << folds.size()
              << " held-out folds, candidates:";
    for (const auto& m : models) std::cerr << " " << m.candidate->name;
    std::cerr << "\n";
  }
  config::SweepSpec spec;
  spec.path = o.config;
  spec.name = "diagnosis";
  spec.base = base.parameters;
  spec.retries = 1;
  spec.config_text = config_text(o, base.parameters, models, levels, objective, bed);
  std::vector<std::string> keys{"contact.sliding_friction"};
  for (const auto& m : models) keys.push_back(m.parameter.spec->key);
  for (const char* k : {"contact.cohesion_model", "settle.cohesion", "case.label"}) keys.emplace_back(k);
  for (const std::string& key : keys) {
    if (std::any_of(spec.axes.begin(), spec.axes.end(), [&](const auto& a) { return a.key == key; })) continue;
    const config::ParamSpec* p = config::find_param(key);
    spec.axes.push_back({.key = key, .column = p->alias.empty() ? p->key : p->alias});
  }
  fit::Options fit_options;
  fit_options.confidence = o.confidence;
  fit_options.max_simulations = o.max_simulations;
  fit_options.seed = o.design_seed;
  const double threshold = o.threshold;
  const SelectionOptions selection{.forward = o.max_causes > 1,
                                   .folds = folds,
                                   .threshold = threshold,
                                   .misfit_alpha = 0.01,
                                   .pair_budget = o.candidate_simulations};
  DiagnosisSource source(base.parameters, models, levels, objective, fit_options, o.candidate_simulations, bed,
                         o.screen, selection);
  if (root && o.resume && std::filesystem::exists(o.output)) source.replay(store::ArchiveReader(o.output));

  const ensemble::RunSummary summary = ensemble::run_sweep(
      world, spec, adaptive_run_options(o.output, o.resume, o.force, o.quiet, hooks, root ? &source : nullptr));
  if (!root) return 0;
  if (summary.interrupted) {
    std::cerr << "cofsweep: interrupted; continue the diagnosis with --resume\n";
    return 3;
  }
  std::vector<ModelScore> scores;
  ModelScore base_score;
  try {
    base_score = score_model("base", source.base(), folds);
    for (std::size_t k = 0; k < models.size(); ++k) {
      if (source.screening()[k].fitted)
        scores.push_back(score_model(models[k].candidate->name, *source.candidates()[k], folds));
    }
  } catch (const std::runtime_error& e) {
    std::cerr << "cofsweep: the diagnosis has no result: " << e.what() << " (" << summary.failed << " failed)\n";
    return 1;
  }
  Diagnosis d = decide(base_score, scores, models, threshold, 0.01);
  std::vector<ModelScore> pair_scores;
  for (const auto& p : source.pairs()) {
    try {
      pair_scores.push_back(score_model(p.fit->model(), *p.fit, folds));
    } catch (const std::runtime_error& e) {
      std::cerr << "cofsweep: the model " << p.fit->model() << " has no result: " << e.what() << "\n";
    }
  }
  add_second_cause(d, pair_scores);
  for (std::size_t k = 0; k < models.size(); ++k) d.screening.emplace_back(models[k].candidate->name, source.screening()[k]);
  const std::size_t n = summary.done;
  const std::vector<SetUpCorrection> corrections = set_up_corrections(base.parameters, levels, lab_cell_diameter_m);
  const std::string json = diagnosis_json(d, n, corrections);
  store::ResultGroup group{.name = "diagnosis"};
  group.numbers = {{"gain", d.gain}, {"threshold", d.threshold}, {"n_simulations", static_cast<double>(n)},
                   {"identifiable", d.identifiable ? 1.0 : 0.0}};
  group.texts = {{"cause", d.cause}, {"separating_test", d.separating_test}, {"objective", objective_name(objective)},
                 {"json", json}, {"line", diagnosis_line(d, n)}};
  group.groups.push_back(to_result_group(make_fit_record(source.base(), source.base().calibration().result(), notes), "base"));
  for (std::size_t k = 0; k < models.size(); ++k) {
    if (!source.screening()[k].fitted) continue;
    const FitSource& f = *source.candidates()[k];
    group.groups.push_back(to_result_group(make_fit_record(f, f.calibration().result(), notes), "candidate_" + models[k].candidate->name));
  }
  for (const auto& p : source.pairs()) {
    if (p.fit->calibration().result().parameters.empty()) continue;
    group.groups.push_back(to_result_group(make_fit_record(*p.fit, p.fit->calibration().result(), notes), "pair_" + p.fit->model()));
  }
  // For the figures (cofsweep plot): the chosen model's group, the features' names, the
  // base model's standardized residuals and each candidate's step shift in those units.
  std::string chosen_group = "base";
  if (d.combined_index >= 0) chosen_group = "pair_" + d.chosen().model;
  else if (d.chosen_index >= 0) chosen_group = "candidate_" + d.chosen().model;
  std::string names;
  for (const auto& n : d.base.feature_names) names += (names.empty() ? "" : "\n") + n;
  group.texts.emplace_back("chosen_model", chosen_group);
  group.texts.emplace_back("feature_names", names);
  group.datasets.push_back({.name = "base_z", .unit = "1", .values = d.base.misfit.standardized});
  for (std::size_t k = 0; k < models.size(); ++k) {
    const Screening& sc = source.screening()[k];
    if (!sc.shift_z.empty())
      group.datasets.push_back({.name = "screen_shift_" + models[k].candidate->name, .unit = "1", .values = sc.shift_z});
  }
  store::add_result_group(o.output, group);
  if (!o.report.empty()) {
    std::filesystem::create_directories(o.report);
    write_text_atomically((std::filesystem::path(o.report) / "diagnosis.json").string(), json);
    write_text_atomically((std::filesystem::path(o.report) / "diagnosis.svg").string(),
                          plot::render_svg(diagnosis_panels(o.output, ""), 2));
    write_text_atomically((std::filesystem::path(o.report) / "diagnosis.md").string(), markdown(d, n, corrections));
  }
  std::cout << diagnosis_line(d, n) << "\n";
  return 0;
}

}  // namespace

Runner add_diagnose_command(CLI::App& app, const RunHooks& hooks) {
  auto o = std::make_shared<DiagnoseOptions>();
  CLI::App* c = app.add_subcommand(
      "diagnose",
      "Find what the calibrated simulation gets wrong and why (docs/diagnosis.md): the base model (mu, as fit\n"
      "does) is fitted first; each candidate cause (cohesion, capillary_cohesion, rolling_resistance,\n"
      "wall_friction, polydispersity: one extra parameter each, run through the DEM) is screened by a step of\n"
      "its parameter to its prior's far end, and those whose step can explain the base model's misfit are\n"
      "fitted into the same archive, the base fit's simulations shared; each model is scored by how well it\n"
      "predicts measured tests it was not fitted to (leave one level out, or one shear-to-failure point with a\n"
      "single level), and a second cause is added where the model with both beats the first. The report\n"
      "(--report DIR: diagnosis.json, diagnosis.md, diagnosis.svg) has the residuals per feature and states\n"
      "the set-up's differences from the lab (cell size, stiffness, ring speed). The last line reads\n"
      "  cause: cohesion (k_c = 6.1e+04 [5.2e+04, 7e+04]); held-out error 212 Pa -> 48 Pa; 64 simulations\n"
      "  mpirun -n 3 --oversubscribe cofsweep diagnose --measured beads.csv --config base.toml -o diagnosis.h5\n"
      "Exit code 0: a result; 1: no result (cases failed); 2: bad input; 3: interrupted (--resume continues).");
  c->add_option("--measured", o->measured, "measured shear tests (cofsweep-measured CSV)")->required()->check(CLI::ExistingFile);
  c->add_option("--config", o->config, "the base DEM case (case config TOML)")->required()->check(CLI::ExistingFile);
  add_set_option(*c, o->overrides, "override a base-case parameter: key=value (full key or short name)");
  c->add_option("-o,--output", o->output, "archive to write")->capture_default_str();
  c->add_option("--report", o->report, "folder for diagnosis.json and diagnosis.md");
  c->add_option("--candidates", o->candidates, "all, or a comma-separated list of candidate causes")->capture_default_str();
  c->add_option("--test", o->tests, "diagnose only these measured tests (by name or level id); default: all")->expected(1, -1);
  c->add_option("--measurement-sd", o->measurement_sd, "relative sd of one reading where the file gives no noise (as fit)")
      ->check(CLI::Range(0.0, 0.5));
  c->add_option("--confidence", o->confidence, "of the intervals")->capture_default_str();
  c->add_option("--max-simulations", o->max_simulations, "budget of the base fit (0: 20)")->capture_default_str();
  c->add_option("--candidate-simulations", o->candidate_simulations, "new simulations per candidate beyond the shared ones")
      ->capture_default_str();
  c->add_option("--threshold", o->threshold,
                "nats by which a candidate's cross-validation score must beat the base model's (its evidence must be "
                "higher too); the default is the null panel's calibration (docs/validation.md)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  c->add_option("--screen-replicas", o->screen.replicas,
                "runs at each candidate's screening step (its prior's far end); 0: no screening, every "
                "candidate fitted")
      ->capture_default_str();
  c->add_option("--screen-threshold", o->screen.threshold,
                "chi^2 drop of the base model's misfit the step's direction must allow for a candidate to be fitted")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  c->add_option("--lab-cell-diameter", o->lab_cell_diameter_m,
                "the lab cell's diameter in m, for the report's cell-size statement (default: the measured file's "
                "cell_diameter_m, where it has one)")
      ->check(CLI::PositiveNumber);
  c->add_option("--max-causes", o->max_causes,
                "causes to report: 2 adds a second cause by forward selection where the model with both beats the "
                "first by the threshold; 1 stops at one")
      ->capture_default_str()
      ->check(CLI::Range(1, 2));
  c->add_option("--design-seed", o->design_seed, "seed of the calibrations' own choices")->capture_default_str();
  c->add_flag("--resume", o->resume, "continue a diagnosis' archive");
  c->add_flag("--force", o->force, "replace an existing archive");
  c->add_flag("-q,--quiet", o->quiet, "no progress on stderr");
  return [o, hooks] {
    return run_under_mpi([&](const boost::mpi::communicator& world) { return run_diagnose(*o, hooks, world); });
  };
}

}  // namespace cofsweep::app
