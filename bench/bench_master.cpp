// The master's cost per result, without MPI in the way: a synthetic result stream
// (the size of a real case: 151 samples per phase) goes through what the master does
// with each result (deserialize the message, journal it, and write it into the HDF5
// archive at the commits), and the time of each part is printed per result.
//
//   bench_master [RESULTS] [SAMPLES_PER_PHASE] [COMMIT_INTERVAL_S] [COMMIT_EVERY]
//
// COMMIT_EVERY > 0 commits after every that many results instead of by the clock: a
// sweep's commits each hold the results of one commit interval, and with the synthetic
// stream (far faster than real workers) the clock alone would give a single commit.
#include <sys/resource.h>

#include <boost/archive/binary_iarchive.hpp>
#include <boost/archive/binary_oarchive.hpp>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>

#include "ensemble/case_execution.h"
#include "support/synthetic_result.h"
#include "config/sweep_config.h"
#include "store/archive.h"
#include "store/serialization.h"
#include "store/sweep_archive.h"

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

}  // namespace

int main(int argc, char** argv) {
  using namespace cofsweep;
  const std::size_t n = argc > 1 ? std::strtoul(argv[1], nullptr, 10) : 4000;
  const double samples = argc > 2 ? std::strtod(argv[2], nullptr) : 151;
  const double commit_interval_s = argc > 3 ? std::strtod(argv[3], nullptr) : 2.0;
  const std::size_t commit_every = argc > 4 ? std::strtoul(argv[4], nullptr, 10) : 0;

  shear::CaseParameters p;
  p.shear_displacement_m = (samples - 1) * p.sample_interval_m;  // the synthetic series has this many samples
  const store::ArchiveLayout layout = store::standard_layout({"contact.sliding_friction"});
  std::vector<store::CaseRow> rows(n);
  for (std::size_t k = 0; k < n; ++k) {
    rows[k].case_id = config::case_id(k);
    rows[k].parameters = store::parameter_values(layout, p);
  }
  const auto dir = std::filesystem::temp_directory_path() / ("bench_master_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "master.h5").string();

  double t_receive = 0, t_journal = 0, t_commit = 0;
  std::size_t commits = 0;
  std::size_t bytes = 0;
  const auto t0 = Clock::now();
  {
    store::SweepArchive archive =
        store::SweepArchive::create(path, "[sweep]\nname = \"bench\"\n", layout, rows, true, commit_interval_s);
    // One message, made once: what a worker sends.
    std::string message;
    {
      ensemble::CaseOutcome outcome;
      outcome.ok = true;
      outcome.result = test::synthetic_result(p);
      std::ostringstream out;
      boost::archive::binary_oarchive oa(out);
      oa << outcome;
      message = out.str();
    }
    for (std::size_t k = 0; k < n; ++k) {
      auto t = Clock::now();
      ensemble::CaseOutcome outcome;
      {
        std::istringstream in(message);
        boost::archive::binary_iarchive ia(in);
        ia >> outcome;
      }
      bytes += message.size();
      t_receive += seconds_since(t);
      t = Clock::now();
      archive.mark_running(k);
      store::CaseRow row = archive.rows()[k];
      store::set_result_scalars(row, outcome.result);
      archive.record_done(k, row, p, outcome.result);
      t_journal += seconds_since(t);
      const bool due = commit_every ? (k + 1) % commit_every == 0 : archive.commit_due();
      if (due || k + 1 == n) {
        t = Clock::now();
        archive.commit();
        ++commits;
        t_commit += seconds_since(t);
      }
    }
  }  // the final commit and clean-up
  const double total = seconds_since(t0);
  const double size_mb = static_cast<double>(std::filesystem::file_size(path)) / 1048576.0;
  std::filesystem::remove_all(dir);
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  std::printf(
      "master: %zu results of %.0f samples per phase (%.0f KB each), %zu commits, in %.2f s = %.0f results per "
      "second\n",
      n, samples, static_cast<double>(bytes) / static_cast<double>(n) / 1024.0, commits, total,
      static_cast<double>(n) / total);
  std::printf(
      "  per result: receive (deserialize) %.1f us, journal %.1f us, HDF5 commits %.1f us; archive %.0f MB, "
      "peak RSS %.1f MB\n",
      1e6 * t_receive / static_cast<double>(n), 1e6 * t_journal / static_cast<double>(n),
      1e6 * t_commit / static_cast<double>(n), size_mb, static_cast<double>(usage.ru_maxrss) / 1024.0);
  return 0;
}
