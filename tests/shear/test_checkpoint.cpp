// Checkpoints: a world saved at one step and loaded into a world built from the same
// case continues bit for bit as the run that was never stopped (MercuryDPM's restart
// tests: run, save, restore, continue, compare with an uninterrupted run).
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "dem/world.h"
#include "shear/protocol.h"

namespace cofsweep::shear {
namespace {

CaseParameters small_cell() {
  CaseParameters p;
  p.cell.cell_diameter_m = 5e-3;
  p.cell.ring_height_m = 1.25e-3;
  p.cell.top_ring_top_m = 10e-3;
  p.cell.flange_width_m = 1e-3;
  p.cell.lid_start_height_m = 8e-3;
  p.cell.segments = 32;
  p.particle_count = 350;
  return p;
}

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
  const CaseParameters p = small_cell();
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
  CaseParameters p = small_cell();
  ShearCell a = build_shear_cell(p);
  a.world->run(10);
  const std::string state = a.world->save_state();
  p.cell.segments = 48;  // other meshes
  ShearCell b = build_shear_cell(p);
  EXPECT_THROW(b.world->load_state(state), std::runtime_error);
  p = small_cell();
  p.rolling_model = "cdt";  // another contact model
  ShearCell c = build_shear_cell(p);
  EXPECT_THROW(c.world->load_state(state), std::runtime_error);
  EXPECT_THROW(a.world->load_state(state.substr(0, state.size() / 2)), std::runtime_error) << "truncated";
}

}  // namespace
}  // namespace cofsweep::shear
