#!/bin/bash
# The two-parameter coverage panel of the diagnosis' extended fits (docs/fit.md section
# 9): each draw a blind measurement of CONFIG at a drawn mu with one extension parameter
# at a drawn value (k_c, gamma, mu_r, mu_wall or the diameter spread, going round), with
# three shear-to-failure points, exported with NOISE relative sd; then that one
# candidate fitted as `cofsweep diagnose` fits it (--candidates <it> --screen-replicas 0:
# the base fit first, its simulations shared, then the candidate's own). Prints one line
# per draw and the coverage of the nominal 90 % intervals, pooled over mu and the
# extension parameter, and per parameter.
#   bash bench/diagnosis_coverage.sh [DRAWS] [CONFIG]   (defaults 40, tests/data/small-case.toml)
# FIRST_DRAW=k starts at draw k; WORK=dir keeps the files.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=${COFSWEEP:-$root/build/src/app/cofsweep}
work=${WORK:-$(mktemp -d /tmp/diagnosis-coverage.XXXXXX)}
draws=${1:-40}
config=${2:-$root/tests/data/small-case.toml}
first=${FIRST_DRAW:-0}
ranks=${RANKS:-3}
noise=${NOISE:-0.01}
if ((EUID == 0)); then export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1; fi
python=/usr/bin/python3
mkdir -p "$work"
table=$work/draws.tsv
[[ -f $table ]] || printf 'draw\tcandidate\tmu\tvalue\tmu_est\tmu_low\tmu_high\tvalue_est\tvalue_low\tvalue_high\tn_sim\twall_s\n' >"$table"
for ((draw = first; draw < first + draws; ++draw)); do
    # A fixed sequence of truths, not tuned to anything: mu and the extension's value
    # uniform over most of the candidate's prior (the small cell allows spreads below 0.2).
    read -r candidate mu value sets < <("$python" - "$draw" <<'PY'
import random, sys
k = int(sys.argv[1])
r = random.Random(20261223 + k)
mu = r.uniform(0.15, 0.45)
c = ["cohesion", "capillary_cohesion", "rolling_resistance", "wall_friction", "polydispersity"][k % 5]
if c == "cohesion":
    v = r.uniform(2e4, 2.5e5); s = "--set cohesion_model=sjkr --set settle_cohesion=off --set k_c=%.4g" % v
elif c == "capillary_cohesion":
    v = r.uniform(0.005, 0.09); s = "--set cohesion_model=capillary --set settle_cohesion=off --set contact.surface_tension_n_m=%.4g" % v
elif c == "rolling_resistance":
    v = r.uniform(0.02, 0.28); s = "--set mu_r=%.4g" % v
elif c == "wall_friction":
    v = r.uniform(0.05, 0.75); s = "--set wall.sliding_friction=%.4g" % v
else:
    v = r.uniform(0.02, 0.19); s = "--set particles.diameter_spread=%.4g" % v
print(c, "%.4f" % mu, "%.4g" % v, s)
PY
)
    seed=$((1900001 + 131 * draw))
    t0=$SECONDS
    # shellcheck disable=SC2086 # $sets is a list of --set arguments
    "$bin" case "$config" --set mu="$mu" --set seed=$seed $sets --set 'failure_sigma_pa=[600, 1000, 1400]' \
        -q --force -o "$work/truth.h5" >/dev/null
    "$bin" export-measured "$work/truth.h5" --noise "$noise" --noise-seed $seed --force -o "$work/truth.csv" >/dev/null
    rep=$work/draw-$draw
    mpirun -n "$ranks" --oversubscribe "$bin" diagnose --measured "$work/truth.csv" --config "$config" \
        --set seed=$((4000000 + 1000 * draw)) --candidates "$candidate" --screen-replicas 0 -q --force \
        -o "$work/diagnosis.h5" --report "$rep" >/dev/null
    row=$("$python" - "$rep/diagnosis.json" "$candidate" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
c = [x for x in d["candidates"] if x["cause"] == sys.argv[2]][0]
ps = c["parameters"]
other = [n for n in ps if n != "mu"][0]
m, v = ps["mu"], ps[other]
print("\t".join("%.6g" % x for x in (m["estimate"], m["ci_low"], m["ci_high"], v["estimate"], v["ci_low"], v["ci_high"]))
      + "\t%d" % c["n_simulations"])
PY
)
    printf '%d\t%s\t%s\t%s\t%s\t%d\n' "$draw" "$candidate" "$mu" "$value" "$row" $((SECONDS - t0)) | tee -a "$table"
done
"$python" - "$table" <<'PY'
import csv, math, sys
rows = list(csv.DictReader(open(sys.argv[1]), delimiter="\t"))
def held(r, p):
    return float(r[p + "_low"]) <= float(r[p if p == "value" else "mu"]) <= float(r[p + "_high"])
n = len(rows)
mu = sum(held(r, "mu") for r in rows)
val = sum(held(r, "value") for r in rows)
both = sum(held(r, "mu") and held(r, "value") for r in rows)
se = math.sqrt(0.9 * 0.1 / (2 * n)) if n else float("nan")
print("\n%d draws: pooled over mu and the extension, %d of %d intervals hold the truth (%.0f %%; binomial sd at 90 %%: %.1f points)"
      % (n, mu + val, 2 * n, 100.0 * (mu + val) / max(1, 2 * n), 100 * se))
print("mu: %d of %d; the extension: %d of %d; both in one draw: %d of %d" % (mu, n, val, n, both, n))
for c in sorted(set(r["candidate"] for r in rows)):
    sel = [r for r in rows if r["candidate"] == c]
    print("  %-20s %d draws: mu %d, extension %d" % (c, len(sel), sum(held(r, "mu") for r in sel), sum(held(r, "value") for r in sel)))
PY
echo "table in $table"
