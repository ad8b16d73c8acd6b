#!/usr/bin/env python3
"""Prints the table of docs/validation.md: steady force ratio and tau/sigma of our
validation runs (the archives test_validation writes into the build folder) next to the
LIGGGHTS 3.8 runs in tests/data/liggghts.

usage: validation_table.py BUILD_DIR REPO_ROOT   (needs only the Python standard library)
"""
import csv, glob, io, math, os, statistics, subprocess, sys

build, repo = sys.argv[1], sys.argv[2]
cofsweep = os.path.join(build, "src", "app", "cofsweep")
r = 0.005


def area(d):
    h = r - d / 2
    a = 2 * math.acos(1 - h / r)
    return r * r * (a - math.sin(a))


def liggghts(mu, v, sigma="2000"):
    out = []
    pattern = f"*-v{v}-sigma{sigma}-mu{mu}-*.csv" if sigma != "2000" else f"*-v{v}-sigma2000-mu{mu}*.csv"
    for f in sorted(glob.glob(os.path.join(repo, "tests", "data", "liggghts", pattern))):
        rows = [l.strip().split(",") for l in open(f) if not l.startswith("#")][1:]
        d = [(float(x[2]), float(x[3]), float(x[4])) for x in rows]
        half = d[-1][0] / 2
        sel = [x for x in d if x[0] >= half]
        fs = sum(t * area(dd) for dd, s, t in sel)
        fn = sum(s * math.pi * r * r for dd, s, t in sel)
        out.append((fs / fn, sum(t for _, _, t in sel) / sum(s for _, s, _ in sel)))
    return out


def ours(mu, v, sigma="2000"):
    # ctest runs the test in BUILD/tests; by hand it may have run in BUILD.
    name = f"validation-v{v}-mu{mu}.h5" if sigma == "2000" else f"validation-v{v}-mu{mu}-sigma{sigma}.h5"
    candidates = [os.path.join(build, d, name) for d in ("tests", ".")]
    found = [c for c in candidates if os.path.exists(c)]
    if not found:
        return []
    path = found[0]
    text = subprocess.run([cofsweep, "summary", "--csv", path], capture_output=True, text=True, check=True).stdout
    return [(float(row["force_ratio_steady"]), float(row["tau_over_sigma"])) for row in csv.DictReader(io.StringIO(text))]


def stats(values):
    m = statistics.mean(values)
    return m, (statistics.stdev(values) if len(values) > 1 else float("nan"))


print("| v_ring (m/s) | mu | cofsweep F_s/F_n (seeds) | LIGGGHTS F_s/F_n (seeds) | difference | cofsweep tau/sigma | LIGGGHTS tau/sigma |")
print("|---|---|---|---|---|---|---|")
for v in ("0.1", "0.7"):
    for mu in ("0.1", "0.2", "0.3"):
        a, b = ours(mu, v), liggghts(mu, v)
        if not a or not b:
            continue
        fa, sa = stats([x[0] for x in a])
        fb, sb = stats([x[0] for x in b])
        ta, _ = stats([x[1] for x in a])
        tb, _ = stats([x[1] for x in b])
        print(f"| {v} | {mu} | {fa:.3f} +- {sa:.3f} ({len(a)}) | {fb:.3f} +- {sb:.3f} ({len(b)}) | {100 * (fa - fb) / fb:+.1f} % | {ta:.3f} | {tb:.3f} |")

print()
print("| sigma_pre (kPa) | cofsweep F_s/F_n (seeds) | LIGGGHTS F_s/F_n (seeds) | difference | cofsweep tau/sigma | LIGGGHTS tau/sigma |")
print("|---|---|---|---|---|---|")
for sigma in ("1000", "2000", "4000"):
    a, b = ours("0.2", "0.1", sigma), liggghts("0.2", "0.1", sigma)
    if not a or not b:
        continue
    fa, sa = stats([x[0] for x in a])
    fb, sb = stats([x[0] for x in b])
    ta, _ = stats([x[1] for x in a])
    tb, _ = stats([x[1] for x in b])
    print(f"| {int(sigma) / 1000:g} | {fa:.3f} +- {sa:.3f} ({len(a)}) | {fb:.3f} +- {sb:.3f} ({len(b)}) | {100 * (fa - fb) / fb:+.1f} % | {ta:.3f} | {tb:.3f} |")
