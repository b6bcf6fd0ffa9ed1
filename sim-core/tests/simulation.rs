//! End-to-end checks of one simulation: the servo reaches its pressure, the
//! run is deterministic for any thread count, and checkpoint → restore →
//! continue is bit-identical to an uninterrupted run.

use sim_core::outcome::names;
use sim_core::{Outcome, Params, Phase, Simulation};

/// A small, fast system: 400 spheres in a 10a × 10a cell, soft enough
/// (E/(ηγ̇) = 3e4, E/P_p = 3e3 at I_v = 0.1) and heavy enough (St = 0.02)
/// for a large time step; 2 % transient tolerance for its large fluctuations.
fn small(iv: f64) -> Params {
    Params {
        n: 400,
        lx: 10.0,
        lz: 10.0,
        iv: Some(iv),
        e_over_eta_gd: 3e4,
        stokes: 0.02,
        target_rel_err: 0.05,
        transient_tol: 0.02,
        min_average_strain: 3.0,
        max_strain: 16.0,
        seed: 7,
        ..Params::default()
    }
}

fn state_bits(sim: &Simulation) -> Vec<u64> {
    let p = sim.particles();
    p.pos.iter().chain(&p.vel).chain(&p.spin).flat_map(|v| v.iter().map(|c| c.to_bits()).collect::<Vec<_>>()).collect()
}

#[test]
fn imposed_pressure_reaches_target_and_is_steady() {
    let iv = 0.1;
    let mut sim = Simulation::new(small(iv)).unwrap();
    let r = sim.run(5000, |_| {});
    assert_eq!(r.outcome, Outcome::Steady, "{}", r.reason);
    let o = &r.observables;
    let p = o[names::P_P].mean;
    assert!((p * iv - 1.0).abs() < 0.05, "bulk P_p = {p}, target {}", 1.0 / iv);
    let pw = o[names::P_WALL].mean;
    assert!((pw / p - 1.0).abs() < 0.05, "wall traction {pw} vs bulk {p}");
    let tw = o[names::TAU_WALL].mean;
    let tau = o[names::TAU].mean;
    assert!((tw / tau - 1.0).abs() < 0.1, "wall shear {tw} vs bulk {tau}");
    let mu = o[names::MU];
    let phi = o[names::PHI];
    assert!(mu.rel_err() < 0.05 && phi.rel_err() < 0.05);
    // The paper's own laws at the measured I_v (μ_m = 0.4): Eq. 14 (corrected,
    // docs/model.md §9.3) for μ and Eq. 15 with Eq. 13 for φ. Loose tolerances (25 % and
    // 8 %): 400 spheres between walls are far from the paper's 5000.
    let iv_m = o[names::IV].mean;
    let phi_m = 0.6301 - 0.0794 * (1.0 - (-0.4f64 / 0.4032).exp());
    let phi_eq15 = phi_m / (1.0 + iv_m.sqrt());
    let mu_eq14 = 0.36 + (0.7 - 0.36) / (1.0 + 0.0133 / iv_m) + iv_m * (1.0 - phi_eq15).powf(-2.5);
    assert!((mu.mean / mu_eq14 - 1.0).abs() < 0.25, "μ = {mu:?} vs Eq. 14 {mu_eq14} at I_v = {iv_m}");
    assert!((phi.mean / phi_eq15 - 1.0).abs() < 0.08, "φ = {phi:?} vs Eq. 15 {phi_eq15} at I_v = {iv_m}");
    // The stress split adds up.
    let parts = o[names::MU_C].mean + o[names::MU_L].mean;
    assert!((parts / mu.mean - 1.0).abs() < 1e-9);
    assert!(o[names::INERTIAL_FRAC].mean < 0.05);
}

#[test]
fn same_seed_same_bits_for_any_thread_count() {
    let mut p = small(0.3);
    p.n = 120;
    let mut a = Simulation::new(p.clone()).unwrap();
    let mut b = Simulation::new(p.clone()).unwrap();
    p.threads = 2;
    let mut c = Simulation::new(p).unwrap();
    for s in [&mut a, &mut b, &mut c] {
        while s.progress().phase == Phase::Preparing {
            s.advance(1000);
        }
        s.advance(3000);
    }
    assert_eq!(a.progress().steps, c.progress().steps);
    assert_eq!(state_bits(&a), state_bits(&b));
    assert_eq!(state_bits(&a), state_bits(&c));
    assert_eq!(a.samples(), c.samples());
    let mut d = Simulation::new(Params { seed: 8, ..small(0.3) }).unwrap();
    d.advance(10);
    assert_ne!(state_bits(&a), state_bits(&d));
}

#[test]
fn checkpoint_restore_continue_is_bit_identical() {
    let mut p = small(0.3);
    p.n = 120;
    let mut straight = Simulation::new(p.clone()).unwrap();
    let mut prep = 0;
    while straight.progress().phase == Phase::Preparing {
        straight.advance(100);
        prep += 100;
    }
    let total = prep + 3000;
    straight.advance(3000);
    let mut first = Simulation::new(p).unwrap();
    first.advance(prep + 1234); // stop in the middle of shear
    let bytes = first.checkpoint();
    drop(first);
    let mut resumed = Simulation::restore(&bytes).unwrap();
    resumed.advance(total - prep - 1234);
    assert!(!straight.samples().is_empty());
    assert_eq!(straight.checkpoint(), resumed.checkpoint());
}

/// A finished run's checkpoint holds its result (the final state a warm start
/// reads): it restores, with its result, whatever optional parts the result lacks
/// (here a run too short for profiles, with no Delaunay counters).
#[test]
fn a_finished_run_checkpoints_and_restores_with_its_result() {
    let mut p = small(1.0);
    p.n = 120;
    p.max_strain = 0.05;
    let mut sim = Simulation::new(p).unwrap();
    while sim.result().is_none() {
        sim.advance(1000);
    }
    let r = sim.result().unwrap();
    assert!(r.finder.is_none() && r.profiles.is_none(), "the case must exercise absent parts");
    let back = Simulation::restore(&sim.checkpoint()).expect("a finished run restores");
    assert_eq!(back.result(), sim.result());
    assert_eq!(back.checkpoint(), sim.checkpoint());
}

#[test]
fn checkpoint_of_another_model_version_is_refused() {
    let sim = Simulation::new(Params { n: 30, lx: 6.0, lz: 6.0, iv: Some(1.0), ..Params::default() }).unwrap();
    let mut bytes = sim.checkpoint();
    bytes[0] ^= 0x55;
    assert!(Simulation::restore(&bytes).is_err());
    assert!(Simulation::restore(b"garbage").is_err());
}
