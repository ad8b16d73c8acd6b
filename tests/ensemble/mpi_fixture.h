// The fixture of the MPI tests: runs `mpirun -n N cofsweep run ...` in a folder of its
// own, in the foreground or in a session of its own (to signal it as a scheduler
// would), and compares archives case by case.
#pragma once

#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>
#include <vector>

#include "store/archive.h"
#include "test_files.h"

namespace cofsweep::test {

namespace fs = std::filesystem;
using store::ArchiveReader;
using store::CaseStatus;

inline const std::string kTinySweep = std::string(COFSWEEP_TEST_DATA_DIR) + "/tiny-sweep.toml";


class MpiSweep : public ::testing::Test {
 protected:
  // "mpirun -n N cofsweep run ARGS", run to the end; returns the exit code. With test
  // hooks in `env` (COFSWEEP_INJECT_...), the build with hooks runs instead.
  std::string command(int ranks, const std::string& args, const std::string& env = "") const {
    const std::string binary = env.empty() ? COFSWEEP_BINARY : COFSWEEP_TEST_HOOKS_BINARY;
    return "cd '" + dir_.string() + "' && exec env OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 " + env +
           " mpirun -n " + std::to_string(ranks) + " --oversubscribe '" + binary + "' run " + args +
           " >stdout 2>stderr";
  }
  int run(int ranks, const std::string& args, const std::string& env = "") const {
    const int status = std::system(command(ranks, args, env).c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  // Starts the same in a session of its own (the shell execs mpirun, so the pid is
  // mpirun's and the session's); returns it.
  pid_t start(int ranks, const std::string& args) const {
    const pid_t pid = fork();
    if (pid == 0) {
      setsid();
      execl("/bin/sh", "sh", "-c", command(ranks, args).c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    return pid;
  }
  // The live processes of a session. mpirun puts every rank in a process group of its
  // own, so kill(-pgid) reaches mpirun alone, and ranks outlive a SIGKILLed mpirun by
  // seconds (until they notice it is gone); the session holds them all.
  static std::vector<pid_t> session_members(pid_t session) {
    std::vector<pid_t> out;
    for (const auto& entry : fs::directory_iterator("/proc")) {
      const std::string name = entry.path().filename().string();
      if (name.find_first_not_of("0123456789") != std::string::npos) continue;
      std::ifstream stat(entry.path() / "stat");
      std::string line;
      if (!std::getline(stat, line)) continue;
      // pid (comm) state ppid pgrp session ...; comm may contain spaces, so parse after ')'.
      const auto close = line.rfind(')');
      if (close == std::string::npos) continue;
      std::istringstream rest(line.substr(close + 1));
      char state = 0;
      long ppid = 0, pgrp = 0, sid = 0;
      rest >> state >> ppid >> pgrp >> sid;
      if (sid == session && state != 'Z' && state != 'X') out.push_back(static_cast<pid_t>(std::stol(name)));
    }
    return out;
  }
  // Signals the whole job, every rank and mpirun at once, as a scheduler (scancel, a
  // node failure) does.
  static void signal_job(pid_t session, int signal) {
    for (const pid_t pid : session_members(session)) kill(pid, signal);
  }
  // Signals mpirun alone, as a user's kill or Ctrl-C does; mpirun forwards SIGTERM and
  // SIGINT to the ranks.
  static void signal_mpirun(pid_t session, int signal) { kill(session, signal); }
  // Waits for mpirun, then for every process of its session: a rank can outlive mpirun
  // by a moment (the master finishing its last commit after SIGTERM).
  static int wait_for(pid_t session) {
    int status = 0;
    waitpid(session, &status, 0);
    for (int k = 0; k < 400 && !session_members(session).empty(); ++k) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    EXPECT_TRUE(session_members(session).empty()) << "processes of the job still alive 20 s after mpirun ended";
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::string err() const { return slurp(dir_ / "stderr"); }
  std::string out() const { return slurp(dir_ / "stdout"); }
  TempDir dir_;
};

// Every done case of `a` has exactly the series of the same case in `b`.
inline void expect_same_results(const std::string& a, const std::string& b) {
  const ArchiveReader ra(a), rb(b);
  ASSERT_EQ(ra.rows().size(), rb.rows().size());
  for (std::size_t k = 0; k < ra.rows().size(); ++k) {
    ASSERT_EQ(ra.rows()[k].status, CaseStatus::Done) << a << " " << ra.rows()[k].case_id;
    ASSERT_EQ(rb.rows()[k].status, CaseStatus::Done) << b << " " << rb.rows()[k].case_id;
    EXPECT_EQ(ra.rows()[k].tau_steady_pa, rb.rows()[k].tau_steady_pa);
    for (const char* phase : {"shear", "consolidation", "settle"}) {
      const auto sa = ra.read_series(ra.rows()[k].case_id, phase), sb = rb.read_series(rb.rows()[k].case_id, phase);
      ASSERT_EQ(sa.names, sb.names);
      for (std::size_t c = 0; c < sa.columns.size(); ++c) {
        EXPECT_EQ(sa.columns[c], sb.columns[c]) << sa.names[c] << " of case " << ra.rows()[k].case_id << ", " << phase;
      }
    }
  }
}

}  // namespace cofsweep::test
