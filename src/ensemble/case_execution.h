// Running one case on a worker and turning whatever happens into an outcome: a result,
// or a failure with a message that says what to change. Nothing a case does can take
// the worker down (exceptions, non-finite results, the wall-time limit).
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>

#include "shear/protocol.h"

namespace cofsweep::ensemble {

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

// Runs the case.
CaseOutcome execute_case(std::uint64_t index, const std::string& case_id, const shear::CaseParameters& p);

// What runs one case on a worker: execute_case, or (tests, benchmarks) a stand-in that
// fails in a chosen way or makes a result up at once.
using CaseExecutor =
    std::function<CaseOutcome(std::uint64_t index, const std::string& case_id, const shear::CaseParameters& p)>;

// Turns a finished run's result into an outcome: a CaseFailure if any series is not
// finite (shared by execute_case and its stand-ins).
void check_result_finite(const shear::CaseResult& r);

}  // namespace cofsweep::ensemble
