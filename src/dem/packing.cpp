#include "dem/packing.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <stdexcept>
#include <string>
#include <unordered_map>

namespace cofsweep::dem {

std::vector<PackedSphere> random_packing(const CylinderRegion& region, std::size_t count, double mean_radius_m,
                                         double radius_spread, std::uint64_t seed) {
  Random rng(seed);
  std::vector<double> radii(count);
  for (auto& r : radii) r = mean_radius_m * (1.0 + radius_spread * (2.0 * rng.uniform() - 1.0));
  std::sort(radii.begin(), radii.end(), std::greater<>());

  const double r_max = radii.empty() ? mean_radius_m : radii.front();
  const double cell = 2.0 * r_max;
  auto cell_key = [&](const Vec3& p) {
    const auto ix = static_cast<std::int64_t>(std::floor(p.x / cell)) & 0x1fffff;
    const auto iy = static_cast<std::int64_t>(std::floor(p.y / cell)) & 0x1fffff;
    const auto iz = static_cast<std::int64_t>(std::floor(p.z / cell)) & 0x1fffff;
    return (ix << 42) | (iy << 21) | iz;
  };
  std::unordered_map<std::int64_t, std::vector<std::uint32_t>> grid;
  std::vector<PackedSphere> placed;
  placed.reserve(count);

  // One attempt budget for the whole packing (as LIGGGHTS' insert/pack): near the
  // random-sequential-addition limit (~0.38 volume fraction) the last spheres need many.
  std::size_t attempts_left = std::max<std::size_t>(100000, 200 * count);
  for (const double r : radii) {
    const double rr = region.radius_m - r;
    const double z0 = region.z_bottom_m + r, z1 = region.z_top_m - r;
    if (rr <= 0 || z1 <= z0) throw std::runtime_error("the fill region is smaller than one particle");
    bool ok = false;
    while (!ok && attempts_left > 0) {
      --attempts_left;
      // Uniform in the disk: radius from sqrt of a uniform number.
      const double rho = rr * std::sqrt(rng.uniform());
      const double phi = 2.0 * std::numbers::pi * rng.uniform();
      const Vec3 p{rho * std::cos(phi), rho * std::sin(phi), rng.uniform(z0, z1)};
      ok = true;
      for (int dx = -1; dx <= 1 && ok; ++dx)
        for (int dy = -1; dy <= 1 && ok; ++dy)
          for (int dz = -1; dz <= 1 && ok; ++dz) {
            auto it = grid.find(cell_key(p + Vec3{dx * cell, dy * cell, dz * cell}));
            if (it == grid.end()) continue;
            for (std::uint32_t k : it->second) {
              const double s = placed[k].radius_m + r;
              if (norm2(placed[k].position - p) < s * s) {
                ok = false;
                break;
              }
            }
          }
      if (ok) {
        grid[cell_key(p)].push_back(static_cast<std::uint32_t>(placed.size()));
        placed.push_back({p, r});
      }
    }
    if (!ok) {
      throw std::runtime_error("could not place particle " + std::to_string(placed.size() + 1) + " of " +
                               std::to_string(count) +
                               " without overlap in the fill region: lower the particle count or enlarge the region");
    }
  }
  return placed;
}

}  // namespace cofsweep::dem
