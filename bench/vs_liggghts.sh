#!/bin/bash
# Side by side on this machine: the reference shear cell in LIGGGHTS 3.8 (the shared
# reference/liggghts/run.sh) and configs/liggghts-reference.toml in cofsweep, same
# particles and physics, one after the other on one core each (taskset). Prints ns per
# particle-step per phase (settle, consolidate, shear), the ratios, and the steady force
# ratio of both runs.
#   bench/vs_liggghts.sh [BUILD_DIR] [MU] [V_RING]      needs `liggghts` (installed if missing)
# REPEAT=N: N pairs of runs, LIGGGHTS then cofsweep, and the fastest of each code.
# CELL_DP=40: the same physics in a 40 d_p cell (20 mm; the reference input with R, the
# box and the insertion cylinder scaled, ~12,000 particles; cofsweep gets as many
# particles as LIGGGHTS inserted).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
mu=${2:-0.2}
vring=${3:-0.1}
reference=${LIGGGHTS_REFERENCE:-$root/bench/liggghts}  # run.sh, in.shear, make_cell_stl.py
if ! command -v liggghts >/dev/null; then
  echo "vs_liggghts: installing liggghts (Debian package)"
  apt-get install -y -qq liggghts python3 >/dev/null
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
core=${CORE:-0}
nout=$([ "$vring" = "0.7" ] && echo 20 || echo 100)

cell_dp=${CELL_DP:-20}
repeat=${REPEAT:-1}
[ "$cell_dp" = 20 ] || [ "$cell_dp" = 40 ] || { echo "vs_liggghts: CELL_DP must be 20 or 40" >&2; exit 2; }

# One LIGGGHTS run, then one cofsweep run; appends "lig_settle lig_cons lig_shear cs_settle
# cs_cons cs_shear lig_ratio cs_ratio" to $work/runs.
one_pair() {
  rm -rf "$work/liggghts"
  local cofsweep_sets=()
  echo "LIGGGHTS 3.8 ($cell_dp d_p cell) ..."
  if [ "$cell_dp" = 20 ]; then
    taskset -c "$core" bash "$reference/run.sh" "$work/liggghts" ref -var mu "$mu" -var vring "$vring" -var nout "$nout" >/dev/null
  else
    mkdir -p "$work/liggghts"
    sed -e 's/^variable R     equal 0.005/variable R     equal 0.010/' \
        -e 's/^region reg block .*/region reg block -0.0165 0.0165 -0.0135 0.0135 -0.001 0.017 units box/' \
        -e 's/^region ins cylinder .*/region ins cylinder z 0 0 0.0097 0.0003 0.0092 units box/' \
        "$reference/in.shear" > "$work/liggghts/in.shear40"
    (cd "$work/liggghts" && python3 "$reference/make_cell_stl.py" 0.0005 40 5 0.016 0.0115 128 &&
     OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 taskset -c "$core" liggghts -in in.shear40 -var tag ref \
       -var mu "$mu" -var vring "$vring" -var nout "$nout" > log.ref 2>&1)
    local inserted
    inserted=$(sed -n 's/.*inserted \([0-9]*\) particle templates.*/\1/p' "$work/liggghts/log.ref" | head -n 1)
    cofsweep_sets=(--set cell_diameter_m=0.02 --set fill.particle_count="$inserted" --set fill.region_radius_m=0
                   --set fill.region_top_m=0.02 --set cell.lid_start_height_m=0.021 --set cell.top_ring_top_m=0.025
                   --set cell.segments=128)
    echo "LIGGGHTS inserted $inserted particles"
  fi
  # "Loop time of T on 1 procs for N steps with M atoms": runs 2, 3, 4 are settle, consolidate, shear.
  local lig lig_ratio out cs cs_ratio
  lig=$(grep "^Loop time" "$work/liggghts/log.ref" | awk '{printf "%.1f ", $4 / ($9 * $12) * 1e9}' | awk '{print $(NF-2), $(NF-1), $NF}')
  lig_ratio=$(python3 - "$work/liggghts/shear_ref.dat" "$vring" <<'PY'
import sys
rows = [list(map(float, l.split())) for l in open(sys.argv[1]) if l.strip() and not l.startswith("#")]
t0, v = rows[0][0], float(sys.argv[2])
d = [((r[0] - t0) * v, abs(r[1]), abs(r[2])) for r in rows]
sel = [x for x in d if x[0] >= d[-1][0] / 2]
print("%.4f" % (sum(x[1] for x in sel) / sum(x[2] for x in sel)))
PY
  )
  echo "cofsweep ..."
  out=$(taskset -c "$core" "$build/src/app/cofsweep" case "$root/configs/liggghts-reference.toml" --set mu="$mu" \
        --set v_ring_m_s="$vring" "${cofsweep_sets[@]}" -q --force -o "$work/cofsweep.h5")
  cs=$(echo "$out" | sed -n 's/.*speed: settle \([0-9.]*\)  consolidate \([0-9.]*\)  shear \([0-9.]*\) ns.*/\1 \2 \3/p')
  cs_ratio=$(echo "$out" | sed -n 's/.*force ratio \([0-9.]*\).*/\1/p')
  echo "$lig $cs $lig_ratio $cs_ratio" >> "$work/runs"
}

for ((r = 1; r <= repeat; ++r)); do
  [ "$repeat" = 1 ] || echo "== pair $r of $repeat"
  one_pair
done

# Per run, and (with REPEAT > 1) the fastest run of each code: the VM's speed drifts, and
# the fastest is the figure of the code rather than of the moment.
python3 - "$work/runs" <<'PY'
import sys
runs = [list(map(float, l.split())) for l in open(sys.argv[1]) if l.strip()]
phases = ["settle", "consolidate", "shear"]
print("\n%-16s %12s %12s %8s" % ("phase", "LIGGGHTS", "cofsweep", "ratio"))
print("%-16s %12s %12s %8s" % ("", "ns/p-step", "ns/p-step", ""))
for k, name in enumerate(phases):
    for i, r in enumerate(runs):
        label = name if len(runs) == 1 else "%s #%d" % (name, i + 1)
        print("%-16s %12.1f %12.1f %7.1fx" % (label, r[k], r[3 + k], r[k] / r[3 + k]))
    if len(runs) > 1:
        lo, co = min(r[k] for r in runs), min(r[3 + k] for r in runs)
        print("%-16s %12.1f %12.1f %7.1fx   (fastest of %d each)" % (name + " min", lo, co, lo / co, len(runs)))
print("\nsteady force ratio F_s/F_n (one seed each): LIGGGHTS %.4f, cofsweep %.4f" % (runs[-1][6], runs[-1][7]))
PY
