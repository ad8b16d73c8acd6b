// The cofsweep command line as a function, so that the production binary (main.cpp) and
// the test build with hooks (tests/support/cofsweep_with_test_hooks.cpp) run the same
// code: the test hooks are arguments here, not switches read from the environment.
#pragma once

#include <cstddef>
#include <functional>

#include "ensemble/case_execution.h"

namespace cofsweep::app {

struct RunHooks {
  ensemble::CaseExecutor execute = ensemble::execute_case;  // how `run` executes a case
  std::function<void(std::size_t commit)> commit_written;   // see store::SweepArchive::set_commit_observer
};

// Parses the arguments and runs the subcommand; returns the exit code (0 ok, 1 a case
// failed, 2 bad input, 3 interrupted).
int run_cli(int argc, char** argv, const RunHooks& hooks = {});

}  // namespace cofsweep::app
