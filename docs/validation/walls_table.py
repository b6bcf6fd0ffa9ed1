#!/usr/bin/env python3
"""The walls table of docs/validation/README.md from `sweep export --format json` files:

    python3 docs/validation/walls_table.py EXPORT.json [EXPORT.json ...]

One row per steady imposed-pressure plate run: walls and their thickness, μ_m, I_v
imposed and measured, the gap H, the bulk shear rate over the nominal one (the
`shear_rate_ratio` observable), the local rate in each third of the open gap (least-squares
slope of v_x(y) over the third, 0.5a trimmed at each end, over the nominal rate 2V/(H − 2e)
with V the plate speed and e the walls' exclusion), the mean φ of each third, and the
layering index of compare.py.
"""
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from compare import EXCLUSION, layering  # noqa: E402


def slope(xs, vs):
    n = len(xs)
    mx, mv = sum(xs) / n, sum(vs) / n
    return sum((x - mx) * (v - mv) for x, v in zip(xs, vs)) / sum((x - mx) ** 2 for x in xs)


def thirds(r):
    """(rate per third over nominal, φ per third) of a plate row's profiles."""
    p = r["result"]["profiles"]
    y, vx, phi = p["y"], p["vx"]["mean"], p["phi"]["mean"]
    h = y[-1] + 0.5 * (y[1] - y[0])
    e = EXCLUSION[r["params"].get("walls") or "slab"]
    t = (h - 2 * e) / 3
    rates, phis = [], []
    for i in range(3):
        lo, hi = e + i * t, e + (i + 1) * t
        ks = [k for k in range(len(y)) if lo + 0.5 <= y[k] <= hi - 0.5]
        # γ̇ = 1 in the internal units: the nominal rate of the open gap is 1.
        rates.append(slope([y[k] for k in ks], [vx[k] for k in ks]))
        inside = [phi[k] for k in range(len(y)) if lo <= y[k] <= hi]
        phis.append(sum(inside) / len(inside))
    return h, rates, phis


def main(paths):
    rows = [r for p in paths for r in json.load(open(p))["rows"]]
    rows = [
        r
        for r in rows
        if r["result"]["outcome"] == "steady"
        and r["params"].get("iv") is not None
        and r["params"].get("boundary") != "lees_edwards"
        and r["result"].get("profiles")
    ]
    rows.sort(key=lambda r: (r["params"].get("walls") or "slab", r["params"].get("wall_thickness") or 4.0,
                             r["params"]["iv"], r["params"]["mu_m"]))
    print("| walls (thickness) | μ_m | I_v imposed | I_v measured | H (a) | γ̇_bulk/γ̇ | rate by third | φ by third | layering |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        p, o = r["params"], r["result"]["observables"]
        h, rates, phis = thirds(r)
        kind = p.get("walls") or "slab"
        thick = f" ({p.get('wall_thickness') or 4.0:g}a)" if kind == "slab" else ""
        ratio = o["shear_rate_ratio"]
        lay = layering(r)
        print(
            f"| {kind}{thick} | {p['mu_m']:g} | {p['iv']:g} | {o['iv']['mean']:.3g} | {h:.1f} | "
            f"{ratio['mean']:.3f} ± {ratio['sem']:.3f} | {' / '.join(f'{x:.2f}' for x in rates)} | "
            f"{' / '.join(f'{x:.3f}' for x in phis)} | {'–' if lay is None else f'{100 * lay:.1f} %'} |"
        )


if __name__ == "__main__":
    main(sys.argv[1:])
