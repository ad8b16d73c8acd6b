// Reading case configs (TOML) against the schema, and `--set key=value` overrides.
// Every error is an InputError naming the file and line (or "--set" and the key).
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "config/schema.h"
#include "shear/protocol.h"

namespace toml {
inline namespace v3 {
class table;
}
}  // namespace toml

namespace cofsweep::config {

struct CaseConfig {
  shear::CaseParameters parameters;
  std::string path;            // empty for the built-in default
  std::string base_directory;  // STL paths are relative to it
};

// Reads a case config, applies the overrides, reads the STL meshes it names and
// validates the result. Throws InputError.
CaseConfig load_case_config(const std::string& path, const std::vector<std::string>& overrides);

// Applies the values of a parsed TOML document (tables named in `ignored_tables` are
// left to the caller, e.g. [sweep]). Throws InputError for unknown keys, wrong types and
// values out of range.
void apply_toml(const toml::table& document, const std::string& path, shear::CaseParameters& p,
                const std::vector<std::string>& ignored_tables = {});

// Parses the text of one value as the parameter's type ("0.2", "epsd2", "true").
// Throws InputError(source, 0, ...).
ParamValue parse_value_text(const ParamSpec& spec, std::string_view text, const std::string& source);

// Applies "key=value" (key or alias). Throws InputError("--set", 0, ...).
void apply_override(shear::CaseParameters& p, std::string_view assignment);

// Reads the STL files named in the parameters (relative to base_directory); `source`
// (the config) is named in the errors.
void load_meshes(shear::CaseParameters& p, const std::string& base_directory, const std::string& source = "");

// shear::validate, with the problem reported as an InputError against `source`.
void validate_case(const shear::CaseParameters& p, const std::string& source);

}  // namespace cofsweep::config
