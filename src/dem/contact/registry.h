// The sub-model lists seen from outside the contact loops: their names and every
// coefficient they declare, for the config schema, `cofsweep params` and validation.
// Generated from dem/contact/models.h.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "dem/contact/models.h"

namespace cofsweep::dem {

enum class SubModelKind { Cohesion, Rolling };

// One config coefficient, merged over the models that declare it.
struct SubModelParameterInfo {
  std::string name, alias, unit, help;
  double lo = 0, hi = 0;
  bool lo_open = false, hi_open = false;
  double default_value = 0;
  SubModelKind kind = SubModelKind::Cohesion;
  std::vector<std::string> models;  // names of the models that read it
};

std::vector<std::string> model_names(SubModelKind kind);
std::string model_description(SubModelKind kind, std::string_view name);
// Index of the named model in its list, or the list's size.
std::size_t find_model(SubModelKind kind, std::string_view name);

// Every coefficient, rolling models first, each name once (throws std::logic_error if two
// models declare one name with different units, ranges or defaults).
const std::vector<SubModelParameterInfo>& sub_model_parameters();
const SubModelParameterInfo* find_sub_model_parameter(std::string_view name);

// The value of a coefficient (as the first model that declares it holds it) and setting
// it in every model that declares it. Unknown names throw std::invalid_argument.
double get_sub_model_parameter(const SubModelParameters& p, std::string_view name);
void set_sub_model_parameter(SubModelParameters& p, std::string_view name, double value);

}  // namespace cofsweep::dem
