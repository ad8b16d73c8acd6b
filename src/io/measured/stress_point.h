// A (normal stress, shear stress) reading and the two conventions by which a shear
// tester reduces an interval's readings to one point: the steady preshear point (the
// mean of its last readings) and the failure point (its largest shear stress). The
// measured-data readers and the derived observables (observe/yield_locus.h) share them.
#pragma once

#include <cstddef>
#include <vector>

namespace cofsweep::measured {

struct StressPoint {
  double sigma_pa = 0.0;  // normal stress
  double tau_pa = 0.0;    // shear stress
};

// Samples of a preshear interval averaged over this many at its end give its steady point.
inline constexpr std::size_t kSteadyPreshearSamples = 20;

// The steady preshear point of one interval: the mean over its last `steady_samples`
// samples (all of them when it has fewer). `samples` must not be empty.
StressPoint steady_preshear_point(const std::vector<StressPoint>& samples,
                                  std::size_t steady_samples = kSteadyPreshearSamples);

// The failure point of one shear-to-failure interval: its sample of largest shear stress
// (the first of equals), with that sample's normal stress. `samples` must not be empty.
StressPoint failure_point(const std::vector<StressPoint>& samples);

}  // namespace cofsweep::measured
