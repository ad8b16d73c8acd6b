// Sweep configs: a case config (the base case) plus a [sweep] table that declares the
// swept axes, the number of seeds (replicas) and how the run behaves.
//
//   [sweep]
//   name = "cof"
//   seeds = 3                          # replica r has seed = fill.seed + r
//   retries = 1                        # a failed case is run once more
//   [sweep.axes]                       # the grid is the product of the axes
//   mu = [0.1, 0.2, 0.3]               # a list, by short name or full key
//   sigma_pre_pa = { from = 1000.0, to = 4000.0, count = 4 }   # or a range (count or step)
//   cell_diameter_dp = [25, 50]        # cell diameter in particle diameters
//   [[sweep.case]]                     # or an explicit case list instead of axes
//   mu = 0.2
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "config/schema.h"
#include "shear/protocol.h"

namespace cofsweep::config {

// The one axis that is not a schema key: the cell diameter in particle diameters.
inline constexpr const char* kCellDiameterDpAxis = "cell_diameter_dp";

struct SweepAxis {
  std::string key;     // schema key (full) or kCellDiameterDpAxis
  std::string column;  // name in the /cases table (the short name where there is one)
  std::vector<ParamValue> values;
};

using CaseAssignment = std::vector<std::pair<std::string, ParamValue>>;  // key (full) -> value

struct SweepSpec {
  std::string path;  // empty: the built-in quick default
  std::string name;
  shear::CaseParameters base;
  std::vector<SweepAxis> axes;
  std::vector<CaseAssignment> explicit_cases;
  std::int64_t seeds = 1;
  std::int64_t retries = 0;
  double commit_interval_s = 10.0;
  std::string config_text;  // the resolved sweep (base + [sweep]) for the archive and --resume
};

struct SweepCase {
  std::size_t index = 0;
  std::string case_id;
  shear::CaseParameters parameters;
  double expected_cost = 0;  // particle-steps, for scheduling the longest first
};

// Reads a sweep config (empty path: the built-in quick default) and applies the
// overrides to the base case. Every case of the grid is validated here, so a bad value
// anywhere is reported before anything runs. Throws InputError.
SweepSpec load_sweep_config(const std::string& path, const std::vector<std::string>& overrides);

// A key whose resolved value differs between two resolved configs: its value in each
// as TOML text, "(not set)" where one of them lacks the key.
struct ConfigDifference {
  std::string key, first, second;
};

// Compares two resolved configs (SweepSpec::config_text) by their parsed values, so that
// comments (the config file's path, --set notes) and formatting do not count. Returns
// the first key that differs, in the order of `first`, then keys only `second` has;
// nullopt if both resolve to the same sweep.
std::optional<ConfigDifference> first_config_difference(const std::string& first, const std::string& second);

// Whether the TOML file at `path` has a [sweep] table (false too if it does not parse:
// the case-config reader then reports why).
bool has_sweep_table(const std::string& path);

// The base case of a resolved config text (SweepSpec::config_text, as an archive stores
// it): every key applied, the [sweep], [fit] and [diagnose] tables left out, meshes not
// read (their paths kept). Throws InputError(source, ...).
shear::CaseParameters base_case_of_config_text(const std::string& config_text, const std::string& source);

// The id of case number `index` of a sweep: zero-padded, "000042".
std::string case_id(std::size_t index);

// The cases in a fixed order: axes in file order, the last one fastest, seeds innermost.
std::vector<SweepCase> expand_cases(const SweepSpec& spec);

// Archive columns for the swept parameters (beyond the standard ones).
std::vector<std::string> swept_columns(const SweepSpec& spec);

// Text of the built-in quick default sweep (configs/quick-default.toml).
const char* builtin_quick_sweep_text();

}  // namespace cofsweep::config
