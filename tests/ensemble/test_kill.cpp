// Reliability of a sweep under kills (the promise: nothing lost). Twenty SIGKILLs of
// the whole job at random moments, with commits every 50 ms so that many land in the
// middle of an HDF5 write; then SIGTERM and SIGINT at random moments. After each: the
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
using cofsweep::io::ArchiveReader;
using cofsweep::io::CaseStatus;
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

// Was the kill in the middle of a commit? Then the spare is half written (HDF5 cannot open it).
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
    kill(-group, SIGKILL);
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
  std::printf("20 SIGKILLs: %d after the archive existed, %d of them in the middle of a commit's HDF5 write\n",
              with_archive, in_write);
  EXPECT_GE(with_archive, 15);
}

TEST_F(MpiSweep, SigtermAndSigintEndCleanlyAtRandomMoments) {
  ASSERT_EQ(run(3, "'" + kTinySweep + "' -q -o reference.h5" + kFrequentCommits), 0) << err();
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> delay_ms(1000, 6000);
  for (int attempt = 0; attempt < 6; ++attempt) {
    const int signal = attempt % 2 ? SIGINT : SIGTERM;
    const std::string archive = "term" + std::to_string(attempt) + ".h5";
    const pid_t group = start(3, "'" + kTinySweep + "' -q -o " + archive + kFrequentCommits);
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms(rng)));
    kill(-group, signal);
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
