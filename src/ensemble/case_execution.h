// Running one case on a worker and turning whatever happens into an outcome: a result,
// or a failure with a message that says what to change. Nothing a case does can take
// the worker down (exceptions, non-finite results, the wall-time limit).
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>

#include "shear/protocol.h"
#include "store/snapshots.h"

namespace cofsweep::ensemble {

// `cofsweep run --checkpoint-every`'s default: a case loses at most this much wall time
// to a kill (Slurm sends its warning 120 s before the limit, docs/physics.md 5.5).
inline constexpr double kDefaultCheckpointEveryS = 300.0;

struct CaseOutcome {
  std::uint64_t index = 0;
  bool ok = false;
  bool interrupted = false;  // stopped by SIGTERM/SIGINT: the case goes back to pending
  std::string message;
  shear::CaseResult result;

  template <class Archive>
  void serialize(Archive& ar, unsigned /*version*/) {
    ar & index & ok & interrupted & message;
    if (ok) ar & result;
  }
};

// Set by SIGTERM/SIGINT; a running case checks it at every progress report.
std::atomic<bool>& interrupt_flag();
void install_interrupt_handlers();

// Snapshots of the cases this process runs (`cofsweep run --snapshots`; every rank sets
// them before the sweep): execute_case writes them under `folder` (store/snapshots.h),
// from the worker that runs the case. A snapshot that cannot be written fails the case
// with the message naming the file. Off unless set.
void set_case_snapshots(const store::SnapshotOptions& options, const std::string& folder);

// Checkpoints of the cases this process runs (`cofsweep run` sets them to
// ARCHIVE.checkpoints/): a case writes `folder/CASE_ID.ckpt` (shear::ProtocolCheckpoint
// with the case's resolved parameters) after its consolidation, then during its shear
// and between its shear-to-failure stages every `every_s` seconds of wall time (0: no
// periodic ones) and once more when SIGTERM/SIGINT stops it; each replaces the last. A
// case that finds its own there (the same parameters) continues from it instead of
// starting again, and says on stderr from where; a finished or failed case removes it,
// an interrupted one keeps it for --resume. Only a resumed run reads them (`resume`): a
// fresh one, which may run another build, writes its own. A checkpoint that cannot be
// written costs only the shortcut (a line on stderr). Off while the folder is empty.
void set_case_checkpoints(const std::string& folder, bool resume, double every_s = kDefaultCheckpointEveryS);
// The checkpoint file of a case in `folder`.
std::string case_checkpoint_path(const std::string& folder, const std::string& case_id);

// Runs the case (with snapshots and checkpoints if switched on).
CaseOutcome execute_case(std::uint64_t index, const std::string& case_id, const shear::CaseParameters& p);

// What runs one case on a worker: execute_case, or (tests, benchmarks) a stand-in that
// fails in a chosen way or makes a result up at once.
using CaseExecutor =
    std::function<CaseOutcome(std::uint64_t index, const std::string& case_id, const shear::CaseParameters& p)>;

// Turns a finished run's result into an outcome: a CaseFailure if any series is not
// finite (shared by execute_case and its stand-ins).
void check_result_finite(const shear::CaseResult& r);

}  // namespace cofsweep::ensemble
