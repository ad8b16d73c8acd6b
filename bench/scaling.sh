#!/bin/bash
# ns per particle-step of the shear-phase step against the particle count: the reference
# cell's physics in cells of growing diameter (bed height 4 mm), 2,000 to 200,000
# particles, plus the peak memory per particle. The first run of each size settles and
# consolidates once (minutes for the largest) and keeps a checkpoint in $CHECKPOINTS.
#   bench/scaling.sh [BUILD_DIR]      (default: build; SIZES="2000 20000" for a subset)
#   PAIR="20000 200000" bench/scaling.sh [BUILD_DIR]   two sizes side by side, block by block
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
bench=$build/bench/bench_shear_kernel
checkpoints=${CHECKPOINTS:-$build/bench-checkpoints}
mkdir -p "$checkpoints"
# diameter (m) giving about N particles at a bed height of 4 mm and packing fraction 0.6
# The arguments of bench_shear_kernel for a cell of about N particles.
cell_args() {
  local n=$1 d segments
  d=$(python3 -c "import math; print('%.5f' % (2 * math.sqrt($n * math.pi / 6 * 0.0005**3 / (0.6 * math.pi * 0.004))))")
  segments=$(python3 -c "print(max(64, int(round(3.14159 * $d / 0.0005 / 2))))")
  echo "== about $n particles: cell diameter $d m, $segments segments" >&2
  args=("$root/configs/liggghts-reference.toml" --set cell.diameter_m="$d" --set fill.particle_count=0
    --set fill.bed_height_m=0.004 --set fill.region_radius_m=0 --set fill.region_top_m=0.0135 --set cell.lid_start_height_m=0.014 --set cell.top_ring_top_m=0.018 --set cell.segments="$segments"
    --set settle.max_time_s=0.12 --set consolidate.max_time_s=0.06 --checkpoint "$checkpoints/scaling-$n.bin")
}
if [ -n "${PAIR:-}" ]; then
  # PAIR="20000 200000": both cells in one process, block by block in turn, so that
  # the ratio is taken under the same conditions of the VM (its speed drifts by tens
  # of percent within minutes); each cell's figures, then the ratio of the fastest.
  read -r small large <<< "$PAIR"
  cell_args "$small"; first=("${args[@]}")
  cell_args "$large"; second=("${args[@]}")
  out=$("$bench" "${first[@]}" --and "${second[@]}" --steps "${STEPS:-2100}")
  echo "$out"
  echo "$out" | awk '/^shear kernel/ {for (i = 1; i <= NF; ++i) if ($(i+1) == "ns") v[++k] = $i} END {if (k == 2) printf("ratio %s / %s particles: %.2fx (fastest blocks)\n", "'"$large"'", "'"$small"'", v[2] / v[1])}'
  exit 0
fi
for n in ${SIZES:-2000 5000 20000 50000 200000}; do
  cell_args "$n"
  "$bench" "${args[@]}" --steps 2100
done
