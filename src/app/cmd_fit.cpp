// `cofsweep fit`: calibrate contact parameters (mu, ...) against measured shear tests,
// with the simulations run by the ensemble master (docs/fit.md).
#include <CLI/CLI.hpp>
#include <boost/mpi/communicator.hpp>
#include <boost/mpi/environment.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "app/commands.h"
#include "app/fit_source.h"
#include "common/input_error.h"
#include "config/case_config.h"
#include "config/sweep_config.h"
#include "ensemble/case_execution.h"
#include "ensemble/runner.h"
#include "measured/measured_csv.h"
#include "observe/calibration_targets.h"
#include "store/archive.h"
#include "store/output_path.h"
#include "store/snapshots.h"

namespace cofsweep::app {

namespace {

struct FitOptions {
  std::vector<std::string> measured;
  std::string config;
  std::vector<std::string> overrides;
  std::string output = "fit.h5";
  std::vector<std::string> params{"mu"};
  std::string objective = "steady";
  double confidence = 0.9;
  std::size_t max_simulations = 0;
  std::uint64_t design_seed = 1;
  std::vector<std::string> tests;  // --test: the tests to fit (by test name or level id); empty: all
  double measurement_sd = 0;       // --measurement-sd: relative sd of one reading (0: from the file)
  bool resume = false, force = false, quiet = false;
  bool snapshots = false;  // --snapshots: of every simulation, as `run` writes them
  double snapshot_every_mm = 0;
};

// 'a', 'b', 'c'
std::string quoted_list(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& name : names) out += (out.empty() ? "'" : ", '") + name + "'";
  return out;
}

// A level id "<Test>/level k" (several tests in one export) belongs to the test "<Test>";
// a name also selects a level by its own id.
bool level_chosen(const std::string& id, const std::vector<std::string>& names) {
  if (names.empty()) return true;
  const std::size_t slash = id.rfind("/level ");
  for (const std::string& name : names) {
    if (name == id || (slash != std::string::npos && id.compare(0, slash, name) == 0 && slash == name.size()))
      return true;
  }
  return false;
}

// The measured levels of every file, checked against the base case.
// `notes` gets what the fit took from elsewhere than the files (the config's particle
// diameter where a file has none), for stderr and the /fit text.
std::vector<observe::LevelTarget> measured_levels(const FitOptions& o, const shear::CaseParameters& base,
                                                  FitObjective objective, std::vector<std::string>& notes) {
  std::vector<observe::LevelTarget> levels;
  std::vector<std::string> all_tests, used_tests;
  std::vector<bool> name_matched(o.tests.size(), false);
  for (const std::string& path : o.measured) {
    const measured::MeasuredData data = measured::read_measured_csv(path);
    if (!data.has_particle_diameter()) {
      notes.push_back(path + " has no particle_diameter_m: the config's particles.diameter_m = " +
                      config::format_value(base.particle_diameter_m) + " m is taken");
    } else if (std::abs(data.particle_diameter_m - base.particle_diameter_m) > 0.01 * base.particle_diameter_m) {
      throw InputError(path, 0,
                       "particle_diameter_m " + config::format_value(data.particle_diameter_m) +
                           " m does not match the config's particles.diameter_m = " +
                           config::format_value(base.particle_diameter_m) + " m");
    }
    std::vector<observe::LevelTarget> file_levels;
    try {
      file_levels = observe::calibration_targets(data);
    } catch (const std::invalid_argument& e) {
      throw InputError(path, 0, e.what());
    }
    for (auto& level : file_levels) {
      all_tests.push_back(level.test);
      if (!level_chosen(level.test, o.tests)) continue;
      for (std::size_t n = 0; n < o.tests.size(); ++n)
        name_matched[n] = name_matched[n] || level_chosen(level.test, {o.tests[n]});
      used_tests.push_back(level.test);
      if (objective == FitObjective::YieldLocus && level.failure_ratio.empty()) {
        throw InputError(path, 0,
                         "test " + level.test +
                             " has no shear-to-failure points: the yield-locus objective needs them "
                             "(or use --objective steady)");
      }
      if (objective == FitObjective::Curve) {
        if (level.curve_ratio.empty()) {
          throw InputError(path, 0,
                           "test " + level.test +
                               " has no displacement column: the curve objective compares tau/sigma along the "
                               "displacement (use --objective steady or peak)");
        }
        for (std::size_t k = 0; k < level.curve_ratio.size(); ++k) {
          if (!(level.curve_ratio_variance[k] > 0)) {
            throw InputError(path, 0,
                             "test " + level.test + ": bin " + std::to_string(k + 1) + " of " +
                                 std::to_string(observe::kCurveBins) +
                                 " of its first preshear interval's displacement holds no sample, or the "
                                 "interval has no measurable noise (3 samples or more)");
          }
        }
      }
      if (objective == FitObjective::Peak && !(level.preshear_peak_variance > 0)) {
        throw InputError(path, 0, "test " + level.test + " has too few preshear samples for a peak (3 or more)");
      }
      if (o.measurement_sd > 0) observe::set_single_reading_sd(level, o.measurement_sd);
      if (!(level.preshear_ratio_variance > 0)) {
        throw InputError(path, 0,
                         "test " + level.test +
                             (level.preshear_single_reading
                                  ? " has one preshear reading (an analysis report) and fewer than three yield points "
                                    "to estimate its measurement noise from: give --measurement-sd"
                                  : " has too few preshear samples to estimate its measurement noise (10 or more), "
                                    "or give --measurement-sd"));
      }
      if (level.preshear_single_reading) {
        notes.push_back("test " + level.test + ": measurement noise of its preshear point from " +
                        level.preshear_noise);
      }
      if (o.measured.size() > 1) level.test = std::filesystem::path(path).filename().string() + ":" + level.test;
      levels.push_back(std::move(level));
    }
  }
  for (std::size_t n = 0; n < o.tests.size(); ++n) {
    if (name_matched[n]) continue;
    throw InputError(
        "--test", 0,
        "'" + o.tests[n] + "' names no test of the measured data (its tests: " + quoted_list(all_tests) + ")");
  }
  if (levels.empty()) throw InputError(o.measured.front(), 0, "no measured test to fit");
  notes.push_back("fitted to " + std::to_string(used_tests.size()) + " of " + std::to_string(all_tests.size()) +
                  " measured tests: " + quoted_list(used_tests) +
                  (o.tests.empty() ? " (all; --test chooses)" : " (chosen by --test)"));
  return levels;
}

// The resolved settings of the fit, for the archive and for --resume's comparison.
std::string fit_config_text(const FitOptions& o, const shear::CaseParameters& base,
                            const std::vector<FittedParameter>& parameters,
                            const std::vector<observe::LevelTarget>& levels) {
  std::ostringstream out;
  out << "# cofsweep fit\n" << config::to_toml(base) << "\n[fit]\n";
  out << "objective = \"" << o.objective << "\"\nconfidence = " << config::format_value(o.confidence) << "\n";
  out << "max_simulations = " << o.max_simulations << "\ndesign_seed = " << o.design_seed << "\nparameters = [";
  for (std::size_t k = 0; k < parameters.size(); ++k) {
    out << (k ? ", " : "") << "\"" << parameters[k].spec->key << "=" << config::format_value(parameters[k].prior.lo)
        << ":" << config::format_value(parameters[k].prior.hi) << "\"";
  }
  out << "]\n";
  if (o.measurement_sd > 0) out << "measurement_sd = " << config::format_value(o.measurement_sd) << "\n";
  if (!o.tests.empty()) {  // only when chosen, so that the text of a fit without --test is as it was
    out << "tests = [";
    for (std::size_t k = 0; k < o.tests.size(); ++k) {
      out << (k ? ", " : "") << config::format_value(config::ParamValue{o.tests[k]});  // a TOML string
    }
    out << "]\n";
  }
  out << "measured_sigma_pre_pa = [";
  for (std::size_t k = 0; k < levels.size(); ++k)
    out << (k ? ", " : "") << config::format_value(levels[k].sigma_pre_pa);
  out << "]\nmeasured_preshear_ratio = [";
  for (std::size_t k = 0; k < levels.size(); ++k)
    out << (k ? ", " : "") << config::format_value(levels[k].preshear_ratio);
  out << "]\n";
  return out.str();
}

std::string interval_text(const fit::ParameterResult& p, double confidence) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "%s = %.3g [%.3g, %.3g] (%.0f %%)", p.name.c_str(), p.estimate, p.ci_low, p.ci_high,
                100.0 * confidence);
  return buf;
}

// The /fit group: the result, the measured and simulated features, the surrogate and the
// posterior on grids (for `plot` and for readers without cofsweep).
store::ResultGroup fit_group(const FitSource& source, const fit::Result& r, const std::vector<std::string>& notes) {
  store::ResultGroup g{.name = "fit"};
  g.numbers = {{"confidence", r.confidence},
               {"n_simulations", static_cast<double>(r.n_simulations)},
               {"n_points", static_cast<double>(r.n_points)},
               {"seed_scatter_dof", r.seed_scatter_dof}};
  g.texts = {{"objective", objective_name(source.objective())},
             {"stop_reason", r.stop_reason == fit::StopReason::converged ? "converged"
                             : r.stop_reason == fit::StopReason::budget  ? "budget"
                                                                         : "running"},
             {"text", r.text + [&] {
                std::string t;
                for (const std::string& note : notes) t += "\nnote: " + note;
                return t;
              }()}};
  for (const auto& p : r.parameters) {
    g.numbers.emplace_back(p.name, p.estimate);
    g.numbers.emplace_back(p.name + "_ci_low", p.ci_low);
    g.numbers.emplace_back(p.name + "_ci_high", p.ci_high);
    g.numbers.emplace_back(p.name + "_identifiable", p.identifiable ? 1.0 : 0.0);
    // The two intervals the reported one is the hull of (docs/fit.md section 1).
    g.numbers.emplace_back(p.name + "_credible_low", p.credible_low);
    g.numbers.emplace_back(p.name + "_credible_high", p.credible_high);
    g.numbers.emplace_back(p.name + "_likelihood_low", p.likelihood_low);
    g.numbers.emplace_back(p.name + "_likelihood_high", p.likelihood_high);
  }
  std::string names;
  for (const auto& n : source.feature_names()) names += (names.empty() ? "" : "; ") + n;
  g.texts.emplace_back("features", names);
  g.datasets.push_back({.name = "measured_features", .unit = "1", .values = source.measured().value});
  g.datasets.push_back({.name = "measured_variance", .unit = "1", .values = source.measured().variance});
  g.datasets.push_back({.name = "seed_scatter_sd", .unit = "1", .values = r.seed_scatter_sd});
  // The normal stress of each feature (a level's sigma_pre, a point's sigma_S), in the
  // features' order: with the ratios it gives the yield locus in Pa (plot fit.h5).
  // With the curve objective, each feature's bin centre (feature_displacement_m): the
  // measured and the best-fit curve.
  store::ResultGroup::Dataset stress{.name = "feature_normal_stress_pa", .unit = "Pa"};
  store::ResultGroup::Dataset where{.name = "feature_displacement_m", .unit = "m"};
  for (const auto& level : source.levels()) {
    switch (source.objective()) {
      case FitObjective::Curve:
        for (std::size_t k = 0; k + 1 < level.curve_edges_m.size(); ++k) {
          stress.values.push_back(level.sigma_pre_pa);
          where.values.push_back(0.5 * (level.curve_edges_m[k] + level.curve_edges_m[k + 1]));
        }
        break;
      case FitObjective::Peak:
        stress.values.insert(stress.values.end(), 2, level.sigma_pre_pa);
        break;
      case FitObjective::Steady:
        stress.values.push_back(level.sigma_pre_pa);
        break;
      case FitObjective::YieldLocus:
        stress.values.push_back(level.sigma_pre_pa);
        stress.values.insert(stress.values.end(), level.failure_sigma_pa.begin(), level.failure_sigma_pa.end());
        break;
    }
  }
  if (stress.values.size() == source.measured().value.size()) g.datasets.push_back(std::move(stress));
  if (where.values.size() == source.measured().value.size()) g.datasets.push_back(std::move(where));
  // The surrogate at the estimate: the best fit of every feature, mean and sd.
  if (!r.parameters.empty()) {
    std::vector<double> estimate;
    for (const auto& p : r.parameters) estimate.push_back(p.estimate);
    const fit::SurrogateValue best = source.calibration().surrogate(estimate);
    g.datasets.push_back({.name = "best_fit_mean", .unit = "1", .values = best.mean});
    g.datasets.push_back({.name = "best_fit_sd", .unit = "1", .values = best.sd});
  }
  // Each told simulation point: its parameters, then its features.
  const std::size_t d = source.parameters().size(), k = source.measured().value.size();
  store::ResultGroup::Dataset told{.name = "simulated", .unit = "1", .columns = d + k};
  for (const auto& t : source.told()) {
    told.values.insert(told.values.end(), t.theta.begin(), t.theta.end());
    told.values.insert(told.values.end(), t.features.begin(), t.features.end());
  }
  g.datasets.push_back(std::move(told));
  if (!r.parameters.empty()) {
    for (std::size_t p = 0; p < d; ++p) {
      const fit::Marginal m = source.calibration().marginal(p);
      store::ResultGroup posterior{.name = "posterior_" + source.parameters()[p].column};
      posterior.datasets.push_back({.name = "theta", .unit = source.parameters()[p].spec->unit, .values = m.theta});
      posterior.datasets.push_back({.name = "probability", .unit = "1", .values = m.probability});
      g.groups.push_back(std::move(posterior));
    }
    if (d == 1) {  // the surrogate of every feature along the parameter, mean and sd
      const fit::Parameter& prior = source.parameters()[0].prior;
      store::ResultGroup surrogate{.name = "surrogate"};
      store::ResultGroup::Dataset theta{.name = "theta", .unit = source.parameters()[0].spec->unit};
      store::ResultGroup::Dataset mean{.name = "mean", .unit = "1", .columns = k},
          sd{.name = "sd", .unit = "1", .columns = k};
      for (int i = 0; i <= 200; ++i) {
        const double x = prior.lo + (prior.hi - prior.lo) * i / 200.0;
        const fit::SurrogateValue v = source.calibration().surrogate({x});
        theta.values.push_back(x);
        mean.values.insert(mean.values.end(), v.mean.begin(), v.mean.end());
        sd.values.insert(sd.values.end(), v.sd.begin(), v.sd.end());
      }
      surrogate.datasets = {std::move(theta), std::move(mean), std::move(sd)};
      g.groups.push_back(std::move(surrogate));
    }
  }
  return g;
}

int run_fit(const FitOptions& o, const RunHooks& hooks, const boost::mpi::communicator& world) {
  const bool root = world.rank() == 0;
  if (o.resume && o.force) throw InputError("--resume", 0, "--resume and --force exclude each other");
  if (!(o.confidence > 0 && o.confidence < 1)) throw InputError("--confidence", 0, "must be in (0, 1)");
  if (root) store::check_output_path(o.output);
  const config::CaseConfig base = config::load_case_config(o.config, o.overrides);
  const FitObjective objective = parse_objective(o.objective);
  const std::vector<FittedParameter> parameters = parse_fitted_parameters(o.params);
  std::vector<std::string> notes;
  const std::vector<observe::LevelTarget> levels = measured_levels(o, base.parameters, objective, notes);
  if (root && !o.quiet) {  // also in the /fit text
    for (const std::string& note : notes) std::cerr << "cofsweep: " << note << "\n";
  }

  config::SweepSpec spec;
  spec.path = o.config;
  spec.name = "fit";
  spec.base = base.parameters;
  spec.retries = 1;
  spec.config_text = fit_config_text(o, base.parameters, parameters, levels);
  for (const auto& p : parameters) spec.axes.push_back({.key = p.spec->key, .column = p.column});

  fit::Options fit_options;
  fit_options.confidence = o.confidence;
  fit_options.max_simulations = o.max_simulations;
  fit_options.seed = o.design_seed;
  FitSource source(base.parameters, parameters, levels, objective, fit_options);
  if (root && o.resume && std::filesystem::exists(o.output)) source.replay(store::ArchiveReader(o.output));

  // Snapshots of every simulation, written by the rank that runs it (as `run` does).
  const std::string snapshots = store::snapshot_folder(o.output);
  if (o.snapshots) {
    try {
      store::prepare_snapshot_folder(snapshots);
    } catch (const InputError&) {
      if (!root) return 2;  // rank 0 reports it
      throw;
    }
  }
  ensemble::set_case_snapshots({.enabled = o.snapshots, .every_m = 1e-3 * o.snapshot_every_mm}, snapshots);

  ensemble::RunOptions options;
  options.output = o.output;
  options.resume = o.resume;
  options.force = o.force;
  options.quiet = o.quiet;
  options.execute = hooks.execute;
  options.commit_written = hooks.commit_written;
  options.source = root ? &source : nullptr;
  const ensemble::RunSummary summary = ensemble::run_sweep(world, spec, options);
  if (!root) return 0;
  if (summary.interrupted) {
    std::cerr << "cofsweep: interrupted; continue the fit with --resume\n";
    return 3;
  }
  const fit::Result result = source.calibration().result();
  store::add_result_group(o.output, fit_group(source, result, notes));
  if (!o.quiet) std::cout << result.text << "\n";
  if (result.parameters.empty()) {
    std::cerr << "cofsweep: the fit has no result: too few simulations succeeded (" << summary.failed << " failed)\n";
    return 1;
  }
  std::string line;
  for (const auto& p : result.parameters) line += (line.empty() ? "" : ", ") + interval_text(p, result.confidence);
  std::cout << line << ", " << result.n_simulations << " simulations\n";
  return 0;
}

}  // namespace

Runner add_fit_command(CLI::App& app, const RunHooks& hooks) {
  auto o = std::make_shared<FitOptions>();
  CLI::App* c = app.add_subcommand(
      "fit",
      "Calibrate contact parameters (the sliding friction mu by default) against measured shear tests: the DEM\n"
      "case of CONFIG is run at each measured test's normal stresses for parameter values that a Bayesian\n"
      "calibration chooses (a Gaussian-process surrogate refined where the posterior is, replicas for the seed\n"
      "scatter), until the interval is settled or the budget spent. The interval accounts for the measurement\n"
      "noise and the DEM's seed-to-seed scatter (docs/fit.md). The simulations go into the archive as an\n"
      "ordinary case table (summary and plot work on it), the result into its /fit group; the last line reads\n"
      "  mu = 0.21 [0.18, 0.24] (90 %), 23 simulations\n"
      "Under MPI rank 0 runs the fit, the others the cases:\n"
      "  mpirun -n 3 --oversubscribe cofsweep fit --measured beads.csv --config base.toml -o fit.h5\n"
      "Exit code 0: a result; 1: no result (cases failed); 2: bad input; 3: interrupted (--resume continues).");
  c->add_option("--measured", o->measured, "measured shear tests (cofsweep-measured CSV; cofsweep import makes them)")
      ->required()
      ->check(CLI::ExistingFile);
  c->add_option("--config", o->config, "the DEM case to calibrate (case config TOML)")
      ->required()
      ->check(CLI::ExistingFile);
  add_set_option(*c, o->overrides, "override a base-case parameter: key=value (full key or short name)");
  c->add_option("-o,--output", o->output, "archive to write")->capture_default_str();
  c->add_option("--params", o->params, "parameters to fit, with their prior range: mu, mu=0.05:0.6, mu_r=0:0.3")
      ->delimiter(',')
      ->capture_default_str();
  c->add_option("--objective", o->objective,
                "what is compared: steady (the steady preshear ratio of each test), peak (that and the preshear's "
                "peak), curve (the preshear's tau/sigma in 8 bins of its displacement; needs the measured "
                "displacement) or yield-locus (the steady ratio and the ratios of the shear-to-failure points, run "
                "as the tester does)")
      ->capture_default_str();
  c->add_option("--test", o->tests,
                "fit only these measured tests, by test name (a name '<Test>' takes every level '<Test>/level k' of\n"
                "an export of several tests, e.g. a sample and the same sample consolidated) or level id; default: all")
      ->expected(1, -1);
  c->add_option("--measurement-sd", o->measurement_sd,
                "relative sd of one reading of tau/sigma, for points the file gives no noise of (an analysis "
                "report's\npreshear point; yield points fewer than three); default: an analysis report's preshear "
                "point takes\nthe scatter of its level's yield points about their linear locus (docs/fit.md)")
      ->check(CLI::Range(0.0, 0.5));
  c->add_option("--confidence", o->confidence, "of the interval")->capture_default_str();
  c->add_option("--max-simulations", o->max_simulations, "budget (0: 20 for one parameter, 120 for more)")
      ->capture_default_str();
  c->add_option("--design-seed", o->design_seed, "seed of the calibration's own choices")->capture_default_str();
  add_snapshot_options(*c, o->snapshots, o->snapshot_every_mm);
  c->add_flag("--resume", o->resume, "continue a fit's archive: its done cases count, the rest is chosen anew");
  c->add_flag("--force", o->force, "replace an existing archive");
  c->add_flag("-q,--quiet", o->quiet, "no progress on stderr");
  return [o, hooks] {
    return run_under_mpi([&](const boost::mpi::communicator& world) { return run_fit(*o, hooks, world); });
  };
}

}  // namespace cofsweep::app
