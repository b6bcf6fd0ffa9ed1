//! Synthetic data from known coefficients with deterministic noise: the fits recover them
//! within 3 reported standard errors, and a wrong model is detected.

use sim_core::outcome::names;
use sim_core::Estimate;
use sweep::fit::analysis::fit_names;
use sweep::fit::laws::{self, PaperCoefficients, PAPER};
use sweep::fit::synthetic::{rows, Rng, SynthSpec};
use sweep::fit::{analyse, Fit, FitOptions};
use sweep::store::ResultRow;

fn logspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n).map(|i| 10f64.powf(a.log10() + (b.log10() - a.log10()) * i as f64 / (n - 1) as f64)).collect()
}

fn within(f: &Fit, name: &str, truth: f64, k: f64) {
    let (v, se) = (f.get(name).unwrap(), f.se(name).unwrap());
    assert!(se > 0.0 && se.is_finite(), "{}: {name} se {se}", f.name);
    assert!((v - truth).abs() < k * se, "{}: {name} = {v} ± {se}, truth {truth} ({:.1} SE)", f.name, (v - truth) / se);
}

fn set(r: &mut ResultRow, name: &str, mean: f64, sem: f64) {
    r.result.observables.insert(name.to_string(), Estimate { mean, sem });
}

const TRUE: PaperCoefficients =
    PaperCoefficients { phi0: 0.62, delta: 0.07, mu_star: 0.3, mu1: 0.33, mu2: 0.75, i0: 0.02, eta_int: 2.2, n: 0.45 };

#[test]
fn fit_phi_m_power_law_and_eq13_recover_known_coefficients() {
    // φ = φ_m(μ_m) (1 − A I_v^α) exactly (the paper's definition of φ_m), noise 5e-4 on φ.
    let (a, alpha, noise) = (0.9, 0.48, 5e-4);
    let spec = SynthSpec {
        mu_ms: vec![0.0, 0.15, 0.3, 0.5, 0.8, 1.2, 2.0],
        ivs: logspace(1e-4, 0.1, 7),
        coeffs: TRUE,
        seed: 7,
        ..SynthSpec::paper_default()
    };
    let mut rs = rows(&spec);
    let mut rng = Rng::new(99);
    for r in &mut rs {
        let pm = laws::eq13_phi_m(r.params.mu_m, TRUE.phi0, TRUE.delta, TRUE.mu_star);
        let iv = r.params.iv.unwrap();
        set(r, names::PHI, pm * (1.0 - a * iv.powf(alpha)) + noise * rng.normal(), noise);
    }
    let an = analyse(&rs, &FitOptions { sem_floor: 0.0, ..FitOptions::default() }, None);
    assert_eq!(an.groups.len(), 7);
    for g in &an.groups {
        let pl = g.power_law.as_ref().expect("power-law fit");
        let pm = laws::eq13_phi_m(g.mu_m, TRUE.phi0, TRUE.delta, TRUE.mu_star);
        within(pl, "phi_m", pm, 3.0);
        within(pl, "A", a, 3.0);
        within(pl, "alpha", alpha, 3.0);
        assert_eq!(g.method, "power law");
        assert!(g.se >= g.se_stat);
    }
    let f = an.fit(fit_names::EQ13).expect("Eq. 13 fitted");
    for (n, t) in [("phi0", TRUE.phi0), ("Delta", TRUE.delta), ("mu_star", TRUE.mu_star)] {
        within(f, n, t, 3.0);
    }
    assert_eq!(f.dof, 4);
}

#[test]
fn fit_contact_lubrication_and_n_recover_known_coefficients() {
    let spec = SynthSpec {
        mu_ms: vec![0.4, 0.7, 1.0],
        ivs: logspace(1e-4, 5.0, 12),
        coeffs: TRUE,
        rel_noise: 0.02,
        phi_noise: 5e-4,
        seed: 11,
        ..SynthSpec::paper_default()
    };
    // Eq. 15's exponent over the whole range of the rows; over the paper's I_v ≤ 0.1 (the
    // default) it is 5 % low here, the bias of the power-law φ_m of each group on data that
    // follow Eq. 15 exactly (checked below).
    let all = FitOptions { eq15_iv_max: 10.0, ..FitOptions::default() };
    let an = analyse(&rows(&spec), &all, None);
    let low = analyse(&rows(&spec), &FitOptions::default(), None);
    let n_low = low.fit(fit_names::EQ15).and_then(|f| f.get("n")).expect("Eq. 15 fit over I_v <= 0.1");
    assert!((n_low / TRUE.n - 1.0).abs() < 0.10, "n over I_v <= 0.1 = {n_low}, truth {}", TRUE.n);
    let c = an.fit(fit_names::EQ14_CONTACT).expect("contact fit");
    within(c, "mu1", TRUE.mu1, 3.0);
    within(c, "mu2", TRUE.mu2, 3.0);
    within(c, "I0", TRUE.i0, 3.0);
    assert_eq!(c.n_points, 36);
    let l = an.fit(fit_names::EQ14_LUB).expect("lubrication fit");
    within(l, "eta_int", TRUE.eta_int, 3.0);
    let n = an.fit(fit_names::EQ15).expect("Eq. 15 fit");
    within(n, "n", TRUE.n, 3.0);
    // And far from the paper's values, so the test could fail if the truth were ignored.
    assert!((c.get("I0").unwrap() - PAPER.i0).abs() > 3.0 * c.se("I0").unwrap());
    assert!(c.flag.is_none() && l.flag.is_none(), "{:?} {:?}", c.flag, l.flag);
}

#[test]
fn fit_lubrication_with_eq15_phi_recovers_eta() {
    // With n = 1/2 the second form of the lubrication part is exact too.
    let spec = SynthSpec {
        coeffs: PaperCoefficients { eta_int: 2.8, n: 0.5, ..TRUE },
        ivs: logspace(1e-4, 5.0, 10),
        seed: 5,
        ..SynthSpec::paper_default()
    };
    let an = analyse(&rows(&spec), &FitOptions::default(), None);
    within(an.fit(fit_names::EQ14_LUB_EQ15).unwrap(), "eta_int", 2.8, 3.0);
    within(an.fit(fit_names::EQ14_LUB).unwrap(), "eta_int", 2.8, 3.0);
}

fn contact_rows(f: impl Fn(f64) -> f64) -> Vec<ResultRow> {
    let spec = SynthSpec {
        mu_ms: vec![0.5, 1.0],
        ivs: logspace(1e-4, 5.0, 12),
        rel_noise: 0.01,
        seed: 3,
        ..SynthSpec::paper_default()
    };
    let mut rs = rows(&spec);
    let mut rng = Rng::new(1);
    for r in &mut rs {
        let m = f(r.params.iv.unwrap());
        set(r, names::MU_C, m * (1.0 + 0.01 * rng.normal()), 0.01 * m);
    }
    rs
}

#[test]
fn fit_detects_a_wrong_contact_model_by_chi2() {
    // μ_C linear in log I_v over five decades: the sigmoid of Eq. 14 fits it badly.
    let rs = contact_rows(|iv| 0.36 + 0.08 * (iv.log10() + 4.0));
    let an = analyse(&rs, &FitOptions::default(), None);
    let c = an.fit(fit_names::EQ14_CONTACT).unwrap_or_else(|| panic!("{:?}", an.skipped));
    assert!(c.reduced_chi2.unwrap() > 10.0, "chi2_red {:?}", c.reduced_chi2);
    assert!(c.flag.as_deref().unwrap_or("").contains("rejected"), "{:?}", c.flag);
    assert!(c.se_scaled_by_chi2);
}

#[test]
fn fit_rejects_a_wrong_contact_model_running_out_of_range() {
    // μ_C with a bump in log I_v: the best sigmoid needs μ₁ < 0, which is rejected, not reported.
    let rs = contact_rows(|iv| 0.4 + 0.3 * (-(iv.log10() + 2.0).powi(2)).exp());
    let an = analyse(&rs, &FitOptions::default(), None);
    assert!(an.fit(fit_names::EQ14_CONTACT).is_none());
    let s = an.skipped.iter().find(|s| s.name == fit_names::EQ14_CONTACT).expect("skipped");
    assert!(s.why.contains("physical range"), "{}", s.why);
}

#[test]
fn fit_detects_a_wrong_lubrication_model() {
    // μ_L = I_v (1 − φ/0.6)^{−2} (Krieger–Dougherty), fitted with I_v (1 − φ)^{−[η]}.
    let spec = SynthSpec { ivs: logspace(1e-4, 5.0, 10), seed: 4, ..SynthSpec::paper_default() };
    let mut rs = rows(&spec);
    for r in &mut rs {
        let iv = r.params.iv.unwrap();
        let phi = r.result.observables[names::PHI].mean;
        let m = iv * (1.0 - phi / 0.64).powi(-2);
        set(r, names::MU_L, m, 0.02 * m);
    }
    let an = analyse(&rs, &FitOptions::default(), None);
    let l = an.fit(fit_names::EQ14_LUB).expect("fit converges");
    assert!(l.reduced_chi2.unwrap() > 10.0, "{:?}", l.reduced_chi2);
    assert!(l.flag.is_some());
}

#[test]
fn fit_understated_errors_scale_the_standard_errors() {
    // Noise three times the reported sem: χ²_red ≈ 9, SE scaled, truth still within 3 SE.
    let spec = SynthSpec {
        mu_ms: vec![0.4, 1.0],
        ivs: logspace(1e-4, 5.0, 12),
        coeffs: TRUE,
        seed: 21,
        ..SynthSpec::paper_default()
    };
    let mut rs = rows(&spec);
    let mut rng = Rng::new(8);
    for r in &mut rs {
        let iv = r.params.iv.unwrap();
        let m = laws::mu_contact(iv, TRUE.mu1, TRUE.mu2, TRUE.i0);
        set(r, names::MU_C, m * (1.0 + 0.03 * rng.normal()), 0.01 * m);
    }
    let an = analyse(&rs, &FitOptions { sem_floor: 0.0, ..FitOptions::default() }, None);
    let c = an.fit(fit_names::EQ14_CONTACT).unwrap();
    let red = c.reduced_chi2.unwrap();
    assert!(red > 4.0 && red < 20.0, "{red}");
    assert!(c.se_scaled_by_chi2);
    within(c, "mu1", TRUE.mu1, 3.0);
    within(c, "mu2", TRUE.mu2, 3.0);
    within(c, "I0", TRUE.i0, 3.0);
}
