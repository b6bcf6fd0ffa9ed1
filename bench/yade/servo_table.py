#!/usr/bin/env python3
"""The imposed-pressure table of docs/benchmarks.md from the raw JSON of both codes.

    python3 bench/yade/servo_table.py SWEEP_EXPORT.json YADE_IV1.json [YADE_IV2.json ...]

SWEEP_EXPORT.json: `sweep export --db DB --format json` of bench/yade/servo.toml;
YADE_*.json: `shear.py --iv ... --out` (imposed pressure, with an averaging window).
Prints one Markdown row per run (sweep's replicas, Yade's seeds), then per code and
I_v the mean over the runs (standard error: `mean_of`), then the differences of those means in combined standard errors,
(sweep - Yade) / sqrt(sem_sweep^2 + sem_yade^2), and for each Yade run the drift
of its averaging window: phi and mu over its first and second halves (sweep's
runs end `steady` by its own test, docs/model.md).
"""
import json
import math
import sys

COLS = ["phi", "mu", "mu_c", "mu_l", "iv"]


def fmt(e):
    m, s = e["mean"], e["sem"]
    digits = max(0, 1 - int(math.floor(math.log10(s)))) if s > 0 else 4
    return "%.*f ± %.*f" % (digits, m, digits, s)


def mean_of(es):
    """Mean over independent runs; its standard error is the larger of the blocked
    errors propagated, sqrt(sum sem_i^2)/n, and the scatter between the runs,
    sd/sqrt(n) (n >= 2; with 2 or 3 runs a rough estimate)."""
    n = len(es)
    m = sum(e["mean"] for e in es) / n
    sem = math.sqrt(sum(e["sem"] ** 2 for e in es)) / n
    if n >= 2:
        sd = math.sqrt(sum((e["mean"] - m) ** 2 for e in es) / (n - 1))
        sem = max(sem, sd / math.sqrt(n))
    return {"mean": m, "sem": sem}


def main(argv):
    if len(argv) < 3:
        raise SystemExit(__doc__)
    runs = {}  # (iv, code) -> list of runs
    for row in json.load(open(argv[1]))["rows"]:
        res = row["result"]
        obs = res["observables"]
        runs.setdefault((round(row["params"]["iv"], 12), "sweep"), []).append({
            "run": "replica %d" % row.get("replica", 0),
            "est": {c: obs[c] for c in COLS},
            "window": (res["transient_strain"], res["strain"]),
        })
    halves = []
    for path in argv[2:]:
        y = json.load(open(path))
        if "servo" not in y or "average" not in y:
            raise SystemExit("%s: not an imposed-pressure run of shear.py with --average" % path)
        a = y["average"]
        runs.setdefault((round(1.0 / y["servo"]["p_target"], 12), "Yade"), []).append({
            "run": "seed %d" % y.get("seed", 1),
            "est": {c: a[c] for c in COLS},
            "window": (a["transient_strain"], a["transient_strain"] + a["averaged_strain"]),
        })
        (f1, m1), (f2, m2) = window_halves(y)
        halves.append((1.0 / y["servo"]["p_target"], y.get("seed", 1),
                       "| I_v %g, seed %d | %.4f / %.4f | %.3f / %.3f |" % (1.0 / y["servo"]["p_target"], y.get("seed", 1), f1, f2, m1, m2)))
    print("| I_v imposed | code, run | strain averaged (window) | φ | μ | μ_C | μ_L | I_v measured |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    diffs = []
    for iv in sorted({k[0] for k in runs}):
        means = {}
        for code in ("sweep", "Yade"):
            rs = sorted(runs.get((iv, code), []), key=lambda r: r["run"])
            for r in rs:
                w0, w1 = r["window"]
                print("| %g | %s, %s | %.1f (%.1f–%.1f) | %s |" % (iv, code, r["run"], w1 - w0, w0, w1, " | ".join(fmt(r["est"][c]) for c in COLS)))
            if rs:
                n = len(rs)
                means[code] = {c: mean_of([r["est"][c] for r in rs]) for c in COLS}
                print("| %g | **%s, mean of %d** | %.1f | %s |" % (iv, code, n, sum(r["window"][1] - r["window"][0] for r in rs),
                                                              " | ".join("**%s**" % fmt(means[code][c]) for c in COLS)))
        if len(means) == 2:
            d = []
            for c in COLS:
                a, b = means["sweep"][c], means["Yade"][c]
                d.append("%s %+.1f" % (c, (a["mean"] - b["mean"]) / math.hypot(a["sem"], b["sem"])))
            diffs.append("I_v %g: %s" % (iv, ", ".join(d)))
    print()
    for line in diffs:
        print("- (sweep − Yade)/combined SE, " + line)
    if halves:
        print()
        print("| Yade run | φ, 1st / 2nd half of the window | μ, 1st / 2nd half |")
        print("| --- | --- | --- |")
        for _, _, line in sorted(halves):
            print(line)


def window_halves(y):
    """phi and mu (sum tau / sum P) over the two halves of a Yade run's window."""
    cols = y["series_columns"]
    g, phi, tau, p = (cols.index(c) for c in ("strain", "phi", "tau", "P"))
    win = [x for x in y["series"] if x[g] > y["average"]["transient_strain"]]
    h = len(win) // 2
    out = []
    for part in (win[:h], win[h:]):
        out.append((sum(x[phi] for x in part) / len(part), sum(x[tau] for x in part) / sum(x[p] for x in part)))
    return out


if __name__ == "__main__":
    main(sys.argv)
