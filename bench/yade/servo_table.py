#!/usr/bin/env python3
"""The imposed-pressure table of docs/benchmarks.md from the raw JSON of both codes.

    python3 bench/yade/servo_table.py SWEEP_EXPORT.json YADE_IV1.json [YADE_IV2.json ...]

SWEEP_EXPORT.json: `sweep export --db DB --format json` of bench/yade/servo.toml;
YADE_*.json: `shear.py --iv ... --out` (imposed pressure, with an averaging window).
Prints one Markdown row per code and I_v, then the differences in combined standard
errors, (sweep - Yade) / sqrt(sem_sweep^2 + sem_yade^2).
"""
import json
import math
import sys

COLS = ["phi", "mu", "mu_c", "mu_l", "iv"]


def fmt(e):
    m, s = e["mean"], e["sem"]
    digits = max(0, 1 - int(math.floor(math.log10(s)))) if s > 0 else 4
    return "%.*f ± %.*f" % (digits, m, digits, s)


def main(argv):
    if len(argv) < 3:
        raise SystemExit(__doc__)
    sweep = {}
    for row in json.load(open(argv[1]))["rows"]:
        res = row["result"]
        obs = res["observables"]
        sweep[row["params"]["iv"]] = {
            "est": {c: obs[c] for c in COLS},
            "window": (res["transient_strain"], res["strain"]),
        }
    yade = {}
    for path in argv[2:]:
        y = json.load(open(path))
        if "servo" not in y or "average" not in y:
            raise SystemExit("%s: not an imposed-pressure run of shear.py with --average" % path)
        a = y["average"]
        iv = y["servo"]["p_target"] ** -1
        yade[round(iv, 12)] = {
            "est": {c: a[c] for c in COLS},
            "window": (a["transient_strain"], a["transient_strain"] + a["averaged_strain"]),
        }
    print("| I_v imposed | code | strain averaged (window) | φ | μ | μ_C | μ_L | I_v measured |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    diffs = []
    for iv in sorted(sweep):
        y = yade.get(round(iv, 12))
        for name, r in (("sweep", sweep[iv]), ("Yade", y)):
            if r is None:
                continue
            w0, w1 = r["window"]
            print("| %g | %s | %.1f (%.1f–%.1f) | %s |" % (iv, name, w1 - w0, w0, w1, " | ".join(fmt(r["est"][c]) for c in COLS)))
        if y is not None:
            d = []
            for c in COLS:
                a, b = sweep[iv]["est"][c], y["est"][c]
                d.append("%s %+.1f" % (c, (a["mean"] - b["mean"]) / math.hypot(a["sem"], b["sem"])))
            diffs.append("I_v %g: %s" % (iv, ", ".join(d)))
    print()
    for line in diffs:
        print("- (sweep − Yade)/combined SE, " + line)


if __name__ == "__main__":
    main(sys.argv)
