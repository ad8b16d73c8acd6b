// The config schema: every parameter of a case declared once, with its TOML key, short
// name, unit, default, allowed range and help. The config reader, `--set`, the
// `cofsweep params` listing, the archive attributes and the error messages all come
// from this table. Defaults are read from a default-constructed shear::CaseParameters.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "shear/protocol.h"

namespace cofsweep::config {

enum class ParamType { Real, Integer, Boolean, Text, Choice, RealList };

// RealList: a list of numbers (TOML array), each in the parameter's range.
using ParamValue = std::variant<double, std::int64_t, bool, std::string, std::vector<double>>;

struct Range {
  double lo = -1e308;
  double hi = 1e308;
  bool lo_open = false;  // lo itself excluded
  bool hi_open = false;
  [[nodiscard]] bool contains(double v) const { return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi); }
  [[nodiscard]] std::string describe() const;  // e.g. "(0, 1]"
};

struct ParamSpec {
  std::string key;    // "section.name", as in the TOML file
  std::string alias;  // short name accepted by --set and used in tables ("mu"), or empty
  std::string unit;   // SI unit, "1" for dimensionless
  ParamType type = ParamType::Real;
  Range range;
  std::vector<std::string> choices;  // ParamType::Choice
  std::string inherits;              // key whose value applies while this one is not set
  std::string help;
  bool is_path = false;  // a file: relative to the config file's folder, or to the working folder for --set
  std::function<ParamValue(const shear::CaseParameters&)> get;  // effective value
  std::function<void(shear::CaseParameters&, const ParamValue&)> set;
  std::function<bool(const shear::CaseParameters&)> is_set;  // only for inheriting parameters

  [[nodiscard]] std::string type_name() const;
  [[nodiscard]] std::string default_text() const;
};

const std::vector<ParamSpec>& case_schema();

// By full key or alias; nullptr if unknown.
const ParamSpec* find_param(std::string_view key_or_alias);

// The closest known key (for "did you mean ...?"), or empty.
std::string suggest_key(std::string_view unknown);

std::string format_value(const ParamValue& v);
// Checks type and range; returns an empty string if fine, else what is wrong.
std::string check_value(const ParamSpec& spec, const ParamValue& v);

// The complete resolved parameter set as TOML text, one section per table, every key
// with its value (inheriting keys that are not set appear as comments).
std::string to_toml(const shear::CaseParameters& p);

}  // namespace cofsweep::config
