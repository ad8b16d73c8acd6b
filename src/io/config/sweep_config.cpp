#include "config/sweep_config.h"

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>
#include <tuple>

#include "common/input_error.h"
#include "config/case_config.h"
#include "quick_default_sweep.h"  // generated from configs/quick-default.toml (src/CMakeLists.txt)

namespace cofsweep::config {

namespace {

long line_of(const toml::node& n) { return static_cast<long>(n.source().begin.line); }

// The value of one TOML node as the type of `spec` (numbers: integers accepted for reals).
ParamValue node_value(const ParamSpec& spec, const toml::node& node, const std::string& path) {
  const long line = line_of(node);
  switch (spec.type) {
    case ParamType::Real:
      if (auto v = node.as_floating_point()) return v->get();
      if (auto v = node.as_integer()) return static_cast<double>(v->get());
      break;
    case ParamType::Integer:
      if (auto v = node.as_integer()) return v->get();
      break;
    case ParamType::Boolean:
      if (auto v = node.as_boolean()) return v->get();
      break;
    case ParamType::Text:
    case ParamType::Choice:
      if (auto v = node.as_string()) return v->get();
      break;
    case ParamType::RealList:
      throw InputError(path, line, "'" + spec.key + "' is a list of numbers; set it in the base case, not per case");
  }
  throw InputError(path, line, "a value of '" + spec.key + "' must be " + spec.type_name());
}

void check_or_throw(const ParamSpec& spec, const ParamValue& v, const std::string& path, long line) {
  const std::string problem = check_value(spec, v);
  if (!problem.empty()) throw InputError(path, line, "'" + spec.key + "' = " + format_value(v) + " " + problem);
}

// The pseudo-spec of the cell_diameter_dp axis: a real number of particle diameters.
const ParamSpec& cell_diameter_dp_spec() {
  static const ParamSpec spec = [] {
    ParamSpec s;
    s.key = kCellDiameterDpAxis;
    s.alias = kCellDiameterDpAxis;
    s.unit = "d_p";
    s.type = ParamType::Real;
    s.range = {1, 100000, false, false};
    s.help = "cell diameter in particle diameters (sets cell.diameter_m = value * particles.diameter_m)";
    return s;
  }();
  return spec;
}

const ParamSpec* axis_spec(const std::string& name) {
  if (name == kCellDiameterDpAxis) return &cell_diameter_dp_spec();
  return find_param(name);
}

std::vector<ParamValue> axis_values(const ParamSpec& spec, const toml::node& node, const std::string& path) {
  std::vector<ParamValue> values;
  if (const auto* list = node.as_array()) {
    for (const auto& item : *list) values.push_back(node_value(spec, item, path));
  } else if (const auto* range = node.as_table()) {
    // { from, to, count } or { from, to, step }
    auto number = [&](const char* key) -> std::optional<double> {
      const toml::node* n = range->get(key);
      if (!n) return std::nullopt;
      if (auto v = n->as_floating_point()) return v->get();
      if (auto v = n->as_integer()) return static_cast<double>(v->get());
      throw InputError(path, line_of(*n), std::string("range key '") + key + "' must be a number");
    };
    for (const auto& [k, v] : *range) {
      const std::string key(k.str());
      if (key != "from" && key != "to" && key != "count" && key != "step") {
        throw InputError(path, line_of(v), "unknown range key '" + key + "' (use from, to and count or step)");
      }
    }
    const auto from = number("from"), to = number("to"), count = number("count"), step = number("step");
    if (!from || !to || (!count == !step)) {
      throw InputError(path, line_of(node), "a range needs from, to and one of count or step");
    }
    if (spec.type != ParamType::Real && spec.type != ParamType::Integer) {
      throw InputError(path, line_of(node), "'" + spec.key + "' is not a number: give a list of values");
    }
    std::size_t n = 0;
    double delta = 0;
    if (count) {
      if (*count < 1 || *count != std::floor(*count))
        throw InputError(path, line_of(node), "range count must be a positive integer");
      n = static_cast<std::size_t>(*count);
      delta = n > 1 ? (*to - *from) / static_cast<double>(n - 1) : 0.0;
    } else {
      if (!(*step > 0)) throw InputError(path, line_of(node), "range step must be positive");
      if (!(*to >= *from))
        throw InputError(path, line_of(node), "range 'to' is below 'from' (with a step, ranges go up)");
      const double steps = std::floor((*to - *from) / *step + 1e-9);
      if (!(steps < 100000)) throw InputError(path, line_of(node), "a range of more than 100000 values");
      n = static_cast<std::size_t>(steps) + 1;
      delta = *step;
    }
    if (n > 100000) throw InputError(path, line_of(node), "a range of more than 100000 values");
    for (std::size_t k = 0; k < n; ++k) {
      const double v = *from + delta * static_cast<double>(k);
      if (spec.type == ParamType::Integer)
        values.emplace_back(static_cast<std::int64_t>(std::llround(v)));
      else
        values.emplace_back(v);
    }
  } else {
    throw InputError(path, line_of(node), "axis '" + spec.key + "' must be a list of values or a range table");
  }
  if (values.empty()) throw InputError(path, line_of(node), "axis '" + spec.key + "' has no values");
  for (const auto& v : values) check_or_throw(spec, v, path, line_of(node));
  return values;
}

void apply_value(shear::CaseParameters& p, const std::string& key, const ParamValue& v) {
  if (key == kCellDiameterDpAxis) {
    p.cell.cell_diameter_m = std::get<double>(v) * p.particle_diameter_m;
    return;
  }
  find_param(key)->set(p, v);
}

std::string column_name(const ParamSpec& spec) { return spec.alias.empty() ? spec.key : spec.alias; }

std::string sweep_table_text(const SweepSpec& s) {
  std::ostringstream out;
  out << "\n[sweep]\nname = " << format_value(s.name) << "\nseeds = " << s.seeds << "\nretries = " << s.retries
      << "\ncommit_interval_s = " << format_value(s.commit_interval_s) << "\n";
  if (!s.axes.empty()) {
    out << "\n[sweep.axes]\n";
    for (const auto& a : s.axes) {
      out << a.key << " = [";
      for (std::size_t k = 0; k < a.values.size(); ++k) out << (k ? ", " : "") << format_value(a.values[k]);
      out << "]\n";
    }
  }
  for (const auto& c : s.explicit_cases) {
    out << "\n[[sweep.case]]\n";
    for (const auto& [key, value] : c) out << key << " = " << format_value(value) << "\n";
  }
  return out.str();
}

struct ConfigEntry {
  std::string key;
  std::string value;  // canonical (toml++'s exact form), for comparing
  std::string text;   // as written, for messages
  long line = 0, column = 0;
};

// The text of a node's source region (TOML positions are 1-based; values of a resolved
// config are on one line).
std::string source_text(const std::vector<std::string>& lines, const toml::source_region& r) {
  if (r.begin.line == 0 || r.begin.line != r.end.line || r.begin.line > lines.size()) return {};
  const std::string& line = lines[r.begin.line - 1];
  const std::size_t from = r.begin.column - 1, to = std::min<std::size_t>(r.end.column - 1, line.size());
  return from < to ? line.substr(from, to - from) : std::string();
}

// Every value of a parsed config by its dotted key ("servo.sigma_pre_pa",
// "sweep.case[1].mu").
void flatten(const toml::node& node, const std::string& key, const std::vector<std::string>& lines,
             std::vector<ConfigEntry>& out) {
  if (const auto* table = node.as_table()) {
    for (const auto& [k, child] : *table) {
      flatten(child, key.empty() ? std::string(k.str()) : key + "." + std::string(k.str()), lines, out);
    }
    return;
  }
  if (const auto* array = node.as_array(); array && array->is_array_of_tables()) {
    for (std::size_t k = 0; k < array->size(); ++k)
      flatten(*array->get(k), key + "[" + std::to_string(k) + "]", lines, out);
    return;
  }
  std::ostringstream value;
  node.visit([&](const auto& v) { value << v; });
  std::string text = source_text(lines, node.source());
  out.push_back({key, value.str(), text.empty() ? value.str() : text, static_cast<long>(node.source().begin.line),
                 static_cast<long>(node.source().begin.column)});
}

// The entries of a config text, in the order of the text.
std::vector<ConfigEntry> config_entries(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  std::vector<ConfigEntry> entries;
  flatten(toml::parse(text), "", lines, entries);
  std::sort(entries.begin(), entries.end(), [](const ConfigEntry& a, const ConfigEntry& b) {
    return std::tie(a.line, a.column) < std::tie(b.line, b.column);
  });
  return entries;
}

double expected_cost(const shear::CaseParameters& p) {
  const double dt = shear::resolved_time_step_s(p);
  const double steps =
      (p.settle_min_time_s + p.consolidate_min_time_s) / dt + p.shear_displacement_m / (p.v_ring_m_s * dt);
  return static_cast<double>(shear::resolved_particle_count(p)) * steps;
}

}  // namespace

const char* builtin_quick_sweep_text() { return kQuickDefaultSweepToml; }

SweepSpec load_sweep_config(const std::string& path_in, const std::vector<std::string>& overrides) {
  SweepSpec spec;
  spec.path = path_in;
  const std::string source = path_in.empty() ? "built-in quick default" : path_in;
  toml::table document;
  try {
    if (path_in.empty()) {
      document = toml::parse(std::string_view(builtin_quick_sweep_text()), std::string_view("built-in quick default"));
    } else {
      if (!std::filesystem::is_regular_file(path_in)) throw InputError(path_in, 0, "cannot open the sweep config");
      document = toml::parse_file(path_in);
    }
  } catch (const toml::parse_error& e) {
    throw InputError(source, static_cast<long>(e.source().begin.line), std::string(e.description()));
  }
  apply_toml(document, source, spec.base, {"sweep"});
  const std::string base_directory = path_in.empty() ? "" : std::filesystem::path(path_in).parent_path().string();

  // [sweep]
  const toml::table* sweep = document["sweep"].as_table();
  if (!sweep)
    throw InputError(source, 0, "no [sweep] table: a sweep config needs one (cofsweep case runs a single case)");
  spec.name = std::filesystem::path(path_in.empty() ? "quick-default" : path_in).stem().string();
  for (const auto& [k, node] : *sweep) {
    const std::string key(k.str());
    const long line = line_of(node);
    if (key == "name") {
      if (!node.as_string()) throw InputError(source, line, "sweep.name must be a string");
      spec.name = node.as_string()->get();
    } else if (key == "seeds" || key == "retries") {
      const auto* v = node.as_integer();
      if (!v || v->get() < (key == "seeds" ? 1 : 0) || v->get() > 100000) {
        throw InputError(source, line,
                         "sweep." + key + " must be an integer in [" + (key == "seeds" ? "1" : "0") + ", 100000]");
      }
      (key == "seeds" ? spec.seeds : spec.retries) = v->get();
    } else if (key == "commit_interval_s") {
      const double v = node.as_floating_point() ? node.as_floating_point()->get()
                       : node.as_integer()      ? static_cast<double>(node.as_integer()->get())
                                                : -1.0;
      if (!(v > 0)) throw InputError(source, line, "sweep.commit_interval_s must be a positive number of seconds");
      spec.commit_interval_s = v;
    } else if (key == "axes") {
      const toml::table* axes = node.as_table();
      if (!axes) throw InputError(source, line, "sweep.axes must be a table of axis = [values]");
      for (const auto& [ak, an] : *axes) {
        const std::string name(ak.str());
        const ParamSpec* s = axis_spec(name);
        if (!s) {
          const std::string hint = suggest_key(name);
          throw InputError(
              source, line_of(an),
              "unknown sweep axis '" + name + "'" + (hint.empty() ? "" : "; did you mean '" + hint + "'?"));
        }
        for (const auto& other : spec.axes) {
          if (other.key == s->key) throw InputError(source, line_of(an), "axis '" + name + "' is given twice");
        }
        spec.axes.push_back({s->key, column_name(*s), axis_values(*s, an, source)});
      }
    } else if (key == "case") {
      const toml::array* cases = node.as_array();
      if (!cases) throw InputError(source, line, "sweep.case must be an array of tables ([[sweep.case]])");
      for (const auto& c : *cases) {
        const toml::table* t = c.as_table();
        if (!t) throw InputError(source, line_of(c), "each [[sweep.case]] must be a table");
        CaseAssignment assignment;
        for (const auto& [ck, cn] : *t) {
          const std::string name(ck.str());
          const ParamSpec* s = axis_spec(name);
          if (!s) throw InputError(source, line_of(cn), "unknown key '" + name + "' in [[sweep.case]]");
          const ParamValue v = node_value(*s, cn, source);
          check_or_throw(*s, v, source, line_of(cn));
          assignment.emplace_back(s->key, v);
        }
        spec.explicit_cases.push_back(std::move(assignment));
      }
    } else {
      throw InputError(source, line,
                       "unknown key 'sweep." + key + "' (name, seeds, retries, commit_interval_s, axes, case)");
    }
  }
  if (!spec.axes.empty() && !spec.explicit_cases.empty()) {
    throw InputError(source, 0, "give either [sweep.axes] or [[sweep.case]] entries, not both");
  }

  for (const auto& o : overrides) {
    const auto eq = o.find('=');
    const std::string key = o.substr(0, eq);
    if (key == "sweep.seeds" || key == "sweep.retries" || key == "sweep.commit_interval_s") {
      const std::string text = eq == std::string::npos ? "" : o.substr(eq + 1);
      char* end = nullptr;
      const double v = std::strtod(text.c_str(), &end);
      const bool integer = key != "sweep.commit_interval_s";
      if (text.empty() || *end != '\0' || !(v >= (key == "sweep.seeds" ? 1 : 0)) || v > 100000 ||
          (integer && v != std::floor(v)) || (!integer && !(v > 0))) {
        throw InputError("--set", 0,
                         "'" + o + "': " + key + " must be " + (integer ? "an integer" : "a number") +
                             (key == "sweep.seeds"     ? " >= 1"
                              : key == "sweep.retries" ? " >= 0"
                                                       : " > 0"));
      }
      if (key == "sweep.seeds")
        spec.seeds = static_cast<std::int64_t>(v);
      else if (key == "sweep.retries")
        spec.retries = static_cast<std::int64_t>(v);
      else
        spec.commit_interval_s = v;
      continue;
    }
    const ParamSpec* s = find_param(key);
    for (const auto& a : spec.axes) {
      if (s && a.key == s->key)
        throw InputError("--set", 0, "'" + key + "' is a swept axis of this sweep; --set cannot fix it");
    }
    apply_override(spec.base, o);
  }
  load_meshes(spec.base, base_directory, source);
  spec.config_text =
      "# cofsweep sweep '" + spec.name + "', from " + source + "\n" + to_toml(spec.base) + sweep_table_text(spec);

  // Every case must be valid before anything runs.
  bool sweeps_cell = false;
  for (const auto& a : spec.axes) sweeps_cell |= a.key == kCellDiameterDpAxis || a.key == "cell.diameter_m";
  if (sweeps_cell && spec.base.particle_count > 0) {
    throw InputError(source, 0,
                     "the cell diameter is swept but fill.particle_count is fixed: set fill.particle_count = 0 and "
                     "fill.bed_height_m so that the particle count follows the cell size");
  }
  for (const auto& c : expand_cases(spec)) {
    try {
      shear::validate(c.parameters);
    } catch (const shear::InvalidCase& e) {
      throw InputError(source, 0, "case " + c.case_id + ": " + e.what());
    }
  }
  return spec;
}

std::optional<ConfigDifference> first_config_difference(const std::string& first, const std::string& second) {
  std::vector<ConfigEntry> a, b;
  try {
    a = config_entries(first);
    b = config_entries(second);
  } catch (const toml::parse_error&) {  // not a config cofsweep wrote: only the same text is the same
    if (first == second) return std::nullopt;
    return ConfigDifference{"(config text)", "(not TOML)", "(not TOML)"};
  }
  auto value_of = [](const std::vector<ConfigEntry>& entries, const std::string& key) -> const ConfigEntry* {
    for (const auto& e : entries)
      if (e.key == key) return &e;
    return nullptr;
  };
  for (const auto& e : a) {
    const ConfigEntry* other = value_of(b, e.key);
    if (!other) return ConfigDifference{e.key, e.text, "(not set)"};
    if (other->value != e.value) return ConfigDifference{e.key, e.text, other->text};
  }
  for (const auto& e : b) {
    if (!value_of(a, e.key)) return ConfigDifference{e.key, "(not set)", e.text};
  }
  return std::nullopt;
}

bool has_sweep_table(const std::string& path) {
  try {
    return toml::parse_file(path)["sweep"].is_table();
  } catch (const toml::parse_error&) {
    return false;
  }
}

std::string case_id(std::size_t index) {
  std::string digits = std::to_string(index);
  return digits.size() < 6 ? std::string(6 - digits.size(), '0') + digits : digits;
}

std::vector<SweepCase> expand_cases(const SweepSpec& spec) {
  std::vector<CaseAssignment> points;
  if (!spec.explicit_cases.empty()) {
    points = spec.explicit_cases;
  } else {
    points.emplace_back();
    for (const auto& axis : spec.axes) {
      std::vector<CaseAssignment> next;
      for (const auto& p : points)
        for (const auto& v : axis.values) {
          CaseAssignment a = p;
          a.emplace_back(axis.key, v);
          next.push_back(std::move(a));
        }
      points.swap(next);
    }
  }
  std::vector<SweepCase> cases;
  for (const auto& point : points) {
    for (std::int64_t r = 0; r < spec.seeds; ++r) {
      SweepCase c;
      c.index = cases.size();
      c.case_id = case_id(c.index);
      c.parameters = spec.base;
      for (const auto& [key, value] : point) apply_value(c.parameters, key, value);
      c.parameters.seed = spec.base.seed + static_cast<std::uint64_t>(r);
      if (!spec.explicit_cases.empty()) {
        for (const auto& [key, value] : point) {
          if (key == "fill.seed") c.parameters.seed = static_cast<std::uint64_t>(std::get<std::int64_t>(value)) + r;
        }
      }
      c.expected_cost = expected_cost(c.parameters);
      cases.push_back(std::move(c));
    }
  }
  return cases;
}

std::vector<std::string> swept_columns(const SweepSpec& spec) {
  std::vector<std::string> columns;
  for (const auto& a : spec.axes) columns.push_back(a.column);
  for (const auto& c : spec.explicit_cases)
    for (const auto& [key, value] : c) {
      const ParamSpec* s = axis_spec(key);
      const std::string name = s ? column_name(*s) : key;
      if (std::find(columns.begin(), columns.end(), name) == columns.end()) columns.push_back(name);
    }
  return columns;
}

shear::CaseParameters base_case_of_config_text(const std::string& config_text, const std::string& source) {
  toml::table document;
  try {
    document = toml::parse(config_text, std::string_view(source));
  } catch (const toml::parse_error& e) {
    throw InputError(source, static_cast<long>(e.source().begin.line),
                     "its stored config does not parse: " + std::string(e.description()));
  }
  shear::CaseParameters p;
  apply_toml(document, source, p, {"sweep", "fit", "diagnose"});
  return p;
}

}  // namespace cofsweep::config
