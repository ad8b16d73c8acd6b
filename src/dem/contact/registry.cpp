#include "dem/contact/registry.h"

#include <algorithm>
#include <stdexcept>
#include <tuple>
#include <utility>

namespace cofsweep::dem {

namespace {

template <class List, class F>
void for_each_model(F&& f) {
  [&]<std::size_t... I>(std::index_sequence<I...>) { (f.template operator()<typename List::template At<I>>(), ...); }(
      std::make_index_sequence<List::size>{});
}

template <class F>
void for_each_list(F&& f) {
  f.template operator()<RollingModels>(SubModelKind::Rolling);
  f.template operator()<CohesionModels>(SubModelKind::Cohesion);
}

std::vector<SubModelParameterInfo> collect() {
  std::vector<SubModelParameterInfo> out;
  for_each_list([&]<class List>(SubModelKind kind) {
    for_each_model<List>([&]<class Model>() {
      const typename Model::Params defaults{};
      for (const auto& p : Model::parameters) {
        SubModelParameterInfo info{p.name, p.alias, p.unit, p.help, p.lo, p.hi, p.lo_open, p.hi_open,
                                   defaults.*p.field, kind, {Model::name}};
        auto same = std::find_if(out.begin(), out.end(), [&](const auto& o) { return o.name == info.name; });
        if (same == out.end()) {
          out.push_back(std::move(info));
          continue;
        }
        if (same->unit != info.unit || same->lo != info.lo || same->hi != info.hi || same->lo_open != info.lo_open ||
            same->hi_open != info.hi_open || same->default_value != info.default_value || same->kind != kind) {
          throw std::logic_error(std::string("contact sub-models declare '") + p.name +
                                 "' with different units, ranges or defaults");
        }
        same->models.emplace_back(Model::name);
      }
    });
  });
  return out;
}

// Calls f(value) for the coefficient `name` of every model that declares it; returns how
// many.
template <class Values, class F>
int visit_parameter(Values& values, std::string_view name, F&& f) {
  int visited = 0;
  [&]<std::size_t... I>(std::index_sequence<I...>) {
    auto one = [&]<std::size_t M>() {
      using Model = typename AllSubModels::template At<M>;
      for (std::size_t k = 0; k < Model::parameters.size(); ++k) {
        if (name == Model::parameters[k].name) {
          f(values[parameter_offset<M>() + k]);
          ++visited;
        }
      }
    };
    (one.template operator()<I>(), ...);
  }(std::make_index_sequence<AllSubModels::size>{});
  return visited;
}

}  // namespace

std::vector<std::string> model_names(SubModelKind kind) {
  std::vector<std::string> names;
  for_each_list([&]<class List>(SubModelKind k) {
    if (k == kind) for_each_model<List>([&]<class Model>() { names.emplace_back(Model::name); });
  });
  return names;
}

std::string model_description(SubModelKind kind, std::string_view name) {
  std::string text;
  for_each_list([&]<class List>(SubModelKind k) {
    if (k != kind) return;
    for_each_model<List>([&]<class Model>() {
      if (name == Model::name) text = Model::description;
    });
  });
  return text;
}

std::size_t find_model(SubModelKind kind, std::string_view name) {
  return kind == SubModelKind::Cohesion ? model_index<CohesionModels>(name) : model_index<RollingModels>(name);
}

const std::vector<SubModelParameterInfo>& sub_model_parameters() {
  static const std::vector<SubModelParameterInfo> infos = collect();
  return infos;
}

const SubModelParameterInfo* find_sub_model_parameter(std::string_view name) {
  for (const auto& info : sub_model_parameters()) {
    if (info.name == name) return &info;
  }
  return nullptr;
}

double get_sub_model_parameter(const SubModelParameters& p, std::string_view name) {
  double value = 0;
  bool found = false;
  visit_parameter(p.values, name, [&](const double& v) {
    if (!found) value = v;
    found = true;
  });
  if (!found) throw std::invalid_argument("no contact sub-model has a parameter '" + std::string(name) + "'");
  return value;
}

void set_sub_model_parameter(SubModelParameters& p, std::string_view name, double value) {
  if (visit_parameter(p.values, name, [&](double& v) { v = value; }) == 0) {
    throw std::invalid_argument("no contact sub-model has a parameter '" + std::string(name) + "'");
  }
}

}  // namespace cofsweep::dem
