// Reliability of a sweep under kills (the promise: nothing lost). Twenty SIGKILLs of
// the whole job at random moments, with commits every 50 ms; four SIGKILLs inside a
// commit's HDF5 write; then SIGTERM and SIGINT at random moments. After each: the
// archive opens, every done case is identical to the uninterrupted run, and --resume
// finishes with no case lost and none twice.
#include <gtest/gtest.h>

#include <hdf5.h>

#include <random>

#include "ensemble/mpi_fixture.h"

namespace {

using cofsweep::test::expect_same_results;
using cofsweep::test::kTinySweep;
using cofsweep::test::MpiSweep;
using cofsweep::store::ArchiveReader;
using cofsweep::store::CaseStatus;
namespace fs = std::filesystem;

const std::string kFrequentCommits = " --set sweep.commit_interval_s=0.05";

// Every done case of `partial` equals that case of `reference`.
void expect_done_cases_whole(const std::string& partial, const std::string& reference) {
  const ArchiveReader p(partial), r(reference);
  ASSERT_EQ(p.rows().size(), r.rows().size());
  for (std::size_t k = 0; k < p.rows().size(); ++k) {
    if (p.rows()[k].status != CaseStatus::Done) continue;
    for (const char* phase : {"shear", "consolidation", "settle"}) {
      EXPECT_EQ(p.read_series(p.rows()[k].case_id, phase).columns, r.read_series(r.rows()[k].case_id, phase).columns)
          << partial << " case " << p.rows()[k].case_id << " " << phase;
    }
  }
}

// Does HDF5 refuse to open the spare? Then a kill tore it in the middle of a commit's write
// (a torn file can also open, so this undercounts).
bool spare_half_written(const std::string& archive) {
  const std::string spare = archive + ".spare";
  if (!fs::exists(spare)) return false;
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t f = H5Fopen(spare.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) return true;
  H5Fclose(f);
  return false;
}

TEST_F(MpiSweep, TwentySigkillsAtRandomMomentsLoseNothing) {
  ASSERT_EQ(run(3, "'" + kTinySweep + "' -q -o reference.h5" + kFrequentCommits), 0) << err();
  std::mt19937 rng(2026);
  std::uniform_int_distribution<int> delay_ms(150, 6500);
  int with_archive = 0, in_write = 0;
  for (int attempt = 0; attempt < 20; ++attempt) {
    const std::string archive = "kill" + std::to_string(attempt) + ".h5";
    const pid_t group = start(3, "'" + kTinySweep + "' -q -o " + archive + kFrequentCommits);
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms(rng)));
    signal_job(group, SIGKILL);  // mpirun and every rank at once, as scancel or a node failure does
    wait_for(group);
    if (fs::exists(path(archive))) {
      ++with_archive;
      in_write += spare_half_written(path(archive));
      expect_done_cases_whole(path(archive), path("reference.h5"));
    }
    const std::string mode = fs::exists(path(archive)) ? " --resume" : "";
    ASSERT_EQ(run(3, "'" + kTinySweep + "' -q -o " + archive + mode + kFrequentCommits), 0) << err();
    expect_same_results(path("reference.h5"), path(archive));
    const ArchiveReader resumed(path(archive));
    EXPECT_EQ(resumed.rows().size(), 6u) << "no case lost, none twice";
    EXPECT_FALSE(fs::exists(path(archive + ".journal")));
    EXPECT_FALSE(fs::exists(path(archive + ".spare")));
    fs::remove(path(archive));
  }
  std::printf("20 SIGKILLs: %d after the archive existed, %d of them left a spare torn by a commit's HDF5 write\n",
              with_archive, in_write);
  EXPECT_GE(with_archive, 15);
}

// A random kill seldom lands inside a commit (a few ms of every second), so these four
// land there on purpose: the master SIGKILLs itself in its N-th commit that writes a
// case, after the HDF5 writes into the spare and before they are flushed.
TEST_F(MpiSweep, KilledInTheMiddleOfACommitsHdf5WriteLosesNothing) {
  ASSERT_EQ(run(3, "'" + kTinySweep + "' -q -o reference.h5"), 0) << err();
  int spare_unreadable = 0;
  for (int n = 1; n <= 4; ++n) {
    const std::string archive = "torn" + std::to_string(n) + ".h5";
    EXPECT_NE(run(3, "'" + kTinySweep + "' -q -o " + archive, "COFSWEEP_INJECT_KILL_IN_COMMIT=" + std::to_string(n)), 0)
        << "the master was to die in commit " << n;
    ASSERT_TRUE(fs::exists(path(archive)));
    ASSERT_TRUE(fs::exists(path(archive + ".spare"))) << "killed before the swap, the spare is the torn file";
    spare_unreadable += spare_half_written(path(archive));
    expect_done_cases_whole(path(archive), path("reference.h5"));
    {
      const ArchiveReader killed(path(archive));
      std::size_t done = 0;
      for (const auto& row : killed.rows()) done += row.status == CaseStatus::Done;
      EXPECT_LT(done, 6u) << "the commit that died is not in the archive";
    }
    ASSERT_EQ(run(3, "'" + kTinySweep + "' -q --resume -o " + archive), 0) << err();
    expect_same_results(path("reference.h5"), path(archive));
    EXPECT_FALSE(fs::exists(path(archive + ".journal")));
    EXPECT_FALSE(fs::exists(path(archive + ".spare")));
  }
  std::printf("4 SIGKILLs inside a commit's HDF5 write: the torn spare did not even open in %d\n", spare_unreadable);
}

TEST_F(MpiSweep, SigtermAndSigintEndCleanlyAtRandomMoments) {
  ASSERT_EQ(run(3, "'" + kTinySweep + "' -q -o reference.h5" + kFrequentCommits), 0) << err();
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> delay_ms(1000, 6000);
  for (int attempt = 0; attempt < 6; ++attempt) {
    // SIGTERM to mpirun (kill), SIGINT to mpirun (Ctrl-C), SIGTERM to every process of
    // the job (scancel); mpirun forwards the first two to the ranks.
    const int signal = attempt % 3 == 1 ? SIGINT : SIGTERM;
    const std::string archive = "term" + std::to_string(attempt) + ".h5";
    const pid_t group = start(3, "'" + kTinySweep + "' -q -o " + archive + kFrequentCommits);
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms(rng)));
    if (attempt % 3 == 2) {
      signal_job(group, signal);
    } else {
      signal_mpirun(group, signal);
    }
    wait_for(group);
    {
      // A clean end: no case left running, no journal, no spare; done cases whole.
      const ArchiveReader r(path(archive));
      for (const auto& row : r.rows()) EXPECT_NE(row.status, CaseStatus::Running) << archive << " " << row.case_id;
      EXPECT_FALSE(fs::exists(path(archive + ".journal"))) << archive;
      EXPECT_FALSE(fs::exists(path(archive + ".spare"))) << archive;
    }
    expect_done_cases_whole(path(archive), path("reference.h5"));
    ASSERT_EQ(run(3, "'" + kTinySweep + "' -q --resume -o " + archive + kFrequentCommits), 0) << err();
    expect_same_results(path("reference.h5"), path(archive));
  }
}

}  // namespace
