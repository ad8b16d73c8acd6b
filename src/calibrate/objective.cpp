#include "calibrate/objective.h"

#include <cmath>
#include <stdexcept>

#include "common/input_error.h"

namespace cofsweep::calibrate {

namespace {

struct KnownPrior {
  const char* key;
  PriorRange range;
};
// Prior ranges that cover what bulk solids need (docs/fit.md, "Priors").
constexpr KnownPrior kKnownPriors[] = {{"contact.sliding_friction", {0.02, 0.8}},
                                       {"contact.rolling_friction", {0.0, 0.3}},
                                       {"wall.sliding_friction", {0.02, 0.8}},
                                       {"wall.rolling_friction", {0.0, 0.3}}};

double parse_number(const std::string& text, const std::string& entry) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || !std::isfinite(v))
    throw InputError("--params", 0, "'" + entry + "': '" + text + "' is not a number");
  return v;
}

}  // namespace

const char* objective_name(FitObjective o) {
  switch (o) {
    case FitObjective::Steady:
      return "steady";
    case FitObjective::Peak:
      return "peak";
    case FitObjective::Curve:
      return "curve";
    case FitObjective::YieldLocus:
      return "yield-locus";
  }
  return "";
}

FitObjective parse_objective(const std::string& name) {
  for (const FitObjective o :
       {FitObjective::Steady, FitObjective::Peak, FitObjective::Curve, FitObjective::YieldLocus}) {
    if (name == objective_name(o)) return o;
  }
  throw InputError("--objective", 0, "'" + name + "' is not one of: steady, peak, curve, yield-locus");
}

std::optional<PriorRange> default_prior(const std::string& key) {
  for (const auto& k : kKnownPriors) {
    if (key == k.key) return k.range;
  }
  return std::nullopt;
}

std::vector<FittedParameter> parse_fitted_parameters(const std::vector<std::string>& entries) {
  std::vector<FittedParameter> out;
  for (const std::string& entry : entries) {
    const auto eq = entry.find('=');
    const std::string key = entry.substr(0, eq);
    const config::ParamSpec* spec = config::find_param(key);
    if (!spec) throw InputError("--params", 0, "'" + key + "' is not a config key or short name (cofsweep params)");
    if (spec->type != config::ParamType::Real) throw InputError("--params", 0, "'" + key + "' is not a real number");
    FittedParameter p{.spec = spec, .column = spec->alias.empty() ? spec->key : spec->alias};
    p.prior.name = p.column;
    bool known = false;
    if (const auto range = default_prior(spec->key)) p.prior.lo = range->lo, p.prior.hi = range->hi, known = true;
    if (eq != std::string::npos) {
      const std::string range = entry.substr(eq + 1);
      const auto colon = range.find(':');
      if (colon == std::string::npos) throw InputError("--params", 0, "'" + entry + "': a range is written LO:HI");
      p.prior.lo = parse_number(range.substr(0, colon), entry);
      p.prior.hi = parse_number(range.substr(colon + 1), entry);
      known = true;
    }
    if (!known) throw InputError("--params", 0, "'" + key + "' has no default range: give one, " + key + "=LO:HI");
    if (!(p.prior.lo < p.prior.hi)) throw InputError("--params", 0, "'" + entry + "': the range must have LO < HI");
    for (const double bound : {p.prior.lo, p.prior.hi}) {
      const std::string problem = config::check_value(*spec, bound);
      if (!problem.empty()) {
        throw InputError("--params", 0, "'" + entry + "': " + config::format_value(bound) + " " + problem);
      }
    }
    for (const auto& q : out) {
      if (q.spec == spec) throw InputError("--params", 0, "'" + key + "' is given twice");
    }
    out.push_back(std::move(p));
  }
  if (out.empty()) throw InputError("--params", 0, "no parameter to fit");
  return out;
}

}  // namespace cofsweep::calibrate
