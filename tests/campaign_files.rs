//! Campaign files: every shipped campaign and good fixture loads with the
//! expected number of points; every bad fixture fails with the error written in
//! its first lines (`# expect: <substring>`, `# expect-line: <line>`).

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use sweep::campaign::{self, Campaign, CampaignError};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn toml_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
}

/// The value of a `# <tag>: value` header line.
fn header(text: &str, tag: &str) -> Option<String> {
    let prefix = format!("# {tag}:");
    text.lines().find_map(|l| l.strip_prefix(&prefix).map(|v| v.trim().to_owned()))
}

fn load_ok(path: &Path) -> Campaign {
    campaign::load(path).unwrap_or_else(|e| panic!("{e}"))
}

/// Invariants every loaded campaign must satisfy.
fn check_invariants(c: &Campaign) {
    let mut keys = HashSet::new();
    for p in &c.points {
        assert!(keys.insert(p.key.clone()), "{}: duplicate key {}", c.path.display(), p.key);
        assert_eq!(p.key, campaign::point_key(&p.params, p.replica));
        assert_eq!(p.key.len(), 64);
        assert!(p.params.validate().is_ok());
        assert_eq!(p.params.iv.is_some(), p.params.phi.is_none());
        for (k, v) in &p.coords {
            let json = serde_json::to_value(&p.params).unwrap();
            // A boolean axis (`pore_pressure`) has the coordinates 0 and 1; false is stored as absent.
            let got = json[k]
                .as_f64()
                .or_else(|| json[k].as_bool().map(|b| b as u8 as f64))
                .or(json[k].is_null().then_some(0.0));
            assert_eq!(got, Some(*v), "{}: coordinate {k} of {}", c.path.display(), p.label());
        }
    }
    // Loading twice gives the same points in the same order.
    assert_eq!(&campaign::load(&c.path).unwrap(), c);
}

/// Every `.toml` of `dir` is listed in `expected` (file name, point count), and
/// each listed file loads with that many points and the invariants.
fn check_dir(dir: &Path, expected: &[(&str, usize)]) -> Vec<Campaign> {
    for f in &toml_files(dir) {
        let name = f.file_name().unwrap().to_str().unwrap();
        assert!(expected.iter().any(|(n, _)| *n == name), "{}: add it to this test with its point count", f.display());
    }
    expected
        .iter()
        .map(|&(name, count)| {
            let c = load_ok(&dir.join(name));
            assert_eq!(c.points.len(), count, "{}", dir.join(name).display());
            check_invariants(&c);
            c
        })
        .collect()
}

#[test]
fn shipped_campaigns_load() {
    let expected = [
        ("smoke.toml", 10),
        ("paper.toml", 158),
        ("paper-small.toml", 53),
        ("paper-as-run.toml", 53),
        ("le-servo.toml", 15),
    ];
    for (c, (name, _)) in check_dir(&root().join("campaigns"), &expected).iter().zip(expected) {
        assert_eq!(c.name, name.trim_end_matches(".toml"));
    }
}

/// paper-as-run.toml is paper-small.toml, point for point, with both couples off.
#[test]
fn paper_as_run_is_paper_small_without_the_couples() {
    use sim_core::{RollingKind, TwistingKind};
    let full = load_ok(&root().join("campaigns/paper-small.toml"));
    let as_run = load_ok(&root().join("campaigns/paper-as-run.toml"));
    assert_eq!(full.points.len(), as_run.points.len());
    for (f, r) in full.points.iter().zip(&as_run.points) {
        assert_eq!((f.params.rolling, f.params.twisting), (None, None), "{}", f.label());
        assert_eq!((r.params.rolling, r.params.twisting), (Some(RollingKind::Off), Some(TwistingKind::Off)));
        // The seed derives from the key, so each campaign has its own packings.
        let same = sim_core::Params { rolling: None, twisting: None, seed: f.params.seed, ..r.params.clone() };
        assert_eq!(same, f.params, "{}", r.label());
        assert_ne!(f.key, r.key);
    }
}

#[test]
fn study_campaigns_load() {
    check_dir(
        &root().join("campaigns/studies"),
        &[
            ("couples.toml", 39),
            ("periodic.toml", 35),
            ("pore-pressure.toml", 10),
            ("pore-pressure-permeability.toml", 32),
            ("size.toml", 30),
            ("walls.toml", 3),
        ],
    );
}

/// The pore-pressure study pairs every point with its twin without the fluid
/// (`pore_pressure` a boolean axis: the twin's key is the point's without the key).
#[test]
fn the_pore_pressure_study_pairs_each_point_with_its_dry_twin() {
    let c = load_ok(&root().join("campaigns/studies/pore-pressure.toml"));
    let (wet, dry): (Vec<_>, Vec<_>) = c.points.iter().partition(|p| p.params.pore_pressure());
    assert_eq!(wet.len(), dry.len());
    for w in &wet {
        let twin = sim_core::Params { pore_pressure: None, ..w.params.clone() };
        // The seed derives from the key, so it differs between the twins.
        let found = dry.iter().any(|d| {
            let t = sim_core::Params { seed: d.params.seed, ..twin.clone() };
            d.params == t && d.key == campaign::point_key(&t, d.replica)
        });
        assert!(found, "{}", w.label());
        assert_eq!(w.params.neighbour_kind(), sim_core::NeighbourKind::Delaunay);
    }
}

#[test]
fn smoke_campaign_is_small() {
    let c = load_ok(&root().join("campaigns/smoke.toml"));
    for p in &c.points {
        // The README promises minutes on 2 cores: 10 points × ≤ 8 strain units at n ≤ 300.
        assert!(p.params.n <= 300 && p.params.max_strain <= 8.0, "{}", p.label());
        assert!(p.params.iv.is_some());
    }
}

#[test]
fn paper_campaign_covers_the_study() {
    let c = load_ok(&root().join("campaigns/paper.toml"));
    let main: Vec<_> = c.points.iter().filter(|p| p.block == "main").collect();
    assert_eq!(main.len(), 110);
    assert!(main.iter().all(|p| p.params.n == 5000 && p.params.lx == 30.0 && p.params.lz == 30.0));
    let ivs: Vec<f64> = main.iter().map(|p| p.params.iv.unwrap()).collect();
    assert_eq!(ivs.iter().cloned().fold(f64::INFINITY, f64::min), 1e-4);
    assert_eq!(ivs.iter().cloned().fold(0.0, f64::max), 10.0);
    let stiff: Vec<_> = c.points.iter().filter(|p| p.block == "stiffness").collect();
    assert!(stiff.iter().all(|p| p.params.phi.is_some() && p.params.mu_m == 0.4 && p.params.roughness == 0.02));
    let rough: Vec<_> = c.points.iter().filter(|p| p.block == "roughness").collect();
    assert!(rough.iter().all(|p| p.params.e_over_eta_gd == 1e7));
    assert!(rough.iter().any(|p| p.params.roughness == 0.003) && rough.iter().any(|p| p.params.roughness == 0.2));
}

#[test]
fn good_fixtures_load() {
    let files = toml_files(&root().join("tests/fixtures/good"));
    assert!(!files.is_empty());
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        let count: usize = header(&text, "expect-points")
            .unwrap_or_else(|| panic!("{}: no `# expect-points:` line", f.display()))
            .parse()
            .unwrap();
        let c = load_ok(&f);
        assert_eq!(c.points.len(), count, "{}", f.display());
        check_invariants(&c);
    }
}

#[test]
fn all_forms_fixture_reads_settings_and_replicas() {
    let c = load_ok(&root().join("tests/fixtures/good/all-forms.toml"));
    assert_eq!(c.settings.max_attempts, 5);
    assert_eq!(c.settings.checkpoint_minutes, 2.5);
    assert!(c.points.iter().all(|p| p.params.threads == 2));
    let zipped: Vec<_> = c.points.iter().filter(|p| p.block == "zipped").collect();
    assert_eq!(zipped.iter().filter(|p| p.replica == 1).count(), 6);
    let ns: Vec<usize> = c.points.iter().filter(|p| p.block == "sizes").map(|p| p.params.n).collect();
    assert_eq!(ns, [200, 400]);
}

#[test]
fn bad_fixtures_fail_with_their_error() {
    let files = toml_files(&root().join("tests/fixtures/bad"));
    assert!(files.len() >= 16);
    let mut failures = Vec::new();
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        let expect = header(&text, "expect").unwrap_or_else(|| panic!("{}: no `# expect:` line", f.display()));
        let line: usize = header(&text, "expect-line")
            .unwrap_or_else(|| panic!("{}: no `# expect-line:` line", f.display()))
            .parse()
            .unwrap();
        match campaign::load(&f) {
            Ok(c) => failures.push(format!("{}: loaded ({} points)", f.display(), c.points.len())),
            Err(e) => {
                let msg = e.to_string();
                println!("{msg}");
                let at = format!("{}:{line}:", f.display());
                if !msg.contains(&expect) || !msg.starts_with(&at) || e.line() != Some(line) {
                    failures.push(format!("{}:\n  expected {at} … {expect}\n  got      {msg}", f.display()));
                }
            }
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

#[test]
fn missing_file_is_an_io_error() {
    let e = campaign::load(Path::new("no/such/campaign.toml")).unwrap_err();
    assert!(matches!(e, CampaignError::Io { .. }));
    assert!(e.to_string().contains("no/such/campaign.toml"));
}
