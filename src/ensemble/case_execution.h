// Running one case on a worker and turning whatever happens into an outcome: a result,
// or a failure with a message that says what to change. Nothing a case does can take
// the worker down (exceptions, non-finite results, the wall-time limit).
#pragma once

#include <atomic>
#include <cstdint>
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

// Runs the case. For tests, COFSWEEP_INJECT_FAULT="<case_id>:<throw|nan|hang>" makes
// that case fail in the given way (a case that throws, one whose series turn NaN, one
// that overruns its wall-time limit); for the master benchmark,
// COFSWEEP_SYNTHETIC_RESULTS=1 returns made-up results of the case's size at once.
CaseOutcome execute_case(std::uint64_t index, const std::string& case_id, const shear::CaseParameters& p);

}  // namespace cofsweep::ensemble
