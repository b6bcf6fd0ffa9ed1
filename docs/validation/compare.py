#!/usr/bin/env python3
"""One table with two campaigns' points side by side (docs/validation/README.md):

    python3 docs/validation/compare.py OLD.json NEW.json [--old-label v3] [--new-label v9]
        [--old-where KEY=VALUE ...] [--new-where KEY=VALUE ...]

Both files are `sweep export --format json` (they may be the same file, split by
`--old-where` / `--new-where` on parameters, e.g. `roughness=0.04`, `neighbours=delaunay`;
an absent parameter takes its default: cutoff, slab, plates, and for `rolling` eq8 before
model version 10 and exact from it). Imposed-pressure rows are matched on
(μ_m, imposed I_v), imposed-φ rows (Fig. 1) on (φ, ϵ, E/(ηγ̇)). Each side gives the
measured I_v, φ and its deviation from Eq. 15 (n = ½, Eq. 13's φ_m) at that I_v, μ and
its deviation from Eq. 14 (corrected) at that I_v, and, where the row has them, the bulk
shear rate over the nominal one and the layering index of φ(y) beyond 3a from the walls'
exclusion (the report's points table computes the same index, `Profiles::layering`;
for Lees–Edwards rows, over every bin).
A last table gives the rms of the deviations over the points both campaigns have.
"""
import argparse
import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from make_table import eq13, eq14  # noqa: E402

# Walls' exclusion (a): `walls::SLAB_EXCLUSION` for slab walls, `prepare::PLATE_EXCLUSION`
# for lattice plates (docs/model.md §7).
EXCLUSION = {"slab": 0.35, "lattice": 1.0}
FROM_WALL = 3.0
MIN_BINS = 8


# What an absent (None) parameter means, for --old-where / --new-where. `rolling`'s
# default changed at model version 10 (Eq. 8 as printed before, the exact couple since).
DEFAULTS = {"neighbours": "cutoff", "walls": "slab", "boundary": "plates", "twisting": "eq9",
            "stick_lubrication": "on"}


def default(r, k):
    if k == "rolling":
        return "exact" if int(r["result"].get("model_version", "0")) >= 10 else "eq8"
    return DEFAULTS.get(k)


def select(rows, conds):
    """The rows whose parameters match every KEY=VALUE of `conds` (numbers compared as numbers)."""
    def ok(r, k, v):
        have = r["params"].get(k)
        have = default(r, k) if have is None else have
        try:
            return have is not None and abs(float(have) - float(v)) <= 1e-12 * max(1.0, abs(float(v)))
        except (TypeError, ValueError):
            return str(have) == v
    pairs = [c.split("=", 1) for c in conds]
    return [r for r in rows if all(ok(r, k, v) for k, v in pairs)]


def obs(r, k):
    o = r["result"]["observables"].get(k)
    return None if o is None else (o["mean"], o["sem"])


def layering(r):
    """√max(rms² − noise², 0) of φ(y)/φ̄ over the bins beyond e + 3a from both faces."""
    p = r["result"].get("profiles")
    if not p:
        return None
    # Lees–Edwards has no walls: every bin is used, which gives the index's floor in a
    # homogeneous cell (finite sampling of one packing, beyond the blocked noise).
    le = r["params"].get("boundary") == "lees_edwards"
    e = -FROM_WALL if le else EXCLUSION[r["params"].get("walls") or "slab"]
    y = p["y"]
    if len(y) < 2:
        return None
    gap = y[-1] + 0.5 * (y[1] - y[0])
    used = [
        (m, s)
        for yk, m, s in zip(y, p["phi"]["mean"], p["phi"]["sem"])
        if e + FROM_WALL <= yk <= gap - e - FROM_WALL and s is not None
    ]
    if len(used) < MIN_BINS:
        return None
    bar = sum(m for m, _ in used) / len(used)
    rms2 = sum((m / bar - 1) ** 2 for m, _ in used) / len(used)
    noise2 = sum((s / bar) ** 2 for _, s in used) / len(used)
    return math.sqrt(max(rms2 - noise2, 0.0))


def key(r):
    p = r["params"]
    if p.get("iv") is not None:
        return ("iv", p["mu_m"], round(math.log10(p["iv"]), 3))
    return ("phi", p["mu_m"], p["phi"], p["roughness"], p["e_over_eta_gd"])


def side(r):
    """(cells, Δφ, Δμ) of one row; Δ as fractions, None where not defined."""
    if r is None:
        return ["–"] * 6, None, None
    if r["result"]["outcome"] != "steady":
        return [r["result"]["outcome"]] + ["–"] * 5, None, None
    iv, phi, mu = obs(r, "iv"), obs(r, "phi"), obs(r, "mu")
    ratio, lay = obs(r, "shear_rate_ratio"), layering(r)
    dphi = dmu = None
    cells = [f"{iv[0]:.3g}", f"{phi[0]:.4f}", f"{mu[0]:.3f}"]
    if r["params"].get("iv") is not None:
        pm = eq13(r["params"]["mu_m"])
        dphi = phi[0] / (pm / (1 + math.sqrt(iv[0]))) - 1
        dmu = mu[0] / eq14(iv[0], pm) - 1
        cells[1] += f" ({dphi:+.1%})"
        cells[2] += f" ({dmu:+.1%})"
    else:
        eta = obs(r, "eta_r")
        cells[2] += f"; η_r {eta[0]:.4g}"
    cells.append("–" if ratio is None else f"{ratio[0]:.3f} ± {ratio[1]:.3f}")
    cells.append("–" if lay is None else f"{100 * lay:.1f} %")
    cells.append(f"{r['result']['strain']:.0f}")
    return cells, dphi, dmu


def rms(xs):
    xs = [x for x in xs if x is not None]
    return (math.sqrt(sum(x * x for x in xs) / len(xs)), len(xs)) if xs else (None, 0)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--old-label", default="old")
    ap.add_argument("--new-label", default="new")
    ap.add_argument("--old-where", nargs="*", default=[], metavar="KEY=VALUE")
    ap.add_argument("--new-where", nargs="*", default=[], metavar="KEY=VALUE")
    a = ap.parse_args()
    old = {key(r): r for r in select(json.load(open(a.old))["rows"], a.old_where)}
    new = {key(r): r for r in select(json.load(open(a.new))["rows"], a.new_where)}
    keys = sorted(set(old) | set(new), key=lambda k: (k[0], *k[1:]))
    o, n = a.old_label, a.new_label
    head = ["I_v meas.", "φ (vs Eq. 15)", "μ (vs Eq. 14)", "γ̇_bulk/γ̇", "layering", "strain"]
    print("| μ_m | I_v or (φ, ϵ, E/ηγ̇) | " + " | ".join(f"{o}: {h}" for h in head) + " | "
          + " | ".join(f"{n}: {h}" for h in head) + " |")
    print("|" + "---|" * (2 + 2 * len(head)))
    dev = {o: ([], []), n: ([], [])}
    for k in keys:
        (co, po, mo), (cn, pn, mn) = side(old.get(k)), side(new.get(k))
        where = f"{10 ** k[2]:.3g}" if k[0] == "iv" else f"φ {k[2]:g}, ϵ {k[3]:g}, {k[4]:g}"
        print(f"| {k[1]:g} | {where} | " + " | ".join(co) + " | " + " | ".join(cn) + " |")
        if k[0] == "iv" and None not in (po, pn):
            for lab, dp, dm in ((o, po, mo), (n, pn, mn)):
                dev[lab][0].append((k[1], 10 ** k[2], dp))
                dev[lab][1].append((k[1], 10 ** k[2], dm))
    print()
    print("| rms over the points both have | " + " | ".join(f"{lab}: φ vs Eq. 15 | {lab}: μ vs Eq. 14" for lab in (o, n)) + " |")
    print("|---|---|---|---|---|")
    for name, sel in (
        ("all μ_m", lambda m, iv: True),
        ("frictional, μ_m ≥ 0.4", lambda m, iv: m >= 0.4),
        ("frictional, I_v ≤ 1", lambda m, iv: m >= 0.4 and iv <= 1.0 + 1e-9),
    ):
        cells = []
        for lab in (o, n):
            for d in dev[lab]:
                v, c = rms([x for m, iv, x in d if sel(m, iv)])
                cells.append("–" if v is None else f"{v:.1%} ({c})")
        print(f"| {name} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
