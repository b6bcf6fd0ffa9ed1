//! Bad data gives clear skip messages, never a panic or a silent coefficient; and the
//! `sweep fit` binary on good and bad input.

use sim_core::outcome::names;
use sim_core::{Estimate, Outcome};
use std::path::Path;
use std::process::Command;
use sweep::fit::analysis::fit_names;
use sweep::fit::synthetic::{rows, SynthSpec};
use sweep::fit::{analyse, FitOptions};

fn why<'a>(an: &'a sweep::fit::Analysis, name: &str) -> &'a str {
    &an.skipped
        .iter()
        .find(|s| s.name.starts_with(name))
        .unwrap_or_else(|| panic!("{name} not skipped: {:?}", an.skipped))
        .why
}

#[test]
fn fit_no_rows_at_all() {
    let an = analyse(&[], &FitOptions::default(), None);
    assert!(an.fits.is_empty() && an.groups.is_empty());
    assert!(why(&an, fit_names::EQ13).contains("no rows"));
    assert!(why(&an, fit_names::EQ14_CONTACT).contains("no rows"));
}

#[test]
fn fit_no_steady_rows() {
    let mut r = rows(&SynthSpec::paper_default());
    for x in &mut r {
        x.result.outcome = Outcome::NotSteady;
    }
    r[0].result.outcome = Outcome::Unstable;
    let an = analyse(&r, &FitOptions::default(), None);
    assert!(an.all_fits().is_empty());
    assert!(why(&an, fit_names::EQ15).contains("no steady rows"), "{:?}", an.skipped);
    assert_eq!(an.provenance.n_steady, 0);
}

#[test]
fn fit_single_mu_m_skips_eq13_only() {
    let r = rows(&SynthSpec { mu_ms: vec![0.4], ..SynthSpec::paper_default() });
    let an = analyse(&r, &FitOptions::default(), None);
    assert!(why(&an, fit_names::EQ13).contains("single mu_m value (0.4)"), "{}", why(&an, fit_names::EQ13));
    assert!(an.fit(fit_names::EQ14_CONTACT).is_some());
    assert!(an.fit(fit_names::EQ15).is_some());
}

#[test]
fn fit_frictionless_only_skips_the_contact_law() {
    let r = rows(&SynthSpec { mu_ms: vec![0.0, 0.1], ..SynthSpec::paper_default() });
    let an = analyse(&r, &FitOptions::default(), None);
    assert!(why(&an, fit_names::EQ14_CONTACT).contains("mu_m >= 0.36"));
    assert!(an.fit(fit_names::EQ14_LUB).is_some());
}

#[test]
fn fit_leaves_imposed_volume_rows_out_with_a_warning() {
    // A sensitivity row (imposed φ, another roughness) with a wildly different
    // state must not move the coefficients of the main grid.
    let r = rows(&SynthSpec::paper_default());
    let base = analyse(&r, &FitOptions::default(), None);
    let mut with = r.clone();
    let mut extra = r[0].clone();
    extra.point_key = "sensitivity-row".into();
    extra.params.iv = None;
    extra.params.phi = Some(0.52);
    extra.params.roughness = 0.1;
    extra.result.observables.insert(names::PHI.into(), Estimate { mean: 0.3, sem: 0.001 });
    with.push(extra);
    let an = analyse(&with, &FitOptions::default(), None);
    assert_eq!(an.provenance.n_used, base.provenance.n_used);
    assert!(an.warnings.iter().any(|w| w.contains("1 steady imposed-volume row")), "{:?}", an.warnings);
    assert_eq!(an.all_fits().len(), base.all_fits().len());
    for (a, b) in an.all_fits().iter().zip(base.all_fits()) {
        assert_eq!(a.params, b.params, "{}", a.name);
    }
}

#[test]
fn fit_nans_are_ignored_with_a_warning() {
    let mut r = rows(&SynthSpec::paper_default());
    r[0].result.observables.insert(names::PHI.into(), Estimate { mean: f64::NAN, sem: 0.001 });
    for x in &mut r {
        x.result.observables.insert(names::MU_C.into(), Estimate { mean: f64::NAN, sem: f64::NAN });
    }
    let an = analyse(&r, &FitOptions::default(), None);
    assert_eq!(an.provenance.n_used, r.len() - 1);
    assert!(an.warnings.iter().any(|w| w.contains("phi")), "{:?}", an.warnings);
    assert!(an.warnings.iter().any(|w| w.contains("mu_c is not finite")));
    assert!(why(&an, fit_names::EQ14_CONTACT).contains("0 usable point"), "{}", why(&an, fit_names::EQ14_CONTACT));
    for f in an.all_fits() {
        assert!(f.params.iter().all(|p| p.value.is_finite() && p.se.is_finite()), "{}", f.name);
    }
}

#[test]
fn fit_too_few_points() {
    let r = rows(&SynthSpec { mu_ms: vec![0.0, 0.2, 0.4], ivs: vec![1e-3, 1e-2], ..SynthSpec::paper_default() });
    let an = analyse(&r, &FitOptions::default(), None);
    assert!(why(&an, "phi_m by the power law").contains("at least 3 needed"));
    assert!(why(&an, fit_names::EQ14_CONTACT).contains("at least 3 needed"));
    // φ_m falls back to the Boyer form, and the group says so.
    assert!(an.groups.iter().all(|g| g.method.contains("power law failed")));
    assert!(an.fit(fit_names::EQ13).is_some());
}

#[test]
fn fit_zero_sem_rows_are_fitted_with_the_floor() {
    let mut r = rows(&SynthSpec::paper_default());
    for x in &mut r {
        for e in x.result.observables.values_mut() {
            e.sem = 0.0;
        }
    }
    let an = analyse(&r, &FitOptions::default(), None);
    let c = an.fit(fit_names::EQ14_CONTACT).unwrap();
    assert!(c.params.iter().all(|p| p.se.is_finite() && p.se > 0.0));
}

fn sweep_bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sweep"))
}

#[test]
fn fit_cli_on_the_fixture_prints_json_and_tables() {
    let fx = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/fit/rows.json");
    let out = sweep_bin().args(["fit", "--rows"]).arg(&fx).arg("--json").output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["fits"].as_array().unwrap().len(), 5);
    assert_eq!(v["provenance"]["model_version"], sim_core::MODEL_VERSION);
    assert_eq!(v["provenance"]["git_revision"], sweep::GIT_REVISION);
    let out = sweep_bin().args(["fit", "--rows"]).arg(&fx).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("eq14_contact") && text.contains("paper"), "{text}");
}

#[test]
fn fit_cli_on_bad_input_says_what_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let empty = dir.path().join("empty.json");
    std::fs::write(&empty, "[]").unwrap();
    let out = sweep_bin().args(["fit", "--rows"]).arg(&empty).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no fit could be made") && err.contains("no rows at all"), "{err}");
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, "{not json").unwrap();
    let out = sweep_bin().args(["fit", "--rows"]).arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad.json"));
    let out = sweep_bin().args(["fit", "--db"]).arg(dir.path().join("missing.db")).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.db"));
    let out = sweep_bin().args(["fit", "--rows"]).arg(&empty).arg("--iv-max=-1").output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--iv-max"));
}
