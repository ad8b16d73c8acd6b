// The sweep runner: rank 0 is the master, the other ranks are workers (Boost.MPI).
//
// The master hands the cases out one at a time, the most expensive first, to whichever
// worker reports idle, and writes each result as it arrives (SweepArchive: journal at
// once, archive at commits). It waits with non-blocking probes and short sleeps, so it
// does not burn a core the way a blocking receive in Open MPI does. With one rank the
// master runs the cases itself.
#pragma once

#include <boost/mpi/communicator.hpp>

#include <cstddef>
#include <functional>
#include <string>

#include "config/sweep_config.h"
#include "ensemble/case_execution.h"
#include "ensemble/case_source.h"

namespace cofsweep::ensemble {

struct RunOptions {
  std::string output;   // archive path
  bool resume = false;  // continue the archive (skip done cases)
  bool force = false;   // replace an existing archive
  bool quiet = false;   // no progress on stderr
  int shard_index = 0;  // run only the cases with index % shard_count == shard_index
  int shard_count = 1;
  // What runs a case (every rank uses its own copy); tests and benchmarks substitute it.
  CaseExecutor execute = execute_case;
  // Called by the master in every commit that writes cases (SweepArchive::set_commit_observer).
  std::function<void(std::size_t commit)> commit_written;
  // An adaptive run: the cases come from this source (on rank 0) instead of the spec's
  // grid; the spec gives the base case, the name and the run settings. On resume the
  // archive's done cases are kept and the rows that were not done are marked failed
  // ("superseded"): the source decides anew what to run.
  CaseSource* source = nullptr;
};

struct RunSummary {
  std::size_t done = 0, failed = 0, pending = 0;  // rows of this run's archive at the end
  bool interrupted = false;
  double wall_s = 0;
  double master_cpu_s = 0;
};

// Collective: every rank calls it. Returns on every rank; the summary is filled on rank 0.
RunSummary run_sweep(const boost::mpi::communicator& world, const config::SweepSpec& spec, const RunOptions& options);

}  // namespace cofsweep::ensemble
