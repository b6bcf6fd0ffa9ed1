#!/usr/bin/env python3
"""The pore-pressure study (campaigns/studies/pore-pressure.toml): the paper's Fig. 3 and
the start-up transient, from the campaign's JSON export (with its series).

    python3 docs/validation/pore_pressure.py pore-pressure.json docs/validation/studies [pore-pressure-permeability.json]

prints the Fig. 3 table (η_r with and without the coupling, and their difference in units
of the combined standard error) and the start-up table, and writes
`pore-pressure-fig3.svg` and `pore-pressure-startup.svg` into the output directory. With the
export of campaigns/studies/pore-pressure-permeability.toml it also prints the coupled η_r
against the conductance factor m, beside the dry η_r of the first export at the same bulk φ,
with the paper's Fig. 2 statistic |∇p| a / τ (`p_pore_grad`). Standard library only (the figures are plain SVG)."""

import json
import math
import sys


def obs(row, name):
    o = row["result"]["observables"].get(name)
    return (o["mean"], o["sem"]) if o else (math.nan, math.nan)


def svg(path, title, xlabel, ylabel, series, ylog=False):
    """A small line/marker plot: series = [(label, colour, [(x, y, err)], dashed)]."""
    w, h, ml, mr, mt, mb = 640, 420, 70, 20, 40, 55
    xs = [p[0] for _, _, pts, _ in series for p in pts]
    ys = [v for _, _, pts, _ in series for p in pts for v in (p[1] - p[2], p[1] + p[2])]
    ys = [y for y in ys if math.isfinite(y) and (y > 0 or not ylog)]
    x0, x1 = min(xs), max(xs)
    y0, y1 = min(ys), max(ys)
    f = (lambda v: math.log10(v)) if ylog else (lambda v: v)
    pad = 0.05 * (x1 - x0 or 1)
    x0, x1 = x0 - pad, x1 + pad
    ypad = 0.08 * (f(y1) - f(y0) or 1)
    fy0, fy1 = f(y0) - ypad, f(y1) + ypad
    X = lambda x: ml + (x - x0) / (x1 - x0) * (w - ml - mr)
    Y = lambda y: h - mb - (f(y) - fy0) / (fy1 - fy0) * (h - mt - mb)
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">',
           f'<rect width="{w}" height="{h}" fill="white"/>',
           f'<text x="{w / 2}" y="20" text-anchor="middle" font-size="14">{title}</text>',
           f'<rect x="{ml}" y="{mt}" width="{w - ml - mr}" height="{h - mt - mb}" fill="none" stroke="black"/>',
           f'<text x="{(ml + w - mr) / 2}" y="{h - 15}" text-anchor="middle">{xlabel}</text>',
           f'<text x="18" y="{(mt + h - mb) / 2}" text-anchor="middle" transform="rotate(-90 18 {(mt + h - mb) / 2})">{ylabel}</text>']
    for k in range(6):
        xv = x0 + (x1 - x0) * k / 5
        out.append(f'<text x="{X(xv):.1f}" y="{h - mb + 16}" text-anchor="middle">{xv:.3g}</text>')
        fv = fy0 + (fy1 - fy0) * k / 5
        yv = 10 ** fv if ylog else fv
        out.append(f'<text x="{ml - 6}" y="{Y(yv) + 4:.1f}" text-anchor="end">{yv:.3g}</text>')
    for i, (label, colour, pts, dashed) in enumerate(series):
        pts = [p for p in pts if math.isfinite(p[1]) and (p[1] > 0 or not ylog)]
        d = " ".join(f"{X(x):.1f},{Y(y):.1f}" for x, y, _ in pts)
        dash = ' stroke-dasharray="6 4"' if dashed else ""
        out.append(f'<polyline points="{d}" fill="none" stroke="{colour}" stroke-width="1.5"{dash}/>')
        for x, y, e in pts:
            if e > 0:
                out.append(f'<line x1="{X(x):.1f}" x2="{X(x):.1f}" y1="{Y(max(y - e, 1e-300)):.1f}" '
                           f'y2="{Y(y + e):.1f}" stroke="{colour}"/>')
                out.append(f'<circle cx="{X(x):.1f}" cy="{Y(y):.1f}" r="3" fill="{colour}"/>')
        out.append(f'<line x1="{ml + 12}" x2="{ml + 36}" y1="{mt + 16 + 16 * i}" y2="{mt + 16 + 16 * i}" '
                   f'stroke="{colour}" stroke-width="2"{dash}/>')
        out.append(f'<text x="{ml + 42}" y="{mt + 20 + 16 * i}">{label}</text>')
    out.append("</svg>")
    with open(path, "w") as fh:
        fh.write("\n".join(out) + "\n")


def main(export, outdir, permeability=None):
    rows = json.load(open(export))["rows"]
    fig3 = [r for r in rows if r["params"].get("phi") is not None]
    startup = [r for r in rows if r["params"].get("iv") is not None]
    coupled = lambda r: bool(r["params"].get("pore_pressure"))
    print("Fig. 3, μ_m = 0.3, imposed volume (plates impervious), N = 500:")
    print("| φ (nominal) | φ bulk, dry / coupled | η_r, dry | η_r, coupled | difference / σ | coupled / dry at its φ | μ_F, coupled | p_rms/P_p |")
    print("|---|---|---|---|---|---|---|---|")
    curves = {False: [], True: []}
    dry = sorted((obs(r, "phi")[0], obs(r, "eta_r")[0]) for r in fig3 if not coupled(r))

    def dry_at(phi):
        """ln η_r of the uncoupled rows, interpolated linearly in φ (extrapolated from the end pair)."""
        if len(dry) < 2:
            return math.nan
        k = max(1, min(len(dry) - 1, next((i for i, (f, _) in enumerate(dry) if f >= phi), len(dry) - 1)))
        (f0, e0), (f1, e1) = dry[k - 1], dry[k]
        return math.exp(math.log(e0) + (math.log(e1) - math.log(e0)) * (phi - f0) / (f1 - f0))
    for phi in sorted({r["params"]["phi"] for r in fig3}):
        pair = {coupled(r): r for r in fig3 if r["params"]["phi"] == phi}
        if len(pair) != 2:
            continue
        (ed, sd), (ec, sc) = obs(pair[False], "eta_r"), obs(pair[True], "eta_r")
        z = (ec - ed) / math.hypot(sd, sc)
        mf = obs(pair[True], "mu_f")[0]
        prms = obs(pair[True], "p_pore_rms")[0] / obs(pair[True], "p_p")[0]
        at = ec / dry_at(obs(pair[True], "phi")[0])
        print(f"| {phi} | {obs(pair[False], 'phi')[0]:.4f} / {obs(pair[True], 'phi')[0]:.4f} | {ed:.2f} ± {sd:.2f} | "
              f"{ec:.2f} ± {sc:.2f} | {z:+.2f} | {at:.3f} | {mf:+.4f} | {prms:.3f} |")
        for c in (False, True):
            curves[c].append((obs(pair[c], "phi")[0], obs(pair[c], "eta_r")[0], obs(pair[c], "eta_r")[1]))
    if curves[False]:
        svg(f"{outdir}/pore-pressure-fig3.svg", "Fig. 3: η_r with and without the pore-pressure coupling, μm = 0.3",
            "bulk solid fraction φ", "η_r", [("without the coupling", "#1f77b4", curves[False], False),
                                            ("with the coupling", "#d62728", curves[True], True)], ylog=True)
    if permeability:
        print()
        print("The coupling's strength: coupled η_r against the conductance factor m (imposed volume):")
        print("| φ (nominal) | m | φ bulk | η_r, coupled | η_r, dry at that φ | coupled / dry | |∇p| a / τ | |∇p| a / P_p | p_rms / P_p |")
        print("|---|---|---|---|---|---|---|---|---|")
        prow = json.load(open(permeability))["rows"]
        seeds = [r for r in prow if r["params"].get("permeability_factor") is None]
        prow = [r for r in prow if r["params"].get("permeability_factor") is not None]
        key = lambda r: (r["params"]["phi"], r["params"].get("permeability_factor") or 1.0)
        for r in sorted(prow, key=key):
            phi, m = key(r)
            (e, se), fb = obs(r, "eta_r"), obs(r, "phi")[0]
            d = dry_at(fb)
            g, tau, p = obs(r, "p_pore_grad")[0], obs(r, "tau")[0], obs(r, "p_p")[0]
            print(f"| {phi} | {m:g} | {fb:.4f} | {e:.2f} ± {se:.2f} | {d:.2f} | {e / d:.3f} | {g / tau:.3f} | "
                  f"{g / p:.3f} | {obs(r, 'p_pore_rms')[0] / p:.3f} |")
        if seeds:
            print()
            print("Seeds: with and without the fluid (m = 1), mean ± standard error over the seeds;")
            print("η_r, coupled at dry φ: the coupled mean moved to the dry mean φ along the dry η_r(φ) of the first export.")
            print("| φ (nominal) | seeds, dry / coupled | φ bulk, dry | φ bulk, coupled | η_r, dry | η_r, coupled | η_r, coupled at dry φ | ratio | difference / σ |")
            print("|---|---|---|---|---|---|---|---|---|")

            def mean_se(v):
                m = sum(v) / len(v)
                se = math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1) / len(v)) if len(v) > 1 else math.nan
                return m, se
            for phi in sorted({r["params"]["phi"] for r in seeds}):
                grp = {c: [r for r in seeds if r["params"]["phi"] == phi and coupled(r) == c] for c in (False, True)}
                if not grp[False] or not grp[True]:
                    continue
                (fd, sfd), (fc, sfc) = (mean_se([obs(r, "phi")[0] for r in grp[c]]) for c in (False, True))
                (ed, sed), (ec, sec) = (mean_se([obs(r, "eta_r")[0] for r in grp[c]]) for c in (False, True))
                shift = dry_at(fd) / dry_at(fc)
                ecd, secd = ec * shift, sec * shift
                z = (ecd - ed) / math.hypot(sed, secd)
                print(f"| {phi} | {len(grp[False])} / {len(grp[True])} | {fd:.4f} ± {sfd:.4f} | {fc:.4f} ± {sfc:.4f} | "
                      f"{ed:.2f} ± {sed:.2f} | {ec:.2f} ± {sec:.2f} | {ecd:.2f} ± {secd:.2f} | {ecd / ed:.3f} | {z:+.2f} |")
    print()
    print("Start-up of shear at imposed pressure (drained plates), I_v = 1e-2:")
    series = []
    for r in sorted(startup, key=coupled):
        s = r["result"].get("series")
        tag = "with" if coupled(r) else "without"
        if not s:
            print(f"  {tag}: no series in the export")
            continue
        pts = [(g, f, 0.0) for g, f in zip(s["strain"], s["phi"])]
        f0, f1 = s["phi"][0], s["phi"][-1]
        done = lambda q: next((g for g, f in zip(s["strain"], s["phi"]) if (f - f0) / (f1 - f0) >= q), math.nan)
        print(f"  {tag} the coupling: φ {f0:.4f} at strain {s['strain'][0]:.2f} → {f1:.4f} at {s['strain'][-1]:.2f}; "
              f"half the change at strain {done(0.5):.2f}, 90 % at {done(0.9):.2f}; outcome {r['result']['outcome']}")
        series.append((f"{tag} the coupling", "#d62728" if coupled(r) else "#1f77b4", pts, coupled(r)))
    if series:
        svg(f"{outdir}/pore-pressure-startup.svg", "Start-up of shear at imposed pressure, Iv = 1e-2, μm = 0.3",
            "strain γ", "bulk solid fraction φ", series)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else ".", sys.argv[3] if len(sys.argv) > 3 else None)
