// Cohesion sub-model "none": no attraction.
#pragma once

#include <array>

#include "dem/contact/contact_data.h"
#include "dem/contact/sub_model.h"

namespace cofsweep::dem {

struct NoCohesion {
  static constexpr const char* name = "none";
  static constexpr const char* description = "no cohesion";
  struct Params {};
  static constexpr std::array<ModelParameter<Params>, 0> parameters{};
  static constexpr int history_size = 0;
  static constexpr std::array<double, 0> history_swap_sign{};
  static constexpr bool has_range = false;
  static double range_m(const Params&) { return 0.0; }
  static void apply(const Params&, ContactData&, double* /*history*/) {}
};

}  // namespace cofsweep::dem
