// The composer: one contact force from the core pieces and the chosen sub-models, in
// LIGGGHTS' order (normal -> cohesion -> tangential -> rolling); it owns the sum of the
// force and the layout of the per-contact memory. The combination is chosen once,
// outside the contact loops (with_contact_model), so the loops are compiled for it and
// no piece is a virtual call.
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <string_view>
#include <tuple>
#include <utility>

#include "dem/contact/contact_data.h"
#include "dem/contact/hertz_normal.h"
#include "dem/contact/models.h"
#include "dem/contact/pair_constants.h"
#include "dem/contact/tangential_history.h"

namespace cofsweep::dem {

template <class Cohesion, class Rolling>
struct ContactModel {
  using CohesionModel = Cohesion;
  using RollingModel = Rolling;
  // Memory slots: tangential spring, then the cohesion model's, then the rolling model's.
  static constexpr int cohesion_offset = TangentialHistory::history_size;
  static constexpr int rolling_offset = cohesion_offset + Cohesion::history_size;
  static constexpr int history_size = rolling_offset + Rolling::history_size;
  static_assert(history_size <= kMaxHistorySize);
  // A model with a range also sees pairs that do not touch (a gap below range_m).
  static constexpr bool has_range = Cohesion::has_range;

  static constexpr std::array<double, history_size> history_swap_sign() {
    std::array<double, history_size> s{};
    for (int k = 0; k < TangentialHistory::history_size; ++k) s[k] = TangentialHistory::history_swap_sign[k];
    for (int k = 0; k < Cohesion::history_size; ++k) s[cohesion_offset + k] = Cohesion::history_swap_sign[k];
    for (int k = 0; k < Rolling::history_size; ++k) s[rolling_offset + k] = Rolling::history_swap_sign[k];
    return s;
  }

  static double range_m(const PairConstants& p) {
    return Cohesion::range_m(p.sub_models.template of<Cohesion>());
  }

  static void evaluate(const PairConstants& p, ContactData& c, double* history) {
    [[maybe_unused]] bool touching = true;
    if constexpr (has_range) {
      // A gap: the core pieces see a contact of zero overlap (no force); their memory
      // ends below, only the cohesion model acts and keeps its own.
      touching = c.overlap_m > 0.0;
      c.gap_m = std::max(-c.overlap_m, 0.0);
      c.overlap_m = std::max(c.overlap_m, 0.0);
    }
    // The sub-models' coefficients as values: read through references into p, the
    // compiler could no longer keep them in registers across the batch loop's stores.
    const typename Cohesion::Params cohesion = p.sub_models.template of<Cohesion>();
    const typename Rolling::Params rolling = p.sub_models.template of<Rolling>();
    HertzNormal::apply(p, c, nullptr);
    Cohesion::apply(cohesion, c, history + cohesion_offset);
    TangentialHistory::apply(p, c, history);
    Rolling::apply(rolling, c, history + rolling_offset);
    if constexpr (has_range) {
      for_each_slot<TangentialHistory::history_size>([&](auto k) { history[k] = touching ? history[k] : 0.0; });
      for_each_slot<Rolling::history_size>(
          [&](auto k) { history[rolling_offset + k] = touching ? history[rolling_offset + k] : 0.0; });
    }
    c.force = c.normal * (c.force_normal_n + c.force_cohesion_n) + c.force_tangential;
  }
};

// f.template operator()<ContactModel<C, R>>() for the cohesion and rolling models at
// these indices of their lists (both must be valid).
template <class F>
decltype(auto) with_contact_model(std::size_t cohesion, std::size_t rolling, F&& f) {
  using Result = decltype(f.template operator()<ContactModel<NoCohesion, NoRolling>>());
  auto over_rolling = [&]<class C>() -> Result {
    return [&]<std::size_t... R>(std::index_sequence<R...>) -> Result {
      using Call = Result (*)(F&);
      constexpr Call calls[] = {+[](F& g) -> Result {
        return g.template operator()<ContactModel<C, RollingModels::template At<R>>>();
      }...};
      return calls[rolling](f);
    }(std::make_index_sequence<RollingModels::size>{});
  };
  return [&]<std::size_t... C>(std::index_sequence<C...>) -> Result {
    using Call = Result (*)(decltype(over_rolling)&);
    constexpr Call calls[] = {+[](decltype(over_rolling)& g) -> Result {
      return g.template operator()<CohesionModels::template At<C>>();
    }...};
    return calls[cohesion](over_rolling);
  }(std::make_index_sequence<CohesionModels::size>{});
}

}  // namespace cofsweep::dem
