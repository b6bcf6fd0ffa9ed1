//! The report renders every figure from the synthetic fixture `tests/fixtures/fit/rows.json`.

use std::path::{Path, PathBuf};
use sweep::fit::synthetic::{rows, SynthSpec};
use sweep::fit::{analyse, read_rows_file, FitOptions};

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/fit/rows.json")
}

/// Regenerates the fixture: `cargo test --test fit_report -- --ignored regenerate`.
#[test]
#[ignore = "rewrites tests/fixtures/fit/rows.json; run on purpose after a generator change"]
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

fn fixture_figures() -> (sweep::fit::Analysis, Vec<sweep::report::plot::Figure>) {
    let an = analyse(&read_rows_file(&fixture(), None).unwrap(), &FitOptions::default(), None);
    let figs = sweep::report::figures::all(&an);
    (an, figs)
}

fn fig<'a>(figs: &'a [sweep::report::plot::Figure], name: &str) -> &'a sweep::report::plot::Figure {
    figs.iter().find(|f| f.name == name).unwrap_or_else(|| panic!("no figure {name}"))
}

#[test]
fn fit_report_axes_are_logarithmic_where_the_paper_has_them() {
    let (_, figs) = fixture_figures();
    for (name, xlog, ylog) in [
        ("fig4_eta_r_phi", false, true),
        ("fig5_mu_iv", true, true),
        ("fig6a_phi_iv", true, false),
        ("fig7a_eta_r_distance", true, true),
        ("fig7b_distance_iv", true, true),
        ("fig8a_stress_split", true, true),
        ("fig8b_contact", true, false),
        ("fig8c_lubrication", true, true),
    ] {
        let f = fig(&figs, name);
        assert_eq!((f.xlog, f.ylog), (xlog, ylog), "{name}");
    }
}

#[test]
fn fit_report_iv_axes_end_where_the_data_end() {
    let (an, figs) = fixture_figures();
    let lo = an.data.iter().map(|p| p.iv).fold(f64::INFINITY, f64::min);
    let hi = an.data.iter().map(|p| p.iv).fold(0.0, f64::max);
    for f in figs.iter().filter(|f| f.xlabel.contains("Iv")) {
        let (a, b) = f.xrange.unwrap_or_else(|| panic!("{}: no I_v range", f.name));
        assert!(a < lo && a > lo / 2.0, "{}: axis starts at {a}, data at {lo}", f.name);
        assert!(b > hi && b < hi * 2.0, "{}: axis ends at {b}, data at {hi}", f.name);
        assert!(f.caption.contains("measured"), "{}: caption does not say I_v is measured: {}", f.name, f.caption);
        assert!(f.xlabel.starts_with("measured"), "{}", f.xlabel);
    }
    // A store whose data stop at I_v = 0.01: the axis stops there too (not at 10).
    let r = rows(&SynthSpec { ivs: vec![1e-4, 1e-3, 3e-3, 1e-2], ..SynthSpec::paper_default() });
    let an = analyse(&r, &FitOptions::default(), None);
    let f5 = sweep::report::figures::all(&an).into_iter().find(|f| f.name == "fig5_mu_iv").unwrap();
    assert!(f5.xrange.unwrap().1 < 0.02, "{:?}", f5.xrange);
}

#[test]
fn fit_report_draws_the_papers_eq14_for_every_mu_m_shown() {
    use sweep::fit::laws::{eq13_phi_m, eq14_mu, PAPER};
    use sweep::report::plot::Style;
    let (an, figs) = fixture_figures();
    let f5 = fig(&figs, "fig5_mu_iv");
    let groups = sweep::fit::analysis::groups(&an.data);
    assert!(groups.len() >= 3);
    let data_colours: Vec<_> =
        f5.series.iter().filter(|s| matches!(s.style, Style::Points(_))).map(|s| s.colour).collect();
    for (i, (mu_m, _)) in groups.iter().enumerate() {
        // The dashed curve in the group's colour is the paper's Eq. 14 with φ_m(μ_m) of Eq. 13.
        let pm = eq13_phi_m(*mu_m, PAPER.phi0, PAPER.delta, PAPER.mu_star);
        let c = f5
            .series
            .iter()
            .find(|s| s.style == Style::Dashed && s.colour == data_colours[i])
            .unwrap_or_else(|| panic!("no paper Eq. 14 curve for μ_m = {mu_m}"));
        let (iv, mu) = c.pts[c.pts.len() / 2];
        assert!((mu - eq14_mu(iv, pm, &PAPER)).abs() < 1e-12 * mu, "μ_m = {mu_m}");
    }
    assert!(!f5.series.iter().any(|s| s.label.as_deref().is_some_and(|l| l.contains("μm = 1)"))));
}

#[test]
fn fit_report_tables_are_rounded_and_cite_the_model_document() {
    let (an, _) = fixture_figures();
    let dir = tempfile::tempdir().unwrap();
    sweep::report::write_report(dir.path(), &an).unwrap();
    let html = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
    // No number with more than 6 decimals anywhere in the text (17-digit floats were printed).
    let long = html.split(|c: char| !(c.is_ascii_digit() || c == '.')).find(|t| {
        t.split_once('.').is_some_and(|(_, frac)| frac.len() > 6 && frac.chars().all(|c| c.is_ascii_digit()))
    });
    assert!(long.is_none(), "unrounded number {long:?} in the report");
    assert!(html.contains("docs/model.md") && !html.contains("memo"), "the report cites a missing document");
    assert!(html.contains("√χ²<sub>red</sub>") && !html.contains("column “scaled”"));
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/model.md");
    let text = std::fs::read_to_string(&model).expect("docs/model.md exists");
    for section in ["## 8.", "## 9.", "## 10.", "### 9.4"] {
        assert!(text.contains(section), "docs/model.md has no section {section}");
    }
}

/// The fixture's rows with synthetic wall profiles on every plate row.
fn rows_with_wall_profiles(w: &sweep::fit::synthetic::WallSpec) -> Vec<sweep::store::ResultRow> {
    let mut r = read_rows_file(&fixture(), None).unwrap();
    sweep::fit::synthetic::add_wall_profiles(&mut r, w);
    r
}

const WALL_FIGURES: [&str; 2] = ["walls_phi_profile", "walls_vx_profile"];

#[test]
fn fit_report_draws_the_wall_profiles_and_the_layering_column() {
    use sweep::fit::synthetic::{synthetic_shear_rate_ratio, WallSpec};
    use sweep::report::plot::Style;
    let w = WallSpec::default();
    let mut r = rows_with_wall_profiles(&w);
    // Only μ_m = 0.4 keeps all its profiles: the wall figures show that group.
    for row in r.iter_mut().filter(|row| row.params.mu_m != 0.4).skip(3) {
        row.result.profiles = None;
    }
    let an = analyse(&r, &FitOptions::default(), None);
    // SWEEP_REPORT_DIR keeps the report to look at (in its walls/ folder).
    let tmp = tempfile::tempdir().unwrap();
    let dir = std::env::var_os("SWEEP_REPORT_DIR")
        .map(|d| PathBuf::from(d).join("walls"))
        .unwrap_or_else(|| tmp.path().to_path_buf());
    let files = sweep::report::write_report(&dir, &an).unwrap();
    assert_eq!(files.len(), 2 * (FIGURES.len() + WALL_FIGURES.len()) + 1);
    let figs = sweep::report::figures::all(&an);
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    for f in WALL_FIGURES {
        let svg = std::fs::read_to_string(dir.join(format!("{f}.svg"))).unwrap();
        assert!(svg.contains("<polyline") && svg.contains("<text"), "{f}: no curves");
        assert!(html.contains(&format!("{f}.png")), "{f} not in the HTML");
    }

    // φ: one curve per I_v of μ_m = 0.4, folded distances within 15a, the level 1 and e + 3a.
    let group: Vec<_> = an.data.iter().filter(|p| p.mu_m == 0.4).collect();
    assert_eq!(group.len(), 8);
    let phi = fig(&figs, "walls_phi_profile");
    assert!(phi.title.contains("μm = 0.4") && phi.caption.contains("8 of its 8 rows"), "{}", phi.caption);
    assert!(phi.caption.contains("√max(rms² − noise², 0)"), "the caption gives the formula");
    let curves: Vec<_> =
        phi.series.iter().filter(|s| s.label.as_deref().is_some_and(|l| l.starts_with("Iv ="))).collect();
    assert_eq!(curves.len(), 8);
    for (c, p) in curves.iter().zip(&group) {
        assert!(c.pts.iter().all(|q| q.0 > 0.0 && q.0 <= 15.0));
        // Bin k and bin b − 1 − k averaged, over φ̄ of the index, every bin centre up to 15a.
        let (pr, _) = p.wall_profiles().unwrap();
        let (b, l) = (pr.y.len(), p.layering().expect("index"));
        assert_eq!(c.pts.len(), pr.y.iter().filter(|y| **y <= 15.0).count().min(b.div_ceil(2)));
        assert!(c.pts.len() >= 28, "bins of about 0.5a up to 15a: {}", c.pts.len());
        for k in [0, 5, c.pts.len() - 1] {
            let want = 0.5 * (pr.phi.mean[k] + pr.phi.mean[b - 1 - k]) / l.mean_phi;
            assert!((c.pts[k].0 - pr.y[k]).abs() < 1e-12 && (c.pts[k].1 - want).abs() < 1e-12, "bin {k}");
        }
        // Near the face φ → 0; the first layer's peak about 1a out; far out ≈ 1.
        let at = |d: f64| c.pts.iter().min_by(|a, b| (a.0 - d).abs().total_cmp(&(b.0 - d).abs())).unwrap().1;
        assert!(at(0.0) < 0.6, "{}", at(0.0));
        let peak = c.pts.iter().filter(|q| q.0 > 0.5 && q.0 < 2.0).map(|q| q.1).fold(0.0, f64::max);
        assert!(peak > 1.03, "first layer {peak}");
        assert!((at(12.0) - 1.0).abs() < 0.06, "bulk {}", at(12.0));
        // The legend's layering is the row's index.
        assert!(c.label.as_deref().unwrap().contains(&format!("{:.1} %", 100.0 * l.excess)));
    }
    let e = sim_core::Params::default().wall_exclusion();
    let mark = phi.series.iter().find(|s| s.style == Style::Dashed).expect("e + 3a marker");
    assert!(mark.pts.iter().all(|q| (q.0 - (e + 3.0)).abs() < 1e-12), "{:?}", mark.pts);
    assert!(phi.series.iter().any(|s| s.pts == vec![(0.0, 1.0), (15.0, 1.0)]), "bulk level 1");

    // v_x: the walls slip by (1 − r) V_wall with r the synthetic bulk rate.
    let vx = fig(&figs, "walls_vx_profile");
    let curves: Vec<_> =
        vx.series.iter().filter(|s| s.label.as_deref().is_some_and(|l| l.starts_with("Iv ="))).collect();
    assert_eq!(curves.len(), 8);
    for (c, p) in curves.iter().zip(&group) {
        let (pr, _) = p.wall_profiles().unwrap();
        let h = pr.gap();
        let ratio = synthetic_shear_rate_ratio(p.iv);
        let last = *c.pts.last().unwrap();
        let expect = ratio * (last.0 * h - 0.5 * h) / (0.5 * (h - 2.0 * e));
        assert!((last.1 - expect).abs() < 0.01, "top bin {last:?}, expected {expect}");
        assert!(c.pts.iter().all(|q| q.0 > 0.0 && q.0 < 1.0 && q.1.abs() < 1.0));
    }
    let affine = vx.series.iter().find(|s| s.style == Style::Dashed).unwrap();
    assert!((affine.pts[0].1 + 1.0).abs() < 1e-12 && (affine.pts[1].1 - 1.0).abs() < 1e-12);

    // The points table: the column, a value for every row with profiles, – for the others.
    assert!(html.contains("layering beyond 3a") && html.contains("√max(rms² − noise², 0)"));
    for p in &an.data {
        match p.layering() {
            Some(l) => {
                let a = w.bulk_layering / 2f64.sqrt();
                assert!(l.excess > 0.8 * a && l.excess < 1.3 * a, "{}: {l:?} vs A/√2 = {a}", p.key);
                let cell = format!("{} bins\">{}</td>", l.bins, sweep::report::html::layering_cell(l.excess));
                assert!(html.contains(&cell), "{}: no cell {cell}", p.key);
            }
            None => assert!(p.profiles.is_none()),
        }
    }
    let rows_html = html.split("<h2>Points</h2>").nth(1).unwrap().split("</table>").next().unwrap();
    assert_eq!(rows_html.matches("<td>–</td>").count(), an.data.iter().filter(|p| p.profiles.is_none()).count());
}

#[test]
fn fit_report_without_wall_profiles_has_no_wall_figures_nor_column() {
    // The fixture carries no profiles; Lees–Edwards rows carry profiles but no walls.
    let plain = read_rows_file(&fixture(), None).unwrap();
    let mut le = rows_with_wall_profiles(&sweep::fit::synthetic::WallSpec::default());
    for row in &mut le {
        row.params.boundary = Some(sim_core::BoundaryKind::LeesEdwards);
    }
    assert!(le.iter().all(|r| r.result.profiles.is_some()));
    for rows in [plain, le] {
        let an = analyse(&rows, &FitOptions::default(), None);
        let figs = sweep::report::figures::all(&an);
        assert_eq!(figs.len(), FIGURES.len());
        assert!(!figs.iter().any(|f| WALL_FIGURES.contains(&f.name.as_str())));
        let dir = tempfile::tempdir().unwrap();
        let files = sweep::report::write_report(dir.path(), &an).unwrap();
        assert_eq!(files.len(), 2 * FIGURES.len() + 1);
        let html = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
        assert!(!html.contains("layering"), "no layering column without wall profiles");
    }
}
