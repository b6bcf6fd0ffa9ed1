use sim_core::{NeighbourKind, Params, Simulation};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let fluid = args.get(1).map(|s| s == "on").unwrap_or(true);
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(60);
    let p = Params {
        n,
        lx: 6.0,
        lz: 6.0,
        iv: Some(0.2),
        e_over_eta_gd: 1e5,
        seed: 3,
        neighbours: Some(NeighbourKind::Delaunay),
        pore_pressure: fluid.then_some(true),
        ..Params::default()
    };
    let mut sim = Simulation::new(p).unwrap();
    while sim.progress().phase == sim_core::Phase::Preparing {
        sim.advance(500);
    }
    for k in 0..40 {
        sim.advance(2000);
        let parts = sim.particles();
        let v2: f64 = parts.vel[..n].iter().map(|v| v.norm_squared()).sum();
        println!(
            "{k} phase {:?} strain {:.3} gap {:.3} v2 {:.3} dt {:.3e}",
            sim.progress().phase,
            sim.progress().strain,
            sim.cell().gap(),
            v2,
            sim.dt()
        );
    }
}
