#!/bin/bash
# The DEM coverage panel of cofsweep fit (docs/fit.md section 5.2): DRAWS draws of a truth
# mu uniform in 0.1..0.4, each a DEM case of CONFIG with a fresh seed exported with 1 %
# noise (the synthetic measurement), fitted with fresh seeds for its simulations. Prints
# one line per draw and then the coverage of the nominal interval, the error and
# half-width distributions, the simulations spent and, where the steady ratio's slope
# d(F_s/F_n)/d(mu) at the truth (from the fit's surrogate) is >= 0.5, the accuracy
# targets |mu_hat - mu| <= 0.02 and half-width <= 0.03.
#   bash bench/fit_coverage.sh [DRAWS] [CONFIG] [OBJECTIVE]
#   (defaults 50, tests/data/small-case.toml, steady; the small case: ~20 s per draw on 2 cores)
# FIRST_DRAW=k starts at draw k (to extend a panel: the draws are a fixed sequence).
# REPORT=1: report-only draws (docs/fit.md, "A report alone"): the truth case runs three
# shear-to-failure points (FAILURE, default 600, 1000, 1400 Pa) and is exported as an
# analysis report keeps it (export-measured --report: one preshear reading and the yield
# points, NOISE relative sd per reading, default 0.02), fitted with the yield-locus
# objective and the report's own noise model.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=${COFSWEEP:-$root/build/src/app/cofsweep}
work=${WORK:-$(mktemp -d /tmp/fit-coverage.XXXXXX)}
draws=${1:-50}
config=${2:-$root/tests/data/small-case.toml}
objective=${3:-steady}
first=${FIRST_DRAW:-0}
ranks=${RANKS:-3}
report=${REPORT:-0}
noise=${NOISE:-0.01}
case_sets=()
export_flags=()
if ((report)); then
    noise=${NOISE:-0.02}
    objective=yield-locus
    case_sets=(--set "failure_sigma_pa=[${FAILURE:-600, 1000, 1400}]")
    export_flags=(--report)
fi
if ((EUID == 0)); then export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1; fi
python=/usr/bin/python3
table=$work/draws.tsv
[[ -f $table ]] || printf 'draw\ttruth\testimate\tlow\thigh\tsimulations\tslope\tidentifiable\twall_s\n' >"$table"
for ((draw = first; draw < first + draws; ++draw)); do
    # The truth of draw k: a fixed sequence (a linear congruential draw), not tuned to anything.
    mu=$("$python" -c "import random; r = random.Random(20261215 + $draw); print('%.4f' % r.uniform(0.1, 0.4))")
    seed=$((700001 + 97 * draw))
    t0=$SECONDS
    "$bin" case "$config" --set mu="$mu" --set seed=$seed "${case_sets[@]}" -q --force -o "$work/truth.h5" >/dev/null
    "$bin" export-measured "$work/truth.h5" "${export_flags[@]}" --noise "$noise" --noise-seed $seed --force \
        -o "$work/truth.csv" >/dev/null
    line=$(mpirun -n "$ranks" --oversubscribe "$bin" fit --measured "$work/truth.csv" --config "$config" \
               --objective "$objective" --set seed=$((seed + 50000)) -q --force -o "$work/fit.h5" | tail -1)
    row=$("$python" - "$work/fit.h5" "$mu" "$line" <<'PY'
import re, sys
import h5py, numpy as np
path, truth, line = sys.argv[1], float(sys.argv[2]), sys.argv[3]
m = re.match(r"mu = (\S+) \[(\S+), (\S+)\] \(90 %\), (\d+) simulations", line)
assert m, "not a fit's last line: " + line
with h5py.File(path, "r") as f:
    g = f["fit"]
    # Full precision from /fit (the printed line has 3 digits: a truth at an end would
    # be decided by its rounding).
    est, lo, hi, n = g.attrs["mu"], g.attrs["mu_ci_low"], g.attrs["mu_ci_high"], int(g.attrs["n_simulations"])
    theta = g["surrogate/theta"][()]
    mean = g["surrogate/mean"][()][:, 0]  # the first feature: the steady ratio of the test
    slope = np.interp(truth, theta, np.gradient(mean, theta))
    ident = int(g.attrs["mu_identifiable"])
print(f"{truth:.4f}\t{est:.6f}\t{lo:.6f}\t{hi:.6f}\t{n}\t{slope:.3f}\t{ident}")
PY
)
    printf '%d\t%s\t%d\n' "$draw" "$row" $((SECONDS - t0)) | tee -a "$table"
done
"$python" - "$table" <<'PY'
import sys
import numpy as np
rows = [l.rstrip("\n").split("\t") for l in open(sys.argv[1])][1:]
a = np.array([[float(x) for x in r] for r in rows])
truth, est, lo, hi, n, slope, ident = a[:, 1], a[:, 2], a[:, 3], a[:, 4], a[:, 5], a[:, 6], a[:, 7]
held = (lo <= truth) & (truth <= hi)
k, d = held.sum(), len(held)
se = np.sqrt(0.9 * 0.1 / d)
print(f"\n{d} draws: the 90 % interval held the truth in {k} ({100 * k / d:.0f} %; binomial sd at 90 %: {100 * se:.1f} points)")
err, half = np.abs(est - truth), 0.5 * (hi - lo)
q = lambda v: "median %.3f, 90th percentile %.3f, max %.3f" % (np.median(v), np.percentile(v, 90), v.max())
print(f"|mu_hat - mu|: {q(err)}")
print(f"half-width:    {q(half)}")
print(f"simulations:   median {np.median(n):.0f}, range {n.min():.0f}..{n.max():.0f}")
print(f"not identifiable: {int((ident == 0).sum())} of {d} (the result says so; their coverage {100 * held[ident == 0].mean() if (ident == 0).any() else float('nan'):.0f} %)")
steep = slope >= 0.5
if steep.any():
    s = steep.sum()
    print(f"slope >= 0.5 at the truth: {s} draws; |mu_hat - mu| <= 0.02 in {(err[steep] <= 0.02).sum()}, "
          f"half-width <= 0.03 in {(half[steep] <= 0.03).sum()}, both in {((err[steep] <= 0.02) & (half[steep] <= 0.03)).sum()}")
print(f"slope at the truth: median {np.median(slope):.2f}, range {slope.min():.2f}..{slope.max():.2f}")
PY
echo "table in $table"
