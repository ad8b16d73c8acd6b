#!/usr/bin/env python3
"""Converts a LIGGGHTS reference output (shear_TAG.dat of bench/liggghts/run.sh:
time, Fx on top ring + lid, Fz on the lid, Fx on the bottom ring) into the cofsweep-measured
CSV format, the way the reference files of this folder are written:
time from the first sample, displacement = v_ring * time, sigma = |Fz| / (pi r^2),
tau = |Fx| / A_cell(displacement) with the circle-overlap area.

usage: convert_liggghts_output.py shear_TAG.dat MU VRING SEED [SIGMA_PA KP] > out.csv
(SIGMA_PA and KP: the run's -var sig and -var kp, when not the defaults 2000 and 5)
"""
import math
import sys

path, mu, vring, seed = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
sigma = float(sys.argv[5]) if len(sys.argv) > 5 else 2000.0
kp = float(sys.argv[6]) if len(sys.argv) > 6 else 5.0
extra = "" if len(sys.argv) <= 5 else f" -var sig {sigma:g} -var kp {kp:g}"
r = 0.005
rows = [list(map(float, l.split())) for l in open(path) if l.strip() and not l.startswith("#")]
t0 = rows[0][0]


def area(d):
    h = r - d / 2
    a = 2 * math.acos(1 - h / r)
    return r * r * (a - math.sin(a))


print("# cofsweep-measured: 1")
print(f"# name: reference cell, mu {mu:g}, v_ring {vring:g} m/s, sigma {sigma / 1000:g} kPa, insert/pack seed {seed}")
print("# source: synthetic, LIGGGHTS 3.8 (Debian package liggghts) simulation of the small reference cell, "
      f"run here with bench/liggghts/run.sh -var mu {mu:g} -var vring {vring:g} -var seed {seed}{extra}")
for line in ("particle_diameter_m: 0.0005", "particle_density_kg_m3: 2500", "youngs_modulus_pa: 5e6",
             "poisson_ratio: 0.45", "restitution: 0.9", "cell_diameter_m: 0.01", "ring_height_m: 0.0025",
             "flange_width_m: 0.002", f"shear_velocity_m_s: {vring:g}"):
    print("# " + line)
print("test,time_s,displacement_m,normal_stress_pa,shear_stress_pa")
for t, fx, fz, _ in rows:
    time = t - t0
    d = vring * time
    print(f"1,{time:.6f},{d:.7f},{abs(fz) / (math.pi * r * r):.2f},{abs(fx) / area(d):.2f}")
