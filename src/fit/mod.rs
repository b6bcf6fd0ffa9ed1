//! Constitutive-law fits: φ_m per μ_m (three methods), Eqs. 13–16 of Chèvremont,
//! Chareyre & Bodiguel (Phys. Rev. Fluids 2019), and `sweep fit`.
//!
//! - [`lsq`]: weighted Levenberg–Marquardt with standard errors and covariance;
//! - [`laws`]: the paper's laws and the appendix correlations;
//! - [`analysis`]: the fits over `&[ResultRow]` (pure, no I/O);
//! - this module: the table printout;
//! - [`cmd`]: the `sweep fit` glue (rows from a store or a `--rows` file, `--json`, `--save`,
//!   `--report DIR`),
//!   the only part that calls the store and [`crate::report`].

pub mod analysis;
pub mod claims;
pub mod fmt;
pub mod laws;
pub mod lsq;
pub mod refine;
pub mod rows;
pub mod synthetic;

pub use analysis::{analyse, Analysis, Comparison, DataPoint, FitOptions, GroupPhiM, Skipped};
pub use lsq::{Fit, FitParam};
pub use rows::{read_rows_file, RowsError};

use fmt::{pm, short};
use std::fmt::Write as _;

/// The human-readable tables: φ_m per group, each fit beside the paper, comparisons,
/// skipped fits and warnings.
pub fn render_table(an: &Analysis) -> String {
    let mut s = String::new();
    let p = &an.provenance;
    let _ = writeln!(
        s,
        "sweep fit — git {} — sim-core model {} — {} rows, {} steady, {} used{}",
        p.git_revision,
        p.model_version,
        p.n_rows,
        p.n_steady,
        p.n_used,
        p.campaign.as_ref().map(|c| format!(" — campaign {c}")).unwrap_or_default()
    );
    if p.campaign.is_none() && !p.campaigns.is_empty() {
        let list: Vec<String> = p.campaigns.iter().map(|(c, n)| format!("{c} ({n} rows)")).collect();
        let _ = writeln!(s, "campaigns fitted together: {}", list.join(", "));
    }
    let _ = writeln!(
        s,
        "weights: 1/σ², σ = max(sem, {} |y|); errors in I_v ignored; SE scaled by sqrt(χ²_red) when χ²_red > 1\n",
        an.options.sem_floor
    );
    if !an.groups.is_empty() {
        let _ = writeln!(s, "φ_m per μ_m (I_v ≤ {}):", an.options.iv_max);
        let _ = writeln!(
            s,
            "  {:>6} {:>4} {:>18} {:>7} {:>18} {:>18} {:>18} {:>8} {:>8} {:>14}",
            "μ_m",
            "n",
            "power law",
            "α",
            "φ_m/(1+I_v^½)",
            "φ at lowest I_v",
            "retained ± total",
            "spread",
            "Eq.13 p.",
            format!("Eq.15 n≤{}", an.options.eq15_iv_max)
        );
        for g in &an.groups {
            let pl = g.power_law.as_ref().map(|f| pm(f.get("phi_m").unwrap_or(f64::NAN), f.se("phi_m").unwrap_or(0.0)));
            let al = g.power_law.as_ref().and_then(|f| f.get("alpha")).map(|a| format!("{a:.3}"));
            let by = g.boyer.as_ref().map(|f| pm(f.get("phi_m").unwrap_or(f64::NAN), f.se("phi_m").unwrap_or(0.0)));
            let lo = g.lowest_iv_mean.as_ref().map(|m| pm(m.value, m.se));
            let n15 = g.eq15.as_ref().map(|f| pm(f.get("n").unwrap_or(f64::NAN), f.se("n").unwrap_or(0.0)));
            let _ = writeln!(
                s,
                "  {:>6} {:>4} {:>18} {:>7} {:>18} {:>18} {:>18} {:>8.4} {:>8.4} {:>14}{}",
                short(g.mu_m),
                g.n_points,
                pl.unwrap_or("skipped".into()),
                al.unwrap_or("-".into()),
                by.unwrap_or("skipped".into()),
                lo.unwrap_or("-".into()),
                pm(g.phi_m, g.se),
                g.spread,
                laws::eq13_phi_m(g.mu_m, an.paper.phi0, an.paper.delta, an.paper.mu_star),
                n15.unwrap_or("-".into()),
                if g.method == "power law" { String::new() } else { format!("  [{}]", g.method) }
            );
        }
        s.push('\n');
    }
    for f in &an.fits {
        let _ = writeln!(s, "{} — {}", f.name, f.equation);
        for p in &f.params {
            let paper = p.paper.map(short).unwrap_or("-".into());
            let dev = if p.se > 0.0 {
                p.paper.map(|v| format!("{:+.1} SE", (p.value - v) / p.se)).unwrap_or_default()
            } else {
                String::new()
            };
            let _ = writeln!(s, "  {:>8} = {:>22}   paper {:>7}   {}", p.name, pm(p.value, p.se), paper, dev);
        }
        let q = fmt::fit_quality(f, "χ²_red", "scaled by sqrt(χ²_red)", "from the input errors (not scaled)");
        let _ = writeln!(s, "  {q}");
        if let Some(fl) = &f.flag {
            let _ = writeln!(s, "  note: {fl}");
        }
        s.push('\n');
    }
    if !an.comparisons.is_empty() {
        let _ = writeln!(s, "comparisons with the data (no fitted parameter):");
        for c in &an.comparisons {
            let _ = writeln!(
                s,
                "  {:<58} {:<6} n = {:>4}  χ²/n = {:>9.3}  rms rel. dev. = {:.3}",
                c.name, c.coefficients, c.n_points, c.chi2_per_point, c.rms_rel_dev
            );
        }
        s.push('\n');
    }
    s.push_str(&claims::render(an));
    if !an.skipped.is_empty() {
        let _ = writeln!(s, "skipped:");
        for k in &an.skipped {
            let _ = writeln!(s, "  {}: skipped: {}", k.name, k.why);
        }
        s.push('\n');
    }
    if !an.warnings.is_empty() {
        let _ = writeln!(s, "warnings ({}):", an.warnings.len());
        for w in an.warnings.iter().take(20) {
            let _ = writeln!(s, "  {w}");
        }
        if an.warnings.len() > 20 {
            let _ = writeln!(s, "  … {} more", an.warnings.len() - 20);
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_table_shows_ours_beside_the_paper() {
        let rows = synthetic::rows(&synthetic::SynthSpec::paper_default());
        let t = render_table(&analyse(&rows, &FitOptions::default(), None));
        assert!(t.contains("paper  0.6301") && t.contains("mu_star") && t.contains("eq14_contact"), "{t}");
        let t = render_table(&analyse(&[], &FitOptions::default(), None));
        assert!(t.contains("skipped: no rows at all"), "{t}");
    }
}
