// Checkpoints: a world saved at one step and loaded into a world built from the same
// case continues bit for bit as the run that was never stopped (MercuryDPM's restart
// tests: run, save, restore, continue, compare with an uninterrupted run).
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "dem/world.h"
#include "servo/servo_wall.h"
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
  std::string consolidated_world;
  const CaseResult writing = run_shear_test(p, {},
                                            [&](World& w, const char* phase) {
                                              if (std::string(phase) == "consolidation")
                                                consolidated_world = w.save_state();
                                            },
                                            {}, {.write = [&](const ProtocolCheckpoint& c) { saved = c, ++writes; }});
  EXPECT_EQ(writes, 1) << "no trigger during the shear is set";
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

  // The format before the mid-shear checkpoints (version 1: tag, version, the result's
  // fields up to the consolidation series, servo, world) is read as "consolidated". Made
  // from this checkpoint: without the position after the version and the later fields.
  {
    EXPECT_EQ(describe(checkpoint_position(saved)), "after its consolidation");
    const auto series_bytes = [](const PhaseSeries& s) { return 10 * (8 + 8 * s.size()); };
    const std::size_t v1_fields =
        8 + 8 + 1 + 1 + 2 * sizeof(PhaseTiming) + 8 + series_bytes(whole.settle) + series_bytes(whole.consolidation);
    const std::size_t tail = sizeof(servo::ServoWall) + 8 + consolidated_world.size();
    const std::size_t head = 4 + 4 + 8 + 4 + 8 + 8;  // tag, version, layout fingerprint, position
    ASSERT_GT(saved.bytes.size(), head + v1_fields + tail);
    const std::uint32_t v1 = 1;
    ProtocolCheckpoint old{saved.bytes.substr(0, 4) + std::string(reinterpret_cast<const char*>(&v1), 4) +
                           saved.bytes.substr(head, v1_fields) + saved.bytes.substr(saved.bytes.size() - tail)};
    ASSERT_EQ(saved.bytes.substr(saved.bytes.size() - consolidated_world.size()), consolidated_world);
    EXPECT_EQ(checkpoint_position(old).stage, CheckpointPosition::Stage::Consolidated);
    // It reads, but carries no fingerprint of its raw records: a sweep starts such a
    // case again (ensemble/case_execution.cpp).
    EXPECT_NE(checkpoint_unreadable_because(old).find("older build"), std::string::npos);
    const CaseResult from_v1 = run_shear_test(p, {}, {}, {}, {.resume = &old});
    expect_same_series(whole.shear, from_v1.shear, "shear (from a version 1 checkpoint)");
    ASSERT_EQ(from_v1.yield_points.size(), 1u);
    EXPECT_EQ(whole.yield_points[0].tau_pa, from_v1.yield_points[0].tau_pa);
  }

  // The fingerprint of the raw records' layout (after tag and version): this build's
  // reads; another one (a build whose servo has another member) is refused, and a sweep
  // starts the case again.
  EXPECT_EQ(checkpoint_unreadable_because(saved), "");
  ProtocolCheckpoint other_layout = saved;
  other_layout.bytes[8] = static_cast<char>(other_layout.bytes[8] ^ 1);
  EXPECT_NE(checkpoint_unreadable_because(other_layout).find("laid out otherwise"), std::string::npos)
      << checkpoint_unreadable_because(other_layout);
  EXPECT_THROW((void)run_shear_test(p, {}, {}, {}, {.resume = &other_layout}), std::runtime_error);

  CaseParameters other = p;
  other.time_step_s = 0.5 * p.time_step_s;
  EXPECT_THROW((void)run_shear_test(other, {}, {}, {}, {.resume = &saved}), std::runtime_error);
  ProtocolCheckpoint cut{saved.bytes.substr(0, saved.bytes.size() / 2)};
  EXPECT_THROW((void)run_shear_test(p, {}, {}, {}, {.resume = &cut}), std::runtime_error);
}

// Everything a case gives back but its wall times, bit for bit.
void expect_same_result(const CaseResult& a, const CaseResult& b, const std::string& what) {
  const auto series = [&](const PhaseSeries& x, const PhaseSeries& y, const std::string& phase) {
    const std::string where = what + ": " + phase;
    EXPECT_EQ(x.time_s, y.time_s) << where;
    EXPECT_EQ(x.displacement_m, y.displacement_m) << where;
    EXPECT_EQ(x.shear_force_n, y.shear_force_n) << where;
    EXPECT_EQ(x.shear_stress_pa, y.shear_stress_pa) << where;
    EXPECT_EQ(x.contact_area_m2, y.contact_area_m2) << where;
    EXPECT_EQ(x.normal_force_n, y.normal_force_n) << where;
    EXPECT_EQ(x.normal_stress_pa, y.normal_stress_pa) << where;
    EXPECT_EQ(x.lid_position_m, y.lid_position_m) << where;
    EXPECT_EQ(x.kinetic_energy_j, y.kinetic_energy_j) << where;
    EXPECT_EQ(x.particle_count, y.particle_count) << where;
  };
  series(a.settle, b.settle, "settle");
  series(a.consolidation, b.consolidation, "consolidation");
  series(a.shear, b.shear, "shear");
  ASSERT_EQ(a.failure.size(), b.failure.size()) << what;
  for (std::size_t k = 0; k < a.failure.size(); ++k) series(a.failure[k], b.failure[k], "stage " + std::to_string(k));
  ASSERT_EQ(a.yield_points.size(), b.yield_points.size()) << what;
  for (std::size_t k = 0; k < a.yield_points.size(); ++k) {
    EXPECT_EQ(a.yield_points[k].sigma_set_pa, b.yield_points[k].sigma_set_pa) << what;
    EXPECT_EQ(a.yield_points[k].sigma_pa, b.yield_points[k].sigma_pa) << what;
    EXPECT_EQ(a.yield_points[k].tau_pa, b.yield_points[k].tau_pa) << what;
    EXPECT_EQ(a.yield_points[k].force_ratio, b.yield_points[k].force_ratio) << what;
    EXPECT_EQ(a.yield_points[k].displacement_m, b.yield_points[k].displacement_m) << what;
    EXPECT_EQ(a.yield_points[k].peak_passed, b.yield_points[k].peak_passed) << what;
  }
  for (auto [x, y, phase] : {std::tuple{&a.settle_timing, &b.settle_timing, "settle"},
                             std::tuple{&a.consolidation_timing, &b.consolidation_timing, "consolidation"},
                             std::tuple{&a.shear_timing, &b.shear_timing, "shear"},
                             std::tuple{&a.failure_timing, &b.failure_timing, "failure"}}) {
    EXPECT_EQ(x->steps, y->steps) << what << ": " << phase << " timing";
    EXPECT_EQ(x->particle_steps, y->particle_steps) << what << ": " << phase << " timing";
  }
  EXPECT_EQ(a.n_particles, b.n_particles) << what;
  EXPECT_EQ(a.steps, b.steps) << what;
  EXPECT_EQ(a.time_step_s, b.time_step_s) << what;
  EXPECT_EQ(a.rayleigh_time_s, b.rayleigh_time_s) << what;
  EXPECT_EQ(a.settled, b.settled) << what;
  EXPECT_EQ(a.consolidated, b.consolidated) << what;
  EXPECT_EQ(a.tau_peak_pa, b.tau_peak_pa) << what;
  EXPECT_EQ(a.tau_steady_pa, b.tau_steady_pa) << what;
  EXPECT_EQ(a.sigma_steady_pa, b.sigma_steady_pa) << what;
  EXPECT_EQ(a.force_ratio_steady, b.force_ratio_steady) << what;
  EXPECT_EQ(a.lid_rise_m, b.lid_rise_m) << what;
  EXPECT_EQ(a.lid_force_jitter, b.lid_force_jitter) << what;
  EXPECT_EQ(a.steady, b.steady) << what;
  EXPECT_EQ(a.force_ratio_drift, b.force_ratio_drift) << what;
  EXPECT_EQ(a.lid_drift_dp, b.lid_drift_dp) << what;
  EXPECT_EQ(a.peak_at_end, b.peak_at_end) << what;
  EXPECT_EQ(a.inertial_number, b.inertial_number) << what;
  EXPECT_EQ(a.final_packing.time_s, b.final_packing.time_s) << what;
  EXPECT_EQ(a.final_packing.id, b.final_packing.id) << what;
  EXPECT_EQ(a.final_packing.position_m, b.final_packing.position_m) << what;
  EXPECT_EQ(a.final_packing.velocity_m_s, b.final_packing.velocity_m_s) << what;
  EXPECT_EQ(a.final_packing.angular_velocity_rad_s, b.final_packing.angular_velocity_rad_s) << what;
}

// Checkpoints in the middle of the shear (by displacement, and by the wall clock at an
// arbitrary step between samples) and between shear-to-failure stages: a case stopped at
// any of them and continued ends bit for bit as the case that ran through, and the
// checkpoints themselves change nothing. The continued case goes on writing its own.
TEST(Checkpoint, ACaseContinuedFromTheMiddleOfItsShearOrBetweenItsStagesIsTheCaseThatRanThrough) {
  CaseParameters p = small_case();
  p.failure_normal_stresses_pa = {1000.0, 1400.0};
  // 85 steps a sample: the checkpoints (every 100 steps, every 1000) fall inside sample
  // intervals, whose force sums they carry.
  p.sample_interval_m = 85 * p.v_ring_m_s * p.time_step_s;
  const CaseResult whole = run_shear_test(p);

  std::vector<ProtocolCheckpoint> saved;
  const CheckpointOptions writing{.write = [&](const ProtocolCheckpoint& c) { saved.push_back(c); },
                                  .every_s = 1e-9,  // at every clock check (every 100 steps)
                                  .every_m = 2e-4,
                                  .at_stages = true};
  expect_same_result(whole, run_shear_test(p, {}, {}, {}, writing), "writing checkpoints");

  using Stage = CheckpointPosition::Stage;
  std::vector<const ProtocolCheckpoint*> picked;  // the ones continued from below
  std::size_t in_shear = 0;
  ASSERT_FALSE(saved.empty());
  EXPECT_EQ(checkpoint_position(saved.front()).stage, Stage::Consolidated);
  double last_m = -1;  // the clock's first may come before the ring has moved
  for (const auto& c : saved) {
    const CheckpointPosition at = checkpoint_position(c);
    if (at.stage == Stage::Shear) {
      ++in_shear;
      EXPECT_GT(at.shear_displacement_m, last_m) << "in the order of the shear";
      EXPECT_LT(at.shear_displacement_m, p.shear_displacement_m);
      last_m = at.shear_displacement_m;
    }
  }
  EXPECT_GT(in_shear, 10u) << "the clock's checkpoints, besides the two by displacement";
  // One by displacement (at a sample), one by the clock (between samples), each stage boundary.
  for (const auto& c : saved) {
    const CheckpointPosition at = checkpoint_position(c);
    if (at.stage == Stage::Shear && at.shear_displacement_m >= 2e-4 && picked.empty()) picked.push_back(&c);
  }
  picked.push_back(&saved[saved.size() / 2]);
  for (const auto& c : saved) {
    if (checkpoint_position(c).stage == Stage::FailureStages) picked.push_back(&c);
  }
  ASSERT_EQ(picked.size(), 4u);
  EXPECT_EQ(checkpoint_position(*picked[1]).stage, Stage::Shear);
  EXPECT_EQ(checkpoint_position(*picked[2]).failure_stages_done, 0u);
  EXPECT_EQ(checkpoint_position(*picked[3]).failure_stages_done, 1u);
  EXPECT_EQ(describe(checkpoint_position(*picked[3])), "before its shear-to-failure stage 2");

  for (const ProtocolCheckpoint* c : picked) {
    const std::string what = "continued " + describe(checkpoint_position(*c));
    std::vector<std::string> phases;
    std::size_t writes = 0;
    const CaseResult continued = run_shear_test(
        p, {}, [&](World&, const char* phase) { phases.emplace_back(phase); }, {},
        {.write = [&](const ProtocolCheckpoint&) { ++writes; }, .every_m = 2e-4, .at_stages = true, .resume = c});
    expect_same_result(whole, continued, what);
    const bool in_the_shear = checkpoint_position(*c).stage == Stage::Shear;
    EXPECT_EQ(phases.front(), in_the_shear ? "shear" : "failure") << what;
    if (in_the_shear) {
      EXPECT_GT(writes, 0u) << what << ": it may be killed again";
    }
  }

  ProtocolCheckpoint newer = *picked[0];
  newer.bytes[4] = 4;  // the version after the tag
  try {
    (void)run_shear_test(p, {}, {}, {}, {.resume = &newer});
    ADD_FAILURE() << "a checkpoint of an unknown version was read";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("version 4, this build reads 1 to 3"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace cofsweep::shear
