#!/bin/bash
# Configures and builds cofsweep (Release) into build/ of the repository: everything, or
# only the targets named in COFSWEEP_BUILD_TARGETS (the quick start builds the program
# alone; scripts/test.sh the rest).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cmake -S "$root" -B "$root/build" -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
targets=()
for t in ${COFSWEEP_BUILD_TARGETS:-}; do targets+=(--target "$t"); done
cmake --build "$root/build" -j "$(nproc)" "${targets[@]}"
