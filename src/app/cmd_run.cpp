// `cofsweep run`: a sweep over MPI ranks (rank 0 the master, the others workers).
#include <CLI/CLI.hpp>
#include <boost/mpi/communicator.hpp>
#include <boost/mpi/environment.hpp>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>

#include "app/commands.h"
#include "app/summary_table.h"
#include "common/input_error.h"
#include "config/sweep_config.h"
#include "ensemble/launcher.h"
#include "ensemble/runner.h"
#include "store/archive.h"
#include "store/snapshots.h"

namespace cofsweep::app {

namespace {

struct RunCommandOptions {
  std::string config;
  std::vector<std::string> overrides;
  std::string output;
  std::string shard;
  bool resume = false;
  bool force = false;
  bool quiet = false;
  bool dry_run = false;
  bool snapshots = false;
  double snapshot_every_mm = 0;
  double checkpoint_every_s = ensemble::kDefaultCheckpointEveryS;
};

struct Shard {
  int index = 0, count = 1;
};

Shard parse_shard(const std::string& text) {
  if (text.empty()) return {};
  int k = -1, n = 0;
  char tail = 0;
  if (std::sscanf(text.c_str(), "%d/%d%c", &k, &n, &tail) != 2 || n < 1 || k < 0 || k >= n) {
    throw InputError("--shard", 0, "'" + text + "' is not K/N with 0 <= K < N");
  }
  return {k, n};
}

std::string default_output(const config::SweepSpec& spec, const Shard& shard) {
  return spec.name + (shard.count > 1 ? "-shard" + std::to_string(shard.index) : "") + ".h5";
}

// --dry-run: the cases the run would start (this shard's), with their swept values, in
// the order of the archive; no MPI, nothing written. With --resume, each case's status
// in the existing archive says what a resume would run.
int dry_run(const RunCommandOptions& o) {
  const Shard shard = parse_shard(o.shard);
  const config::SweepSpec spec = config::load_sweep_config(o.config, o.overrides);
  const std::string output = o.output.empty() ? default_output(spec, shard) : o.output;
  std::vector<std::string> shown_columns = config::swept_columns(spec);
  if (spec.seeds > 1) shown_columns.emplace_back("seed");
  const store::ArchiveLayout shown = store::columns_layout(shown_columns);
  std::map<std::string, store::CaseStatus> archived;
  const bool exists = std::filesystem::exists(output);
  if (o.resume && exists) {
    const store::ArchiveReader reader(output);
    for (const auto& row : reader.rows()) archived[row.case_id] = row.status;
  }
  std::vector<config::SweepCase> cases;
  for (auto& c : config::expand_cases(spec)) {
    if (static_cast<int>(c.index % shard.count) == shard.index) cases.push_back(std::move(c));
  }
  std::size_t to_run = 0;
  std::printf("%-8s", "case");
  for (const auto& column : shown.parameter_columns) std::printf(" %14s", column.c_str());
  std::printf(" %10s %14s%s\n", "particles", "particle-steps", o.resume && exists ? "  status" : "");
  for (const auto& c : cases) {
    std::printf("%-8s", c.case_id.c_str());
    store::CaseRow row;
    store::set_parameters(row, shown, c.parameters);
    for (std::size_t k = 0; k < shown_columns.size(); ++k) {
      std::printf(" %14s", store::parameter_text(shown, row, k).c_str());
    }
    std::printf(" %10llu %14.3g", static_cast<unsigned long long>(shear::resolved_particle_count(c.parameters)),
                c.expected_cost);
    const auto status = archived.find(c.case_id);
    const bool done = status != archived.end() && status->second == store::CaseStatus::Done;
    to_run += !done;
    if (o.resume && exists) {
      std::printf("  %s", status == archived.end() ? "not in the archive" : store::status_name(status->second));
    }
    std::printf("\n");
  }
  std::printf("sweep %s: %zu case%s%s, archive %s%s; %zu to run; nothing was run (--dry-run)\n", spec.name.c_str(),
              cases.size(), cases.size() == 1 ? "" : "s", shard.count > 1 ? (" in shard " + o.shard).c_str() : "",
              output.c_str(),
              !exists    ? ""
              : o.resume ? " (exists: resuming)"
              : o.force  ? " (exists: --force replaces it)"
                         : " (exists: needs --resume or --force)",
              to_run);
  return 0;
}

int run_command(const RunCommandOptions& o, const RunHooks& hooks, const boost::mpi::communicator& world) {
  const bool root = world.rank() == 0;
  ensemble::RunOptions options;
  options.execute = hooks.execute;
  options.commit_written = hooks.commit_written;
  options.resume = o.resume;
  options.force = o.force;
  options.quiet = o.quiet;
  const Shard shard = parse_shard(o.shard);
  options.shard_index = shard.index;
  options.shard_count = shard.count;
  if (o.resume && o.force) throw InputError("--resume", 0, "--resume and --force exclude each other");
  config::SweepSpec spec;
  try {
    spec = config::load_sweep_config(o.config, o.overrides);
  } catch (const InputError&) {
    if (!root) return 2;  // rank 0 reports it
    throw;
  }
  options.output = o.output.empty() ? default_output(spec, shard) : o.output;
  // Snapshots: written by the rank that runs a case (a shared filesystem on clusters).
  // Every rank makes sure of the folder, so that one that cannot be made stops them all
  // before anything runs.
  const std::string snapshots = store::snapshot_folder(options.output);
  if (o.snapshots) {
    try {
      store::prepare_snapshot_folder(snapshots);
    } catch (const InputError&) {
      if (!root) return 2;
      throw;
    }
  }
  ensemble::set_case_snapshots({.enabled = o.snapshots, .every_m = 1e-3 * o.snapshot_every_mm}, snapshots);
  // Each running case's state, for a --resume after a kill (ensemble/case_execution.h).
  const std::string checkpoints = options.output + ".checkpoints";
  ensemble::set_case_checkpoints(checkpoints, o.resume, o.checkpoint_every_s);
  ensemble::RunSummary summary;
  try {
    summary = ensemble::run_sweep(world, spec, options);
  } catch (const InputError&) {
    if (!root) return 2;
    throw;
  }
  if (root && !summary.interrupted) {
    // Left by a rank killed while writing one; then the folder goes if no case left a
    // checkpoint (a failed case removes its own; an interrupted run keeps them).
    std::error_code ignored;
    if (std::filesystem::is_directory(checkpoints, ignored)) {
      for (const auto& e : std::filesystem::directory_iterator(checkpoints, ignored)) {
        if (e.path().filename().string().find(".partial-") != std::string::npos)
          std::filesystem::remove(e.path(), ignored);
      }
    }
    std::filesystem::remove(checkpoints, ignored);
  }
  if (!root) return 0;
  if (!o.quiet) {
    print_summary_table(std::cout, options.output);
    std::fprintf(stdout, "master: %.2f s CPU in %.1f s wall (%.2f %%), %zu done, %zu failed, %zu pending\n",
                 summary.master_cpu_s, summary.wall_s, 100.0 * summary.master_cpu_s / std::max(summary.wall_s, 1e-9),
                 summary.done, summary.failed, summary.pending);
  }
  if (summary.interrupted) {
    std::cerr << "cofsweep: interrupted: " << summary.pending << " cases left pending; continue with --resume\n";
    return 3;
  }
  return summary.failed > 0 ? 1 : 0;
}

}  // namespace

Runner add_run_command(CLI::App& app, const RunHooks& hooks) {
  auto o = std::make_shared<RunCommandOptions>();
  CLI::App* c = app.add_subcommand(
      "run",
      "Run a sweep: every case of the grid in SWEEP.toml (without it the built-in quick default, a COF sweep that\n"
      "takes about 50 s on 2 cores) into one HDF5 archive. Under MPI rank 0 hands out the cases and writes the\n"
      "archive, the other ranks run them:  mpirun -n 3 --oversubscribe cofsweep run configs/cof-sweep.toml\n"
      "A run that is killed or interrupted (SIGTERM, Ctrl-C) continues with --resume; --dry-run lists the cases\n"
      "without running anything. Exit code 0: all done; 1: some cases failed; 2: bad input; 3: interrupted.");
  c->add_option("config", o->config, "sweep config (TOML with a [sweep] table)")->check(CLI::ExistingFile);
  c->add_option("-o,--output", o->output, "archive to write (default: the sweep's name + .h5)");
  add_set_option(*c, o->overrides,
                 "override a base-case parameter: key=value (also sweep.seeds, sweep.retries); repeat --set for more");
  c->add_flag("--resume", o->resume, "continue an existing archive: done cases are kept, the rest is run");
  c->add_flag("--force", o->force, "replace an existing archive");
  c->add_option("--shard", o->shard, "run only the cases with index % N == K (job arrays; combine with merge)")
      ->type_name("K/N");
  c->add_flag("-q,--quiet", o->quiet, "no progress on stderr, no table at the end");
  add_snapshot_options(*c, o->snapshots, o->snapshot_every_mm);
  c->add_option(
       "--checkpoint-every", o->checkpoint_every_s,
       "save each running case's state (ARCHIVE.checkpoints/) every SECONDS of wall time during its shear and\n"
       "between its shear-to-failure stages, so that a killed case continues on --resume from there; it is\n"
       "also saved after the consolidation and when SIGTERM stops the run. 0: those two only")
      ->check(CLI::NonNegativeNumber)
      ->type_name("SECONDS")
      ->capture_default_str();
  c->add_flag("--dry-run", o->dry_run,
              "list the cases (this shard's; with --resume their status in the archive) and run nothing; no MPI");
  return [o, hooks] {
    if (o->dry_run) {
      if (o->resume && o->force) throw InputError("--resume", 0, "--resume and --force exclude each other");
      return dry_run(*o);
    }
    return run_under_mpi([&](const boost::mpi::communicator& world) { return run_command(*o, hooks, world); });
  };
}

int run_under_mpi(const std::function<int(const boost::mpi::communicator&)>& body) {
  // Before MPI starts: a rank whose launcher dies (kill -9 of mpirun) ends with it.
  ensemble::end_with_launcher();
  boost::mpi::environment env;
  boost::mpi::communicator world;
  // Errors end here, inside the MPI environment: an exception leaving it would make
  // Boost.MPI abort the job before the message is printed.
  try {
    return body(world);
  } catch (const InputError& e) {
    if (world.rank() == 0) std::cerr << "cofsweep: error: " << e.what() << "\n";
    return 2;
  } catch (const shear::InvalidCase& e) {  // found only when a case is set up
    if (world.rank() == 0) std::cerr << "cofsweep: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    // Past the start the other ranks wait for this one: end the whole job (the archive
    // on disk is complete at every moment; --resume continues it).
    std::cerr << "cofsweep: error (rank " << world.rank() << "): " << e.what() << "\n";
    if (world.size() > 1) world.abort(1);
    return 1;
  }
}

}  // namespace cofsweep::app
