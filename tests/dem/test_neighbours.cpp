// Neighbour lists: complete (every pair within the cut-off), rebuilt in time, and
// contact histories carried across the spatial reorder of a rebuild; a history slot
// opened between rebuilds for a pair that starts to touch.
#include <gtest/gtest.h>

#include <array>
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
    p.add({rng.uniform(0, box), rng.uniform(0, box), rng.uniform(0, box)}, kRadius * (0.7 + 0.6 * rng.uniform()),
          kDensity);
  }
  return p;
}

// Every pair within the cut-off is listed once, from its lower index; nothing else is.
void expect_exact_half_list(const Particles& p, const NeighbourList& nl, double skin) {
  std::set<std::pair<std::uint32_t, std::uint32_t>> listed;
  for (std::uint32_t i = 0; i < p.size(); ++i)
    for (std::uint32_t k = nl.pair_start()[i]; k < nl.pair_start()[i + 1]; ++k) {
      const std::uint32_t j = nl.pair_partner()[k];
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
        ASSERT_TRUE(listed.count({key.first, key.second}) || listed.count({key.second, key.first}));
      }
    }
  EXPECT_EQ(listed.size(), expected);
}

TEST(NeighbourList, HalfListHoldsExactlyThePairsWithinTheCutoff) {
  Particles p = random_cloud(600, 3, 0.004);
  NeighbourList nl;
  const double skin = 5e-5;
  nl.build(p, {}, skin, {-0.001, -0.001, -0.001}, {0.005, 0.005, 0.005});
  EXPECT_EQ(nl.grid_axes(), (std::array<int, 3>{0, 1, 2})) << "a small grid keeps the x, y, z cell order";
  expect_exact_half_list(p, nl, skin);
}

// A wide, flat bed (87 x 87 cells per layer, 5 layers) is put in cell order with the
// height fastest; the pair list and the wall candidates must be as complete as ever.
TEST(NeighbourList, WideFlatBedInHeightFirstCellOrderIsComplete) {
  Particles p;
  Random rng(11);
  const double side = 0.06, height = 0.002;
  for (int k = 0; k < 12000; ++k) {
    p.add({rng.uniform(0, side), rng.uniform(0, side), rng.uniform(0.9 * kRadius, height)},
          kRadius * (0.7 + 0.6 * rng.uniform()), kDensity);
  }
  std::vector<TriangleMesh> meshes;
  meshes.push_back(test::square_mesh({side / 2, side / 2, 0}, {1, 0, 0}, {0, 1, 0}, side / 2));
  NeighbourList nl;
  const double skin = 5e-5;
  nl.build(p, meshes, skin, {-0.01, -0.01, -0.01}, {0.07, 0.07, 0.01});
  ASSERT_EQ(nl.grid_axes()[0], 2) << "the bed's height must vary fastest";
  expect_exact_half_list(p, nl, skin);
  std::size_t near_floor = 0;
  for (std::uint32_t i = 0; i < p.size(); ++i) {
    const std::set<std::uint32_t> listed(nl.wall_candidate().begin() + nl.wall_start()[i],
                                         nl.wall_candidate().begin() + nl.wall_start()[i + 1]);
    for (std::uint32_t t = 0; t < nl.triangles().size(); ++t) {
      const WallTriangle& tri = nl.triangles()[t];
      const TrianglePoint tp = closest_point_on_triangle(p.position(i), tri.a, tri.b, tri.c);
      const double r_cut = p.radius[i] + skin;
      if (norm2(p.position(i) - tp.point) < r_cut * r_cut) {
        ++near_floor;
        ASSERT_TRUE(listed.count(t)) << "particle " << i << " misses triangle " << t;
      }
    }
  }
  EXPECT_GT(near_floor, 300u);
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

// World::step checks the lists in its kick-and-drift pass: the limits of move_limits,
// compared as check() compares them, and check_counted give check()'s answer, through
// motions below, between and beyond the near and the full limits, and a moving mesh.
TEST(NeighbourList, CountedCheckGivesTheAnswerOfCheck) {
  Particles p = random_cloud(200, 5, 0.003);
  std::vector<TriangleMesh> meshes;
  meshes.push_back(test::square_mesh({0.0015, 0.0015, 0}, {1, 0, 0}, {0, 1, 0}, 0.002));
  NeighbourList nl;
  const double skin = 1e-4;
  nl.build(p, meshes, skin, {-0.001, -0.001, -0.001}, {0.004, 0.004, 0.004});
  auto counted = [&] {
    const NeighbourList::MoveLimits l = nl.move_limits(p.size());
    if (!l.valid) return nl.check_counted(p.size(), meshes, 0, 0);
    std::size_t beyond = 0, near_beyond = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      const double dx = p.x[i] - l.x0[i], dy = p.y[i] - l.y0[i], dz = p.z[i] - l.z0[i];
      beyond += dx * dx + dy * dy + dz * dz > l.limit2;
      const double ex = p.x[i] - l.nx0[i], ey = p.y[i] - l.ny0[i], ez = p.z[i] - l.nz0[i];
      near_beyond += ex * ex + ey * ey + ez * ez > l.near_limit2;
    }
    return nl.check_counted(p.size(), meshes, beyond, near_beyond);
  };
  Random rng(17);
  std::map<NeighbourList::Staleness, int> seen;
  for (int trial = 0; trial < 60; ++trial) {
    const std::size_t i = static_cast<std::size_t>(rng.uniform(0, 4.99));  // a few particles, moved again and again
    const double step = skin * (trial % 3 == 0 ? 0.02 : 0.07);
    p.y[i] += step;
    const NeighbourList::Staleness expected = nl.check(p, meshes);
    ASSERT_EQ(counted(), expected) << "trial " << trial;
    ++seen[expected];
    if (expected == NeighbourList::Staleness::Near) nl.refresh_near(p, meshes);
    if (expected == NeighbourList::Staleness::Full)
      nl.build(p, meshes, skin, {-0.001, -0.001, -0.001}, {0.004, 0.004, 0.004});
  }
  EXPECT_GT(seen[NeighbourList::Staleness::Fresh], 0);
  EXPECT_GT(seen[NeighbourList::Staleness::Near], 0);
  EXPECT_GT(seen[NeighbourList::Staleness::Full], 0);
  meshes[0].translate({0, 0, 0.51 * skin});
  EXPECT_EQ(counted(), NeighbourList::Staleness::Full) << "a mesh that moved skin/2";
  p.add({0.001, 0.001, 0.001}, test::kRadius, test::kDensity);
  EXPECT_FALSE(nl.move_limits(p.size()).valid) << "the list is not of these particles";
  EXPECT_EQ(counted(), NeighbourList::Staleness::Full);
}

// A rebuild reorders the particles (cell order) and must carry every contact history
// over by particle tag, flipping its sign when the pair is stored from the other side.
TEST(NeighbourList, RebuildKeepsHistoriesAcrossTheReorder) {
  Particles p = random_cloud(400, 5, 0.003);
  NeighbourList nl;
  // The history of the default composition: tangential spring and epsd2 rolling torque,
  // both vectors of i relative to j.
  const std::array<double, 6> swap_sign{-1, -1, -1, -1, -1, -1};
  nl.configure(6, swap_sign.data(), 0.0, 0.0);
  const double skin = 1e-4;
  const Vec3 lo{-0.004, -0.004, -0.004}, hi{0.004, 0.004, 0.004};
  nl.build(p, {}, skin, lo, hi);
  std::map<std::pair<std::uint32_t, std::uint32_t>, Vec3> stored;  // oriented from .first
  for (std::uint32_t i = 0; i < p.size(); ++i)
    for (std::uint32_t k = nl.pair_start()[i]; k < nl.pair_start()[i + 1]; ++k) {
      const std::uint32_t ti = p.tag[i], tj = p.tag[nl.pair_partner()[k]];
      const Vec3 h{ti * 1e-3 + tj * 1e-7, 1.0 * ti, -1.0 * tj};
      const std::uint32_t slot = nl.open_slot(k);
      nl.histories().set_stamp(slot, static_cast<double>(nl.evaluation()));  // in contact at the last evaluation
      double* c = nl.histories().history(slot);  // tangential spring, rolling torque
      c[0] = h.x, c[1] = h.y, c[2] = h.z;
      c[3] = 2.0 * h.x, c[4] = 2.0 * h.y, c[5] = 2.0 * h.z;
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
    for (std::uint32_t k = nl.pair_start()[i]; k < nl.pair_start()[i + 1]; ++k) {
      const std::uint32_t ti = p.tag[i], tj = p.tag[nl.pair_partner()[k]];
      const auto* c = nl.touching(k);
      ASSERT_NE(c, nullptr);
      const auto same = stored.find({ti, tj});
      const Vec3 expected = same != stored.end() ? same->second : -stored.at({tj, ti});
      EXPECT_EQ(c[0], expected.x);
      EXPECT_EQ(c[1], expected.y);
      EXPECT_EQ(c[5], 2.0 * expected.z);
      ++checked;
    }
  EXPECT_EQ(checked, stored.size());
}

// Histories live only for touching pairs: a pair that starts to touch between two
// builds must get a slot and keep accumulating its tangential spring; one that parts
// and touches again must start from zero; a rebuild in contact must carry it over.
// With the positions held and a constant sliding velocity v (no rotation), the model
// gives F_t(N) = -k_t N v dt - gamma_t v after N evaluations in contact: the force
// grows by the same step every evaluation, and equals F_t(1) again after a restart.
TEST(PairHistory, OpensBetweenBuildsRestartsAfterPartingSurvivesARebuild) {
  World w(test::settings(0.9, 10.0));       // mu = 10: no sliding, the spring only grows
  const double gap = 2e-6, overlap = 1e-6;  // both well inside the near-list margin
  w.particles().add({0, 0, 0}, kRadius, kDensity);
  w.particles().add({0, 0, 2 * kRadius + gap}, kRadius, kDensity);
  w.compute_forces();  // builds the lists: in range, not touching
  ASSERT_EQ(w.statistics().neighbour_builds, 1u);
  ASSERT_EQ(w.statistics().pair_contacts, 0u);
  auto upper = [&] { return w.particles().tag[0] == 1 ? std::size_t{0} : std::size_t{1}; };
  const double v = 1e-3;  // m/s along x, the upper sphere
  auto touch = [&](bool in_contact) {
    const std::size_t u = upper();
    w.particles().z[u] = in_contact ? 2 * kRadius - overlap : 2 * kRadius + gap;
    w.particles().vx[u] = v;
    w.compute_forces();
    return w.particles().fx[u];
  };
  std::vector<double> f;
  for (int k = 0; k < 4; ++k) f.push_back(touch(true));
  ASSERT_EQ(w.statistics().neighbour_builds, 1u) << "the contact must have formed between builds";
  ASSERT_EQ(w.statistics().pair_contacts, 1u);
  const double step = f[1] - f[0];
  ASSERT_LT(step, 0.0) << "the tangential spring opposes the sliding";
  EXPECT_NEAR(f[2] - f[1], step, 1e-9 * std::abs(step));
  EXPECT_NEAR(f[3] - f[2], step, 1e-9 * std::abs(step));

  EXPECT_EQ(touch(false), 0.0);  // parted for one evaluation
  const double again = touch(true);
  EXPECT_EQ(w.statistics().neighbour_builds, 1u);
  EXPECT_NEAR(again, f[0], 1e-12 * std::abs(f[0])) << "a new contact starts from zero history";

  w.invalidate_neighbours();  // a rebuild while touching: the history must survive it
  const double after_rebuild = touch(true);
  EXPECT_EQ(w.statistics().neighbour_builds, 2u);
  EXPECT_NEAR(after_rebuild - again, step, 1e-9 * std::abs(step));
}

}  // namespace
}  // namespace cofsweep::dem
