#!/bin/bash
# ns per particle-step of the shear-phase step against the particle count: the reference
# cell's physics in cells of growing diameter (bed height 4 mm), 2,000 to 200,000
# particles, plus the peak memory per particle. The first run of each size settles and
# consolidates once (minutes for the largest) and keeps a checkpoint in $CHECKPOINTS.
#   bench/scaling.sh [BUILD_DIR]      (default: build; SIZES="2000 20000" for a subset)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
bench=$build/bench/bench_shear_kernel
checkpoints=${CHECKPOINTS:-$build/bench-checkpoints}
mkdir -p "$checkpoints"
# diameter (m) giving about N particles at a bed height of 4 mm and packing fraction 0.6
for n in ${SIZES:-2000 5000 20000 50000 200000}; do
  d=$(python3 -c "import math; print('%.5f' % (2 * math.sqrt($n * math.pi / 6 * 0.0005**3 / (0.6 * math.pi * 0.004))))")
  segments=$(python3 -c "print(max(64, int(round(3.14159 * $d / 0.0005 / 2))))")
  echo "== about $n particles: cell diameter $d m, $segments segments"
  "$bench" "$root/configs/liggghts-reference.toml" --set cell.diameter_m="$d" --set fill.particle_count=0 \
    --set fill.bed_height_m=0.004 --set fill.region_radius_m=0 --set fill.region_top_m=0.0135 --set cell.lid_start_height_m=0.014 --set cell.top_ring_top_m=0.018 --set cell.segments="$segments" \
    --set settle.max_time_s=0.12 --set consolidate.max_time_s=0.06 --steps 2100 \
    --checkpoint "$checkpoints/scaling-$n.bin"
done
