// `cofsweep run`: a sweep over MPI ranks (rank 0 the master, the others workers).
#include <CLI/CLI.hpp>

#include <boost/mpi/communicator.hpp>
#include <boost/mpi/environment.hpp>

#include <cstdio>
#include <iostream>

#include "app/commands.h"
#include "app/summary_table.h"
#include "ensemble/runner.h"
#include "common/input_error.h"
#include "config/sweep_config.h"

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
};

int run_command(const RunCommandOptions& o, const RunHooks& hooks, const boost::mpi::communicator& world) {
  const bool root = world.rank() == 0;
  ensemble::RunOptions options;
  options.execute = hooks.execute;
  options.commit_written = hooks.commit_written;
  options.resume = o.resume;
  options.force = o.force;
  options.quiet = o.quiet;
  if (!o.shard.empty()) {
    int k = -1, n = 0;
    char tail = 0;
    if (std::sscanf(o.shard.c_str(), "%d/%d%c", &k, &n, &tail) != 2 || n < 1 || k < 0 || k >= n) {
      throw InputError("--shard", 0, "'" + o.shard + "' is not K/N with 0 <= K < N");
    }
    options.shard_index = k;
    options.shard_count = n;
  }
  if (o.resume && o.force) throw InputError("--resume", 0, "--resume and --force exclude each other");
  config::SweepSpec spec;
  try {
    spec = config::load_sweep_config(o.config, o.overrides);
  } catch (const InputError&) {
    if (!root) return 2;  // rank 0 reports it
    throw;
  }
  options.output = o.output.empty() ? spec.name + (options.shard_count > 1 ? "-shard" + std::to_string(options.shard_index) : "") + ".h5" : o.output;
  ensemble::RunSummary summary;
  try {
    summary = ensemble::run_sweep(world, spec, options);
  } catch (const InputError&) {
    if (!root) return 2;
    throw;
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
      "takes about a minute on 2 cores) into one HDF5 archive. Under MPI rank 0 hands out the cases and writes the\n"
      "archive, the other ranks run them:  mpirun -n 3 --oversubscribe cofsweep run configs/cof-sweep.toml\n"
      "A run that is killed or interrupted (SIGTERM, Ctrl-C) continues with --resume. Exit code 0: all done;\n"
      "1: some cases failed; 2: bad input; 3: interrupted.");
  c->add_option("config", o->config, "sweep config (TOML with a [sweep] table)")->check(CLI::ExistingFile);
  c->add_option("-o,--output", o->output, "archive to write (default: the sweep's name + .h5)");
  c->add_option("--set", o->overrides, "override a base-case parameter: key=value (also sweep.seeds, sweep.retries)")
      ->type_name("KEY=VALUE");
  c->add_flag("--resume", o->resume, "continue an existing archive: done cases are kept, the rest is run");
  c->add_flag("--force", o->force, "replace an existing archive");
  c->add_option("--shard", o->shard, "run only the cases with index % N == K (job arrays; combine with merge)")
      ->type_name("K/N");
  c->add_flag("-q,--quiet", o->quiet, "no progress on stderr, no table at the end");
  return [o, hooks] {
    boost::mpi::environment env;
    boost::mpi::communicator world;
    // Errors end here, inside the MPI environment: an exception leaving it would make
    // Boost.MPI abort the job before the message is printed.
    try {
      return run_command(*o, hooks, world);
    } catch (const InputError& e) {
      if (world.rank() == 0) std::cerr << "cofsweep: error: " << e.what() << "\n";
      return 2;
    } catch (const std::exception& e) {
      // Past the start the other ranks wait for this one: end the whole job (the archive
      // on disk is complete at every moment; --resume continues it).
      std::cerr << "cofsweep: error (rank " << world.rank() << "): " << e.what() << "\n";
      if (world.size() > 1) world.abort(1);
      return 1;
    }
  };
}

}  // namespace cofsweep::app
