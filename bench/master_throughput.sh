#!/bin/bash
# How many results per second the master takes (receive + journal + HDF5 commit), with
# workers that make results up instantly (COFSWEEP_SYNTHETIC_RESULTS of the test build with
# hooks, build/tests/cofsweep-test-hooks): 4000 cases of 151
# samples per phase, the size of a 3 mm shear sampled every 20 um.
#   bench/master_throughput.sh [BUILD_DIR] [RANKS]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
ranks=${2:-4}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cat > "$work/many.toml" <<TOML
[sweep]
name = "many"
seeds = 40
commit_interval_s = ${COMMIT:-2.0}
[sweep.axes]
mu = { from = 0.1, to = 0.595, step = 0.005 }
TOML
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 COFSWEEP_SYNTHETIC_RESULTS=1
start=$(date +%s.%N)
mpirun -n "$ranks" --oversubscribe "$build/tests/cofsweep-test-hooks" run "$work/many.toml" -q -o "$work/many.h5"
end=$(date +%s.%N)
cases=$("$build/src/app/cofsweep" summary --csv "$work/many.h5" | grep -c ',done,')
size=$(du -m "$work/many.h5" | cut -f1)
python3 -c "t = $end - $start; print(f'master: {$cases} results in {t:.1f} s = {$cases / t:.0f} results per second ({$ranks} ranks, archive {$size} MB)')"
