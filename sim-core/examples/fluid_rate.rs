//! Cost of the pore network on a random dense periodic packing (φ = 0.60):
//! triangulation, network build (conductances, force cache, factor), the
//! damping-rate estimate, and one step (rates, substitution, forces).
//!
//!     cargo run --release -p sim-core --example fluid_rate -- 1000 5000
//!
//! `AMD=1` orders the factor by minimum degree instead of the nested dissection.
use sim_core::delaunay::Periodic;
use sim_core::fluid::{Network, NetworkConfig, DAMPING_ITERATIONS};

use sim_core::rng::Rng;
use sim_core::state::{Cell, Kind, Particles, V3};
use std::time::Instant;

fn main() {
    let sizes: Vec<usize> = std::env::args().skip(1).filter_map(|s| s.parse().ok()).collect();
    for n in if sizes.is_empty() { vec![1000, 5000] } else { sizes } {
        let l = (n as f64 * 4.0 / 3.0 * std::f64::consts::PI / 0.6).cbrt();
        let mut rng = Rng::new(1);
        let mut p = Particles::default();
        for (x, r) in sim_core::walls::dense_packing(l, l, l, 0.05, &mut rng) {
            p.push(x, r, 0.01, Kind::Mobile);
        }
        for v in &mut p.vel {
            *v = V3::new(rng.normal(), rng.normal(), rng.normal());
        }
        let cell = Cell::lees_edwards(l, l, l);
        let checked = vec![true; p.len()];
        let t = Instant::now();
        let per =
            Periodic::build(&p.pos, &p.radius, &checked, &cell, sim_core::delaunay::periodic::DEFAULT_PAD).unwrap();
        let t_tri = t.elapsed().as_secs_f64();
        let nd = std::env::var_os("AMD").is_none();
        let t = Instant::now();
        let mut net =
            Network::build(&per, &p, &cell, NetworkConfig { nested_dissection: nd, ..Default::default() }).unwrap();
        let t_net = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let lambda = net.damping_rate(&p, &cell, p.len(), DAMPING_ITERATIONS);
        let t_damp = t.elapsed().as_secs_f64();
        let (mut rates, mut pr) = (vec![], vec![]);
        let (mut fp, mut fv) = (vec![V3::zeros(); p.len()], vec![V3::zeros(); p.len()]);
        let steps = 20;
        let (mut tr, mut ts, mut tf) = (0.0, 0.0, 0.0);
        for _ in 0..steps {
            let t = Instant::now();
            net.rates(&p, &cell, &mut rates);
            tr += t.elapsed().as_secs_f64();
            let t = Instant::now();
            net.solve(&rates, &mut pr);
            ts += t.elapsed().as_secs_f64();
            let t = Instant::now();
            net.forces(&pr, &mut fp, &mut fv);
            tf += t.elapsed().as_secs_f64();
        }
        let k = 1e3 / steps as f64;
        println!(
            "N = {} ({}): {} pores, {} entries in L; triangulation {:.0} ms, network + factor {:.0} ms, damping rate ({} solves) {:.0} ms (λ = {lambda:.3e}); \
per step: rates {:.2} ms, solve {:.2} ms, forces {:.2} ms",
            p.len(),
            if nd { "nested dissection" } else { "AMD" },
            net.len(),
            net.factor.nnz(),
            1e3 * t_tri,
            1e3 * t_net,
            DAMPING_ITERATIONS,
            1e3 * t_damp,
            k * tr,
            k * ts,
            k * tf
        );
    }
}
