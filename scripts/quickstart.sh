#!/bin/bash
# Quick start, step 1 of 2: install what is missing, build, and run the main job: the
# built-in default sweep (configs/quick-default.toml, 8 cases, about 50 s on 2 cores)
# under MPI, then show its table and a plot.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/install-deps.sh"
# The program alone: the ~290 tests are built by scripts/test.sh.
COFSWEEP_BUILD_TARGETS=cofsweep "$root/scripts/build.sh"
cd "$root"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1  # harmless when not root
# Rank 0 only hands out work and writes the archive, so one rank more than cores.
ranks=$(( $(nproc) + 1 ))
mpirun -n "$ranks" --oversubscribe build/src/app/cofsweep run --force -o quick-default.h5
build/src/app/cofsweep plot quick-default.h5 --mean -o quick-default.svg
