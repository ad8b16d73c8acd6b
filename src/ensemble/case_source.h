// Where a run's cases come from, when they are not a fixed grid: a strategy that adds
// cases as results arrive (the fit, later the diagnosis). The master asks it for cases
// whenever workers are idle and nothing is pending, and tells it every result; archive,
// fault handling, retries and interrupts are the sweep's own.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "config/sweep_config.h"
#include "shear/case_result.h"

namespace cofsweep::ensemble {

class CaseSource {
 public:
  virtual ~CaseSource() = default;
  // Cases to run now, numbered from `first_index` on (their index and case id must
  // follow on), for `idle_workers` waiting workers; none while the source waits for
  // results, or once it is finished.
  virtual std::vector<config::SweepCase> more_cases(std::size_t first_index, std::size_t idle_workers) = 0;
  // A case that finished, and one that failed for good (its retries spent).
  virtual void on_done(const config::SweepCase& c, const shear::CaseResult& result) = 0;
  virtual void on_failed(const config::SweepCase& c, const std::string& message) = 0;
  // No case will come any more.
  [[nodiscard]] virtual bool finished() const = 0;
};

}  // namespace cofsweep::ensemble
