//! `sweep refine`: the next points of a campaign, placed where they shrink the uncertainty
//! of φ_m most, so that a researcher grows a campaign instead of planning a dense grid.
//!
//! φ_m of a μ_m group comes from the paper's power law φ = φ_m (1 − A I_v^α) over the points with
//! I_v ≤ `iv_max` (see [`super::analysis::GroupPhiM`]). Around the current best fit θ = (φ_m, A, α)
//! the Fisher information of the group's points is F = Σ_k J_k J_kᵀ / σ_k², with
//! J = ∂φ/∂θ = (1 − A I^α, −φ_m I^α, −φ_m A I^α ln I) and σ_k the standard error the fit weights
//! the point with; the variance of φ_m is (F⁻¹)₀₀. A new point at I_v = c with the group's
//! typical error σ_c adds J_c J_cᵀ/σ_c² (a rank-one update). Points are chosen greedily, one at a
//! time, each the candidate that lowers (F⁻¹)₀₀ most: a sequential A-optimal design for φ_m
//! (Fedorov 1972). Candidates are quarter decades of I_v in [`RefineOptions::iv_min`, `iv_max`]
//! not already within 10 % of a point of the group, each used at most once.
//!
//! The expected standard errors are the linearised ones; after the points have run, `sweep fit`
//! gives the real ones.

use nalgebra::{Matrix3, Vector3};
use std::fmt::Write as _;

use super::analysis::{groups, Analysis};
use super::lsq::{self, Point};

/// What to propose.
#[derive(Clone, Debug, PartialEq)]
pub struct RefineOptions {
    /// New points per μ_m group.
    pub per_group: usize,
    /// Smallest I_v proposed (low I_v costs long transients and layers next to walls, §II D).
    pub iv_min: f64,
}

impl Default for RefineOptions {
    fn default() -> Self {
        RefineOptions { per_group: 3, iv_min: 1e-4 }
    }
}

/// One proposed point.
#[derive(Clone, Debug, PartialEq)]
pub struct Proposal {
    /// μ_m of the group.
    pub mu_m: f64,
    /// Imposed I_v.
    pub iv: f64,
    /// Linearised standard error of φ_m before this point (with the points proposed before it).
    pub se_before: f64,
    /// After it.
    pub se_after: f64,
}

/// A group that gets no proposal, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct NoProposal {
    /// μ_m of the group.
    pub mu_m: f64,
    /// Why.
    pub why: String,
}

/// The proposals of all groups.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Plan {
    /// Proposed points, group by group, in the order chosen.
    pub points: Vec<Proposal>,
    /// Groups left alone.
    pub skipped: Vec<NoProposal>,
}

fn jacobian(iv: f64, th: &[f64; 3]) -> Vector3<f64> {
    let (phi_m, a, alpha) = (th[0], th[1], th[2]);
    let p = iv.powf(alpha);
    Vector3::new(1.0 - a * p, -phi_m * p, -phi_m * a * p * iv.ln())
}

fn var_phi_m(f: &Matrix3<f64>) -> Option<f64> {
    f.try_inverse().map(|c| c[(0, 0)]).filter(|v| v.is_finite() && *v > 0.0)
}

/// Candidate I_v: quarter decades in [lo, hi].
fn candidates(lo: f64, hi: f64) -> Vec<f64> {
    let (k0, k1) = ((lo.log10() * 4.0).ceil() as i32, (hi.log10() * 4.0).floor() as i32);
    // Rounded to 6 significant digits so that they read as written in the campaign file.
    (k0..=k1).map(|k| round6(10f64.powf(k as f64 / 4.0))).collect()
}

fn round6(v: f64) -> f64 {
    format!("{v:.5e}").parse().unwrap_or(v)
}

/// Linearised standard error of φ_m for a group's points plus extra I_v values with error
/// `sigma_new`, around the fit θ; `None` when the information matrix is singular.
pub fn expected_se(pts: &[(f64, f64)], extra: &[f64], sigma_new: f64, th: &[f64; 3]) -> Option<f64> {
    let mut f = Matrix3::zeros();
    for &(iv, s) in pts {
        let j = jacobian(iv, th);
        f += j * j.transpose() / (s * s);
    }
    for &iv in extra {
        let j = jacobian(iv, th);
        f += j * j.transpose() / (sigma_new * sigma_new);
    }
    var_phi_m(&f).map(f64::sqrt)
}

/// Proposes the next points of every μ_m group of `an`.
pub fn plan(an: &Analysis, ro: &RefineOptions) -> Plan {
    let fo = &an.options;
    let mut out = Plan::default();
    for (mu_m, group) in groups(&an.data) {
        let Some(gp) = an.groups.iter().find(|g| (g.mu_m - mu_m).abs() < 1e-9) else {
            out.skipped.push(NoProposal { mu_m, why: "no φ_m for this group".into() });
            continue;
        };
        let Some(fit) = gp.power_law.as_ref() else {
            out.skipped.push(NoProposal {
                mu_m,
                why: format!(
                    "the power-law fit of φ_m failed ({}); add points at I_v ≤ {} first",
                    gp.method, fo.iv_max
                ),
            });
            continue;
        };
        let th = [
            fit.get("phi_m").unwrap_or(f64::NAN),
            fit.get("A").unwrap_or(f64::NAN),
            fit.get("alpha").unwrap_or(f64::NAN),
        ];
        let low: Vec<(f64, f64)> = group
            .iter()
            .filter(|p| p.iv <= fo.iv_max)
            .map(|p| {
                let pt = Point { x: [p.iv, 0.0], y: p.phi.mean, sem: p.phi.sem, key: String::new() };
                (p.iv, lsq::sigma(&pt, fo.sem_floor))
            })
            .collect();
        // A new point's error: the median of the group's (φ's error barely depends on I_v).
        let mut sig: Vec<f64> = low.iter().map(|p| p.1).collect();
        sig.sort_by(f64::total_cmp);
        let sigma_new = sig[sig.len() / 2];
        let mut taken: Vec<f64> = Vec::new();
        let mut pool: Vec<f64> = candidates(ro.iv_min, fo.iv_max)
            .into_iter()
            .filter(|c| low.iter().all(|(iv, _)| (c / iv - 1.0).abs() > 0.1))
            .collect();
        for _ in 0..ro.per_group {
            let Some(before) = expected_se(&low, &taken, sigma_new, &th) else {
                out.skipped.push(NoProposal { mu_m, why: "the points do not determine φ_m, A and α".into() });
                break;
            };
            let best = pool
                .iter()
                .enumerate()
                .filter_map(|(k, &c)| {
                    let mut with = taken.clone();
                    with.push(c);
                    expected_se(&low, &with, sigma_new, &th).map(|se| (k, c, se))
                })
                .min_by(|a, b| a.2.total_cmp(&b.2));
            let Some((k, c, after)) = best else { break };
            pool.remove(k);
            taken.push(c);
            out.points.push(Proposal { mu_m, iv: c, se_before: before, se_after: after });
        }
    }
    out
}

/// The proposals as a campaign block to append to the campaign file (TOML comments say why).
pub fn block_text(plan: &Plan, name: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "\n# Added by `sweep refine`: points chosen to shrink the standard error of φ_m");
    let _ = writeln!(s, "# (sequential A-optimal design on the power law φ = φ_m(1 − A I_v^α), linearised).");
    let mut mus: Vec<f64> = plan.points.iter().map(|p| p.mu_m).collect();
    mus.dedup();
    for mu in &mus {
        let ps: Vec<&Proposal> = plan.points.iter().filter(|p| p.mu_m == *mu).collect();
        if let (Some(a), Some(b)) = (ps.first(), ps.last()) {
            let _ = writeln!(s, "# μ_m = {mu}: expected SE(φ_m) {:.4} → {:.4}", a.se_before, b.se_after);
        }
    }
    let _ = writeln!(s, "[[block]]\nname = \"{name}\"\npoints = [");
    for p in &plan.points {
        let _ = writeln!(s, "    {{ mu_m = {}, iv = {} }},", p.mu_m, p.iv);
    }
    s.push_str("]\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::analysis::{analyse, FitOptions};
    use crate::fit::synthetic::{rows, SynthSpec};

    fn spec(ivs: Vec<f64>, seed: u64) -> SynthSpec {
        SynthSpec { mu_ms: vec![0.4], ivs, seed, phi_noise: 0.002, ..SynthSpec::paper_default() }
    }

    fn se_phi_m(ivs: &[f64], seed: u64) -> f64 {
        let r = rows(&spec(ivs.to_vec(), seed));
        let an = analyse(&r, &FitOptions::default(), None);
        an.groups[0].power_law.as_ref().and_then(|f| f.se("phi_m")).expect("power law fits")
    }

    #[test]
    fn refined_points_shrink_phi_m_faster_than_grid_points() {
        // A coarse start: I_v = 10⁻³ … 10⁻¹ in decades plus the half decade 3·10⁻².
        let start = vec![1e-3, 1e-2, 3.16228e-2, 0.1];
        let r = rows(&spec(start.clone(), 1));
        let an = analyse(&r, &FitOptions::default(), None);
        let ro = RefineOptions { per_group: 3, iv_min: 1e-4 };
        let plan = plan(&an, &ro);
        assert_eq!(plan.points.len(), 3, "{plan:?}");
        let refined: Vec<f64> = plan.points.iter().map(|p| p.iv).collect();
        // The same number of points on the grid a planner would add: the missing half decades.
        let grid = [3.16228e-4, 3.16228e-3, 1e-4];
        // The expected errors decrease point by point.
        for w in plan.points.windows(2) {
            assert!(w[1].se_before <= w[0].se_before + 1e-15 && w[0].se_after < w[0].se_before);
        }
        // Realised errors, refitting noisy synthetic data at both designs over 12 seeds.
        let (mut sr, mut sg) = (0.0, 0.0);
        for seed in 0..12 {
            let mut a = start.clone();
            a.extend(&refined);
            let mut b = start.clone();
            b.extend(grid);
            sr += se_phi_m(&a, 100 + seed);
            sg += se_phi_m(&b, 100 + seed);
        }
        eprintln!("refined {refined:?}: mean SE(φ_m) {:.5}; grid {grid:?}: {:.5}", sr / 12.0, sg / 12.0);
        assert!(sr < sg, "refined design {sr} should beat the grid {sg}");
        let text = block_text(&plan, "refine-1");
        assert!(
            text.contains("[[block]]")
                && text.contains("name = \"refine-1\"")
                && text.matches("mu_m = 0.4").count() >= 3
        );
    }

    #[test]
    fn candidates_are_quarter_decades_rounded() {
        let c = candidates(1e-3, 0.1);
        assert_eq!(c.len(), 9);
        assert_eq!(c[0], 1e-3);
        assert_eq!(c[2], 3.16228e-3);
        assert_eq!(*c.last().unwrap(), 0.1);
    }

    #[test]
    fn a_group_without_a_power_law_fit_is_skipped_with_a_reason() {
        let r = rows(&spec(vec![0.5, 1.0, 3.0], 2));
        let an = analyse(&r, &FitOptions::default(), None);
        let p = plan(&an, &RefineOptions::default());
        assert!(p.points.is_empty());
        assert_eq!(p.skipped.len(), 1, "{p:?}");
    }
}
