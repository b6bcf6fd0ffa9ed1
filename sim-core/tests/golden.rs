//! Golden-number regression test. The numbers in `tests/golden/golden.json`
//! were produced by the model version recorded beside them. If the physics
//! output changes, this test fails: bump `sim_core::MODEL_VERSION` (results in
//! campaign stores are keyed on it) and regenerate with
//! `UPDATE_GOLDEN=1 cargo test -p sim-core --test golden`.

use sim_core::{NeighbourKind, Params, Simulation, MODEL_VERSION};
use std::collections::BTreeMap;
use std::io::Write;

/// The golden run: 60 spheres between plates, with the cutoff (default) or
/// the Delaunay lubrication graph.
fn golden_case(neighbours: Option<NeighbourKind>) -> BTreeMap<String, f64> {
    golden_run(Params { neighbours, ..golden_params() })
}

fn golden_params() -> Params {
    Params { n: 60, lx: 6.0, lz: 6.0, iv: Some(0.2), e_over_eta_gd: 1e5, seed: 3, ..Params::default() }
}

fn golden_run(p: Params) -> BTreeMap<String, f64> {
    let mut sim = Simulation::new(p).unwrap();
    while sim.progress().phase == sim_core::Phase::Preparing {
        sim.advance(500);
    }
    sim.advance(3000);
    let parts = sim.particles();
    let n = sim.params().n;
    let mut m = BTreeMap::new();
    m.insert("sum_x".into(), parts.pos[..n].iter().map(|x| x.x).sum());
    m.insert("sum_y".into(), parts.pos[..n].iter().map(|x| x.y).sum());
    m.insert("sum_v2".into(), parts.vel[..n].iter().map(|v| v.norm_squared()).sum());
    m.insert("sum_spin2".into(), parts.spin[..n].iter().map(|v| v.norm_squared()).sum());
    m.insert("gap".into(), sim.cell().gap());
    m.insert("pairs".into(), sim.pair_count() as f64);
    m.insert("strain".into(), sim.progress().strain);
    if let Some(s) = sim.samples().last() {
        m.insert("last_tau".into(), s.tau_total());
        m.insert("last_p".into(), s.p_total());
    }
    m
}

#[test]
fn golden_numbers_match_the_model_version() {
    compare(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden/golden.json"), golden_case(None));
}

/// The same run under `neighbours = "delaunay"` (its own file, since model version 8).
#[test]
fn delaunay_golden_numbers_match_the_model_version() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden/golden_delaunay.json");
    compare(path, golden_case(Some(NeighbourKind::Delaunay)));
}

/// The Delaunay run with the pore fluid (drained plates at imposed pressure;
/// its own file, since model version 11).
#[test]
fn pore_pressure_golden_numbers_match_the_model_version() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden/golden_pore_pressure.json");
    let p = Params { neighbours: Some(NeighbourKind::Delaunay), pore_pressure: Some(true), ..golden_params() };
    let mut got = golden_run(p.clone());
    // The fluid must act: the same run without it ends elsewhere.
    let dry = golden_run(Params { pore_pressure: None, ..p });
    assert!((got["sum_v2"] - dry["sum_v2"]).abs() > 1e-6 * dry["sum_v2"], "the pore fluid changed nothing");
    got.insert("dry_sum_v2".into(), dry["sum_v2"]);
    compare(path, got);
}

/// True when the golden files are to be regenerated (`UPDATE_GOLDEN` set).
/// Under CI (`CI` set) that is refused: a run that rewrites its own
/// reference cannot fail, so it must not pass as a test.
fn updating() -> bool {
    let update = std::env::var_os("UPDATE_GOLDEN").is_some();
    assert!(
        !(update && std::env::var_os("CI").is_some()),
        "UPDATE_GOLDEN is set under CI: the golden tests would rewrite their references instead of checking them"
    );
    if update {
        let _ =
            writeln!(std::io::stderr().lock(), "UPDATE_GOLDEN: regenerating the golden files instead of checking them");
    }
    update
}

fn compare(path: &str, got: BTreeMap<String, f64>) {
    if updating() {
        let doc = serde_json::json!({ "model_version": MODEL_VERSION, "values": got });
        std::fs::write(path, serde_json::to_string_pretty(&doc).unwrap()).unwrap();
        return;
    }
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).expect("golden file")).unwrap();
    let version = doc["model_version"].as_str().unwrap();
    assert_eq!(
        version, MODEL_VERSION,
        "golden numbers are from model version {version}: regenerate them with UPDATE_GOLDEN=1 after an intended physics change"
    );
    let want: BTreeMap<String, f64> = serde_json::from_value(doc["values"].clone()).unwrap();
    assert_eq!(want.keys().collect::<Vec<_>>(), got.keys().collect::<Vec<_>>());
    for (k, w) in &want {
        let g = got[k];
        let tol = 1e-9 * w.abs().max(1e-12);
        assert!(
            (g - w).abs() <= tol,
            "golden `{k}`: {g} != {w}. The physics output changed: bump sim_core::MODEL_VERSION and regenerate (UPDATE_GOLDEN=1)."
        );
    }
}

/// The checkpoint layout of this model version: a checkpoint written by the
/// committed code must restore with any later code of the same
/// MODEL_VERSION, or campaign points in flight across an upgrade restart from
/// scratch (it happened once: new fields in `Params`/`Cell`/`Skin` changed the
/// postcard layout). If this fails after an intended change of the state
/// types, either decode the old layout too, or bump MODEL_VERSION and
/// regenerate (`UPDATE_GOLDEN=1 cargo test -p sim-core --test golden`).
#[test]
fn checkpoints_of_this_model_version_still_restore() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden/checkpoint.bin");
    let p = Params { n: 40, lx: 6.0, lz: 6.0, iv: Some(0.2), e_over_eta_gd: 1e5, seed: 5, ..Params::default() };
    let mut sim = Simulation::new(p).unwrap();
    sim.advance(300);
    if updating() {
        std::fs::write(path, sim.checkpoint()).unwrap();
        return;
    }
    let bytes = std::fs::read(path).expect("checkpoint fixture");
    let restored = Simulation::restore(&bytes).unwrap_or_else(|e| {
        panic!(
            "the committed checkpoint of model version {MODEL_VERSION} no longer restores ({e}); see the doc comment"
        )
    });
    // Same state as a fresh run of the same steps (bits), and it continues.
    assert_eq!(restored.checkpoint(), sim.checkpoint(), "restored state differs from a fresh run of the same steps");
    let mut restored = restored;
    restored.advance(10);
    sim.advance(10);
    assert_eq!(restored.checkpoint(), sim.checkpoint());
}
