//! Walls that grip: between the default slab walls (frozen slabs of a random
//! dense packing, `sim_core::walls`) the bulk is sheared at nearly the nominal
//! rate, while on the former lattice plates (one jittered triangular layer) the
//! suspension slips and the bulk shear rate falls well below it. Same packing,
//! seed and budget for both; imposed volume φ = 0.5, μ_m = 0.4.
//!
//! Measured with these parameters (N = 400, 10a × 10a, 4 strain): bulk
//! γ̇/γ̇_nominal = 0.91 ± 0.03 (slab) and 0.74 ± 0.02 (lattice). The paper-scale
//! figures (N = 1000, 10⁻³ ≤ I_v ≤ 10) are in docs/validation/README.md.

use sim_core::outcome::names;
use sim_core::{Params, Simulation, WallKind};

fn bulk_shear_ratio(walls: Option<WallKind>) -> (f64, f64) {
    let p = Params {
        n: 400,
        lx: 10.0,
        lz: 10.0,
        phi: Some(0.5),
        mu_m: 0.4,
        walls,
        transient_window: 0.5,
        min_average_strain: 2.0,
        max_strain: 4.0,
        ..Params::default()
    };
    let r = Simulation::new(p).unwrap().run(5000, |_| {});
    let ratio = r.observables[names::SHEAR_RATE_RATIO];
    (ratio.mean, ratio.sem)
}

#[test]
fn slab_walls_shear_the_bulk_at_the_nominal_rate_and_lattice_plates_slip() {
    let (slab, slab_se) = bulk_shear_ratio(None);
    let (lattice, lattice_se) = bulk_shear_ratio(Some(WallKind::Lattice));
    eprintln!("bulk shear rate / nominal: slab {slab:.3} ± {slab_se:.3}, lattice {lattice:.3} ± {lattice_se:.3}");
    assert!(slab > 0.85 && slab < 1.05, "slab walls: bulk shear rate {slab:.3} of nominal");
    assert!(slab - lattice > 0.1, "the slab ({slab:.3}) must grip better than the lattice ({lattice:.3})");
}
