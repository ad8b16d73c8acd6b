// The sweep runner under mpirun, as users run it: results bit-identical whatever the
// number of workers, faults recorded without stopping the sweep, SIGKILL of the whole
// job at a random moment followed by --resume, config mismatch refused, SIGTERM.
#include <gtest/gtest.h>

#include <map>
#include <random>
#include <regex>

#include "ensemble/mpi_fixture.h"

namespace {

using cofsweep::store::ArchiveReader;
using cofsweep::store::CaseStatus;
using cofsweep::test::expect_same_results;
using cofsweep::test::kTinySweep;
using cofsweep::test::MpiSweep;
namespace fs = std::filesystem;

TEST_F(MpiSweep, ResultsAreBitIdenticalForOneTwoAndThreeWorkers) {
  ASSERT_EQ(run(2, "'" + kTinySweep + "' -q -o w1.h5"), 0) << err();
  ASSERT_EQ(run(3, "'" + kTinySweep + "' -q -o w2.h5"), 0) << err();
  ASSERT_EQ(run(4, "'" + kTinySweep + "' -q -o w3.h5"), 0) << err();
  ASSERT_EQ(run(1, "'" + kTinySweep + "' -q -o serial.h5"), 0) << err();
  expect_same_results(path("w1.h5"), path("w2.h5"));
  expect_same_results(path("w1.h5"), path("w3.h5"));
  expect_same_results(path("w1.h5"), path("serial.h5"));
}

// --snapshots in a sweep: each worker writes the snapshots of the cases it runs, the
// final packing reaches the master's archive through MPI; read back with VTK and h5py
// (tests/app/check_snapshots.py).
TEST_F(MpiSweep, WorkersWriteSnapshotsAndTheFinalPackingReachesTheArchive) {
  ASSERT_EQ(run(3, "'" + kTinySweep + "' -q -o s.h5 --set sweep.seeds=1 --snapshots"), 0) << err();
  const std::string stl =
      "cd '" + dir_.string() + "' && '" COFSWEEP_BINARY "' export-mesh '" + kTinySweep + "' -o stl >/dev/null";
  ASSERT_EQ(std::system(stl.c_str()), 0);
  const ArchiveReader archive(path("s.h5"));
  ASSERT_EQ(archive.rows().size(), 2u);
  std::string ids;
  for (const auto& row : archive.rows()) {
    EXPECT_EQ(row.status, CaseStatus::Done);
    ids += " " + row.case_id;
    EXPECT_TRUE(archive.read_final_packing(row.case_id).has_value()) << row.case_id;
  }
  const std::string check = "cd '" + dir_.string() +
                            "' && '" COFSWEEP_SYSTEM_PYTHON "' '" COFSWEEP_SNAPSHOT_CHECKER "' s.h5 stl 0" + ids +
                            " >check.out 2>&1";
  EXPECT_EQ(std::system(check.c_str()), 0) << cofsweep::test::slurp(dir_ / "check.out");
  // A snapshot folder that cannot be made stops every rank before anything runs.
  std::ofstream(dir_ / "blocked.snapshots") << "a file where the folder goes";
  EXPECT_EQ(run(3, "'" + kTinySweep + "' -q -o blocked.h5 --set sweep.seeds=1 --snapshots"), 2) << err();
  EXPECT_NE(err().find("blocked.snapshots: cannot create the snapshot folder"), std::string::npos) << err();
  EXPECT_FALSE(fs::exists(dir_ / "blocked.h5"));
}

TEST_F(MpiSweep, FailingCasesAreRecordedAndTheSweepGoesOn) {
  // A case that throws, one that turns NaN, one that overruns its wall-time limit.
  const std::string env = "COFSWEEP_INJECT_FAULT=000001:throw,000002:nan,000004:hang";
  EXPECT_EQ(run(3, "'" + kTinySweep + "' --set sweep.retries=1 -o faults.h5", env), 1) << err();
  const ArchiveReader r(path("faults.h5"));
  ASSERT_EQ(r.rows().size(), 6u);
  EXPECT_EQ(r.rows()[1].status, CaseStatus::Failed);
  EXPECT_NE(r.rows()[1].message.find("injected fault"), std::string::npos) << r.rows()[1].message;
  EXPECT_EQ(r.rows()[2].status, CaseStatus::Failed);
  EXPECT_NE(r.rows()[2].message.find("non-finite"), std::string::npos) << r.rows()[2].message;
  EXPECT_EQ(r.rows()[4].status, CaseStatus::Failed);
  EXPECT_NE(r.rows()[4].message.find("wall-time limit"), std::string::npos) << r.rows()[4].message;
  for (std::size_t k : {0u, 3u, 5u}) EXPECT_EQ(r.rows()[k].status, CaseStatus::Done);
  EXPECT_NE(err().find("retrying"), std::string::npos) << "retries = 1 runs a failed case once more";
  EXPECT_NE(out().find("failed 000002:"), std::string::npos) << out();
}

TEST_F(MpiSweep, KilledAtRandomMomentsTheArchiveOpensAndResumeCompletes) {
  ASSERT_EQ(run(3, "'" + kTinySweep + "' -q -o reference.h5"), 0) << err();
  std::mt19937 rng(12345);
  std::uniform_int_distribution<int> delay_ms(300, 7000);
  for (int attempt = 0; attempt < 3; ++attempt) {
    const std::string archive = "killed" + std::to_string(attempt) + ".h5";
    const pid_t group = start(3, "'" + kTinySweep + "' -q -o " + archive);
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms(rng)));
    signal_job(group, SIGKILL);  // the whole job at once, as a scheduler does
    wait_for(group);
    if (fs::exists(path(archive))) {
      // Whatever moment it was: the file opens and its done cases are whole.
      const ArchiveReader r(path(archive));
      for (const auto& row : r.rows()) {
        if (row.status != CaseStatus::Done) continue;
        const auto shear = r.read_series(row.case_id);
        ASSERT_NE(shear.find("shear_stress_pa"), nullptr);
        EXPECT_GT(shear.find("shear_stress_pa")->size(), 10u);
      }
    }
    // Resume (a kill before the archive was created is a fresh start).
    const std::string mode = fs::exists(path(archive)) ? " --resume" : "";
    ASSERT_EQ(run(3, "'" + kTinySweep + "' -q -o " + archive + mode), 0) << err();
    expect_same_results(path("reference.h5"), path(archive));
    EXPECT_FALSE(fs::exists(path(archive + ".journal"))) << "a complete sweep leaves no journal";
    EXPECT_FALSE(fs::exists(path(archive + ".spare"))) << "nor a spare";
  }
}

TEST_F(MpiSweep, ResumeRefusesAnotherConfigAndRunRefusesToOverwrite) {
  ASSERT_EQ(run(1, "'" + kTinySweep + "' -q -o a.h5"), 0) << err();
  EXPECT_EQ(run(1, "'" + kTinySweep + "' -q -o a.h5"), 2);
  EXPECT_NE(err().find("--resume"), std::string::npos) << err();
  EXPECT_EQ(run(3, "'" + kTinySweep + "' -q --resume --set servo.sigma_pre_pa=1500 -o a.h5"), 2);
  EXPECT_NE(err().find("different sweep config: servo.sigma_pre_pa is 2000.0 in the archive, 1500.0 now"),
            std::string::npos)
      << err();
  EXPECT_EQ(run(1, "'" + kTinySweep + "' -q --resume -o a.h5"), 0) << "nothing left to do";
}

TEST_F(MpiSweep, SigtermLeavesPendingCasesThatResumeFinishes) {
  const pid_t group = start(3, "'" + kTinySweep + "' -o term.h5");
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  signal_mpirun(group, SIGTERM);
  const int code = wait_for(group);
  const ArchiveReader r(path("term.h5"));
  std::size_t done = 0, left = 0;
  for (const auto& row : r.rows()) {
    if (row.status == CaseStatus::Done)
      ++done;
    else if (row.status == CaseStatus::Pending)
      ++left;
    else
      ADD_FAILURE() << row.case_id << " is " << cofsweep::store::status_name(row.status);
  }
  EXPECT_EQ(done + left, 6u);
  if (left > 0) {
    // Rank 0 exits with 3; mpirun, itself signalled, reports failure as 1.
    EXPECT_NE(code, 0);
    EXPECT_NE(err().find("interrupted: " + std::to_string(left) + " cases left pending"), std::string::npos) << err();
  }
  ASSERT_EQ(run(3, "'" + kTinySweep + "' -q --resume -o term.h5"), 0) << err();
}

// Where each case of a run's stderr says it continued from: case id -> mm of its shear
// ("case 000001: continued from its checkpoint at 0.31 mm of its shear (...)").
std::map<std::string, double> continued_in_shear(const std::string& err) {
  static const std::regex line(R"(case (\w+): continued from its checkpoint at ([0-9.e+-]+) mm of its shear)");
  std::map<std::string, double> out;
  for (std::sregex_iterator m(err.begin(), err.end(), line), end; m != end; ++m) out[(*m)[1]] = std::stod((*m)[2]);
  return out;
}

// A case killed late in its shear continues on --resume from its last checkpoint
// (ARCHIVE.checkpoints/CASE_ID.ckpt), not from its start or its consolidation, and ends
// bit for bit as the case that ran through: killed with SIGKILL (a scheduler's hard
// kill) it continues from the last of the checkpoints written every --checkpoint-every
// seconds; stopped with SIGTERM it continues from the step it was at (the checkpoint
// written on the signal). The checkpoints are gone once all is done.
TEST_F(MpiSweep, ACaseKilledInItsShearContinuesFromItsLastCheckpointOnResume) {
  // Two cases with a slow ring: seconds of shear after a consolidation of about one. (At
  // 5 mm/s the engine of 2026-12-22 finished both cases' shear before the SIGTERM below
  // arrived; at 2.5 mm/s 0.4 mm of shear left takes about 2 s.)
  const std::string sweep = "'" + kTinySweep + "' -q --set sweep.seeds=1 --set shear.v_ring_m_s=0.0025";
  ASSERT_EQ(run(3, sweep + " -o whole.h5"), 0) << err();
  EXPECT_FALSE(fs::exists(path("whole.h5.checkpoints"))) << "a sweep that ended leaves no checkpoint";

  const fs::path folder = path("killed.h5.checkpoints");
  const auto count = [&] {
    std::size_t n = 0;
    if (fs::exists(folder)) {
      for (const auto& e : fs::directory_iterator(folder)) n += e.path().extension() == ".ckpt";
    }
    return n;
  };
  const pid_t job = start(3, sweep + " --checkpoint-every 0.2 -o killed.h5");
  for (int k = 0; k < 6000 && count() < 2; ++k) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_EQ(count(), 2u) << "both cases write their checkpoint after consolidation";
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));  // into the shear, checkpoints every 0.2 s
  signal_job(job, SIGKILL);
  wait_for(job);
  ASSERT_TRUE(fs::exists(path("killed.h5")));
  EXPECT_EQ(count(), 2u) << "a killed case keeps its checkpoint";

  // Resumed without periodic checkpoints, and stopped by SIGTERM once both cases run.
  const pid_t resumed = start(3, sweep + " --checkpoint-every 0 --resume -o killed.h5");
  for (int k = 0; k < 2000 && continued_in_shear(err()).size() < 2; ++k)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  const std::map<std::string, double> after_kill = continued_in_shear(err());
  ASSERT_EQ(after_kill.size(), 2u) << "both continue in their shear, from the clock's checkpoints: " << err();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  signal_mpirun(resumed, SIGTERM);
  EXPECT_NE(wait_for(resumed), 0);
  {
    const ArchiveReader r(path("killed.h5"));
    std::size_t pending = 0;
    for (const auto& row : r.rows()) pending += row.status == CaseStatus::Pending;
    std::string statuses;
    for (const auto& row : r.rows()) statuses += " " + std::string(cofsweep::store::status_name(row.status));
    ASSERT_EQ(pending, 2u) << "the SIGTERM came during the shear:" << statuses << "\n" << err();
  }

  ASSERT_EQ(run(3, sweep + " --resume -o killed.h5"), 0) << err();
  const std::map<std::string, double> after_term = continued_in_shear(err());
  ASSERT_EQ(after_term.size(), 2u) << err();
  for (const auto& [id, mm] : after_kill) {
    EXPECT_GT(mm, 0.0) << id;
    EXPECT_GT(after_term.at(id), mm) << id << ": continued from where SIGTERM stopped it, further on";
  }
  expect_same_results(path("killed.h5"), path("whole.h5"));
  EXPECT_FALSE(fs::exists(folder)) << "all done: no checkpoint left";
}

// Two masters on one archive would swap files under each other: while a run writes it,
// another (a --resume typed while the ranks of a killed mpirun still live, a --force)
// is refused, and the first finishes undisturbed.
TEST_F(MpiSweep, ASecondRunIsRefusedWhileTheArchiveIsBeingWritten) {
  const pid_t job = start(3, "'" + kTinySweep + "' -q -o busy.h5");
  for (int k = 0; k < 400 && !fs::exists(path("busy.h5")); ++k)
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
  ASSERT_TRUE(fs::exists(path("busy.h5")));
  EXPECT_EQ(run(1, "'" + kTinySweep + "' -q --resume -o busy.h5"), 2);
  EXPECT_NE(err().find("another cofsweep run is writing this archive"), std::string::npos) << err();
  EXPECT_EQ(run(1, "'" + kTinySweep + "' -q --force -o busy.h5"), 2);
  EXPECT_NE(err().find("another cofsweep run is writing this archive"), std::string::npos) << err();
  EXPECT_EQ(wait_for(job), 0);
  const ArchiveReader r(path("busy.h5"));
  for (const auto& row : r.rows()) EXPECT_EQ(row.status, CaseStatus::Done) << row.case_id;
  EXPECT_FALSE(fs::exists(path("busy.h5.lock"))) << "a run that ended leaves no lock file";
}

// `kill -9` of mpirun alone (a user's kill, not a scheduler's, which signals every
// rank): the kernel sends its ranks SIGTERM as their parent dies (PR_SET_PDEATHSIG), so
// they stop cleanly at once instead of living on for seconds holding the archive; and
// a --resume typed at once waits for a master that is still ending. The obvious
// sequence, kill and resume, just works.
TEST_F(MpiSweep, KillNineOfMpirunThenAnImmediateResumeCompletes) {
  ASSERT_EQ(run(3, "'" + kTinySweep + "' -q -o reference.h5"), 0) << err();
  for (int attempt = 0; attempt < 2; ++attempt) {
    const std::string archive = "k" + std::to_string(attempt) + ".h5";
    const pid_t job = start(3, "'" + kTinySweep + "' -q -o " + archive);
    for (int k = 0; k < 400 && !fs::exists(path(archive)); ++k)
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
    ASSERT_TRUE(fs::exists(path(archive)));
    std::this_thread::sleep_for(std::chrono::milliseconds(1500 + 1500 * attempt));
    signal_mpirun(job, SIGKILL);
    waitpid(job, nullptr, 0);
    if (attempt == 0) {
      // The ranks end by themselves, cleanly: the master committed and left no journal,
      // spare or lock (a rank killed by Open MPI when it notices would leave them).
      const auto t0 = std::chrono::steady_clock::now();
      while (!session_members(job).empty() && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(10)) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      const double ended_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::printf("the ranks of the killed mpirun ended %.2f s after it\n", ended_s);
      EXPECT_LT(ended_s, 2.0);
      for (const char* leftover : {".journal", ".spare", ".lock"}) {
        EXPECT_FALSE(fs::exists(path(archive + leftover))) << leftover << ": the master did not end cleanly";
      }
    }
    ASSERT_EQ(run(3, "'" + kTinySweep + "' -q --resume -o " + archive), 0) << err();
    expect_same_results(path("reference.h5"), path(archive));
    EXPECT_TRUE(session_members(job).empty());
  }
}

// Users open the archive with h5py while the sweep runs. Reading it in a loop during a
// sweep that commits every 10 ms: every snapshot opens and every done case in it is
// whole (a reader that holds a file also makes the master's next commit copy a new
// spare, so that path runs here too).
TEST_F(MpiSweep, ReadersDuringTheSweepAlwaysSeeAConsistentArchive) {
  const pid_t job = start(3, "'" + kTinySweep + "' -q -o live.h5 --set sweep.commit_interval_s=0.01");
  int reads = 0, done_seen = 0;
  while (waitpid(job, nullptr, WNOHANG) == 0) {
    if (!fs::exists(path("live.h5"))) continue;
    const ArchiveReader r(path("live.h5"));
    ++reads;
    for (const auto& row : r.rows()) {
      if (row.status != CaseStatus::Done) continue;
      ++done_seen;
      EXPECT_FALSE(r.read_series(row.case_id, "shear").columns.empty()) << row.case_id;
    }
  }
  wait_for(job);
  EXPECT_GT(reads, 20);
  EXPECT_GT(done_seen, 0);
  std::printf("%d snapshots read during the sweep, %d done cases in them, all whole\n", reads, done_seen);
  const ArchiveReader r(path("live.h5"));
  for (const auto& row : r.rows()) EXPECT_EQ(row.status, CaseStatus::Done) << row.case_id;
}

TEST_F(MpiSweep, ShardsMergeIntoTheWholeSweep) {
  ASSERT_EQ(run(3, "'" + kTinySweep + "' -q -o whole.h5"), 0) << err();
  ASSERT_EQ(run(2, "'" + kTinySweep + "' -q --shard 0/2 -o s0.h5"), 0) << err();
  ASSERT_EQ(run(2, "'" + kTinySweep + "' -q --shard 1/2 -o s1.h5"), 0) << err();
  EXPECT_EQ(ArchiveReader(path("s0.h5")).rows().size(), 3u);
  const std::string merge =
      "cd '" + dir_.string() + "' && '" COFSWEEP_BINARY "' merge -o merged.h5 s0.h5 s1.h5 >stdout 2>stderr";
  ASSERT_EQ(std::system(merge.c_str()), 0) << err();
  expect_same_results(path("whole.h5"), path("merged.h5"));
  // Shards of different sweeps do not merge.
  ASSERT_EQ(run(1, "'" + kTinySweep + "' -q --shard 1/2 --set servo.sigma_pre_pa=1500 -o other.h5"), 0) << err();
  const std::string bad =
      "cd '" + dir_.string() + "' && '" COFSWEEP_BINARY "' merge -o bad.h5 s0.h5 other.h5 >stdout 2>stderr";
  const int status = std::system(bad.c_str());
  EXPECT_EQ(WEXITSTATUS(status), 2);
  EXPECT_NE(err().find("not a shard of the same sweep"), std::string::npos) << err();
  EXPECT_FALSE(fs::exists(path("bad.h5")));
}

TEST_F(MpiSweep, MasterUsesLittleCpu) {
  ASSERT_EQ(run(3, "'" + kTinySweep + "' -o cpu.h5"), 0) << err();
  const std::string o = out();
  const auto at = o.find("master: ");
  ASSERT_NE(at, std::string::npos) << o;
  const auto open = o.find('(', at), percent = o.find(" %)", at);
  const double share = std::stod(o.substr(open + 1, percent - open - 1));
  EXPECT_LT(share, 5.0) << o.substr(at);
}

}  // namespace
