//! The time-step rules (docs/model.md §6) end to end: the stiffness rule
//! follows the contacts, a far too large safety factor ends `unstable`, the
//! fixed rule keeps its step, and samples are equally spaced in strain
//! whatever the step does.

use sim_core::{DtRule, Outcome, Params, Phase, Simulation};

/// 120 spheres in a 10a × 10a cell at the default stiffness and Stokes number
/// (E/(ηγ̇) = 1e6, St = 1e-2), imposed pressure.
fn small(iv: f64) -> Params {
    Params { n: 120, lx: 10.0, lz: 10.0, iv: Some(iv), max_strain: 4.0, seed: 3, ..Params::default() }
}

fn to_shear(sim: &mut Simulation) {
    while sim.progress().phase == Phase::Preparing {
        sim.advance(500);
    }
}

#[test]
fn the_stiffness_step_starts_at_its_cap_and_shrinks_with_contacts() {
    let p = small(1e-2);
    let safety = p.dt_safety;
    let mut sim = Simulation::new(p.clone()).unwrap();
    let start = sim.dt();
    // The one-contact bound of the smallest sphere, √(m/(k_n + k_s)) with
    // k_n = E r: below the bound of a unit sphere √((4π/3)·0.01/(1.3e6)).
    let unit = (4.0 * std::f64::consts::PI / 3.0 * 0.01 / 1.3e6f64).sqrt();
    assert!(start < safety * unit && start > 0.7 * safety * unit, "{start} vs {}", safety * unit);
    to_shear(&mut sim);
    sim.advance(2000);
    let dense = sim.dt();
    assert!(dense < 0.8 * start, "dense {dense} vs dilute {start}");
    // The same physics under the fixed rule (8 contacts of the smallest sphere) at the same safety.
    let fixed = Simulation::new(Params { dt_rule: Some(DtRule::Fixed), ..p }).unwrap().dt();
    assert!(dense > 0.5 * fixed, "dense {dense} vs fixed rule {fixed}");
}

#[test]
fn a_far_too_large_safety_ends_unstable() {
    let mut sim = Simulation::new(Params { dt_safety: 4.0, ..small(1e-2) }).unwrap();
    let r = sim.run(1000, |_| {});
    assert_eq!(r.outcome, Outcome::Unstable, "{}", r.reason);
    assert!(r.steps < 100_000, "{} steps", r.steps);
}

#[test]
fn the_fixed_rule_keeps_its_step() {
    let mut sim = Simulation::new(Params { dt_rule: Some(DtRule::Fixed), dt_safety: 0.3, ..small(0.1) }).unwrap();
    let dt = sim.dt();
    to_shear(&mut sim);
    sim.advance(3000);
    assert_eq!(sim.dt(), dt);
    assert!((sim.time() / (sim.steps() as f64 * dt) - 1.0).abs() < 1e-9);
}

#[test]
fn samples_are_equally_spaced_in_strain() {
    let p = small(0.1);
    let ss = p.sample_strain;
    let mut sim = Simulation::new(p).unwrap();
    to_shear(&mut sim);
    sim.advance(20_000);
    let strain = sim.progress().strain;
    assert!(strain > 0.5, "{strain}");
    // One sample at the first step at or past each multiple of sample_strain,
    // the first at the start of shear.
    let n = sim.samples().len() as f64;
    let want = (strain / ss).ceil();
    assert!((n - want).abs() <= 1.0, "{n} samples over strain {strain} at {ss}");
}

#[test]
fn a_value_out_of_range_names_the_key() {
    let e = Simulation::new(Params { dt_safety: 5.0, ..small(0.1) }).unwrap_err().to_string();
    assert!(e.contains("dt_safety") && e.contains("[0.01, 4]"), "{e}");
    let e = Params::from_json(&serde_json::json!({"iv": 0.1, "dt_rule": "global"})).unwrap_err().to_string();
    assert!(e.contains("stiffness") && e.contains("fixed"), "{e}");
    let p = Params::from_json(&serde_json::json!({"iv": 0.1, "dt_rule": "stiffness"})).unwrap();
    assert_eq!(p.dt_rule, None);
}
