// What a contact sub-model is (docs/physics.md section 2, docs/architecture.md "Add a
// contact sub-model").
//
// A contact force is composed from pieces in a fixed order, as in LIGGGHTS 3.x:
// normal (Hertz) -> cohesion -> tangential (Mindlin with Coulomb cap) -> rolling. The
// normal and tangential pieces are the core; the cohesion and rolling laws are
// selectable sub-models, one header each, listed in dem/contact/models.h. A sub-model
// is a struct with
//
//   static constexpr const char* name;          // its value of contact.cohesion_model or
//                                               // contact.rolling_model ("sjkr", "epsd2")
//   static constexpr const char* description;   // one line for `cofsweep params`
//   struct Params { double x = default; ... };  // its own coefficients, with defaults
//   static constexpr ModelParameter<Params> parameters[] = {...};  // their config entries
//   static constexpr int history_size;          // doubles of per-contact memory it keeps
//   static constexpr std::array<double, history_size> history_swap_sign;
//                                               // how each slot changes when the contact
//                                               // is seen from the partner: -1 for a
//                                               // vector of i relative to j, +1 for a scalar
//   static void apply(const Params&, ContactData&, double* history);
//
// and a cohesion sub-model also
//
//   static constexpr bool has_range;            // acts beyond touching (liquid bridges)
//   static double range_m(const Params&);       // gap up to which it acts (0 if !has_range)
//
// Its config keys are contact.<name> (particle-particle) and wall.<name>
// (particle-wall, the particle value unless set); two models that declare the same
// name share the key (epsd2 and cdt both use contact.rolling_friction). Nothing else in
// the engine or the config needs to change: the dispatch, the schema, the history
// storage and the pair search's reach are generated from the lists.
#pragma once

#include <array>
#include <cstddef>
#include <limits>
#include <string_view>
#include <tuple>
#include <utility>

namespace cofsweep::dem {

// One coefficient of a sub-model: its config entry and where it lives in Params.
template <class Params>
struct ModelParameter {
  const char* name;   // key inside [contact] and [wall], e.g. "cohesion_energy_density_j_m3"
  const char* alias;  // short name for --set and tables ("k_c"; the wall's is alias + "_wall"), or ""
  const char* unit;   // SI unit, "1" for dimensionless
  double lo = 0;      // allowed range [lo, hi] (open ends below)
  double hi = std::numeric_limits<double>::max();
  bool lo_open = false;
  bool hi_open = false;
  const char* help = "";
  double Params::*field = nullptr;
};

// A compile-time list of sub-models of one kind.
template <class... Models>
struct ModelList {
  static constexpr std::size_t size = sizeof...(Models);
  using Tuple = std::tuple<Models...>;
  template <std::size_t I>
  using At = std::tuple_element_t<I, Tuple>;
};

// f(std::integral_constant<int, S>{}) for S = 0 .. K-1, unrolled at compile time: the
// contact loops touch the history slots with constant indices only, so that the
// compiler keeps them in registers and vectorises the loop over contacts.
template <int K, class F>
inline void for_each_slot(F&& f) {
  [&]<int... S>(std::integer_sequence<int, S...>) { (f(std::integral_constant<int, S>{}), ...); }(
      std::make_integer_sequence<int, K>{});
}

// The index of the model called `name` in a list, or List::size if there is none.
template <class List>
std::size_t model_index(std::string_view name) {
  return [&]<std::size_t... I>(std::index_sequence<I...>) {
    std::size_t found = List::size;
    ((found = (found == List::size && name == List::template At<I>::name) ? I : found), ...);
    return found;
  }(std::make_index_sequence<List::size>{});
}

}  // namespace cofsweep::dem
