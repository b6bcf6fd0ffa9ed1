//! Cost of the pore network on a random dense periodic packing (φ = 0.60):
//! triangulation, network build (conductances, force cache, factor or AMG
//! hierarchy), the damping-rate estimate, and steps (rates, solve, forces),
//! with each pressure solver; the velocities (normal deviates) get 10⁻³ × a
//! normal deviate per step, so that the AMG solver starts from the previous step's pressures as
//! in a run. The AMG pressures and forces are compared with the Cholesky ones.
//!
//!     cargo run --release -p sim-core --example fluid_rate -- 1000 5000
//!
//! `AMD=1` orders the factor by minimum degree instead of the nested
//! dissection; `TOL=1e-6` sets the AMG tolerance; `STEPS=50` the steps;
//! `KICK=1e-2` the velocities' change per step (10⁻³).
use sim_core::delaunay::Periodic;
use sim_core::fluid::amg::Amg;
use sim_core::fluid::network::{System, AMG_TOL};
use sim_core::fluid::solve::Factor;
use sim_core::fluid::{Network, NetworkConfig, PressureSolver, DAMPING_ITERATIONS};
use sim_core::rng::Rng;
use sim_core::state::{Cell, Kind, Particles, V3};
use std::time::Instant;

fn env<T: std::str::FromStr>(k: &str, default: T) -> T {
    std::env::var(k).ok().and_then(|s| s.parse().ok()).unwrap_or(default)
}

/// One solver's run: pressures and forces per step, and timings.
struct Run {
    pressures: Vec<Vec<f64>>,
    forces: Vec<Vec<V3>>,
}

fn main() {
    let sizes: Vec<usize> = std::env::args().skip(1).filter_map(|s| s.parse().ok()).collect();
    let tol = env("TOL", AMG_TOL);
    let steps: usize = env("STEPS", 20);
    let nd = std::env::var_os("AMD").is_none();
    let kick: f64 = env("KICK", 1e-3);
    for n in if sizes.is_empty() { vec![1000, 5000] } else { sizes } {
        let l = (n as f64 * 4.0 / 3.0 * std::f64::consts::PI / 0.6).cbrt();
        let mut rng = Rng::new(1);
        let mut p0 = Particles::default();
        // Spatially sorted, as the neighbour stage keeps the bodies of a run.
        let mut spheres = sim_core::walls::dense_packing(l, l, l, 0.05, &mut rng);
        let key = |x: &V3| ((x.z / 2.0) as i64, (x.y / 2.0) as i64, (x.x / 2.0) as i64);
        spheres.sort_by_key(|(x, _)| key(x));
        for (x, r) in spheres {
            p0.push(x, r, 0.01, Kind::Mobile);
        }
        for v in &mut p0.vel {
            *v = V3::new(rng.normal(), rng.normal(), rng.normal());
        }
        let cell = Cell::lees_edwards(l, l, l);
        let checked = vec![true; p0.len()];
        let t = Instant::now();
        let per =
            Periodic::build(&p0.pos, &p0.radius, &checked, &cell, sim_core::delaunay::periodic::DEFAULT_PAD).unwrap();
        println!("N = {}: triangulation {:.0} ms", p0.len(), 1e3 * t.elapsed().as_secs_f64());
        let mut runs = vec![];
        for solver in [PressureSolver::Cholesky, PressureSolver::Amg { tol }] {
            let mut p = p0.clone();
            let config = NetworkConfig { nested_dissection: nd, solver, ..Default::default() };
            let t = Instant::now();
            let mut net = Network::build(&per, &p, &cell, config).unwrap();
            let t_net = t.elapsed().as_secs_f64();
            let t = Instant::now();
            let lambda = net.damping_rate(&p, &cell, p.len(), DAMPING_ITERATIONS);
            let t_damp = t.elapsed().as_secs_f64();
            let damp_counts = net.solve_counts();
            let (mut rates, mut pr) = (vec![], vec![]);
            let (mut fp, mut fv) = (vec![V3::zeros(); p.len()], vec![V3::zeros(); p.len()]);
            let (mut tr, mut ts, mut tf) = (0.0, 0.0, 0.0);
            let mut run = Run { pressures: vec![], forces: vec![] };
            let mut noise = Rng::new(7);
            for _ in 0..steps {
                for v in &mut p.vel {
                    *v += V3::new(noise.normal(), noise.normal(), noise.normal()) * kick;
                }
                let t = Instant::now();
                net.rates(&p, &cell, &mut rates);
                tr += t.elapsed().as_secs_f64();
                let t = Instant::now();
                net.solve(&rates, &mut pr);
                ts += t.elapsed().as_secs_f64();
                let t = Instant::now();
                fp.iter_mut().chain(fv.iter_mut()).for_each(|f| *f = V3::zeros());
                net.forces(&pr, &mut fp, &mut fv);
                tf += t.elapsed().as_secs_f64();
                run.pressures.push(pr.clone());
                run.forces.push(fp.iter().zip(&fv).map(|(a, b)| a + b).collect());
            }
            let k = 1e3 / steps as f64;
            let what = match &net.system {
                System::Cholesky(f) => {
                    format!("Cholesky ({}): {} entries in L", if nd { "ND" } else { "AMD" }, f.nnz())
                }
                System::Amg { amg, .. } => format!(
                    "AMG-PCG (tol {tol:.0e}): levels {:?}, entries {:?}, operator complexity {:.2}",
                    amg.sizes(),
                    amg.entries(),
                    amg.operator_complexity()
                ),
            };
            println!("  {what}; {} pores", net.len());
            // Over the steps: one solve from zero (no previous pressures), the rest warm.
            let steps_counts = net.solve_counts().zip(damp_counts).map(|(a, b)| {
                let iterations = a.iterations - b.iterations;
                (iterations as f64 / (a.solves - b.solves).max(1) as f64, a.mean_warm(), a.max_iterations)
            });
            println!(
                "    network build {:.0} ms; damping rate ({DAMPING_ITERATIONS} solves{}) {:.0} ms (λ = {lambda:.4e})",
                1e3 * t_net,
                damp_counts.map_or(String::new(), |c| format!(", {:.1} iterations each", c.mean())),
                1e3 * t_damp,
            );
            println!(
                "    per step: rates {:.2} ms, solve {:.2} ms{}, forces {:.2} ms",
                k * tr,
                k * ts,
                steps_counts.map_or(String::new(), |(all, warm, max)| format!(
                    " ({all:.1} iterations per solve, {warm:.1} per warm-started one, at most {max} in any solve)"
                )),
                k * tf
            );
            // The setup alone, on the same matrix.
            if let System::Amg { amg, .. } = &net.system {
                let a = amg.matrix();
                let diag = a.diagonal();
                let mut off = vec![];
                for i in 0..a.rows {
                    for k in a.start[i]..a.start[i + 1] {
                        if (a.col[k] as usize) > i {
                            off.push((i as u32, a.col[k], a.val[k]));
                        }
                    }
                }
                let t = Instant::now();
                let _ = Amg::new(&diag, &off).unwrap();
                let t_amg = t.elapsed().as_secs_f64();
                let t = Instant::now();
                let f = Factor::new(&diag, &off, nd.then_some(net.centre.as_slice())).unwrap();
                let t_chol = t.elapsed().as_secs_f64();
                println!(
                    "    setup alone: AMG hierarchy {:.1} ms, Cholesky factor {:.1} ms ({} entries)",
                    1e3 * t_amg,
                    1e3 * t_chol,
                    f.nnz()
                );
            }
            runs.push(run);
        }
        // The AMG pressures and forces against the Cholesky ones.
        let (mut dp, mut df) = (0.0f64, 0.0f64);
        for s in 0..steps {
            let (a, b) = (&runs[0].pressures[s], &runs[1].pressures[s]);
            let scale = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            dp = dp.max(a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())) / scale);
            let (a, b) = (&runs[0].forces[s], &runs[1].forces[s]);
            let scale = a.iter().fold(0.0f64, |m, x| m.max(x.norm()));
            df = df.max(a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).norm())) / scale);
        }
        println!(
            "  AMG vs Cholesky: max |Δp| / max |p| = {dp:.2e}, max |ΔF| / max |F| = {df:.2e} (over {steps} steps)"
        );
    }
}
