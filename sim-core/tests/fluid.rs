//! The pore-fluid stage in whole simulations (`pore_pressure = true`): what
//! the parameter needs, and short coupled runs in both boundaries.

use sim_core::{BoundaryKind, NeighbourKind, Params, Phase, Simulation};

fn coupled(boundary: Option<BoundaryKind>) -> Params {
    Params {
        n: 120,
        lx: 7.0,
        lz: 7.0,
        phi: Some(0.5),
        e_over_eta_gd: 1e5,
        seed: 4,
        boundary,
        neighbours: Some(NeighbourKind::Delaunay),
        pore_pressure: Some(true),
        ..Params::default()
    }
}

#[test]
fn pore_pressure_needs_the_triangulation_and_a_cell_that_can_drain() {
    let e = Params { neighbours: None, ..coupled(None) }.validate().unwrap_err().to_string();
    assert!(e.contains("pore_pressure") && e.contains("delaunay"), "{e}");
    let e = Params { phi: None, iv: Some(0.1), ..coupled(Some(BoundaryKind::LeesEdwards)) }
        .validate()
        .unwrap_err()
        .to_string();
    assert!(e.contains("pore_pressure") && e.contains("lees_edwards"), "{e}");
    coupled(None).validate().unwrap();
    Params { phi: None, iv: Some(0.1), ..coupled(None) }.validate().unwrap();
    // The conductances' factor: with the fluid only, within its range.
    let e = Params { pore_pressure: None, permeability_factor: Some(10.0), ..coupled(None) }
        .validate()
        .unwrap_err()
        .to_string();
    assert!(e.contains("permeability_factor") && e.contains("pore_pressure"), "{e}");
    let e = Params { permeability_factor: Some(0.0), ..coupled(None) }.validate().unwrap_err().to_string();
    assert!(e.contains("permeability_factor") && e.contains("[1e-3, 1e4]"), "{e}");
    Params { permeability_factor: Some(100.0), ..coupled(None) }.validate().unwrap();
}

/// Shears a coupled system for `strain` after the preparation: it stays
/// stable, the fluid acts (pressures, forces) and its share of the stress is
/// reported.
fn shear(p: Params, strain: f64) -> Simulation {
    let mut sim = Simulation::new(p).unwrap();
    while sim.progress().phase == Phase::Preparing {
        sim.advance(500);
    }
    let dry_dt = sim.dt();
    while sim.progress().strain < strain && sim.result().is_none() {
        sim.advance(500);
    }
    assert!(sim.result().is_none(), "{:?}", sim.result().map(|r| r.reason.clone()));
    let f = sim.fluid();
    let net = f.net.as_ref().expect("a pore network");
    assert!(f.last_error.is_none());
    assert_eq!(net.stats.unpaired_faces, 0);
    assert!(f.pressure.iter().any(|p| p.abs() > 0.0));
    assert!(sim.dt() <= dry_dt * 1.0001 || f.dt_bound.is_some());
    let s = sim.samples().last().expect("samples");
    assert!(s.fluid.rms > 0.0 && s.fluid.grad > 0.0);
    sim
}

#[test]
fn a_coupled_lees_edwards_cell_shears_stably() {
    let sim = shear(coupled(Some(BoundaryKind::LeesEdwards)), 0.15);
    assert!(sim.fluid().net.as_ref().unwrap().stats.pinned);
}

#[test]
fn coupled_plates_shear_stably_impervious_and_drained() {
    let sim = shear(coupled(None), 0.1);
    let st = sim.fluid().net.as_ref().unwrap().stats;
    assert!(st.pinned && st.reservoir_faces == 0, "{st:?}");
    let sim = shear(Params { phi: None, iv: Some(0.1), ..coupled(None) }, 0.1);
    let st = sim.fluid().net.as_ref().unwrap().stats;
    assert!(!st.pinned && st.reservoir_faces > 0, "{st:?}");
}
