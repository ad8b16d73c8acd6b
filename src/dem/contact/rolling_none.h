// Rolling sub-model "none": no rolling resistance.
#pragma once

#include <array>

#include "dem/contact/contact_data.h"
#include "dem/contact/sub_model.h"

namespace cofsweep::dem {

struct NoRolling {
  static constexpr const char* name = "none";
  static constexpr const char* description = "no rolling resistance";
  struct Params {};
  static constexpr std::array<ModelParameter<Params>, 0> parameters{};
  static constexpr int history_size = 0;
  static constexpr std::array<double, 0> history_swap_sign{};
  static void apply(const Params&, ContactData&, double* /*history*/) {}
};

}  // namespace cofsweep::dem
