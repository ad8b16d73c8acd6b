// Random loose packing: spheres placed one by one at random positions inside a
// vertical cylinder, rejected if they overlap an earlier one (random sequential
// addition). Deterministic for a given seed on every platform: the generator is
// std::mt19937_64 (fully specified by the standard) and the conversion to [0, 1) is ours.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "dem/vec3.h"

namespace cofsweep::dem {

class Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }  // [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }

 private:
  std::mt19937_64 engine_;
};

struct CylinderRegion {
  double radius_m = 0;
  double z_bottom_m = 0;
  double z_top_m = 0;
};

struct PackedSphere {
  Vec3 position;
  double radius_m;
};

// Draws `count` radii uniformly in [r_mean (1 - spread), r_mean (1 + spread)] and
// places them, largest first, fully inside the region without overlap.
// Throws std::runtime_error when they do not fit within the attempt budget.
std::vector<PackedSphere> random_packing(const CylinderRegion& region, std::size_t count, double mean_radius_m,
                                         double radius_spread, std::uint64_t seed);

}  // namespace cofsweep::dem
