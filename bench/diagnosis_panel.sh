#!/bin/bash
# The hidden-effect panel of cofsweep diagnose (docs/validation.md, "Diagnosis panel").
# Each draw is a blind measurement made by the project's DEM: the base case of CONFIG at a
# drawn mu plus one material effect drawn from the catalogue (or none) at a drawn
# strength, sheared at sigma_pre 2 kPa with shear-to-failure points at 600, 1000 and 1400
# Pa, exported with NOISE relative sd per stress (export-measured: no name, id, seed or
# parameter of the truth), then diagnosed with every candidate, without being told
# anything, on simulations whose seeds never meet the generator's. Prints one line per
# draw, then the confusion matrix, the accuracy by effect size, the false extensions
# without an effect and the threshold those draws calibrate.
#   bash bench/diagnosis_panel.sh [DRAWS] [CONFIG]
#   (defaults 36, tests/data/small-case.toml: 12 draws without an effect, 24 over the five
#   causes; ~1 minute per draw on 2 cores)
# FIRST_DRAW=k starts at draw k (the draws are a fixed sequence); WORK=dir keeps the files
# (draws.tsv, each draw's diagnosis.json); SUMMARY_ONLY=1 prints the summary of WORK.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=${COFSWEEP:-$root/build/src/app/cofsweep}
work=${WORK:-$(mktemp -d /tmp/diagnosis-panel.XXXXXX)}
draws=${1:-36}
config=${2:-$root/tests/data/small-case.toml}
first=${FIRST_DRAW:-0}
ranks=${RANKS:-3}
noise=${NOISE:-0.01}
if ((EUID == 0)); then export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1; fi
python=/usr/bin/python3
mkdir -p "$work"
table=$work/draws.tsv
[[ -f $table ]] || printf 'draw\ttruth\tparameter\tstrength\tmu\tanswer\tcauses\tidentifiable\tfirst\tin_interval\tgain\teffect_size\tbest_gain\tn_sim\twall_s\n' >"$table"

if [[ ${SUMMARY_ONLY:-0} != 1 ]]; then
for ((draw = first; draw < first + draws; ++draw)); do
    # The truth of draw k, a fixed sequence not tuned to anything: every third draw has no
    # effect, the others go round the five causes; mu and the strength uniform on ranges
    # wide enough to hold effects the small cell hides and effects it shows.
    read -r cause key strength mu sets < <("$python" - "$draw" <<'PY'
import random, sys
k = int(sys.argv[1])
r = random.Random(20261222 + k)
mu = r.uniform(0.15, 0.45)
causes = ["cohesion", "capillary_cohesion", "rolling_resistance", "wall_friction", "polydispersity"]
if k % 3 == 0:
    print("none", "-", 0, "%.4f" % mu, "--set mu_r=0.06")
    sys.exit()
cause = causes[(k - k // 3 - 1) % 5]
if cause == "cohesion":
    v = r.uniform(5e4, 2.5e5)
    print(cause, "k_c", "%.4g" % v, "%.4f" % mu, "--set cohesion_model=sjkr --set settle_cohesion=off --set k_c=%.4g" % v)
elif cause == "capillary_cohesion":
    v = r.uniform(0.01, 0.1)
    print(cause, "surface_tension_n_m", "%.4g" % v, "%.4f" % mu,
          "--set cohesion_model=capillary --set settle_cohesion=off --set contact.surface_tension_n_m=%.4g" % v)
elif cause == "rolling_resistance":
    v = r.uniform(0.12, 0.3)
    print(cause, "mu_r", "%.4g" % v, "%.4f" % mu, "--set mu_r=%.4g" % v)
elif cause == "wall_friction":
    v = mu
    while abs(v - mu) < 0.15:
        v = r.uniform(0.02, 0.8)
    print(cause, "mu_wall", "%.4g" % v, "%.4f" % mu, "--set wall.sliding_friction=%.4g" % v)
else:
    v = r.uniform(0.08, 0.19)  # the small cell's lid clearance allows spreads below 0.2
    print(cause, "diameter_spread", "%.4g" % v, "%.4f" % mu, "--set particles.diameter_spread=%.4g" % v)
PY
)
    seed=$((900001 + 131 * draw))           # the generator's
    diagnosis_seed=$((3000000 + 1000 * draw))  # the diagnosis' simulations: seed .. seed + a few hundred
    t0=$SECONDS
    # shellcheck disable=SC2086 # $sets is a list of --set arguments
    "$bin" case "$config" --set mu="$mu" --set seed=$seed $sets --set 'failure_sigma_pa=[600, 1000, 1400]' \
        -q --force -o "$work/truth.h5" >/dev/null
    "$bin" export-measured "$work/truth.h5" --noise "$noise" --noise-seed $seed --force -o "$work/truth.csv" >/dev/null
    rep=$work/draw-$draw
    mpirun -n "$ranks" --oversubscribe "$bin" diagnose --measured "$work/truth.csv" --config "$config" \
        --set seed=$diagnosis_seed --candidates all -q --force -o "$work/diagnosis.h5" --report "$rep" >/dev/null
    row=$("$python" - "$rep/diagnosis.json" "$cause" "$key" "$strength" "$mu" <<'PY'
import json, math, sys
d = json.load(open(sys.argv[1]))
truth, key, strength, mu = sys.argv[2], sys.argv[3], float(sys.argv[4]), float(sys.argv[5])
ranked = [c for c in d["candidates"] if c["score"] is not None]
first = ranked[0]["cause"] if ranked else "-"
# The recovered parameters in their intervals: without an effect the base model's mu; with
# one, mu and the effect's parameter as the truth's candidate fitted them.
def inside(parameters, name, value):
    p = parameters.get(name)
    return p is not None and p["ci_low"] <= value <= p["ci_high"]
if truth == "none":
    ok = inside(d["base"]["parameters"], "mu", mu)
else:
    fitted = [c for c in ranked if c["cause"] == truth]
    ps = fitted[0]["parameters"] if fitted else {}
    ok = bool(fitted) and inside(ps, "mu", mu) and all(inside(ps, n, strength) for n in ps if n != "mu")
m = d["base"]["misfit"]
effect = math.sqrt(max(0.0, m["statistic"] - m["dof"]))
base = d["base"]["score"]
best = max([c["score"] - base for c in ranked], default=float("nan"))
print("\t".join([d["cause"], ",".join(d["causes"]) or "-", str(d["identifiable"]).lower(), first,
                 str(ok).lower(), "%.3g" % d["gain"], "%.2f" % effect, "%.2f" % best, str(d["n_simulations"])]))
PY
)
    printf '%d\t%s\t%s\t%s\t%s\t%s\t%d\n' "$draw" "$cause" "$key" "$strength" "$mu" "$row" $((SECONDS - t0)) |
        tee -a "$table"
done
fi

"$python" "$root/bench/diagnosis_panel_summary.py" "$work"
