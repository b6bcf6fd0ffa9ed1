//! `sweep bench`: throughput of the simulation on fixed reference systems.
//!
//! For each N: a cell of the paper's shape scaled to N (L_x = L_z = 30a at
//! N = 5000, ∝ N^{1/3}, so the plate gap is ≈ 55a for every N; plates,
//! imposed volume φ = 0.5, μ_m = 0.4, ϵ = 0.02, E/(ηγ̇) = 1e6, St = 1e-2)
//! is prepared (not timed), then
//! `--steps` shear steps are timed. Reported: particle-steps per second
//! (mobile spheres × steps / s), wall seconds per unit strain, per-stage
//! timings, and the cost per particle-step relative to the smallest N of the
//! same run (the flatness figure). Ratios, never absolute thresholds: the
//! machine's speed varies.

use anyhow::Result;
use sim_core::{Params, Phase, Simulation};
use std::time::Instant;

/// Arguments of `sweep bench`.
#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// Numbers of mobile spheres, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = vec![1000usize, 5000])]
    pub n: Vec<usize>,
    /// Timed shear steps per system.
    #[arg(long, default_value_t = 2000)]
    pub steps: u64,
    /// Thread counts to time, comma-separated (results are identical for all).
    #[arg(long, value_delimiter = ',', default_values_t = vec![1usize])]
    pub threads: Vec<usize>,
    /// Imposed solid fraction of the reference systems.
    #[arg(long, default_value_t = 0.5)]
    pub phi: f64,
    /// Particle Stokes number (sets the time step, not the cost per step).
    #[arg(long, default_value_t = 1e-2)]
    pub stokes: f64,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Instead of the table: per N, alternate the scalar and the vector
    /// (AVX-512) gather of the pair stage on one prepared system for this
    /// many rounds of `--steps` steps each, and report the fastest round of
    /// each and their ratio (a same-run baseline; the results are identical).
    #[arg(long, default_value_t = 0)]
    pub ab_gather: usize,
}

/// One measured configuration.
#[derive(Debug, serde::Serialize)]
pub struct BenchRow {
    /// Mobile spheres.
    pub n: usize,
    /// Mobile plus plate spheres.
    pub bodies: usize,
    /// Listed pairs at the end.
    pub pairs: usize,
    /// Threads of the pair stage.
    pub threads: usize,
    /// Time step (1/γ̇).
    pub dt: f64,
    /// Mobile particle-steps per wall second.
    pub particle_steps_per_s: f64,
    /// Wall seconds per unit strain.
    pub seconds_per_strain: f64,
    /// Nanoseconds per particle-step.
    pub ns_per_particle_step: f64,
    /// Cost per particle-step relative to the first row of the same thread count.
    pub cost_ratio: f64,
    /// Seconds per stage over the timed steps.
    pub stages: Vec<(String, f64)>,
}

/// The reference system of `n` spheres, prepared and warmed up.
fn prepared(n: usize, threads: usize, phi: f64, stokes: f64) -> Result<Simulation> {
    let l = 30.0 * (n as f64 / 5000.0).cbrt();
    let p = Params { n, lx: l, lz: l, phi: Some(phi), stokes, threads, max_strain: 1e5, ..Params::default() };
    let mut sim = Simulation::new(p)?;
    while sim.progress().phase == Phase::Preparing {
        sim.advance(500);
    }
    sim.advance(200); // warm-up
    if let Some(r) = sim.result() {
        anyhow::bail!("N = {n}: the reference system ended during preparation: {}", r.reason);
    }
    Ok(sim)
}

/// `--ab-gather`: the scalar and the vector gather alternating on one system.
fn ab_gather(a: &BenchArgs) -> Result<u8> {
    println!("{:>7} {:>18} {:>18} {:>8}", "N", "scalar ns/p-step", "vector ns/p-step", "ratio");
    for &n in &a.n {
        eprintln!("preparing N = {n} …");
        let mut sim = prepared(n, 1, a.phi, a.stokes)?;
        let mut best = [f64::INFINITY; 2];
        for _ in 0..a.ab_gather {
            for (k, on) in [false, true].into_iter().enumerate() {
                sim_core::gather::set_vector_gather(on);
                let t0 = Instant::now();
                sim.advance(a.steps);
                best[k] = best[k].min(t0.elapsed().as_secs_f64() * 1e9 / (n as f64 * a.steps as f64));
            }
        }
        sim_core::gather::set_vector_gather(true);
        println!("{:>7} {:>18.1} {:>18.1} {:>8.3}", n, best[0], best[1], best[0] / best[1]);
    }
    println!("fastest of {} rounds of {} steps each, alternating on the same system.", a.ab_gather, a.steps);
    Ok(0)
}

/// Prepares and times one system.
pub fn measure(n: usize, threads: usize, steps: u64, phi: f64, stokes: f64) -> Result<BenchRow> {
    let mut sim = prepared(n, threads, phi, stokes)?;
    let before = sim.timings();
    let t0 = Instant::now();
    sim.advance(steps);
    let el = t0.elapsed().as_secs_f64();
    let after = sim.timings();
    let stages = after.stages.iter().zip(&before.stages).map(|((k, a), (_, b))| (k.clone(), a - b)).collect();
    let ps = n as f64 * steps as f64 / el;
    Ok(BenchRow {
        n,
        bodies: sim.bodies(),
        pairs: sim.pair_count(),
        threads,
        dt: sim.dt(),
        particle_steps_per_s: ps,
        seconds_per_strain: el / (steps as f64 * sim.dt()),
        ns_per_particle_step: 1e9 / ps,
        cost_ratio: 1.0,
        stages,
    })
}

/// Entry point of `sweep bench`.
pub fn main(a: BenchArgs) -> Result<u8> {
    if a.ab_gather > 0 {
        return ab_gather(&a);
    }
    let mut rows: Vec<BenchRow> = Vec::new();
    for &t in &a.threads {
        let mut base: Option<f64> = None;
        for &n in &a.n {
            eprintln!("preparing N = {n} ({t} thread{}) …", if t == 1 { "" } else { "s" });
            let mut r = measure(n, t, a.steps, a.phi, a.stokes)?;
            let b = *base.get_or_insert(r.ns_per_particle_step);
            r.cost_ratio = r.ns_per_particle_step / b;
            rows.push(r);
        }
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(0);
    }
    println!(
        "{:>7} {:>7} {:>8} {:>3} {:>10} {:>14} {:>10} {:>9} {:>6}  stages (% of time)",
        "N", "bodies", "pairs", "thr", "dt", "p-steps/s", "s/strain", "ns/p-step", "cost"
    );
    for r in &rows {
        let total: f64 = r.stages.iter().map(|s| s.1).sum();
        let st: Vec<String> = r.stages.iter().map(|(k, s)| format!("{k} {:.0}", 100.0 * s / total)).collect();
        println!(
            "{:>7} {:>7} {:>8} {:>3} {:>10.3e} {:>14.3e} {:>10.1} {:>9.1} {:>6.2}  {}",
            r.n,
            r.bodies,
            r.pairs,
            r.threads,
            r.dt,
            r.particle_steps_per_s,
            r.seconds_per_strain,
            r.ns_per_particle_step,
            r.cost_ratio,
            st.join(", ")
        );
    }
    println!("cost = ns per particle-step relative to the first N of the same thread count (flat = 1.00).");
    Ok(0)
}
