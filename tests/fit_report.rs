//! The report renders every figure from the synthetic fixture `tests/fixtures/fit/rows.json`.

use std::path::{Path, PathBuf};
use sweep::fit::synthetic::{rows, SynthSpec};
use sweep::fit::{analyse, read_rows_file, FitOptions};

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/fit/rows.json")
}

/// Regenerates the fixture: `cargo test --test fit_report -- --ignored regenerate`.
#[test]
#[ignore]
fn regenerate_fixture() {
    let r = rows(&SynthSpec::paper_default());
    std::fs::write(fixture(), serde_json::to_string_pretty(&r).unwrap() + "\n").unwrap();
}

#[test]
fn fit_fixture_is_the_generator_output() {
    // Compare what the fits read (control parameters and observables), not the
    // whole Params: a change of an unrelated default must not break the fixture.
    let stored = read_rows_file(&fixture(), None).expect("fixture readable");
    let generated = rows(&SynthSpec::paper_default());
    let view = |r: &sweep::store::ResultRow| {
        (r.point_key.clone(), r.params.iv, r.params.phi, r.params.mu_m, r.result.outcome, r.result.observables.clone())
    };
    assert_eq!(stored.len(), 24);
    assert_eq!(
        stored.iter().map(view).collect::<Vec<_>>(),
        generated.iter().map(view).collect::<Vec<_>>(),
        "run the ignored test regenerate_fixture"
    );
}

const FIGURES: [&str; 10] = [
    "fig4_eta_r_phi",
    "fig5_mu_iv",
    "fig6a_phi_iv",
    "fig6b_phi_ratio_iv",
    "fig6c_phi_m_mu_m",
    "fig7a_eta_r_distance",
    "fig7b_distance_iv",
    "fig8a_stress_split",
    "fig8b_contact",
    "fig8c_lubrication",
];

#[test]
fn fit_report_renders_every_figure() {
    let r = read_rows_file(&fixture(), None).unwrap();
    let an = analyse(&r, &FitOptions::default(), None);
    assert!(an.skipped.is_empty(), "{:?}", an.skipped);
    let dir =
        std::env::var_os("SWEEP_REPORT_DIR").map(PathBuf::from).unwrap_or_else(|| tempfile::tempdir().unwrap().keep());
    let files = sweep::report::write_report(&dir, &an).unwrap();
    assert_eq!(files.len(), 2 * FIGURES.len() + 1);
    for f in FIGURES {
        let svg = dir.join(format!("{f}.svg"));
        let png = dir.join(format!("{f}.png"));
        let text = std::fs::read_to_string(&svg).unwrap_or_else(|e| panic!("{}: {e}", svg.display()));
        assert!(text.contains("<svg") && text.contains("</svg>"), "{f}: not an SVG");
        assert!(text.len() > 10_000, "{f}: SVG only {} bytes", text.len());
        // Data markers and text (labels) are present.
        assert!(text.contains("<circle") || text.contains("<rect") || text.contains("<polyline"), "{f}: no drawing");
        assert!(text.contains("<text"), "{f}: no text");
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG", "{f}: not a PNG");
        assert!(bytes.len() > 15_000, "{f}: PNG only {} bytes", bytes.len());
    }
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    for f in FIGURES {
        assert!(html.contains(&format!("{f}.png")), "{f} not in the HTML");
    }
    for needle in
        ["eq13_phi_m_of_mu_m", "eq14_contact", "eq15_n", "eq14_lub_measured_phi", "Provenance", "paper", "Skipped fits"]
    {
        assert!(html.contains(needle), "HTML lacks {needle}");
    }
}
