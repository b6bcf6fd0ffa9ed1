//! The paper, claim by claim: the statements of Chèvremont et al. (2019) §III
//! and the fidelity checks of a campaign against Eqs. 13–15, each beside our
//! figure. Pure functions of an [`Analysis`]; the text table, the JSON and the
//! report show the same list.
//!
//! Checks at the *measured* I_v (the imposed one is the servo's target):
//! - μ within [`MU_TOL`] of Eq. 14 (corrected form, paper's coefficients and
//!   Eq. 13's φ_m) for μ_m ≥ `frictional_min`, 10⁻³ ≤ I_v ≤ 10;
//! - φ within [`PHI_TOL`] of Eq. 15 (n = ½) with Eq. 13's φ_m, for I_v ≤ 1;
//! - Eq. 15's exponent fitted over I_v ≤ `eq15_iv_max` within 0.5 ± 0.05;
//! - μ₁, μ₂, I₀ of Eq. 14's contact part within 0.03, 0.07 and a factor 2 of the paper's.

use super::analysis::{fit_names, Analysis, DataPoint};
use super::laws::{self, PAPER};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// Relative tolerance of μ against Eq. 14.
pub const MU_TOL: f64 = 0.10;
/// Absolute tolerance of φ against Eq. 15.
pub const PHI_TOL: f64 = 0.015;
/// Largest I_v of the φ check.
pub const PHI_IV_MAX: f64 = 1.0;
/// I_v range of the μ check (measured I_v, with 10 % slack on the grid's ends).
pub const MU_IV_RANGE: (f64, f64) = (0.9e-3, 11.0);

/// One statement of the paper and our figure.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Claim {
    /// The statement, short.
    pub claim: String,
    /// What the paper says (figure and place).
    pub paper: String,
    /// Our figure.
    pub ours: String,
    /// Whether ours agrees, by the rule in `rule`; `None` when the data cannot tell.
    pub holds: Option<bool>,
    /// The rule used to say it holds.
    pub rule: String,
}

/// One fidelity check over points or fits: how many held, and every miss.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Check {
    /// What is checked.
    pub name: String,
    /// Items that held.
    pub held: usize,
    /// Items checked.
    pub total: usize,
    /// One line per miss.
    pub misses: Vec<String>,
}

fn group_of<'a>(an: &'a Analysis, frictional: bool) -> impl Iterator<Item = &'a DataPoint> + 'a {
    let fmin = an.options.frictional_min;
    an.data.iter().filter(move |p| (p.mu_m >= fmin) == frictional)
}

/// The fidelity checks of the module doc.
pub fn checks(an: &Analysis) -> Vec<Check> {
    let mut out = Vec::new();
    let phi_m13 = |mu_m: f64| laws::eq13_phi_m(mu_m, PAPER.phi0, PAPER.delta, PAPER.mu_star);

    let mut c = Check {
        name: format!(
            "mu within {:.0} % of Eq. 14, mu_m >= {}, 1e-3 <= I_v <= 10",
            MU_TOL * 100.0,
            an.options.frictional_min
        ),
        held: 0,
        total: 0,
        misses: vec![],
    };
    for p in group_of(an, true).filter(|p| p.iv >= MU_IV_RANGE.0 && p.iv <= MU_IV_RANGE.1) {
        let Some(mu) = p.mu else { continue };
        let want = laws::eq14_mu(p.iv, phi_m13(p.mu_m), &PAPER);
        let dev = mu.mean / want - 1.0;
        c.total += 1;
        if dev.abs() <= MU_TOL {
            c.held += 1;
        } else {
            c.misses.push(format!(
                "mu_m {} I_v {:.3e}: mu {:.3} vs {:.3} ({:+.1} %)",
                p.mu_m,
                p.iv,
                mu.mean,
                want,
                100.0 * dev
            ));
        }
    }
    out.push(c);

    let mut c = Check {
        name: format!("phi within {PHI_TOL} of Eq. 15 with Eq. 13's phi_m, I_v <= {PHI_IV_MAX}"),
        held: 0,
        total: 0,
        misses: vec![],
    };
    for p in an.data.iter().filter(|p| p.iv <= PHI_IV_MAX) {
        let want = phi_m13(p.mu_m) * laws::eq15_ratio(p.iv, 0.5);
        let dev = p.phi.mean - want;
        c.total += 1;
        if dev.abs() <= PHI_TOL {
            c.held += 1;
        } else {
            c.misses
                .push(format!("mu_m {} I_v {:.3e}: phi {:.4} vs {:.4} ({:+.4})", p.mu_m, p.iv, p.phi.mean, want, dev));
        }
    }
    out.push(c);

    let mut c = Check {
        name: format!("Eq. 15's n within 0.5 ± 0.05, fitted over I_v <= {}", an.options.eq15_iv_max),
        held: 0,
        total: 1,
        misses: vec![],
    };
    match an.fit(fit_names::EQ15).and_then(|f| Some((f.get("n")?, f.se("n")?))) {
        Some((n, _)) if (n - 0.5).abs() <= 0.05 => c.held = 1,
        Some((n, se)) => c.misses.push(format!("n = {n:.3} ± {se:.3}")),
        None => c.misses.push("no Eq. 15 fit".into()),
    }
    out.push(c);

    let mut c =
        Check { name: "mu1, mu2, I0 within 0.03, 0.07, x2 of the paper's".into(), held: 0, total: 3, misses: vec![] };
    let f = an.fit(fit_names::EQ14_CONTACT);
    for (name, paper, ok) in [
        ("mu1", PAPER.mu1, &(|v: f64| (v - PAPER.mu1).abs() <= 0.03) as &dyn Fn(f64) -> bool),
        ("mu2", PAPER.mu2, &|v: f64| (v - PAPER.mu2).abs() <= 0.07),
        ("I0", PAPER.i0, &|v: f64| v / PAPER.i0 <= 2.0 && PAPER.i0 / v <= 2.0),
    ] {
        match f.and_then(|f| f.get(name)) {
            Some(v) if ok(v) => c.held += 1,
            Some(v) => c.misses.push(format!("{name} = {v:.4} (paper {paper})")),
            None => c.misses.push(format!("{name}: no Eq. 14 contact fit")),
        }
    }
    out.push(c);
    out
}

/// Points bucketed by I_v (a tenth of a decade), for comparing groups at the same I_v.
fn iv_bucket(iv: f64) -> i64 {
    (iv.log10() * 10.0).round() as i64
}

/// ln-linear interpolation of the I_v where `f` (of a group's points sorted by I_v)
/// changes sign, and of `g` there.
fn crossing(
    pts: &[&DataPoint],
    f: impl Fn(&DataPoint) -> Option<f64>,
    g: impl Fn(&DataPoint) -> f64,
) -> Option<(f64, f64)> {
    let v: Vec<(f64, f64, f64)> = pts.iter().filter_map(|p| Some((p.iv.ln(), f(p)?, g(p)))).collect();
    v.windows(2).find_map(|w| {
        let ((x0, y0, g0), (x1, y1, g1)) = (w[0], w[1]);
        (y0.signum() != y1.signum() && y0 != 0.0).then(|| {
            let t = y0 / (y0 - y1);
            ((x0 + t * (x1 - x0)).exp(), g0 + t * (g1 - g0))
        })
    })
}

fn range_text(v: &[f64], digits: usize) -> String {
    if v.is_empty() {
        return "no data".into();
    }
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    format!("{lo:.digits$} … {hi:.digits$}")
}

/// The §III statements of the paper with our figures.
pub fn claims(an: &Analysis) -> Vec<Claim> {
    let mut out = Vec::new();
    let groups = super::analysis::groups(&an.data);
    let fmin = an.options.frictional_min;
    let phi_m = |mu: f64| an.phi_m(mu);

    // 1. μ(I_v) only weakly dependent on μ_m (frictional groups).
    let mut buckets: std::collections::BTreeMap<i64, Vec<f64>> = Default::default();
    for p in group_of(an, true) {
        if let Some(mu) = p.mu {
            buckets.entry(iv_bucket(p.iv)).or_default().push(mu.mean);
        }
    }
    let spreads: Vec<f64> = buckets
        .values()
        .filter(|v| v.len() >= 2)
        .map(|v| {
            let (lo, hi) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
            (hi - lo) / (v.iter().sum::<f64>() / v.len() as f64)
        })
        .collect();
    out.push(Claim {
        claim: format!("mu(I_v) depends only weakly on mu_m for mu_m >= {fmin}"),
        paper: "weak dependence (Fig. 5, §III B)".into(),
        ours: if spreads.is_empty() {
            "no I_v with two frictional groups".into()
        } else {
            format!(
                "spread (max − min)/mean at each I_v: {} %",
                range_text(&spreads.iter().map(|s| 100.0 * s).collect::<Vec<_>>(), 1)
            )
        },
        holds: (!spreads.is_empty()).then(|| spreads.iter().all(|&s| s <= 0.10)),
        rule: "spread <= 10 % at every I_v".into(),
    });

    // 2. μ_C in 0.1–0.7.
    let mu_c: Vec<f64> = an.data.iter().filter_map(|p| p.mu_c.map(|e| e.mean)).collect();
    let mu_c_f: Vec<f64> = group_of(an, true).filter_map(|p| p.mu_c.map(|e| e.mean)).collect();
    out.push(Claim {
        claim: "mu_C stays in 0.1–0.7".into(),
        paper: "0.1–0.7 (Fig. 8, §III E)".into(),
        ours: format!("all groups {}; frictional {}", range_text(&mu_c, 3), range_text(&mu_c_f, 3)),
        holds: (!mu_c.is_empty()).then(|| mu_c.iter().all(|&m| (0.1..=0.7).contains(&m))),
        rule: "every point in [0.1, 0.7]".into(),
    });

    // 3. The crossover μ_C = μ_L.
    let mut cross = Vec::new();
    for (mu_m, pts) in &groups {
        let Some(pm) = phi_m(*mu_m) else { continue };
        let c = crossing(pts, |p| Some((p.mu_c?.mean / p.mu_l?.mean).ln()), |p| p.phi.mean / pm);
        if let Some((iv, ratio)) = c {
            cross.push((*mu_m, iv, ratio));
        }
    }
    let ours = cross
        .iter()
        .map(|(m, iv, r)| format!("mu_m {m}: I_v {iv:.3}, phi/phi_m {r:.3}"))
        .collect::<Vec<_>>()
        .join("; ");
    out.push(Claim {
        claim: "crossover mu_C = mu_L at I_v ≈ 0.1, phi/phi_m ≈ 0.77, independent of mu_m".into(),
        paper: "I_v ≈ 0.1, phi/phi_m ≈ 0.77 (§III E; Eq. 14 itself puts it at 0.15–0.21)".into(),
        ours: if ours.is_empty() { "no crossing in the data".into() } else { ours },
        holds: (!cross.is_empty())
            .then(|| cross.iter().all(|(_, iv, r)| (0.05..=0.2).contains(iv) && (r - 0.77).abs() <= 0.03)),
        rule: "every group: 0.05 <= I_v <= 0.2 and |phi/phi_m − 0.77| <= 0.03".into(),
    });

    // 4. Tangential lubrication ≈ 1/3 of μ_L.
    let share: Vec<f64> =
        an.data.iter().filter_map(|p| Some(p.mu_ls?.mean / p.mu_l?.mean)).filter(|s| s.is_finite()).collect();
    let mean = share.iter().sum::<f64>() / share.len().max(1) as f64;
    out.push(Claim {
        claim: "tangential lubrication ≈ 1/3 of mu_L".into(),
        paper: "about one third in all cases (§III E)".into(),
        ours: format!("mu_L^S/mu_L {} (mean {mean:.3})", range_text(&share, 3)),
        holds: (!share.is_empty()).then(|| (mean - 1.0 / 3.0).abs() <= 0.05),
        rule: "mean within 0.05 of 1/3".into(),
    });

    // 5. Inertial stress below 1 %.
    let inertial: Vec<f64> = an.data.iter().filter_map(|p| p.inertial_frac.map(|e| e.mean)).collect();
    out.push(Claim {
        claim: "inertial stress below 1 % of the shear stress".into(),
        paper: "below 1 % even at the highest velocities (§II E)".into(),
        ours: format!("{} %", range_text(&inertial.iter().map(|x| 100.0 * x).collect::<Vec<_>>(), 3)),
        holds: (!inertial.is_empty()).then(|| inertial.iter().all(|&x| x < 0.01)),
        rule: "every point < 1 %".into(),
    });

    // 6. η_r ∝ (1 − φ/φ_m)^−2 near jamming (frictional groups, own φ_m).
    let near: Vec<(f64, f64)> = group_of(an, true)
        .filter_map(|p| {
            let d = 1.0 - p.phi.mean / phi_m(p.mu_m)?;
            (d > 0.0 && d <= ETA_R_NEAR).then_some((d.ln(), p.eta_r?.mean.ln()))
        })
        .collect();
    let slope = ols_slope(&near);
    out.push(Claim {
        claim: format!("eta_r ∝ (1 − phi/phi_m)^−2 near jamming (frictional, 1 − phi/phi_m <= {ETA_R_NEAR})"),
        paper: "−2, Eq. 16's limit mu1 (1 − phi/phi_m)^−2 (§III F)".into(),
        ours: slope.map_or("fewer than 3 points".into(), |s| format!("exponent {s:.2} over {} points", near.len())),
        holds: slope.map(|s| (s + 2.0).abs() <= 0.3),
        rule: "fitted log–log slope within −2 ± 0.3".into(),
    });

    // 7. μ at the lowest I_v: ≈ 0.37 frictional, ≈ 0.1 frictionless.
    let lowest = |pts: &[&DataPoint]| pts.first().and_then(|p| Some((p.iv, p.mu?.mean)));
    let low: Vec<String> = groups
        .iter()
        .filter_map(|(m, pts)| lowest(pts).map(|(iv, mu)| format!("mu_m {m}: {mu:.3} at I_v {iv:.1e}")))
        .collect();
    let frictionless = groups.iter().find(|(m, _)| *m == 0.0).and_then(|(_, pts)| lowest(pts));
    let frictional_low: Vec<f64> =
        groups.iter().filter(|(m, _)| *m >= fmin).filter_map(|(_, pts)| lowest(pts).map(|l| l.1)).collect();
    out.push(Claim {
        claim: "mu(I_v → 0) ≈ 0.37 for frictional spheres, ≈ 0.1 frictionless".into(),
        paper: "0.37 and ~0.1 (§III B)".into(),
        ours: if low.is_empty() { "no data".into() } else { low.join("; ") },
        holds: frictionless
            .filter(|_| !frictional_low.is_empty())
            .map(|(_, mu)| frictional_low.iter().all(|&f| mu < f)),
        rule: "at the lowest I_v, frictionless mu below every frictional group's (the limits themselves are \
               I_v → 0 extrapolations: Eq. 14's mu1 check holds the frictional one)"
            .into(),
    });

    // 8. Wall layering for weakly frictional systems at low I_v.
    let lay = |fr: bool| -> Vec<f64> {
        group_of(an, fr).filter(|p| p.iv <= LAYERING_IV_MAX).filter_map(|p| p.layering().map(|l| l.excess)).collect()
    };
    let (weak, strong) = (lay(false), lay(true));
    if weak.is_empty() && strong.is_empty() {
        // Rows without wall profiles (a CSV export, Lees–Edwards runs) cannot tell.
        return out;
    }
    let m = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let text = |v: &[f64]| {
        if v.is_empty() {
            "no profiles".to_string()
        } else {
            format!("{} (mean {:.3})", range_text(v, 3), m(v))
        }
    };
    out.push(Claim {
        claim: format!(
            "wall layering for weakly frictional systems (mu_m < {fmin}) at low I_v, none for the frictional ones"
        ),
        paper: "layering accompanies the sharp mu_C transition at mu_m < 0.36 (§III F)".into(),
        ours: format!(
            "layering index at I_v <= {LAYERING_IV_MAX}: weakly frictional {}, frictional {}",
            text(&weak),
            text(&strong)
        ),
        holds: (!weak.is_empty() && !strong.is_empty()).then(|| m(&weak) > 1.5 * m(&strong)),
        rule: "mean index of the weakly frictional groups 1.5× the frictional ones' (a layering beyond the noise)"
            .into(),
    });
    out
}

/// Largest 1 − φ/φ_m of the η_r exponent claim.
pub const ETA_R_NEAR: f64 = 0.2;
/// Largest I_v of the layering claim.
pub const LAYERING_IV_MAX: f64 = 1e-2;

fn ols_slope(v: &[(f64, f64)]) -> Option<f64> {
    if v.len() < 3 {
        return None;
    }
    let n = v.len() as f64;
    let (mx, my) = (v.iter().map(|p| p.0).sum::<f64>() / n, v.iter().map(|p| p.1).sum::<f64>() / n);
    let sxx: f64 = v.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = v.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// The text tables of the checks and the claims.
pub fn render(an: &Analysis) -> String {
    let mut s = String::new();
    if an.checks.is_empty() && an.claims.is_empty() {
        return s;
    }
    let (held, total) = an.checks.iter().fold((0, 0), |(h, t), c| (h + c.held, t + c.total));
    let _ = writeln!(s, "checks against the paper (measured I_v): {held}/{total} held");
    for c in &an.checks {
        let _ = writeln!(s, "  {:>3}/{:<3} {}", c.held, c.total, c.name);
        for m in &c.misses {
            let _ = writeln!(s, "          miss: {m}");
        }
    }
    let _ = writeln!(s, "\nthe paper's statements (§III) beside ours:");
    for c in &an.claims {
        let verdict = match c.holds {
            Some(true) => "holds",
            Some(false) => "MISSES",
            None => "n/a",
        };
        let _ = writeln!(
            s,
            "  [{verdict}] {}\n      paper: {}\n      ours:  {}\n      rule:  {}",
            c.claim, c.paper, c.ours, c.rule
        );
    }
    s.push('\n');
    s
}

#[cfg(test)]
mod tests {
    use super::super::analysis::{analyse, FitOptions};
    use super::super::synthetic::{rows, SynthSpec};
    use super::*;

    fn check<'a>(an: &'a Analysis, starts: &str) -> &'a Check {
        an.checks.iter().find(|c| c.name.starts_with(starts)).expect(starts)
    }

    /// Rows drawn from the paper's own laws hold every check; the same rows with φ
    /// 0.02 low (the size of the miss of the full model) fail the φ check point by
    /// point and move Eq. 15's exponent, and μ 15 % high fails the μ check.
    #[test]
    fn the_papers_laws_hold_the_checks_and_a_shifted_copy_does_not() {
        let spec =
            SynthSpec { ivs: vec![1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3, 1.0, 3.0, 10.0], ..SynthSpec::paper_default() };
        let good = rows(&spec);
        let an = analyse(&good, &FitOptions::default(), None);
        let c = check(&an, "phi within");
        assert!(c.total >= 18 && c.held == c.total, "{c:?}");
        let c = check(&an, "mu within");
        assert!(c.total >= 18 && c.held == c.total, "{c:?}");
        assert_eq!(check(&an, "Eq. 15's n").held, 1, "{:?}", an.fit(fit_names::EQ15));
        assert_eq!(check(&an, "mu1, mu2, I0").held, 3, "{:?}", check(&an, "mu1, mu2, I0"));

        let mut bad = good.clone();
        for r in bad.iter_mut() {
            for (k, f) in [(sim_core::outcome::names::PHI, -0.02), (sim_core::outcome::names::MU, 0.15)] {
                if let Some(e) = r.result.observables.get_mut(k) {
                    e.mean = if k == sim_core::outcome::names::PHI { e.mean + f } else { e.mean * (1.0 + f) };
                }
            }
        }
        let an = analyse(&bad, &FitOptions::default(), None);
        let c = check(&an, "phi within");
        assert_eq!(c.held, 0, "{c:?}");
        assert_eq!(c.misses.len(), c.total);
        let c = check(&an, "mu within");
        assert!(c.held < c.total / 2, "{c:?}");
    }

    #[test]
    fn the_claims_read_the_data() {
        let spec =
            SynthSpec { ivs: vec![1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3, 1.0, 3.0, 10.0], ..SynthSpec::paper_default() };
        let an = analyse(&rows(&spec), &FitOptions::default(), None);
        // Eight statements; the layering one needs wall profiles, which these rows lack.
        assert_eq!(an.claims.len(), 7);
        assert!(!an.claims.iter().any(|c| c.claim.contains("layering")));
        let claim = |s: &str| an.claims.iter().find(|c| c.claim.starts_with(s)).expect(s);
        // The generator's μ is Eq. 14 with the same φ/φ_m for every μ_m ≥ 0.36: weak dependence.
        assert_eq!(claim("mu(I_v) depends only weakly").holds, Some(true), "{:?}", claim("mu(I_v) depends"));
        // Eq. 14's own crossover is at I_v 0.15–0.21 (docs/model.md), φ/φ_m ≈ 0.70: it
        // misses the paper's text, as the memo found.
        let c = claim("crossover");
        assert_eq!(c.holds, Some(false), "{c:?}");
        assert!(c.ours.contains("mu_m 0.4: I_v 0.1"), "{c:?}");
        // Near jamming the generator follows Eq. 16, whose limit is the −2 law.
        let c = claim("eta_r");
        assert_eq!(c.holds, Some(true), "{c:?}");
        let text = render(&an);
        assert!(text.contains("checks against the paper") && text.contains("[MISSES] crossover"), "{text}");
    }
}
