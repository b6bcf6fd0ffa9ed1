//! Regression test of the validation campaign: re-fits the committed
//! export `docs/validation/paper-small.csv` (`sweep export --format csv` of the
//! `campaigns/paper-small.toml` store) with `sweep fit`'s analysis and checks
//!
//! 1. the physics the paper states, independent of any fitted number: inertial
//!    stress below 1 % everywhere, the tangential share of the lubrication
//!    stress near 1/3, φ falling and μ rising with I_v in every μ_m group,
//!    φ_m falling with μ_m;
//! 2. the targets of the issue that the data meets (φ_m within ±0.015 of
//!    Eq. 13 where it does);
//! 3. the fitted coefficients against the values recorded in
//!    `docs/validation/README.md` (golden numbers, tolerance 3 of their
//!    standard errors), so that a re-run of the campaign with broken physics,
//!    or a change in the fits, fails here. Where we disagree with the paper the
//!    README says by how much; the golden values are ours, not the paper's;
//! 4. μ(I_v) of the frictional groups against Boyer et al.'s experimental
//!    correlation, which the paper reports its data to match.
//!
//! When the campaign is re-run and the CSV replaced, update the golden values
//! from `sweep fit --rows docs/validation/paper-small.csv`.

use sim_core::outcome::names;
use sweep::fit::analysis::fit_names;
use sweep::fit::{analyse, FitOptions};
use sweep::store::ResultRow;

fn rows() -> Vec<ResultRow> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/validation/paper-small.csv");
    sweep::fit::read_rows_file(&path, Some("paper-small")).expect("read the committed validation CSV")
}

fn obs(r: &ResultRow, name: &str) -> Option<f64> {
    r.result.observables.get(name).map(|e| e.mean)
}

#[test]
fn validation_rows_obey_the_papers_stated_physics() {
    let rows = rows();
    let steady: Vec<&ResultRow> =
        rows.iter().filter(|r| r.result.outcome == sim_core::Outcome::Steady && r.params.iv.is_some()).collect();
    assert!(steady.len() >= 20, "expected the validation campaign's steady rows, got {}", steady.len());
    for r in &rows {
        if let Some(f) = obs(r, names::INERTIAL_FRAC) {
            assert!(f.abs() < 0.01, "{}: inertial share {f} (paper: below 1 %)", r.point_key);
        }
    }
    for r in &steady {
        let s = obs(r, names::LUB_SHEAR_SHARE).expect("lubrication shear share");
        assert!((0.15..0.45).contains(&s), "{}: tangential share of lubrication {s} (paper ≈ 1/3)", r.point_key);
    }
    // Within each μ_m: φ falls and μ rises with I_v (imposed-pressure rows, by measured I_v).
    let mut mus: Vec<f64> = steady.iter().map(|r| r.params.mu_m).collect();
    mus.sort_by(f64::total_cmp);
    mus.dedup();
    for mu_m in mus {
        let mut g: Vec<(f64, f64, f64)> = steady
            .iter()
            .filter(|r| r.params.mu_m == mu_m)
            .map(|r| (obs(r, names::IV).unwrap(), obs(r, names::PHI).unwrap(), obs(r, names::MU).unwrap()))
            .collect();
        g.sort_by(|a, b| a.0.total_cmp(&b.0));
        for w in g.windows(2) {
            assert!(w[1].1 < w[0].1 + 0.003, "μ_m = {mu_m}: φ does not fall with I_v: {w:?}");
            assert!(w[1].2 > w[0].2 - 0.02, "μ_m = {mu_m}: μ does not rise with I_v: {w:?}");
        }
    }
}

/// (μ_m, φ_m, SE) recorded in docs/validation/README.md.
const PHI_M: &[(f64, f64, f64)] = &[
    (0.0, 0.61154, 0.01990),
    (0.2, 0.58662, 0.01809),
    (0.4, 0.58321, 0.02869),
    (0.5, 0.57026, 0.02387),
    (1.0, 0.57966, 0.04557),
];
/// (fit, parameter, value, SE) recorded in docs/validation/README.md.
const COEFFS: &[(&str, &str, f64, f64)] = &[
    ("eq13_phi_m_of_mu_m", "phi0", 0.611614, 0.01986),
    ("eq13_phi_m_of_mu_m", "Delta", 0.0386408, 0.03542),
    ("eq13_phi_m_of_mu_m", "mu_star", 0.191373, 0.4353),
    ("eq15_n", "n", 0.433540, 0.01855), // over I_v ≤ 0.1 (`eq15_iv_max`)
    ("eq14_contact", "mu1", 0.420316, 0.009194),
    ("eq14_contact", "mu2", 0.841261, 0.009852),
    ("eq14_contact", "I0", 0.0107892, 0.001285),
    ("eq14_lub_measured_phi", "eta_int", 2.65369, 0.02368),
    ("eq14_lub_eq15_phi", "eta_int", 2.58261, 0.04035),
];
/// μ_m groups whose φ_m meets the ±0.015 target against Eq. 13.
const EQ13_MET: &[f64] = &[0.2, 0.4, 0.5];

#[test]
fn validation_fits_reproduce_the_recorded_coefficients() {
    let an = analyse(&rows(), &FitOptions::default(), Some("paper-small"));
    let p = &an.paper;
    // φ_m decreases with friction: checked on the fixed-exponent estimate φ_m/(1 + I_v^½)
    // (SE ≤ 0.006), which resolves the order; the retained power-law φ_m of μ_m = 1 carries
    // ±0.046 and is not ordered against μ_m = 0.5 (0.580 against 0.570).
    let mut prev = f64::INFINITY;
    for g in &an.groups {
        let fixed = g.boyer.as_ref().and_then(|f| f.get("phi_m")).expect("φ_m with the exponent ½");
        assert!(fixed < prev, "φ_m/(1 + I_v^½) does not fall with μ_m at μ_m = {}: {fixed} after {prev}", g.mu_m);
        prev = fixed;
    }
    for &(mu_m, phi_m, se) in PHI_M {
        let g = an.groups.iter().find(|g| g.mu_m == mu_m).unwrap_or_else(|| panic!("no group μ_m = {mu_m}"));
        assert!(
            (g.phi_m - phi_m).abs() <= 3.0 * se.max(1e-3),
            "φ_m(μ_m = {mu_m}) = {} vs recorded {phi_m} ± {se}",
            g.phi_m
        );
    }
    for &mu_m in EQ13_MET {
        let g = an.groups.iter().find(|g| g.mu_m == mu_m).unwrap();
        let eq13 = sweep::fit::laws::eq13_phi_m(mu_m, p.phi0, p.delta, p.mu_star);
        assert!((g.phi_m - eq13).abs() <= 0.015, "φ_m(μ_m = {mu_m}) = {} vs Eq. 13 {eq13}", g.phi_m);
    }
    for &(fit, param, value, se) in COEFFS {
        let f = an.fit(fit).unwrap_or_else(|| panic!("fit {fit} missing: skipped = {:?}", an.skipped));
        let v = f.get(param).unwrap();
        assert!((v - value).abs() <= 3.0 * se, "{fit}: {param} = {v} vs recorded {value} ± {se}");
    }
    let _ = fit_names::EQ15;
}

/// μ(I_v) against Boyer et al.'s correlation of their imposed-pressure experiments
/// (appendix A1–A2), which the paper reports its data to match (Fig. 5): the
/// frictional groups at measured I_v ≤ 0.1, rms of μ/μ_Boyer − 1 recorded in
/// docs/validation/README.md as 4.6, 5.6 and 6.5 % for μ_m = 0.4, 0.5, 1 (bound 8 %).
/// The paper's own Eq. 14 is 17–18 % rms off the same correlation at the same
/// points, which the second assertion checks from the formulas alone.
#[test]
fn frictional_mu_follows_boyers_experimental_correlation() {
    use sweep::fit::analysis::{BOYER_COMPARISON, BOYER_IV_MAX};
    use sweep::fit::laws::{eq13_phi_m, eq14_mu, Correlation, PAPER};
    let rows = rows();
    for mu_m in [0.4, 0.5, 1.0] {
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.result.outcome == sim_core::Outcome::Steady && r.params.iv.is_some() && r.params.mu_m == mu_m)
            .map(|r| (obs(r, names::IV).unwrap(), obs(r, names::MU).unwrap()))
            .filter(|&(iv, _)| iv <= BOYER_IV_MAX)
            .collect();
        assert!(pts.len() >= 4, "μ_m = {mu_m}: {} points at I_v ≤ 0.1", pts.len());
        let rms = |f: &dyn Fn(f64, f64) -> f64| {
            (pts.iter().map(|&(iv, mu)| f(iv, mu).powi(2)).sum::<f64>() / pts.len() as f64).sqrt()
        };
        let ours = rms(&|iv, mu| mu / Correlation::Boyer.mu(iv) - 1.0);
        assert!(ours < 0.08, "μ_m = {mu_m}: μ is {:.1} % rms off Boyer's correlation", 100.0 * ours);
        let phi_m = eq13_phi_m(mu_m, PAPER.phi0, PAPER.delta, PAPER.mu_star);
        let paper = rms(&|iv, _| eq14_mu(iv, phi_m, &PAPER) / Correlation::Boyer.mu(iv) - 1.0);
        assert!((0.15..0.20).contains(&paper), "μ_m = {mu_m}: Eq. 14 is {:.1} % rms off Boyer's", 100.0 * paper);
    }
    // `sweep fit` reports the same comparison over the pooled frictional rows.
    let an = analyse(&rows, &FitOptions::default(), Some("paper-small"));
    let c = an.comparisons.iter().find(|c| c.name == BOYER_COMPARISON).expect("the Boyer comparison in the analysis");
    assert_eq!(c.n_points, 15);
    assert!(c.rms_rel_dev < 0.08, "pooled: {:.1} % rms off Boyer's", 100.0 * c.rms_rel_dev);
}

/// The campaign that reproduces the paper (`campaigns/paper-as-run.toml`, the couples of
/// Eqs. 8–9 off), re-fitted from its committed export `docs/validation/as-run/paper-as-run.csv`:
/// the checks recorded in docs/validation/README.md ("Reproducing the paper"), and the
/// couples' effect against the full-model rows of `paper-small.csv` (Eq. 8 as printed):
/// without them the frictional packings are denser, φ_m(μ_m) and Eq. 15's exponent come to
/// the paper's, and more checks hold.
#[test]
fn the_as_run_campaign_reproduces_the_papers_solid_fraction() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/validation/as-run/paper-as-run.csv");
    let as_run = sweep::fit::read_rows_file(&path, Some("paper-as-run")).expect("read the as-run CSV");
    assert!(as_run.iter().all(|r| r.params.rolling == Some(sim_core::RollingKind::Off)));
    let an = analyse(&as_run, &FitOptions::default(), Some("paper-as-run"));
    let full = analyse(&rows(), &FitOptions::default(), Some("paper-small"));
    let held = |a: &sweep::fit::Analysis, name: &str| {
        let c = a.checks.iter().find(|c| c.name.starts_with(name)).unwrap_or_else(|| panic!("check {name}"));
        (c.held, c.total)
    };
    // Recorded: φ 28/35, μ 14/27, n 1/1, μ₁ μ₂ I₀ 1/3 (44/66); the full model 17/35, 10/27, 0/1, 1/3.
    assert_eq!(held(&an, "phi within"), (28, 35));
    assert_eq!(held(&an, "mu within"), (14, 27));
    assert_eq!(held(&an, "Eq. 15's n"), (1, 1));
    assert_eq!(held(&full, "phi within"), (17, 35));
    assert_eq!(held(&full, "Eq. 15's n"), (0, 1));
    let n = an.fit(fit_names::EQ15).and_then(|f| f.get("n")).unwrap();
    assert!((n - 0.520).abs() < 0.01, "n = {n}");
    // φ_m with the exponent ½ within 0.005 of Eq. 13 at every μ_m, and above the full model's
    // for every frictional group.
    for g in &an.groups {
        let fixed = g.boyer.as_ref().and_then(|f| f.get("phi_m")).unwrap();
        let p = &an.paper;
        let eq13 = sweep::fit::laws::eq13_phi_m(g.mu_m, p.phi0, p.delta, p.mu_star);
        assert!((fixed - eq13).abs() < 0.005, "μ_m = {}: φ_m {fixed} vs Eq. 13 {eq13}", g.mu_m);
        let other = full.groups.iter().find(|h| h.mu_m == g.mu_m).and_then(|h| h.boyer.as_ref()?.get("phi_m")).unwrap();
        if g.mu_m > 0.0 {
            assert!(fixed > other + 0.005, "μ_m = {}: {fixed} vs the full model's {other}", g.mu_m);
        }
    }
}
