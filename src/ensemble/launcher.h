// A rank ends with the launcher that started it. After `kill -9` of mpirun its ranks
// would otherwise live on for seconds (until Open MPI notices), the master still
// holding the archive, so that an immediate --resume is refused.
#pragma once

namespace cofsweep::ensemble {

// Under an MPI launcher (Open MPI, MPICH, PMIx), asks the kernel for SIGTERM when the
// parent (mpirun or its daemon) dies; the interrupt handling then stops the sweep
// cleanly. Outside a launcher nothing changes: a sweep started from a shell outlives
// the shell (nohup). Call it before anything else of the run, in every rank.
void end_with_launcher();

}  // namespace cofsweep::ensemble
