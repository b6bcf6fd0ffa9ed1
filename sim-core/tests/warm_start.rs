//! `Simulation::warm_start`: a run started from the sheared state of a
//! neighbouring point refuses incompatible states with a typed error, and its
//! servo brings the packing to the new point's own pressure (not the source's).

use sim_core::{BoundaryKind, Params, Phase, SimError, Simulation, WarmStartError};

/// A small, soft, heavy Lees–Edwards system at imposed pressure (the groups of
/// `lees_edwards.rs`: E/(ηγ̇) = 3e4, St = 0.02, for a large time step).
fn small_le(iv: f64) -> Params {
    Params {
        n: 200,
        iv: Some(iv),
        boundary: Some(BoundaryKind::LeesEdwards),
        e_over_eta_gd: 3e4,
        stokes: 0.02,
        max_strain: 20.0,
        seed: 11,
        ..Params::default()
    }
}

fn shear_until(sim: &mut Simulation, strain: f64) {
    while sim.progress().phase == Phase::Preparing {
        sim.advance(500);
    }
    while sim.progress().strain < strain && sim.progress().phase != Phase::Done {
        sim.advance(200);
    }
}

fn refused(from: &Simulation, p: Params) -> WarmStartError {
    match Simulation::warm_start(from, p) {
        Err(SimError::WarmStart(e)) => e,
        Err(e) => panic!("another error: {e}"),
        Ok(_) => panic!("an incompatible warm start was accepted"),
    }
}

#[test]
fn warm_start_refuses_incompatible_states_with_a_typed_error() {
    let mut from = Simulation::new(small_le(0.3)).unwrap();
    let preparing = from.clone();
    assert!(matches!(refused(&preparing, small_le(0.1)), WarmStartError::NotSheared));
    shear_until(&mut from, 0.05);
    let what = |e: WarmStartError| match e {
        WarmStartError::Incompatible { what, .. } => what,
        other => panic!("expected Incompatible, got {other}"),
    };
    assert_eq!(what(refused(&from, Params { n: 201, ..small_le(0.1) })), "n");
    assert_eq!(what(refused(&from, Params { boundary: None, ..small_le(0.1) })), "boundary");
    assert_eq!(what(refused(&from, Params { polydispersity: 0.1, ..small_le(0.1) })), "polydispersity");
    assert_eq!(what(refused(&from, Params { stokes: 0.01, ..small_le(0.1) })), "stokes");
    let e = refused(&from, Params { iv: None, phi: Some(0.55), ..small_le(0.1) });
    assert!(matches!(e, WarmStartError::ImposedVolume { side: "target", .. }), "{e}");
    assert!(e.to_string().contains("start cold"), "{e}");
    // Plates: the cell's lateral size fixes the packing.
    let plates = Params { n: 50, lx: 8.0, lz: 8.0, iv: Some(0.3), e_over_eta_gd: 1e4, ..Params::default() };
    let mut pf = Simulation::new(plates.clone()).unwrap();
    shear_until(&mut pf, 0.02);
    assert_eq!(what(refused(&pf, Params { lx: 9.0, ..plates.clone() })), "lx, lz");
    // A volume-controlled source is refused too; an invalid target is a parameter error.
    let mut vol = Simulation::new(Params { iv: None, phi: Some(0.5), ..plates.clone() }).unwrap();
    shear_until(&mut vol, 0.02);
    assert!(matches!(refused(&vol, plates.clone()), WarmStartError::ImposedVolume { side: "source", .. }));
    assert!(matches!(Simulation::warm_start(&pf, Params { mu_m: -1.0, ..plates }), Err(SimError::Param(_))));
}

/// Physics: the source is sheared at I_v = 0.3 (P_p ≈ 3.3 ηγ̇); the warm run
/// imposes I_v = 0.03 (P* ≈ 33, ten times more). Its first samples sit near
/// the source's pressure, a tenth of the target; the servo must compress the
/// cell until the cell's pressure over strain 6–10 is within 10 % of the new target, and φ
/// must rise. The warm start is deterministic (two give the same bits) and
/// begins in `Transient` at strain 0 with no samples.
#[test]
fn a_warm_started_run_reaches_its_own_target_pressure() {
    let (iv_from, iv_to) = (0.3, 0.03);
    let mut from = Simulation::new(small_le(iv_from)).unwrap();
    shear_until(&mut from, 4.0);
    let phi_from = from.nominal_phi();
    let p_from = {
        let w = from.samples();
        let tail = &w[w.len() - 100..];
        tail.iter().map(|s| s.p_total()).sum::<f64>() / tail.len() as f64
    };
    assert!((p_from * iv_from - 1.0).abs() < 0.5, "the source is near its own target: P = {p_from}");

    let mut warm = Simulation::warm_start(&from, small_le(iv_to)).unwrap();
    let twin = Simulation::warm_start(&from, small_le(iv_to)).unwrap();
    assert_eq!(warm.checkpoint(), twin.checkpoint(), "a warm start is a function of its inputs");
    assert_eq!(warm.progress().phase, Phase::Transient);
    assert_eq!((warm.progress().strain, warm.progress().steps, warm.samples().len()), (0.0, 0, 0));
    assert_eq!(warm.particles().radius, from.particles().radius, "the packing is the source's");

    shear_until(&mut warm, 10.0);
    let w = warm.samples();
    let head: f64 = w[..20].iter().map(|s| s.p_total()).sum::<f64>() / 20.0;
    // Strain 6–10: the servo compresses L_y by at most G = 10 % per unit strain
    // (e ≤ 1), and φ has 0.36 → 0.48 to go; a cold run at I_v = 0.03 also
    // fluctuates by ±15 % per unit strain at N = 200.
    let tail = &w[w.len() - 400..];
    let p_end = tail.iter().map(|s| s.p_total()).sum::<f64>() / tail.len() as f64;
    eprintln!(
        "source P {p_from:.2} φ {phi_from:.4}; warm: first samples P {head:.2}, strain 6–10 P {p_end:.2} \
         (target {:.2}), φ {:.4}, phase {:?}",
        1.0 / iv_to,
        warm.nominal_phi(),
        warm.progress().phase
    );
    assert!(head * iv_to < 0.5, "the run starts far from its target: P = {head}");
    assert!((p_end * iv_to - 1.0).abs() < 0.1, "the servo holds the new target: P = {p_end}, P* = {}", 1.0 / iv_to);
    assert!(warm.nominal_phi() > phi_from + 0.01, "φ {} → {}", phi_from, warm.nominal_phi());
    assert_eq!(warm.cell().shift.velocity, warm.cell().gap(), "U = γ̇ L_y");
}
