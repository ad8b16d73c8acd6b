// Checkpoints: a world saved at one step and loaded into a world built from the same
// case continues bit for bit as the run that was never stopped (MercuryDPM's restart
// tests: run, save, restore, continue, compare with an uninterrupted run).
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "dem/world.h"
#include "shear/protocol.h"
#include "shear/small_case.h"

namespace cofsweep::shear {
namespace {

void expect_same_state(const dem::World& a, const dem::World& b) {
  const auto& p = a.particles();
  const auto& q = b.particles();
  ASSERT_EQ(p.size(), q.size());
  EXPECT_EQ(p.tag, q.tag);
  EXPECT_EQ(p.x, q.x);
  EXPECT_EQ(p.z, q.z);
  EXPECT_EQ(p.vx, q.vx);
  EXPECT_EQ(p.wy, q.wy);
  EXPECT_EQ(p.fz, q.fz);
  for (std::size_t m = 0; m < a.mesh_count(); ++m) {
    EXPECT_EQ(a.mesh(m).force_n.x, b.mesh(m).force_n.x) << "mesh " << m;
    EXPECT_EQ(a.mesh(m).force_n.z, b.mesh(m).force_n.z) << "mesh " << m;
    EXPECT_EQ(a.mesh(m).displacement().x, b.mesh(m).displacement().x) << "mesh " << m;
  }
  EXPECT_EQ(a.time_s(), b.time_s());
  EXPECT_EQ(a.step_count(), b.step_count());
  EXPECT_EQ(a.statistics().neighbour_builds, b.statistics().neighbour_builds);
}

// The bed falls, touches the walls and itself (pair and wall histories, rebuilds), then
// the ring moves and the lid presses: the saved state holds all of it.
TEST(Checkpoint, ARunContinuedFromASavedStateIsTheRunThatWasNeverStopped) {
  const CaseParameters p = small_case();
  ShearCell run = build_shear_cell(p);
  dem::World& w = *run.world;
  w.run(40000);  // settling: contacts everywhere
  w.mesh(run.bottom).velocity = {0.1, 0.0, 0.0};
  w.mesh(run.lid).velocity = {0.0, 0.0, -0.05};
  w.run(1000);
  ASSERT_GT(w.statistics().pair_contacts, 100u) << "the saved state must hold contact histories";
  ASSERT_GT(w.statistics().wall_contacts, 30u);
  const std::string state = w.save_state();

  ShearCell restored = build_shear_cell(p);
  restored.world->load_state(state);
  expect_same_state(w, *restored.world);
  w.run(3000);
  restored.world->run(3000);
  expect_same_state(w, *restored.world);
  EXPECT_GT(w.statistics().neighbour_builds, 2u);
}

TEST(Checkpoint, AStateOfAnotherCaseIsRefused) {
  CaseParameters p = small_case();
  ShearCell a = build_shear_cell(p);
  a.world->run(10);
  const std::string state = a.world->save_state();
  p.cell.segments = 48;  // other meshes
  ShearCell b = build_shear_cell(p);
  EXPECT_THROW(b.world->load_state(state), std::runtime_error);
  p = small_case();
  p.rolling_model = "cdt";  // another contact model
  ShearCell c = build_shear_cell(p);
  EXPECT_THROW(c.world->load_state(state), std::runtime_error);
  EXPECT_THROW(a.world->load_state(state.substr(0, state.size() / 2)), std::runtime_error) << "truncated";
}

void expect_same_series(const PhaseSeries& a, const PhaseSeries& b, const char* phase) {
  EXPECT_EQ(a.time_s, b.time_s) << phase;
  EXPECT_EQ(a.displacement_m, b.displacement_m) << phase;
  EXPECT_EQ(a.shear_force_n, b.shear_force_n) << phase;
  EXPECT_EQ(a.normal_force_n, b.normal_force_n) << phase;
  EXPECT_EQ(a.lid_position_m, b.lid_position_m) << phase;
  EXPECT_EQ(a.kinetic_energy_j, b.kinetic_energy_j) << phase;
}

// The protocol's own checkpoint (docs/physics.md section 5.5): written once after the
// consolidation; a case continued from it skips fill, settle and consolidation and ends
// bit for bit as the case that ran through, series, scalars and shear-to-failure stage.
TEST(Checkpoint, ACaseContinuedFromItsConsolidationIsTheCaseThatRanThrough) {
  CaseParameters p = small_case();
  p.failure_normal_stresses_pa = {1000.0};
  const CaseResult whole = run_shear_test(p);
  ProtocolCheckpoint saved;
  int writes = 0;
  const CaseResult writing =
      run_shear_test(p, {}, {}, {}, {.write = [&](const ProtocolCheckpoint& c) { saved = c, ++writes; }});
  EXPECT_EQ(writes, 1);
  EXPECT_GT(saved.bytes.size(), 350u * 100u) << "the world's state is in it";
  expect_same_series(whole.shear, writing.shear, "shear (writing the checkpoint changes nothing)");

  int phases = 0;
  const CaseResult continued = run_shear_test(p, {}, [&](World&, const char*) { ++phases; }, {}, {.resume = &saved});
  EXPECT_EQ(phases, 2) << "only the shear and the stage ran: no settle, no consolidation";
  expect_same_series(whole.settle, continued.settle, "settle (from the checkpoint)");
  expect_same_series(whole.consolidation, continued.consolidation, "consolidation (from the checkpoint)");
  expect_same_series(whole.shear, continued.shear, "shear");
  EXPECT_EQ(whole.tau_steady_pa, continued.tau_steady_pa);
  EXPECT_EQ(whole.sigma_steady_pa, continued.sigma_steady_pa);
  EXPECT_EQ(whole.consolidated, continued.consolidated);
  EXPECT_EQ(whole.consolidation_timing.steps, continued.consolidation_timing.steps);
  ASSERT_EQ(whole.yield_points.size(), 1u);
  ASSERT_EQ(continued.yield_points.size(), 1u);
  EXPECT_EQ(whole.yield_points[0].tau_pa, continued.yield_points[0].tau_pa);

  CaseParameters other = p;
  other.time_step_s = 0.5 * p.time_step_s;
  EXPECT_THROW((void)run_shear_test(other, {}, {}, {}, {.resume = &saved}), std::runtime_error);
  ProtocolCheckpoint cut{saved.bytes.substr(0, saved.bytes.size() / 2)};
  EXPECT_THROW((void)run_shear_test(p, {}, {}, {}, {.resume = &cut}), std::runtime_error);
}

}  // namespace
}  // namespace cofsweep::shear
