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
#include "calibrate/fit_record.h"
#include "calibrate/fit_source.h"
#include "calibrate/measured_levels.h"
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

using calibrate::FitObjective;
using calibrate::FitSource;
using calibrate::FittedParameter;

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

int run_fit(const FitOptions& o, const RunHooks& hooks, const boost::mpi::communicator& world) {
  const bool root = world.rank() == 0;
  if (o.resume && o.force) throw InputError("--resume", 0, "--resume and --force exclude each other");
  if (!(o.confidence > 0 && o.confidence < 1)) throw InputError("--confidence", 0, "must be in (0, 1)");
  if (root) store::check_output_path(o.output);
  const config::CaseConfig base = config::load_case_config(o.config, o.overrides);
  const FitObjective objective = calibrate::parse_objective(o.objective);
  const std::vector<FittedParameter> parameters = calibrate::parse_fitted_parameters(o.params);
  std::vector<std::string> notes;
  const std::vector<observe::LevelTarget> levels =
      calibrate::measured_levels({.files = o.measured, .tests = o.tests, .measurement_sd = o.measurement_sd},
                                 base.parameters, objective, notes);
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

  const ensemble::RunSummary summary = ensemble::run_sweep(
      world, spec, adaptive_run_options(o.output, o.resume, o.force, o.quiet, hooks, root ? &source : nullptr));
  if (!root) return 0;
  if (summary.interrupted) {
    std::cerr << "cofsweep: interrupted; continue the fit with --resume\n";
    return 3;
  }
  const fit::Result result = source.calibration().result();
  store::add_result_group(o.output, calibrate::to_result_group(calibrate::make_fit_record(source, result, notes)));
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
