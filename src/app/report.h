// Console output shared by the commands: throttled progress lines and the closing
// report of a case (results and speed per phase).
#pragma once

#include <chrono>
#include <ostream>
#include <string>

#include "shear/protocol.h"
#include "store/archive.h"

namespace cofsweep::app {

class ProgressPrinter {
 public:
  ProgressPrinter(std::string label, bool quiet) : label_(std::move(label)), quiet_(quiet) {}
  void update(const shear::Progress& p);
  void finish();

 private:
  std::string label_;
  bool quiet_;
  bool printed_ = false;
  std::chrono::steady_clock::time_point last_{};
};

void print_case_report(std::ostream& out, const std::string& case_id, const shear::CaseResult& r);

}  // namespace cofsweep::app
