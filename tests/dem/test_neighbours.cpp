// Neighbour lists: complete (every pair within the cut-off), rebuilt in time, and
// contact histories carried across the spatial reorder of a rebuild.
#include <gtest/gtest.h>

#include <map>
#include <set>

#include "dem/neighbour_list.h"
#include "dem/test_support.h"

namespace cofsweep::dem {
namespace {

using test::kDensity;
using test::kRadius;

Particles random_cloud(std::size_t n, std::uint64_t seed, double box) {
  Particles p;
  Random rng(seed);
  for (std::size_t i = 0; i < n; ++i) {
    p.add({rng.uniform(0, box), rng.uniform(0, box), rng.uniform(0, box)}, kRadius * (0.7 + 0.6 * rng.uniform()), kDensity);
  }
  return p;
}

TEST(NeighbourList, HalfListHoldsExactlyThePairsWithinTheCutoff) {
  Particles p = random_cloud(600, 3, 0.004);
  NeighbourList nl;
  const double skin = 5e-5;
  nl.build(p, {}, skin, {-0.001, -0.001, -0.001}, {0.005, 0.005, 0.005});
  std::set<std::pair<std::uint32_t, std::uint32_t>> listed;
  for (std::uint32_t i = 0; i < p.size(); ++i)
    for (std::uint32_t k = nl.pair_start[i]; k < nl.pair_start[i + 1]; ++k) {
      const std::uint32_t j = nl.pair_partner[k];
      ASSERT_GT(j, i) << "half list";
      listed.insert({p.tag[i], p.tag[j]});
    }
  std::size_t expected = 0;
  for (std::uint32_t i = 0; i < p.size(); ++i)
    for (std::uint32_t j = i + 1; j < p.size(); ++j) {
      const double cut = p.radius[i] + p.radius[j] + skin;
      if (norm2(p.position(i) - p.position(j)) < cut * cut) {
        ++expected;
        const auto key = std::minmax(p.tag[i], p.tag[j]);
        EXPECT_TRUE(listed.count({key.first, key.second}) || listed.count({key.second, key.first}));
      }
    }
  EXPECT_EQ(listed.size(), expected);
}

TEST(NeighbourList, StaleAfterHalfASkinOfMotion) {
  Particles p = random_cloud(50, 4, 0.003);
  std::vector<TriangleMesh> meshes;
  meshes.push_back(test::square_mesh({0.0015, 0.0015, 0}, {1, 0, 0}, {0, 1, 0}, 0.002));
  NeighbourList nl;
  const double skin = 1e-4;
  nl.build(p, meshes, skin, {-0.001, -0.001, -0.001}, {0.004, 0.004, 0.004});
  EXPECT_FALSE(nl.stale(p, meshes));
  p.x[7] += 0.49 * skin;
  EXPECT_FALSE(nl.stale(p, meshes));
  p.x[7] += 0.02 * skin;
  EXPECT_TRUE(nl.stale(p, meshes));
  p.x[7] -= 0.51 * skin;
  meshes[0].translate({0, 0, 0.51 * skin});
  EXPECT_TRUE(nl.stale(p, meshes)) << "a mesh that moved skin/2 makes the list stale";
}

// A rebuild reorders the particles (cell order) and must carry every contact history
// over by particle tag, flipping its sign when the pair is stored from the other side.
TEST(NeighbourList, RebuildKeepsHistoriesAcrossTheReorder) {
  Particles p = random_cloud(400, 5, 0.003);
  NeighbourList nl;
  const double skin = 1e-4;
  const Vec3 lo{-0.004, -0.004, -0.004}, hi{0.004, 0.004, 0.004};
  nl.build(p, {}, skin, lo, hi);
  std::map<std::pair<std::uint32_t, std::uint32_t>, Vec3> stored;  // oriented from .first
  for (std::uint32_t i = 0; i < p.size(); ++i)
    for (std::uint32_t k = nl.pair_start[i]; k < nl.pair_start[i + 1]; ++k) {
      const std::uint32_t ti = p.tag[i], tj = p.tag[nl.pair_partner[k]];
      const Vec3 h{ti * 1e-3 + tj * 1e-7, 1.0 * ti, -1.0 * tj};
      nl.pair_stamp[k] = nl.evaluation;  // in contact at the last evaluation
      nl.pair_history[k].tangential_m = h;
      nl.pair_history[k].rolling_nm = h * 2.0;
      stored[{ti, tj}] = h;
    }
  ASSERT_GT(stored.size(), 500u);
  // Turn the cloud by 90 degrees about z (exact in floating point: distances unchanged):
  // the cell order, hence the particle order, changes.
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double x = p.x[i];
    p.x[i] = -p.y[i];
    p.y[i] = x;
  }
  const std::vector<std::uint32_t> tags_before = p.tag;
  nl.build(p, {}, skin, lo, hi);
  ASSERT_NE(p.tag, tags_before) << "the rebuild must have reordered the particles";
  std::size_t checked = 0;
  for (std::uint32_t i = 0; i < p.size(); ++i)
    for (std::uint32_t k = nl.pair_start[i]; k < nl.pair_start[i + 1]; ++k) {
      const std::uint32_t ti = p.tag[i], tj = p.tag[nl.pair_partner[k]];
      ASSERT_EQ(nl.pair_stamp[k], nl.evaluation);
      const auto same = stored.find({ti, tj});
      const Vec3 expected = same != stored.end() ? same->second : -stored.at({tj, ti});
      EXPECT_EQ(nl.pair_history[k].tangential_m.x, expected.x);
      EXPECT_EQ(nl.pair_history[k].tangential_m.y, expected.y);
      EXPECT_EQ(nl.pair_history[k].rolling_nm.z, 2.0 * expected.z);
      ++checked;
    }
  EXPECT_EQ(checked, stored.size());
}

}  // namespace
}  // namespace cofsweep::dem
