#!/usr/bin/python3
"""The summary of a diagnosis panel (bench/diagnosis_panel.sh): the confusion matrix, the
accuracy by effect size, the false extensions without an effect, and the threshold the
draws without an effect calibrate, with every draw decided again at that threshold.

    /usr/bin/python3 bench/diagnosis_panel_summary.py WORK

WORK holds draws.tsv and each draw's diagnosis.json (draw-<k>/). A draw is right when the
named cause is the truth (`identifiable: false` counts only with the truth ranked first),
the truth's parameters lie in their intervals, and with an effect the held-out error falls
by at least 30 %. The effect size of a draw is sqrt(max(0, chi^2 - dof)) of the base
model's misfit: the shift of its features, in noise units, that remains after refitting mu
alone (the noise's own share taken out), so that an effect mu absorbs has size near zero.
"""
import csv
import json
import math
import os
import sys

work = sys.argv[1]
rows = list(csv.DictReader(open(os.path.join(work, "draws.tsv")), delimiter="\t"))
causes = ["none", "cohesion", "capillary_cohesion", "rolling_resistance", "wall_friction", "polydispersity"]
answers = causes + ["unexplained"]


def load(r):
    path = os.path.join(work, "draw-%s" % r["draw"], "diagnosis.json")
    return json.load(open(path)) if os.path.exists(path) else None


def gain_of(d, cause):
    """Held-out error base / the named candidate's (1 for none)."""
    for c in d["candidates"]:
        if c["cause"] == cause and c["held_out_error_pa"]:
            return d["base"]["held_out_error_pa"] / c["held_out_error_pa"]
    return 1.0


def decide(d, threshold):
    """The choice of docs/diagnosis.md at another threshold: the best-scoring candidate
    whose score beats the base model's by more than the threshold and whose evidence is
    higher; else none (misfit p >= 0.01) or unexplained. One cause: the forward step's
    pairs were fitted only where the run's own threshold chose a cause."""
    base = d["base"]
    fitted = [c for c in d["candidates"] if c["score"] is not None]
    fitted.sort(key=lambda c: -c["score"])
    for c in fitted:
        if c["score"] - base["score"] > threshold and c["log_evidence"] > base["log_evidence"]:
            return c["cause"], fitted[0]["cause"]
    return ("none" if base["misfit"]["p_value"] >= 0.01 else "unexplained"), (fitted[0]["cause"] if fitted else "-")


def right(r, answer, first, d=None):
    if r["truth"] == "none":
        return answer == "none"
    named = answer == r["truth"] or (r["identifiable"] == "false" and first == r["truth"])
    gain = gain_of(d, answer) if d is not None else float(r["gain"])
    return named and r["in_interval"] == "true" and gain >= 1 / 0.7


def report(label, decided):
    print("\n%s\nconfusion (rows: truth; columns: the answer)" % label)
    print("%-20s" % "" + "".join("%7s" % a[:6] for a in answers))
    for t in causes:
        line = "%-20s" % t
        for a in answers:
            line += "%7d" % sum(1 for r, (ans, _) in decided if r["truth"] == t and ans == a)
        print(line)
    for lo in (0, 3, 5):
        sel = [(r, x) for r, x in decided if r["truth"] != "none" and float(r["effect_size"]) >= lo]
        if sel:
            k = sum(right(r, a, f, dd.get(r["draw"])) for r, (a, f) in sel)
            print("with an effect of size >= %d: %d of %d right (%.0f %%)" % (lo, k, len(sel), 100.0 * k / len(sel)))
    nulls = [(r, x) for r, x in decided if r["truth"] == "none"]
    print("without an effect: %d of %d extended wrongly" % (sum(1 for r, (a, _) in nulls if a != "none"), len(nulls)))


print("%d draws in %s" % (len(rows), work))
data = [(r, load(r)) for r in rows]
data = [(r, d) for r, d in data if d is not None]
dd = {r["draw"]: d for r, d in data}
report("as run (threshold %.2f nats)" % (data[0][1]["threshold"] if data else float("nan")),
       [(r, (r["answer"], r["first"])) for r, d in data])
# Who is right, draw by draw, as run.
print("right as run:", " ".join(r["draw"] for r, d in data if right(r, r["answer"], r["first"], d)))
# The threshold the draws without an effect calibrate: each one's decisive gain, the best
# score gain over the base model of a candidate whose evidence is also higher.
gains = []
for r, d in data:
    if r["truth"] != "none":
        continue
    base = d["base"]
    g = [c["score"] - base["score"] for c in d["candidates"]
         if c["score"] is not None and c["log_evidence"] > base["log_evidence"]]
    gains.append(max(g) if g else -math.inf)
gains.sort(reverse=True)
print("\nnull draws' decisive gains (nats; -inf: no candidate fitted or none with a higher evidence):",
      " ".join("%.2f" % g for g in gains))
if gains:
    allowed = len(gains) // 12
    t = max(0.0, gains[allowed]) if len(gains) > allowed else 0.0
    print("smallest threshold extending at most %d of %d null draws: %.2f nats" % (allowed, len(gains), t))
    report("decided again at the calibrated threshold %.2f nats" % t, [(r, decide(d, t)) for r, d in data])
    k = len(causes) - 1
    report("decided again at ln K = %.2f nats (K = %d candidates)" % (math.log(k), k),
           [(r, decide(d, math.log(k))) for r, d in data])
n = sorted(int(r["n_sim"]) for r in rows)
w = sorted(int(r["wall_s"]) for r in rows)
if rows:
    print("\nsimulations per draw: median %d (%d..%d); wall per draw: median %d s, total %.0f min" % (
        n[len(n) // 2], n[0], n[-1], w[len(w) // 2], sum(w) / 60))
for t in causes[1:]:
    sel = [r for r in rows if r["truth"] == t]
    if sel:
        print("  %-20s effect sizes %s" % (t, " ".join(r["effect_size"] for r in sel)))
