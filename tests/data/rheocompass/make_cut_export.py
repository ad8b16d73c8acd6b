#!/usr/bin/env python3
"""Writes glass-beads-0.5mm-mineral-oil.cut.txt: the measurement of
../glass-beads-0.5mm-mineral-oil.csv laid out as a RheoCompass interval export (UTF-16 LE
with BOM, CRLF, tab-separated blocks, units on their own line), cut to the samples the
yield locus uses: the last 25 of each preshear interval (the steady point is the mean of
the last 20) and the 10 around the largest shear stress of each shear-to-failure interval.
Values and point numbers are unchanged; the export's empty 'Preshear Normal Stress' and
'Gap' cells stand for columns the converted source does not have. Run once by hand:
    python3 tests/data/rheocompass/make_cut_export.py
"""
import csv
import os

here = os.path.dirname(os.path.abspath(__file__))
source = os.path.join(here, "..", "glass-beads-0.5mm-mineral-oil.csv")
with open(source) as f:
    rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
intervals = {}
for r in rows:
    intervals.setdefault(int(r["interval"]), (r["phase"], []))[1].append(r)

lines = ["Project:\tPowderShear | Mineral Oil Actual", "Test:\tMineral Oil 0.5% on 0.5 mm Glass Beads", ""]
for number, (phase, samples) in sorted(intervals.items()):
    if phase == "preshear":
        kept = samples[-25:]
    else:
        peak = max(range(len(samples)), key=lambda i: float(samples[i]["shear_stress_pa"]))
        kept = samples[max(0, peak - 5):peak + 5]
    lines.append(f"Interval and data points:\t{number}\t{len(kept)}")
    lines.append("Interval data:\tPoint No.\tPreshear Normal Stress\tNormal Stress\tShear Stress\tGap")
    lines.append("\t\t[Pa]\t[Pa]\t[Pa]\t[mm]")
    for r in kept:
        lines.append(f"\t{r['point']}\t\t{r['normal_stress_pa']}\t{r['shear_stress_pa']}\t")
    lines.append("")
with open(os.path.join(here, "glass-beads-0.5mm-mineral-oil.cut.txt"), "wb") as f:
    f.write(b"\xff\xfe" + "\r\n".join(lines).encode("utf-16-le"))
