#!/bin/bash
# Code to code: cofsweep fit recovers the friction of LIGGGHTS 3.8 runs of the reference
# cell (tests/data/liggghts/ref-v0.1-sigma2000-mu*.csv, mu 0.1 .. 0.4 at 2 kPa). The
# LIGGGHTS files carry tau on the overlap area of the rings, A(delta); an instrument (and
# the fit's measured side, docs/fit.md) gives tau on a constant area, so each file is put
# back to tau = F_s / A(0) first (sigma is already F_n / A(0)): the measured steady
# tau/sigma is then LIGGGHTS' F_s/F_n, what the fit compares with ours.
#   bash bench/fit_liggghts.sh [MU...]      (default 0.1 0.2 0.3 0.4; ~5-10 min each on 2 cores)
# Prints one line per fit: truth, estimate, interval, simulations, wall time.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=${COFSWEEP:-$root/build/src/app/cofsweep}
work=${WORK:-$(mktemp -d /tmp/fit-liggghts.XXXXXX)}
if ((EUID == 0)); then export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1; fi
mus=("$@")
((${#mus[@]})) || mus=(0.1 0.2 0.3 0.4)
python=/usr/bin/python3
for mu in "${mus[@]}"; do
    src=$root/tests/data/liggghts/ref-v0.1-sigma2000-mu$mu.csv
    [[ -f $src ]] || src=$root/tests/data/liggghts/ref-v0.1-sigma2000-mu$mu-seed2.csv
    csv=$work/liggghts-mu$mu.csv
    "$python" - "$src" "$csv" <<'PY'
import math, sys
src, out = sys.argv[1], sys.argv[2]
r = 0.005  # the reference cell's radius (its metadata: cell_diameter_m 0.01)
def area(d):
    h = r - d / 2
    a = 2 * math.acos(1 - h / r)
    return r * r * (a - math.sin(a))
with open(src) as f, open(out, "w") as o:
    header = None
    for line in f:
        if line.startswith("#"):
            o.write(line)
            continue
        if header is None:
            header = line.strip().split(",")
            o.write("# converted: tau put back from the overlap area A(delta) to the constant area pi r^2 (bench/fit_liggghts.sh)\n")
            o.write(line)
            continue
        v = line.strip().split(",")
        row = dict(zip(header, v))
        d = float(row["displacement_m"])
        row["shear_stress_pa"] = "%.3f" % (float(row["shear_stress_pa"]) * area(d) / (math.pi * r * r))
        o.write(",".join(row[h] for h in header) + "\n")
PY
    t0=$SECONDS
    out=$(mpirun -n 3 --oversubscribe "$bin" fit --measured "$csv" --config "$root/configs/liggghts-reference.toml" \
          -o "$work/fit-mu$mu.h5" --force -q | tail -1)
    echo "LIGGGHTS mu $mu: $out, $((SECONDS - t0)) s"
done
echo "archives in $work"
