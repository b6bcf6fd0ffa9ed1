#!/usr/bin/env python3
"""The finite-size table of docs/validation/README.md from `sweep export --format json` files:

    python3 docs/validation/size_table.py EXPORT.json [EXPORT.json ...]

Takes the steady imposed-pressure rows at the materials of campaigns/studies/size.toml
(ϵ = 0.02, k_s/k_n = 0.3, 5 % polydispersity, the cutoff finder, slab walls for plates)
and groups them by cell (Lees–Edwards or plates), μ_m and imposed I_v; groups with a
single N are left out. One line per group and N (plates: with the cell's lx × lz), with the measured I_v, φ and μ and their blocked
standard errors, their deviations from Eq. 15 (n = ½, Eq. 13's φ_m) and Eq. 14 at the
measured I_v, and the change from the group's smallest N in per cent and in combined
standard errors. A last line per cell gives the largest changes.
"""
import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from compare import obs, select  # noqa: E402
from make_table import eq13, eq14  # noqa: E402

MATERIALS = ["roughness=0.02", "ks_over_kn=0.3", "polydispersity=0.05", "neighbours=cutoff", "walls=slab"]


def wanted(r):
    return (
        r["result"]["outcome"] == "steady"
        and r["params"].get("iv") is not None
        and r["params"].get("wall_thickness") in (None, 4.0)
    )


def main(paths):
    rows, seen = [], set()
    for path in paths:
        for r in select(json.load(open(path))["rows"], MATERIALS):
            if wanted(r) and (r["point_key"], r["replica"]) not in seen:
                seen.add((r["point_key"], r["replica"]))
                rows.append(r)
    groups = {}
    for r in rows:
        p = r["params"]
        cell = "Lees–Edwards" if p.get("boundary") == "lees_edwards" else "plates"
        groups.setdefault((cell, p["mu_m"], p["iv"]), []).append(r)
    print("| cell | μ_m | I_v | N (cell) | I_v measured | φ (vs Eq. 15) | μ (vs Eq. 14) | Δφ from smallest N | Δμ from smallest N |")
    print("|---|---|---|---|---|---|---|---|---|")
    worst = {}
    for (cell, mu_m, iv), rs in sorted(groups.items(), key=lambda kv: (kv[0][0] != "Lees–Edwards", kv[0][1], kv[0][2])):
        if len({r["params"]["n"] for r in rs}) < 2:
            continue
        rs.sort(key=lambda r: r["params"]["n"])
        pm = eq13(mu_m)
        base = rs[0]
        for r in rs:
            p = r["params"]
            ivm, phi, mu = obs(r, "iv")[0], obs(r, "phi"), obs(r, "mu")
            dphi = phi[0] / (pm / (1 + math.sqrt(ivm))) - 1
            dmu = mu[0] / eq14(ivm, pm) - 1
            size = f"{p['n']}" if cell == "Lees–Edwards" else f"{p['n']} ({p['lx']:g}a × {p['lz']:g}a)"
            cells = [cell, f"{mu_m:g}", f"{iv:g}", size, f"{ivm:.3g}",
                     f"{phi[0]:.4f} ± {phi[1]:.4f} ({dphi:+.1%})", f"{mu[0]:.3f} ± {mu[1]:.3f} ({dmu:+.1%})"]
            if r is base:
                cells += ["—", "—"]
            else:
                for k, col in (("phi", 7), ("mu", 8)):
                    (a, sa), (b, sb) = obs(base, k), obs(r, k)
                    rel, z = b / a - 1, (b - a) / math.hypot(sa, sb)
                    cells.append(f"{rel:+.1%} ({z:+.1f} SE)")
                    w = worst.setdefault(cell, {}).get(k, (0.0, 0.0))
                    worst[cell][k] = (max(w[0], abs(rel)), max(w[1], abs(z)))
            print("| " + " | ".join(cells) + " |")
    print()
    for cell, w in worst.items():
        print(f"{cell}: largest |Δφ| {w['phi'][0]:.1%} ({w['phi'][1]:.1f} SE), "
              f"largest |Δμ| {w['mu'][0]:.1%} ({w['mu'][1]:.1f} SE)")


if __name__ == "__main__":
    main(sys.argv[1:])
