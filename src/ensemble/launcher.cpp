#include "ensemble/launcher.h"

#include <sys/prctl.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <initializer_list>

namespace cofsweep::ensemble {

namespace {

bool started_by_mpi_launcher() {
  for (const char* variable : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK"}) {
    if (std::getenv(variable)) return true;
  }
  return false;
}

}  // namespace

void end_with_launcher() {
  if (!started_by_mpi_launcher()) return;
  // The rank's stdout and stderr are pipes to mpirun: once it is gone, a progress line
  // would kill the rank by SIGPIPE before it has stopped cleanly. Failed writes to them
  // are harmless.
  std::signal(SIGPIPE, SIG_IGN);
  const pid_t launcher = ::getppid();
  // Best effort: without it Open MPI's own check still ends the rank, only later.
  if (::prctl(PR_SET_PDEATHSIG, SIGTERM) != 0) return;
  if (::getppid() != launcher) std::raise(SIGTERM);  // it died before the prctl
}

}  // namespace cofsweep::ensemble
