#include "config/case_config.h"

#include <toml++/toml.h>

#include <charconv>
#include <cmath>
#include <filesystem>

#include "common/input_error.h"
#include "config/stl.h"
#include "dem/mesh.h"

namespace cofsweep::config {

namespace {

long line_of(const toml::node& n) { return static_cast<long>(n.source().begin.line); }

std::string unknown_key_message(const std::string& key) {
  std::string m = "unknown key '" + key + "'";
  const std::string hint = suggest_key(key);
  if (!hint.empty()) m += "; did you mean '" + hint + "'?";
  return m + " (cofsweep params lists every key)";
}

ParamValue value_from_node(const ParamSpec& spec, const toml::node& node, const std::string& path) {
  const long line = line_of(node);
  auto wrong_type = [&](const char* got) {
    return InputError(path, line, "'" + spec.key + "' must be " + spec.type_name() + ", got " + got);
  };
  auto type_of = [](const toml::node& n) -> const char* {
    switch (n.type()) {
      case toml::node_type::string:
        return "a string";
      case toml::node_type::integer:
        return "an integer";
      case toml::node_type::floating_point:
        return "a floating-point number";
      case toml::node_type::boolean:
        return "a boolean";
      case toml::node_type::array:
        return "an array";
      case toml::node_type::table:
        return "a table";
      default:
        return "a date or time";
    }
  };
  switch (spec.type) {
    case ParamType::Real:
      if (auto v = node.as_floating_point()) return v->get();
      if (auto v = node.as_integer()) return static_cast<double>(v->get());
      throw wrong_type(type_of(node));
    case ParamType::Integer:
      if (auto v = node.as_integer()) return v->get();
      throw wrong_type(type_of(node));
    case ParamType::Boolean:
      if (auto v = node.as_boolean()) return v->get();
      throw wrong_type(type_of(node));
    case ParamType::Text:
    case ParamType::Choice:
      if (auto v = node.as_string()) return v->get();
      throw wrong_type(type_of(node));
    case ParamType::RealList:
      if (const auto* array = node.as_array()) {
        std::vector<double> list;
        for (const auto& element : *array) {
          if (auto v = element.as_floating_point())
            list.push_back(v->get());
          else if (auto i = element.as_integer())
            list.push_back(static_cast<double>(i->get()));
          else
            throw wrong_type(type_of(element));
        }
        return list;
      }
      throw wrong_type(type_of(node));
  }
  throw wrong_type(type_of(node));
}

void set_checked(shear::CaseParameters& p, const ParamSpec& spec, const ParamValue& v, const std::string& source,
                 long line) {
  const std::string problem = check_value(spec, v);
  if (!problem.empty()) throw InputError(source, line, "'" + spec.key + "' = " + format_value(v) + " " + problem);
  spec.set(p, v);
}

}  // namespace

void apply_toml(const toml::table& document, const std::string& path, shear::CaseParameters& p,
                const std::vector<std::string>& ignored_tables) {
  for (const auto& [table_key, table_node] : document) {
    const std::string table_name(table_key.str());
    if (std::find(ignored_tables.begin(), ignored_tables.end(), table_name) != ignored_tables.end()) continue;
    const toml::table* table = table_node.as_table();
    if (!table) {
      // A top-level key outside any table: often a short name or a key without its table.
      if (const ParamSpec* spec = find_param(table_name)) {
        const auto dot = spec->key.find('.');
        throw InputError(path, line_of(table_node),
                         "'" + table_name + "' belongs in its table: write it as [" + spec->key.substr(0, dot) + "] " +
                             spec->key.substr(dot + 1) + " = ... (short names are for --set and sweep axes)");
      }
      throw InputError(path, line_of(table_node),
                       unknown_key_message(table_name) + "; keys belong in tables such as [contact]");
    }
    for (const auto& [key, node] : *table) {
      const std::string full = table_name + "." + std::string(key.str());
      const ParamSpec* spec = find_param(full);
      if (!spec || spec->key != full) throw InputError(path, line_of(node), unknown_key_message(full));
      set_checked(p, *spec, value_from_node(*spec, node, path), path, line_of(node));
    }
  }
}

ParamValue parse_value_text(const ParamSpec& spec, std::string_view text, const std::string& source) {
  auto fail = [&](const std::string& what) {
    return InputError(source, 0, spec.key + "=" + std::string(text) + ": " + what);
  };
  switch (spec.type) {
    case ParamType::Real: {
      double v = 0;
      const auto* end = text.data() + text.size();
      auto [ptr, ec] = std::from_chars(text.data(), end, v);
      if (ec != std::errc() || ptr != end || text.empty()) throw fail("'" + std::string(text) + "' is not a number");
      return v;
    }
    case ParamType::Integer: {
      std::int64_t v = 0;
      const auto* end = text.data() + text.size();
      auto [ptr, ec] = std::from_chars(text.data(), end, v);
      if (ec != std::errc() || ptr != end || text.empty()) throw fail("'" + std::string(text) + "' is not an integer");
      return v;
    }
    case ParamType::Boolean:
      if (text == "true") return true;
      if (text == "false") return false;
      throw fail("must be true or false");
    case ParamType::Text:
    case ParamType::Choice: {
      std::string t(text);
      if (t.size() >= 2 && t.front() == '"' && t.back() == '"') t = t.substr(1, t.size() - 2);
      return t;
    }
    case ParamType::RealList: {
      // "1000,2000" or "[1000, 2000]"; "[]" or "" for none.
      std::string_view body = text;
      if (body.size() >= 2 && body.front() == '[' && body.back() == ']') body = body.substr(1, body.size() - 2);
      std::vector<double> list;
      while (!body.empty()) {
        const auto comma = body.find(',');
        std::string_view item = body.substr(0, comma);
        while (!item.empty() && item.front() == ' ') item.remove_prefix(1);
        while (!item.empty() && item.back() == ' ') item.remove_suffix(1);
        double v = 0;
        auto [ptr, ec] = std::from_chars(item.data(), item.data() + item.size(), v);
        if (ec != std::errc() || ptr != item.data() + item.size() || item.empty()) {
          throw fail("'" + std::string(item) + "' is not a number (a list is written 1000,2000 or [1000, 2000])");
        }
        list.push_back(v);
        if (comma == std::string_view::npos) break;
        body.remove_prefix(comma + 1);
      }
      return list;
    }
  }
  throw fail("cannot be parsed");
}

void apply_override(shear::CaseParameters& p, std::string_view assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string_view::npos || eq == 0) {
    throw InputError("--set", 0, "'" + std::string(assignment) + "' is not of the form key=value");
  }
  const std::string key(assignment.substr(0, eq));
  const ParamSpec* spec = find_param(key);
  if (!spec) throw InputError("--set", 0, unknown_key_message(key));
  ParamValue v = parse_value_text(*spec, assignment.substr(eq + 1), "--set");
  // A file named on the command line is relative to where the command runs.
  if (spec->is_path && !std::get<std::string>(v).empty())
    v = std::filesystem::absolute(std::get<std::string>(v)).string();
  set_checked(p, *spec, v, "--set", 0);
}

void load_meshes(shear::CaseParameters& p, const std::string& base_directory, const std::string& source) {
  auto resolve = [&](const std::string& f) {
    const std::filesystem::path path(f);
    return (path.is_absolute() || base_directory.empty() ? path : std::filesystem::path(base_directory) / path)
        .string();
  };
  // Read, and weld as the case will, so that a mesh the DEM cannot use is reported
  // against its file now, not when the case starts.
  auto load = [&](const std::string& file, std::optional<dem::TriangleSoup>& soup, const char* name) {
    if (file.empty()) return;
    const std::string path = resolve(file);
    try {
      soup = read_stl(path);
    } catch (const InputError& e) {  // say who asked for the file
      throw InputError(e.file(), e.line(),
                       e.reason() + " (the " + name + " mesh, cell." + name + "_stl" +
                           (source.empty() ? "" : " of " + source) + ")");
    }
    try {
      const dem::TriangleMesh mesh(name, *soup, shear::weld_tolerance_m(p));
      if (&soup == &p.bottom_mesh) shear::check_cup_mesh(*soup, p);
      if (&soup == &p.lid_mesh) shear::check_lid_mesh(*soup, p);
    } catch (const std::invalid_argument& e) {  // also shear::InvalidCase
      throw InputError(path, 0, e.what());
    }
  };
  load(p.bottom_stl, p.bottom_mesh, "bottom");
  load(p.top_stl, p.top_mesh, "top");
  load(p.lid_stl, p.lid_mesh, "lid");
}

void validate_case(const shear::CaseParameters& p, const std::string& source) {
  try {
    shear::validate(p);
  } catch (const shear::InvalidCase& e) {
    throw InputError(source, 0, e.what());
  }
}

CaseConfig load_case_config(const std::string& path, const std::vector<std::string>& overrides) {
  CaseConfig config;
  config.path = path;
  if (!path.empty()) {
    if (!std::filesystem::is_regular_file(path)) throw InputError(path, 0, "cannot open the config file");
    toml::table document;
    try {
      document = toml::parse_file(path);
    } catch (const toml::parse_error& e) {
      throw InputError(path, static_cast<long>(e.source().begin.line), std::string(e.description()));
    }
    apply_toml(document, path, config.parameters);
    config.base_directory = std::filesystem::path(path).parent_path().string();
  }
  for (const auto& o : overrides) apply_override(config.parameters, o);
  load_meshes(config.parameters, config.base_directory, path.empty() ? "--set" : path);
  validate_case(config.parameters, path.empty() ? "built-in default" : path);
  return config;
}

}  // namespace cofsweep::config
