#!/usr/bin/python3
"""The table and the figure of docs/sensitivity.md from a sensitivity archive
(bench/sensitivity/affordable.toml or configs/sensitivity.toml, run by cofsweep run).

usage: report.py ARCHIVE [--svg FIG.svg]   (needs h5py: Debian's /usr/bin/python3 with python3-h5py)

Cases are grouped by cell diameter (in particle diameters), Y, e, nu and rho; the base is the
group of case 000000 (the first [[sweep.case]]). Per group: the steady F_s/F_n and the steady
tau/sigma (both over the second half of the shear), mean +- the single-run standard deviation
over the seeds; the difference from the base with two standard errors of the difference,
2 sqrt(s_v^2/n_v + s_b^2/n_b); how many seeds passed the steady check; the within-run
fluctuation of the per-sample F_s/F_n over the steady half (the smoothness of the signal,
the mean over the seeds of each run's standard deviation); particles and the wall time per
case. Failed cases are listed and left out.
"""
import math
import statistics
import sys

import h5py

KEYS = [  # attribute, label, format
    ("cell_dp", "cell", "{:g} d_p"),
    ("particles.youngs_modulus_pa", "Y", "{:g} Pa"),
    ("contact.restitution", "e", "{:g}"),
    ("particles.poisson_ratio", "nu", "{:g}"),
    ("particles.density_kg_m3", "rho", "{:g} kg/m^3"),
]


def text(v):
    return v.decode() if isinstance(v, bytes) else str(v)


def read(path):
    groups, failed, order, base = {}, [], [], None
    with h5py.File(path, "r") as f:
        wall = {text(r["case_id"]): float(r["wall_s"]) for r in f["cases"][:]}
        for cid in sorted(f["case"].keys()):
            g = f["case"][cid]
            a = g.attrs
            p = {
                "cell_dp": round(float(a["cell.diameter_m"]) / float(a["particles.diameter_m"]), 6),
                **{k: float(a[k]) for k, _, _ in KEYS[1:]},
            }
            key = tuple(p[k] for k, _, _ in KEYS)
            if base is None:
                base = key
            if text(a.get("status", "")) != "done":
                failed.append((cid, key, text(a.get("message", ""))))
                continue
            n = len(g["displacement_m"])
            d = g["displacement_m"][:]
            fs, fn = g["shear_force_n"][:], g["normal_force_n"][:]
            half = d[-1] / 2
            ratios = [fs[i] / fn[i] for i in range(n) if d[i] >= half and fn[i] > 0]
            run = {
                "fsfn": float(a["force_ratio_steady"]),
                "ts": float(a["tau_steady_pa"]) / float(a["sigma_steady_pa"]),
                "steady": int(a["steady"]),
                "drift": float(a["force_ratio_drift"]),
                "fluct": statistics.stdev(ratios),
                "particles": int(a["n_particles"]),
                "seed": int(a["fill.seed"]),
                "wall": wall.get(cid, float("nan")),
            }
            if key not in groups:
                groups[key] = []
                order.append(key)
            groups[key].append(run)
    return order, groups, failed, base, wall


def mean_sd(values):
    m = statistics.mean(values)
    return m, (statistics.stdev(values) if len(values) > 1 else float("nan"))


def label(key, base):
    if key == base:
        return "base"
    parts = []
    for (k, name, fmt), v, b in zip(KEYS, key, base):
        if v != b:
            if k in ("particles.youngs_modulus_pa", "particles.density_kg_m3"):
                parts.append(f"{name} x{v / b:g}")
            else:
                parts.append(f"{name} {fmt.format(v)}")
    return ", ".join(parts)


def summarise(order, groups, base):
    rows = []
    b = groups[base]
    for key in order:
        runs = groups[key]
        row = {"key": key, "label": label(key, base), "n": len(runs)}
        for q in ("fsfn", "ts"):
            m, s = mean_sd([r[q] for r in runs])
            mb, sb = mean_sd([r[q] for r in b])
            row[q] = (m, s)
            row[q + "_diff"] = m - mb
            row[q + "_2se"] = 2 * math.sqrt(s * s / len(runs) + sb * sb / len(b)) if len(runs) > 1 and len(b) > 1 else float("nan")
        row["steady"] = sum(r["steady"] for r in runs)
        row["drift"] = [r["drift"] for r in runs]
        row["fluct"] = statistics.mean(r["fluct"] for r in runs)
        row["particles"] = runs[0]["particles"]
        row["wall"] = statistics.mean(r["wall"] for r in runs)
        rows.append(row)
    return rows


def size_rows(rows, base):
    """The groups that differ from the base in the cell size only, by size."""
    return sorted((r for r in rows if all(v == b for v, b in zip(r["key"][1:], base[1:]))), key=lambda r: r["key"][0])


def wall_fit(rows, q):
    """Least squares of the group means on 1/D: ratio = a + b d_p/D (a wall share that falls as
    perimeter over area); a is the ratio of a cell without walls. None with fewer than 3 sizes."""
    if len(rows) < 3:
        return None
    x = [1 / r["key"][0] for r in rows]
    y = [r[q][0] for r in rows]
    mx, my = statistics.mean(x), statistics.mean(y)
    b = sum((xi - mx) * (yi - my) for xi, yi in zip(x, y)) / sum((xi - mx) ** 2 for xi in x)
    a = my - b * mx
    res = math.sqrt(sum((yi - a - b * xi) ** 2 for xi, yi in zip(x, y)) / (len(x) - 2)) if len(x) > 2 else float("nan")
    return a, b, res


def print_table(rows):
    print("| variant | seeds | particles | F_s/F_n | diff (2 SE) | tau/sigma | diff (2 SE) | steady | drift (%) | fluctuation | wall s/case |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        cells = [r["label"], str(r["n"]), str(r["particles"])]
        for q in ("fsfn", "ts"):
            m, s = r[q]
            cells.append(f"{m:.3f} +- {s:.3f}")
            cells.append("" if r["label"] == "base" else f"{r[q + '_diff']:+.3f} ({r[q + '_2se']:.3f})")
        cells += [f"{r['steady']}/{r['n']}", " ".join(f"{100 * d:+.0f}" for d in r["drift"]), f"{r['fluct']:.3f}", f"{r['wall']:.0f}"]
        print("| " + " | ".join(cells) + " |")


# ---- the figure: hand-written SVG in the style of cofsweep plot (560 x 380 panels) ----
COLORS = {"fsfn": "#222222", "ts": "#b15928", "fluct": "#6a3d9a"}
NAMES = {"fsfn": "F_s/F_n", "ts": "tau/sigma (area-corrected)", "fluct": "within-run sd of F_s/F_n"}


def nice_ticks(lo, hi, n=5):
    span = (hi - lo) or 1.0
    step = 10 ** math.floor(math.log10(span / n))
    for m in (1, 2, 2.5, 5, 10):
        if span / (m * step) <= n:
            step *= m
            break
    t = math.ceil(lo / step) * step
    out = []
    while t <= hi + 1e-12:
        out.append(round(t, 10))
        t += step
    return out


def panel(ox, oy, title, note, x_label, y_label, xs, series, categories=None, band=None, curves=()):
    """series: list of (quantity, [(x, mean, sd)]); categories: tick labels at x = 0, 1, ..."""
    series = [(q, [(x, m, s if s == s else 0.0) for x, m, s in pts]) for q, pts in series]  # one seed: no bar
    W, H, L, R, T, B = 560, 380, 70, 20, 56, 52
    pw, ph = W - L - R, H - T - B
    ys = [m + s for _, pts in series for _, m, s in pts] + [m - s for _, pts in series for _, m, s in pts]
    if band:
        ys += [band[0] - band[1], band[0] + band[1]]
    ylo, yhi = min(ys), max(ys)
    pad = 0.08 * (yhi - ylo or 1)
    ylo, yhi = ylo - pad, yhi + pad
    xlo, xhi = min(xs), max(xs)
    xpad = 0.06 * (xhi - xlo or 1) if categories is None else 0.5
    xlo, xhi = xlo - xpad, xhi + xpad
    X = lambda x: ox + L + (x - xlo) / (xhi - xlo) * pw
    Y = lambda y: oy + T + (yhi - y) / (yhi - ylo) * ph
    o = ["<g class='panel'>"]
    o.append(f"<text class='title' x='{ox + W / 2:g}' y='{oy + 20}' text-anchor='middle' font-size='15' font-weight='bold'>{title}</text>")
    if note:
        o.append(f"<text class='note' x='{ox + W / 2:g}' y='{oy + 36}' text-anchor='middle' font-size='11' fill='#444'>{note}</text>")
    o.append(f"<rect class='plot-area' x='{ox + L}' y='{oy + T}' width='{pw}' height='{ph}' fill='none' stroke='#444'/>")
    for t in nice_ticks(ylo, yhi):
        o.append(f"<line x1='{ox + L}' y1='{Y(t):.3f}' x2='{ox + L + pw}' y2='{Y(t):.3f}' stroke='#ddd'/>")
        o.append(f"<text class='y-tick' x='{ox + L - 6}' y='{Y(t) + 4:.3f}' text-anchor='end' font-size='11'>{t:g}</text>")
    if categories is None:
        for t in nice_ticks(min(xs), max(xs)):
            o.append(f"<line x1='{X(t):.3f}' y1='{oy + T}' x2='{X(t):.3f}' y2='{oy + T + ph}' stroke='#ddd'/>")
            o.append(f"<text class='x-tick' x='{X(t):.3f}' y='{oy + T + ph + 16}' text-anchor='middle' font-size='11'>{t:g}</text>")
    else:
        for i, c in enumerate(categories):
            o.append(f"<line x1='{X(i):.3f}' y1='{oy + T}' x2='{X(i):.3f}' y2='{oy + T + ph}' stroke='#ddd'/>")
            o.append(f"<text class='x-tick' x='{X(i):.3f}' y='{oy + T + ph + 16}' text-anchor='middle' font-size='10'>{c}</text>")
    o.append(f"<text class='x-label' x='{ox + L + pw / 2:g}' y='{oy + H - 8}' text-anchor='middle' font-size='12'>{x_label}</text>")
    o.append(f"<text class='y-label' transform='translate({ox + 16},{oy + T + ph / 2:g}) rotate(-90)' text-anchor='middle' font-size='12'>{y_label}</text>")
    if band:
        for q, m, s in band[2]:
            c = COLORS[q]
            o.append(f"<rect class='base-band' x='{ox + L}' y='{Y(m + s):.3f}' width='{pw}' height='{Y(m - s) - Y(m + s):.3f}' fill='{c}' fill-opacity='0.08'/>")
            o.append(f"<line class='base-mean' x1='{ox + L}' y1='{Y(m):.3f}' x2='{ox + L + pw}' y2='{Y(m):.3f}' stroke='{c}' stroke-dasharray='4 3' stroke-opacity='0.6'/>")
    for q, pts in curves:
        path = " ".join(f"{X(x):.3f},{Y(y):.3f}" for x, y in pts)
        o.append(f"<polyline class='fit' points='{path}' fill='none' stroke='{COLORS[q]}' stroke-dasharray='5 4' stroke-opacity='0.7'/>")
    for k, (q, pts) in enumerate(series):
        c = COLORS[q]
        shift = (k - (len(series) - 1) / 2) * (0.12 if categories is not None else 0.012 * (xhi - xlo))
        o.append(f"<g class='series' data-series='{NAMES[q]}'>")
        if categories is None and len(pts) > 1:
            path = " ".join(f"{X(x + shift):.3f},{Y(m):.3f}" for x, m, _ in pts)
            o.append(f"<polyline points='{path}' fill='none' stroke='{c}' stroke-width='1.5'/>")
        for x, m, s in pts:
            xx = X(x + shift)
            if s == s and s > 0:
                o.append(f"<line class='error-bar' x1='{xx:.3f}' y1='{Y(m - s):.3f}' x2='{xx:.3f}' y2='{Y(m + s):.3f}' stroke='{c}' stroke-width='1.2'/>")
                for y in (m - s, m + s):
                    o.append(f"<line x1='{xx - 4:.3f}' y1='{Y(y):.3f}' x2='{xx + 4:.3f}' y2='{Y(y):.3f}' stroke='{c}' stroke-width='1.2'/>")
            o.append(f"<circle cx='{xx:.3f}' cy='{Y(m):.3f}' r='3.5' fill='{c}'/>")
        o.append("</g>")
    o.append("</g>")
    return o


def figure(rows, base):
    sizes = size_rows(rows, base)
    oat = [r for r in rows if r["key"][0] == base[0]]
    oat = [r for r in oat if r["label"] == "base"] + [r for r in oat if r["label"] != "base"]
    quantities = ("fsfn", "ts")
    out = []
    xs = [r["key"][0] for r in sizes]
    fits = [(q, wall_fit(sizes, q)) for q in quantities]
    curves = [(q, [(x, f[0] + f[1] / x) for x in range(int(min(xs)), int(max(xs)) + 1)]) for q, f in fits if f]
    out += panel(0, 0, "steady ratios vs cell size", "mean +- seed sd; dashed: a + b d_p/D; 3 mm of shear at every size",
                 "cell diameter D (particle diameters)", "steady ratio",
                 xs, [(q, [(r["key"][0], *r[q]) for r in sizes]) for q in quantities], curves=curves)
    out += panel(560, 0, "signal smoothness vs cell size", "per-sample F_s/F_n over the steady half: sd within a run, seed mean",
                 "cell diameter (particle diameters)", "within-run sd of F_s/F_n",
                 xs, [("fluct", [(r["key"][0], r["fluct"], 0.0) for r in sizes])])
    cats = [r["label"].replace(" kg/m^3", "") for r in oat]
    b = next(r for r in oat if r["label"] == "base")
    for k, q in enumerate(quantities):
        out += panel(560 * k, 380, f"{NAMES[q].split(' (')[0]}: one at a time around the base ({base[0]:g} d_p)",
                     "mean +- seed sd; dashed: the base's mean, band: its seed sd", "variant", f"steady {NAMES[q]}",
                     list(range(len(oat))), [(q, [(i, *r[q]) for i, r in enumerate(oat)])], categories=cats,
                     band=(b[q][0], 0, [(q, *b[q])]))
    # legend below the panels
    ly = 380 * 2 + 18
    out.append("<g class='legend'>")
    x = 70
    for q in ("fsfn", "ts", "fluct"):
        out.append(f"<circle cx='{x}' cy='{ly}' r='4' fill='{COLORS[q]}'/>")
        out.append(f"<text x='{x + 10}' y='{ly + 4}' font-size='12'>{NAMES[q]}</text>")
        x += 60 + 7 * len(NAMES[q])
    out.append("</g>")
    W, H = 1120, 380 * 2 + 36
    head = [f"<svg xmlns='http://www.w3.org/2000/svg' width='{W}' height='{H}' viewBox='0 0 {W} {H}' font-family='Helvetica, Arial, sans-serif'>",
            "<rect width='100%' height='100%' fill='white'/>"]
    return "\n".join(head + out + ["</svg>"]) + "\n"


def main(argv):
    if len(argv) < 2 or argv[1] in ("-h", "--help"):
        print(__doc__)
        return 0 if len(argv) > 1 else 2
    path, svg = argv[1], None
    if "--svg" in argv:
        svg = argv[argv.index("--svg") + 1]
    order, groups, failed, base, wall = read(path)
    if base not in groups:
        print(f"{path}: the base (case 000000) has no done seed")
        return 1
    rows = summarise(order, groups, base)
    print_table(rows)
    print()
    print("base: " + ", ".join(f"{name} {fmt.format(v)}" for (k, name, fmt), v in zip(KEYS, base)))
    same_cell = [groups[k] for k in order if k[0] == base[0]]
    for q in ("fsfn", "ts"):
        dof = sum(len(g) - 1 for g in same_cell)
        if dof > 0:
            sp = math.sqrt(sum(sum((r[q] - statistics.mean(x[q] for x in g)) ** 2 for r in g) for g in same_cell) / dof)
            n = len(groups[base])
            print(f"{NAMES[q]}: single-run sd pooled over the {len(same_cell)} groups of the {base[0]:g} d_p cell {sp:.4f} "
                  f"({dof} degrees of freedom); two standard errors of a difference of two {n}-seed means {2 * sp * math.sqrt(2 / n):.3f}")
    for q in ("fsfn", "ts"):
        f = wall_fit(size_rows(rows, base), q)
        if f:
            print(f"{NAMES[q]} over the cell sizes: {f[0]:.3f} + {f[1]:.2f} d_p/D (residual sd {f[2]:.3f})")
    print(f"total wall time of the cases: {sum(wall.values()):.0f} s ({len(wall)} cases)")
    for cid, key, msg in failed:
        print(f"failed: case {cid} ({label(key, base)}): {msg}")
    if svg:
        with open(svg, "w") as o:
            o.write(figure(rows, base))
        print(f"written {svg}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
