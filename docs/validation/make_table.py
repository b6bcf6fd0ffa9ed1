#!/usr/bin/env python3
"""Markdown tables of docs/validation/README.md from the committed files:

    python3 docs/validation/make_table.py docs/validation/paper-small.json docs/validation/fit.json

paper-small.json is `sweep export --format json`, fit.json is `sweep fit --json`
on it. Per-point comparisons use the paper's coefficients (Eq. 13 φ_m, Eq. 14
corrected as in physics memo §6, Eq. 15 with n = ½, Eq. 16) at the *measured*
I_v or φ, and Boyer et al.'s correlation (appendix A1–A2).
"""
import json
import math
import sys

PAPER = dict(phi0=0.6301, delta=0.0794, mu_star=0.4032, mu1=0.36, mu2=0.70, i0=0.0133, eta=2.5)


def eq13(mu_m):
    return PAPER["phi0"] - PAPER["delta"] * (1 - math.exp(-mu_m / PAPER["mu_star"]))


def mu_c(iv, mu1=PAPER["mu1"], mu2=PAPER["mu2"], i0=PAPER["i0"]):
    return mu1 + (mu2 - mu1) / (1 + i0 / iv)


def eq14(iv, phi_m):
    phi = phi_m / (1 + math.sqrt(iv))
    return mu_c(iv) + iv * (1 - phi) ** (-PAPER["eta"])


def eq16(phi, phi_m):
    x = (phi_m / phi - 1) ** 2
    return PAPER["mu1"] / x + (PAPER["mu2"] - PAPER["mu1"]) / (x + PAPER["i0"]) + (1 - phi) ** (-PAPER["eta"])


def boyer_mu(iv):
    """Boyer et al.'s μ(I_v) (A1–A2): contact part and total."""
    c = mu_c(iv, 0.32, 0.7, 0.005)
    return c, c + iv + 2.5 * 0.585 * math.sqrt(iv)


def boyer_eta(phi):
    # Boyer: φ(I_v) = 0.585/(1 + √I_v) inverted for I_v; η_r = μ/I_v.
    if phi >= 0.585:
        return float("nan")
    iv = (0.585 / phi - 1) ** 2
    return boyer_mu(iv)[1] / iv


def rms(xs):
    return math.sqrt(sum(x * x for x in xs) / len(xs)) if xs else float("nan")


def g(x, fmt="{:.3g}"):
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else fmt.format(x)


def main(export_path, fit_path):
    rows = json.load(open(export_path))["rows"]
    fit = json.load(open(fit_path))
    out = []
    out.append("### φ_m(μ_m) against Eq. 13 (target ±0.015)\n")
    out.append("| μ_m | points (I_v ≤ 0.1) | φ_m ours (method) | ± total | Eq. 13 | ours − Eq. 13 | within 0.015 | power-law exponent α |")
    out.append("|---|---|---|---|---|---|---|---|")
    for gr in fit["groups"]:
        ref = eq13(gr["mu_m"])
        pl = gr.get("power_law") or {}
        alpha = next((p for p in pl.get("params", []) if p["name"] == "alpha"), None)
        a = f"{alpha['value']:.3f} ± {alpha['se']:.3f}" if alpha else "–"
        d = gr["phi_m"] - ref
        out.append(
            f"| {gr['mu_m']:g} | {gr['n_low']} | {gr['phi_m']:.4f} ({gr['method']}) | {gr['se']:.4f} | {ref:.4f} | "
            f"{d:+.4f} | {'yes' if abs(d) <= 0.015 else 'no'} | {a} |"
        )
    out.append("\n### Fitted coefficients against the paper\n")
    out.append("| fit | coefficient | ours | paper | (ours − paper)/SE | χ²_red | note |")
    out.append("|---|---|---|---|---|---|---|")
    for f in fit["fits"]:
        for p in f["params"]:
            z = (p["value"] - p["paper"]) / p["se"] if p.get("paper") is not None and p["se"] > 0 else None
            out.append(
                f"| {f['name']} | {p['name']} | {p['value']:.4g} ± {p['se']:.2g} | {g(p.get('paper'), '{:g}')} | "
                f"{g(z, '{:+.1f}')} | {g(f.get('reduced_chi2'), '{:.2f}')} | {'model rejected' if f.get('flag') else ''} |"
            )
    out.append("\n### μ(I_v) against Eq. 14 and Boyer et al.'s correlation (measured I_v ≤ 0.1)\n")
    out.append(
        "Relative deviations at the measured I_v, rms over the steady imposed-pressure rows of each μ_m; "
        "the last column is the paper's Eq. 14 against Boyer's correlation at the same I_v.\n"
    )
    out.append("| μ_m | points | μ vs Eq. 14 | μ vs Boyer | μ_C vs Eq. 14's μ_C | μ_C vs Boyer's μ_C | Eq. 14 vs Boyer |")
    out.append("|---|---|---|---|---|---|---|")
    dense = [
        r for r in rows
        if r["result"]["outcome"] == "steady" and r["params"].get("iv") is not None
        and r["result"]["observables"]["iv"]["mean"] <= 0.1
    ]
    for mu_m in sorted({r["params"]["mu_m"] for r in dense}):
        d = {k: [] for k in ("e14", "b", "c14", "cb", "pb")}
        for r in (r for r in dense if r["params"]["mu_m"] == mu_m):
            o = r["result"]["observables"]
            iv, mu, mc = o["iv"]["mean"], o["mu"]["mean"], o["mu_c"]["mean"]
            bc, b = boyer_mu(iv)
            e14 = eq14(iv, eq13(mu_m))
            d["e14"].append(mu / e14 - 1)
            d["b"].append(mu / b - 1)
            d["c14"].append(mc / mu_c(iv) - 1)
            d["cb"].append(mc / bc - 1)
            d["pb"].append(e14 / b - 1)
        out.append(f"| {mu_m:g} | {len(d['b'])} | " + " | ".join(f"{rms(d[k]):.1%}" for k in d) + " |")
    out.append("\n### Per point (steady rows): measured against the paper's laws at the measured I_v / φ\n")
    out.append(
        "Eq. 14's contact coefficients (μ₁, μ₂, I₀) and Eq. 16 are the paper's fit to its *frictional* data "
        "(μ_m ≥ 0.36): the μ_m = 0 and 0.2 rows are outside their scope and shown for completeness. "
        "Boyer's correlation has φ_m = 0.585 (undefined above it).\n"
    )
    out.append(
        "| μ_m | I_v imposed | I_v measured | φ | φ Eq. 15 | μ | μ Eq. 14 | Δμ/μ | μ_C | μ_L | lub. shear share | "
        "inertial share | η_r | η_r Eq. 16 | η_r Boyer |"
    )
    out.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    steady = [r for r in rows if r["result"]["outcome"] == "steady" and r["params"].get("iv") is not None]
    steady.sort(key=lambda r: (r["params"]["mu_m"], r["params"]["iv"]))
    for r in steady:
        o = r["result"]["observables"]
        v = lambda k: o[k]["mean"] if k in o else None
        mu_m, iv, phi = r["params"]["mu_m"], v("iv"), v("phi")
        pm = eq13(mu_m)
        mu14 = eq14(iv, pm)
        out.append(
            f"| {mu_m:g} | {r['params']['iv']:.3g} | {iv:.3g} ± {o['iv']['sem']:.1g} | {phi:.4f} | {pm / (1 + math.sqrt(iv)):.4f} | "
            f"{v('mu'):.3f} ± {o['mu']['sem']:.1g} | {mu14:.3f} | {(v('mu') - mu14) / mu14:+.1%} | {g(v('mu_c'))} | {g(v('mu_l'))} | "
            f"{g(v('lub_shear_share'), '{:.3f}')} | {g(v('inertial_frac'), '{:.1e}')} | {g(v('eta_r'))} | {g(eq16(phi, pm))} | {g(boyer_eta(phi))} |"
        )
    sens = [r for r in rows if r["params"].get("phi") is not None]
    if sens:
        out.append("\n### Fig. 1: stiffness and roughness at imposed φ = 0.52 (μ_m = 0.4)\n")
        out.append("| E/(ηγ̇) | ϵ | outcome | strain | η_r | μ | μ_C | φ bulk | I_v measured | contacts/sphere |")
        out.append("|---|---|---|---|---|---|---|---|---|---|")
        for r in sorted(sens, key=lambda r: (r["params"].get("roughness"), r["params"].get("e_over_eta_gd"))):
            o = r["result"]["observables"]
            v = lambda k, f="{:.4g}": (f.format(o[k]["mean"]) + " ± " + "{:.2g}".format(o[k]["sem"])) if k in o else "–"
            p = r["params"]
            out.append(
                f"| {p['e_over_eta_gd']:g} | {p['roughness']:g} | {r['result']['outcome']} | {r['result']['strain']:.1f} | "
                f"{v('eta_r')} | {v('mu')} | {v('mu_c')} | {v('phi')} | {v('iv')} | {v('z_contact', '{:.2f}')} |"
            )
    others = [r for r in rows if r not in steady and r not in sens]
    if others:
        out.append("\n### Other rows (not steady, or imposed φ: sensitivity blocks)\n")
        out.append("| block coords | outcome | strain | μ | φ | η_r | I_v measured | reason |")
        out.append("|---|---|---|---|---|---|---|---|")
        for r in others:
            o = r["result"]["observables"]
            v = lambda k: f"{o[k]['mean']:.4g} ± {o[k]['sem']:.2g}" if k in o else "–"
            c = " ".join(f"{k}={val:g}" for k, val in sorted(r.get("coords", {}).items()))
            out.append(
                f"| {c} | {r['result']['outcome']} | {r['result']['strain']:.1f} | {v('mu')} | {v('phi')} | {v('eta_r')} | "
                f"{v('iv')} | {r['result']['reason']} |"
            )
    print("\n".join(out))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
