// The selectable contact sub-models: adding one is a new header plus one entry here
// (docs/architecture.md, "Add a contact sub-model"). The config keys
// contact.cohesion_model and contact.rolling_model choose by `name`; the first entry of
// each list is the "none" model.
#pragma once

#include <algorithm>
#include <cstddef>
#include <array>
#include <tuple>
#include <type_traits>

#include "dem/contact/cohesion_capillary.h"
#include "dem/contact/cohesion_none.h"
#include "dem/contact/cohesion_sjkr.h"
#include "dem/contact/rolling_cdt.h"
#include "dem/contact/rolling_epsd2.h"
#include "dem/contact/rolling_none.h"
#include "dem/contact/sub_model.h"

namespace cofsweep::dem {

using CohesionModels = ModelList<NoCohesion, SjkrCohesion, CapillaryCohesion>;
using RollingModels = ModelList<NoRolling, RollingEpsd2, RollingCdt>;

// --- Generated from the lists: nothing below needs editing for a new model. ---

namespace detail {
template <class... Lists>
struct Concat;
template <class... C, class... R>
struct Concat<ModelList<C...>, ModelList<R...>> {
  using Type = ModelList<R..., C...>;
};
template <class List>
struct MaxHistory;
template <class... M>
struct MaxHistory<ModelList<M...>> {
  static constexpr int value = std::max({0, M::history_size...});
};
}  // namespace detail

// Every sub-model, rolling models first.
using AllSubModels = detail::Concat<CohesionModels, RollingModels>::Type;

// Where model I's coefficients start in SubModelParameters::values.
template <std::size_t I>
constexpr std::size_t parameter_offset() {
  return [&]<std::size_t... K>(std::index_sequence<K...>) {
    return (std::size_t{0} + ... + AllSubModels::template At<K>::parameters.size());
  }(std::make_index_sequence<I>{});
}

template <class Model>
constexpr std::size_t model_position() {
  return [&]<std::size_t... K>(std::index_sequence<K...>) {
    std::size_t found = AllSubModels::size;
    ((found = std::is_same_v<Model, typename AllSubModels::template At<K>> ? K : found), ...);
    return found;
  }(std::make_index_sequence<AllSubModels::size>{});
}

// The coefficients of every sub-model, one array of doubles (a plain aggregate, so
// that the contact loop keeps the ones it reads in registers; a std::tuple of the
// Params structs defeats GCC's vectoriser), per pair of materials.
struct SubModelParameters {
  std::array<double, parameter_offset<AllSubModels::size>()> values = defaults();

  // The Params of one model, by value.
  template <class Model>
  [[nodiscard]] typename Model::Params of() const {
    typename Model::Params q{};
    constexpr std::size_t offset = parameter_offset<model_position<Model>()>();
    for_each_slot<static_cast<int>(Model::parameters.size())>(
        [&](auto k) { q.*(Model::parameters[k].field) = values[offset + k]; });
    return q;
  }

 private:
  static constexpr std::array<double, parameter_offset<AllSubModels::size>()> defaults() {
    std::array<double, parameter_offset<AllSubModels::size>()> v{};
    [&]<std::size_t... I>(std::index_sequence<I...>) {
      auto one = [&]<std::size_t M>() {
        using Model = typename AllSubModels::template At<M>;
        const typename Model::Params d{};
        for (std::size_t k = 0; k < Model::parameters.size(); ++k) v[parameter_offset<M>() + k] = d.*(Model::parameters[k].field);
      };
      (one.template operator()<I>(), ...);
    }(std::make_index_sequence<AllSubModels::size>{});
    return v;
  }
};

// Per-contact memory of the largest composition: the core's tangential spring (3) plus
// the largest cohesion and rolling memories.
inline constexpr int kMaxHistorySize =
    3 + detail::MaxHistory<CohesionModels>::value + detail::MaxHistory<RollingModels>::value;

}  // namespace cofsweep::dem
