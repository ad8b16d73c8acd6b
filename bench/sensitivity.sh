#!/bin/bash
# The seed study's sensitivity claim, at the size a 2-core machine affords (docs/sensitivity.md):
# runs bench/sensitivity/affordable.toml (cell 25..100 d_p, and Y, e, nu, rho one at a time
# around a 30 d_p cell; 3 seeds each, 39 cases, 18 minutes on one worker here), then prints the
# table (steady F_s/F_n and tau/sigma, mean +- seed sd per variant, the difference from the base
# with two standard errors, the steady check, the within-run fluctuation, particles, wall time)
# and writes the figure.
#   bash bench/sensitivity.sh [CONFIG]        (default bench/sensitivity/affordable.toml)
# Environment: OUT (folder for the archive and the figure, default /tmp/sens), WORKERS (MPI
# workers, default 1), COFSWEEP (the binary, default build/src/app/cofsweep). An archive that
# exists is resumed (done cases kept); delete it to start over. The full study
# (configs/sensitivity.toml) is for Slurm: slurm/README.md, docs/sensitivity.md.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=${COFSWEEP:-$root/build/src/app/cofsweep}
config=${1:-$root/bench/sensitivity/affordable.toml}
out=${OUT:-/tmp/sens}
workers=${WORKERS:-1}
python=/usr/bin/python3    # Debian's, with python3-h5py
if ((EUID == 0)); then export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1; fi
mkdir -p "$out"
name=$(basename "$config" .toml)
archive=$out/$name.h5
resume=()
[[ -f $archive ]] && resume=(--resume)
start=$(date +%s)
status=0
mpirun -n $((workers + 1)) --oversubscribe "$bin" run "$config" -o "$archive" --quiet "${resume[@]}" || status=$?
echo "cofsweep run: exit $status, $(($(date +%s) - start)) s wall ($workers worker(s))"
"$python" "$root/bench/sensitivity/report.py" "$archive" --svg "$out/$name.svg"
exit $status
