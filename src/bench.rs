//! `sweep bench`: throughput of the simulation on fixed reference systems.
//!
//! For each N: a cell of the paper's shape scaled to N (L_x = L_z = 30a at
//! N = 5000, ∝ N^{1/3}, so the plate gap is ≈ 55a for every N; plates,
//! imposed volume φ = 0.5, μ_m = 0.4, ϵ = 0.02, E/(ηγ̇) = 1e6, St = 1e-2),
//! or with `--boundary lees_edwards` the cubic periodic cell at the same φ
//! (the case of the Yade comparison, `bench/yade/run.sh`), is prepared (not
//! timed), then `--steps` shear steps are timed, `--rounds` times on the same
//! system (the fastest round is reported; every round is in the JSON).
//! `--between CMD` runs a shell command between rounds, so that another code
//! can be timed on the same core in turn (interleaved rounds see the same
//! machine noise). Reported: particle-steps per second (mobile spheres ×
//! steps / s), wall seconds per unit strain, per-stage timings, and the cost
//! per particle-step relative to the smallest N of the same run (the flatness
//! figure). Ratios, never absolute thresholds: the machine's speed varies.
//!
//! `--neighbours cutoff,delaunay` prepares one system per finder (same seed)
//! and alternates their timed rounds (round r of each finder in turn, so
//! both see the same machine noise); each row then carries the per-round
//! ratio of its cost to the first finder's. `--triangulation 1000,5000,20000`
//! times the regular triangulation alone instead (points/s, plain and
//! periodic, on the packings of `sim_core::delaunay::rate`).

/// Why `sweep bench` stopped; messages name the flag or the system size.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error(transparent)]
    Sim(#[from] sim_core::SimError),
    /// The reference system of `n` spheres ended (`when`: during preparation or warm-up, …).
    #[error("N = {n}: the reference system ended during {when}: {reason}")]
    Ended { n: usize, when: &'static str, reason: String },
    #[error("--between: cannot run `{cmd}`: {source}")]
    BetweenSpawn { cmd: String, source: std::io::Error },
    #[error("--between: `{cmd}` failed after round {round} ({status})")]
    BetweenFailed { cmd: String, round: u32, status: std::process::ExitStatus },
    #[error("--triangulation: N = {0} is outside [4, 2000000]")]
    TriangulationSize(usize),
    #[error("triangulation of N = {n}: {source}")]
    Triangulation { n: usize, source: sim_core::delaunay::DelaunayError },
    #[error("--neighbours: give at least one of cutoff, delaunay")]
    NoFinder,
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    #[error("{0}")]
    Output(#[from] crate::output::OutputError),
}

type Result<T, E = BenchError> = std::result::Result<T, E>;
use sim_core::{BoundaryKind, NeighbourKind, Params, Phase, Simulation};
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
    /// Instruction set of the pair stage: `portable`, `avx2` or `avx512`
    /// (default: the widest this CPU runs; a set it lacks falls back to that
    /// one, which the table names). The results are the same bits for all.
    #[arg(long)]
    pub isa: Option<sim_core::Isa>,
    /// Verlet skin of the neighbour list (a), as the job key `skin`.
    #[arg(long, default_value_t = Params::default().skin)]
    pub skin: f64,
    /// Boundary of the reference systems: `plates` (rough walls) or
    /// `lees_edwards` (cubic periodic cell, the Yade comparison's case).
    #[arg(long, value_enum, default_value_t = BenchBoundary::Plates)]
    pub boundary: BenchBoundary,
    /// Timed windows of `--steps` steps per system (the fastest is reported).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub rounds: u32,
    /// Strain sheared after the preparation and before the first timed
    /// round (not timed): 0 times the start of shear, a strain of order one
    /// the steady state a campaign spends its time in. At least 200 steps
    /// are always run.
    #[arg(long, default_value_t = 0.0, value_parser = warm_strain)]
    pub warm_strain: f64,
    /// Neighbour finders to time, comma-separated (`cutoff`, `delaunay`):
    /// one system each, their rounds alternated.
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = vec![BenchNeighbours::Cutoff])]
    pub neighbours: Vec<BenchNeighbours>,
    /// Instead of the step: time the triangulation alone at these N
    /// (comma-separated; `--rounds` rounds each, the median reported).
    #[arg(long, value_delimiter = ',')]
    pub triangulation: Vec<usize>,
    /// Shell command run after every round but the last (environment:
    /// `SWEEP_BENCH_N`, `SWEEP_BENCH_ROUND` from 0), not timed; a non-zero
    /// exit stops the bench with an error.
    #[arg(long)]
    pub between: Option<String>,
}

/// `--warm-strain`: a finite strain in [0, 100].
fn warm_strain(s: &str) -> Result<f64, String> {
    let x: f64 = s.parse().map_err(|e| format!("`{s}` is not a number: {e}"))?;
    if (0.0..=100.0).contains(&x) {
        Ok(x)
    } else {
        Err(format!("{x} is outside the allowed range [0, 100] (strain)"))
    }
}

/// `--boundary` of `sweep bench`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum BenchBoundary {
    /// Rough plates, gap ≈ 55a.
    Plates,
    /// Cubic Lees–Edwards cell (spelt as in campaign files).
    #[value(name = "lees_edwards")]
    LeesEdwards,
}

impl BenchBoundary {
    /// The simulation's boundary (`None`: the default, plates) and the name
    /// written to the JSON (as on the command line).
    fn kind_and_name(self) -> (Option<BoundaryKind>, &'static str) {
        match self {
            BenchBoundary::Plates => (None, "plates"),
            BenchBoundary::LeesEdwards => (Some(BoundaryKind::LeesEdwards), "lees_edwards"),
        }
    }
}

/// `--neighbours` of `sweep bench` (spelt as the job key `neighbours`).
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum BenchNeighbours {
    /// Cell list, pairs within `lub_cutoff`.
    Cutoff,
    /// The regular triangulation's edges.
    Delaunay,
    /// The regular triangulation's edges and the pore fluid on its
    /// tetrahedra (`pore_pressure = true`).
    #[value(name = "delaunay_fluid")]
    DelaunayFluid,
}

impl BenchNeighbours {
    fn kind_and_name(self) -> (Option<NeighbourKind>, &'static str) {
        match self {
            BenchNeighbours::Cutoff => (None, "cutoff"),
            BenchNeighbours::Delaunay => (Some(NeighbourKind::Delaunay), "delaunay"),
            BenchNeighbours::DelaunayFluid => (Some(NeighbourKind::Delaunay), "delaunay_fluid"),
        }
    }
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
    /// Instruction set of the pair stage (`portable`, `avx2`, `avx512`).
    pub isa: String,
    /// Mean time step over the timed steps (1/γ̇): strain sheared / steps
    /// (the step follows the contacts under the default `dt_rule`).
    pub dt: f64,
    /// Mobile particle-steps per wall second.
    pub particle_steps_per_s: f64,
    /// Wall seconds per unit strain.
    pub seconds_per_strain: f64,
    /// Nanoseconds per particle-step (the fastest round).
    pub ns_per_particle_step: f64,
    /// Nanoseconds per particle-step of every round, in order.
    pub rounds_ns: Vec<f64>,
    /// Wall seconds of the preparation, warm-up excluded (deterministic work,
    /// the same for a given N, so its time tells how fast the machine ran for
    /// this code; the Yade script records its own `prepare_wall_s`).
    pub prepare_wall_s: f64,
    /// Asperity contacts per mobile sphere at the last sample of every round
    /// (NaN if the round took none): the cost of a step depends on it, so a
    /// comparison of codes should see the same microstructure.
    pub rounds_z: Vec<f64>,
    /// `plates` or `lees_edwards`.
    pub boundary: String,
    /// Cost per particle-step relative to the first row of the same thread count.
    pub cost_ratio: f64,
    /// Seconds per stage over the timed steps of all rounds.
    pub stages: Vec<(String, f64)>,
    /// Neighbour-list builds during the timed steps of all rounds.
    pub rebuilds: u64,
    /// `cutoff` or `delaunay`.
    pub neighbours: String,
    /// Per round: ns per particle-step over that of the first finder of
    /// `--neighbours` in the same round (1 for the first finder).
    pub rounds_ratio: Vec<f64>,
    /// Triangulations during the timed steps (delaunay only, else 0).
    pub triangulations: u64,
    /// Pores of the fluid's last network (delaunay_fluid only, else 0).
    pub pores: usize,
    /// Pore networks built during the timed steps.
    pub fluid_rebuilds: u64,
    /// Seconds of the fluid stage spent building networks during the timed steps.
    pub fluid_build_s: f64,
    /// Mean PCG iterations per warm-started pressure solve of the last network
    /// (the AMG solver only), and per solve from zero (the damping-rate estimate's).
    pub fluid_iterations: Option<(f64, f64)>,
}

/// The reference system of `n` spheres, prepared and warmed up (at least 200
/// steps, and at least `warm_strain` of shear), and the wall seconds of the
/// preparation alone.
fn prepared(n: usize, threads: usize, nb: BenchNeighbours, a: &BenchArgs) -> Result<(Simulation, f64)> {
    let l = 30.0 * (n as f64 / 5000.0).cbrt();
    let boundary = a.boundary.kind_and_name().0;
    // Budgets that never end the run: it only shears.
    let p = Params {
        n,
        lx: l,
        lz: l,
        phi: Some(a.phi),
        stokes: a.stokes,
        skin: a.skin,
        threads,
        max_strain: 1e5,
        min_average_strain: 1e4,
        boundary,
        neighbours: nb.kind_and_name().0,
        pore_pressure: (nb == BenchNeighbours::DelaunayFluid).then_some(true),
        ..Params::default()
    };
    let t0 = Instant::now();
    let mut sim = Simulation::new(p)?;
    if let Some(isa) = a.isa {
        sim.set_isa(isa);
    }
    while sim.progress().phase == Phase::Preparing {
        sim.advance(500);
    }
    let prepare_s = t0.elapsed().as_secs_f64();
    // `advance` stops by itself if the run ends.
    sim.advance(((a.warm_strain / sim.dt()).ceil() as u64).max(200));
    if let Some(r) = sim.result() {
        return Err(BenchError::Ended { n, when: "preparation or warm-up", reason: r.reason.clone() });
    }
    Ok((sim, prepare_s))
}

/// One system under timing.
struct Timed {
    sim: Simulation,
    nb: BenchNeighbours,
    prepare_wall_s: f64,
    before: sim_core::StageTimings,
    builds0: u64,
    tri0: u64,
    fluid0: (u64, f64),
    strain0: f64,
    rounds_ns: Vec<f64>,
    rounds_z: Vec<f64>,
}

fn triangulations(sim: &Simulation) -> u64 {
    sim.delaunay().map_or(0, |d| d.counters.builds)
}

/// Prepares one system per finder of `a.neighbours` and times `a.rounds`
/// windows of `a.steps` steps of each, the finders in turn within a round,
/// running `a.between` after every round but the last.
pub fn measure(n: usize, threads: usize, a: &BenchArgs) -> Result<Vec<BenchRow>> {
    let mut systems = Vec::new();
    for &nb in &a.neighbours {
        let (sim, prepare_wall_s) = prepared(n, threads, nb, a)?;
        let (before, builds0, tri0) = (sim.timings(), sim.neighbour_builds(), triangulations(&sim));
        let fluid0 = (sim.fluid().rebuilds, sim.fluid().build_seconds);
        let strain0 = sim.progress().strain;
        systems.push(Timed {
            sim,
            nb,
            prepare_wall_s,
            before,
            builds0,
            tri0,
            fluid0,
            strain0,
            rounds_ns: vec![],
            rounds_z: vec![],
        });
    }
    for r in 0..a.rounds {
        for t in systems.iter_mut() {
            let seen = t.sim.samples().len();
            let t0 = Instant::now();
            t.sim.advance(a.steps);
            let el = t0.elapsed().as_secs_f64();
            t.rounds_ns.push(el * 1e9 / (n as f64 * a.steps as f64));
            t.rounds_z.push(t.sim.samples()[seen..].last().map_or(f64::NAN, |s| s.z));
        }
        if let (Some(cmd), true) = (&a.between, r + 1 < a.rounds) {
            let st = std::process::Command::new("sh")
                .arg("-c")
                .arg(cmd)
                .env("SWEEP_BENCH_N", n.to_string())
                .env("SWEEP_BENCH_ROUND", r.to_string())
                .status()
                .map_err(|source| BenchError::BetweenSpawn { cmd: cmd.clone(), source })?;
            if !st.success() {
                return Err(BenchError::BetweenFailed { cmd: cmd.clone(), round: r, status: st });
            }
        }
    }
    let first: Vec<f64> = systems.first().map(|t| t.rounds_ns.clone()).unwrap_or_default();
    let mut rows = Vec::new();
    for t in systems {
        let sim = &t.sim;
        if let Some(r) = sim.result() {
            return Err(BenchError::Ended { n, when: "the timed steps", reason: r.reason.clone() });
        }
        let after = sim.timings();
        let stages = after.stages.iter().zip(&t.before.stages).map(|((k, a), (_, b))| (k.clone(), a - b)).collect();
        let ns = t.rounds_ns.iter().cloned().fold(f64::INFINITY, f64::min);
        // The mean step over the timed rounds (the stiffness rule varies it).
        let dt = (sim.progress().strain - t.strain0) / (a.rounds as f64 * a.steps as f64);
        let ps = 1e9 / ns;
        rows.push(BenchRow {
            n,
            bodies: sim.bodies(),
            pairs: sim.pair_count(),
            threads,
            isa: sim.isa().name().to_string(),
            dt,
            particle_steps_per_s: ps,
            seconds_per_strain: ns * 1e-9 * n as f64 / dt,
            ns_per_particle_step: ns,
            rounds_ratio: t.rounds_ns.iter().zip(&first).map(|(x, f)| x / f).collect(),
            rounds_ns: t.rounds_ns,
            prepare_wall_s: t.prepare_wall_s,
            rounds_z: t.rounds_z,
            boundary: a.boundary.kind_and_name().1.into(),
            cost_ratio: 1.0,
            stages,
            rebuilds: sim.neighbour_builds() - t.builds0,
            neighbours: t.nb.kind_and_name().1.into(),
            triangulations: triangulations(sim) - t.tri0,
            pores: sim.fluid().net.as_ref().map_or(0, |n| n.len()),
            fluid_rebuilds: sim.fluid().rebuilds - t.fluid0.0,
            fluid_build_s: sim.fluid().build_seconds - t.fluid0.1,
            fluid_iterations: sim.fluid().net.as_ref().and_then(|n| n.solve_counts()).map(|c| {
                let cold = (c.iterations - c.warm_iterations) as f64 / (c.solves - c.warm_solves).max(1) as f64;
                (c.mean_warm(), cold)
            }),
        });
    }
    Ok(rows)
}

/// `--triangulation`: the rates at each N, `a.rounds` rounds (at least 1).
fn triangulation_main(a: &BenchArgs) -> Result<u8> {
    use sim_core::delaunay::rate;
    let mut all = Vec::new();
    for &n in &a.triangulation {
        if !(4..=2_000_000).contains(&n) {
            return Err(BenchError::TriangulationSize(n));
        }
        crate::errln!("packing N = {n} …");
        all.push(rate::rate(n, (a.rounds as usize).max(1)).map_err(|source| BenchError::Triangulation { n, source })?);
    }
    if a.json {
        crate::outln!("{}", serde_json::to_string_pretty(&all)?)?;
        return Ok(0);
    }
    crate::outln!(
        "{:>7} {:>14} {:>16} {:>8} {:>15} {:>8}  rounds (plain | periodic | default band)",
        "N",
        "plain pts/s",
        "periodic pts/s",
        "ghosts",
        "default pts/s",
        "ghosts"
    )?;
    for r in &all {
        let fmt = |v: &[f64]| v.iter().map(|x| format!("{x:.0}")).collect::<Vec<_>>().join(" ");
        crate::outln!(
            "{:>7} {:>14.0} {:>16.0} {:>8.2} {:>15.0} {:>8.2}  {} | {} | {}",
            r.n,
            rate::median(&r.plain),
            rate::median(&r.periodic),
            r.ghosts_per_sphere,
            rate::median(&r.default_band),
            r.default_ghosts_per_sphere,
            fmt(&r.plain),
            fmt(&r.periodic),
            fmt(&r.default_band)
        )?;
    }
    crate::outln!(
        "median of the rounds; 5 % polydisperse random packing at φ = 0.45; periodic: real spheres/s, ghosts (5a band) \
         triangulated too; ghosts = ghost points per sphere; default: from the finder's default band {}a (ghosts: with \
         the images the check added beyond it).",
        sim_core::delaunay::periodic::DEFAULT_PAD
    )?;
    Ok(0)
}

/// Entry point of `sweep bench`.
pub fn main(a: BenchArgs) -> Result<u8> {
    if !a.triangulation.is_empty() {
        return triangulation_main(&a);
    }
    if a.neighbours.is_empty() {
        return Err(BenchError::NoFinder);
    }
    let mut rows: Vec<BenchRow> = Vec::new();
    for &t in &a.threads {
        let mut base: Vec<Option<f64>> = vec![None; a.neighbours.len()];
        for &n in &a.n {
            crate::errln!("preparing N = {n} ({t} thread{}) …", if t == 1 { "" } else { "s" });
            for (k, mut r) in measure(n, t, &a)?.into_iter().enumerate() {
                let b = *base[k].get_or_insert(r.ns_per_particle_step);
                r.cost_ratio = r.ns_per_particle_step / b;
                rows.push(r);
            }
        }
    }
    if a.json {
        crate::outln!("{}", serde_json::to_string_pretty(&rows)?)?;
        return Ok(0);
    }
    crate::outln!(
        "{:>7} {:>7} {:>8} {:>3} {:>8} {:>9} {:>10} {:>14} {:>10} {:>9} {:>6}  stages (% of time)",
        "N",
        "bodies",
        "pairs",
        "thr",
        "isa",
        "finder",
        "dt",
        "p-steps/s",
        "s/strain",
        "ns/p-step",
        "cost"
    )?;
    for r in &rows {
        let total: f64 = r.stages.iter().map(|s| s.1).sum();
        let st: Vec<String> = r.stages.iter().map(|(k, s)| format!("{k} {:.0}", 100.0 * s / total)).collect();
        crate::outln!(
            "{:>7} {:>7} {:>8} {:>3} {:>8} {:>9} {:>10.3e} {:>14.3e} {:>10.1} {:>9.1} {:>6.2}  {}",
            r.n,
            r.bodies,
            r.pairs,
            r.threads,
            r.isa,
            r.neighbours,
            r.dt,
            r.particle_steps_per_s,
            r.seconds_per_strain,
            r.ns_per_particle_step,
            r.cost_ratio,
            st.join(", ")
        )?;
    }
    crate::outln!(
        "cost = ns per particle-step relative to the first N of the same thread count and finder (flat = 1.00)."
    )?;
    if a.rounds > 1 {
        crate::outln!("ns/p-step = the fastest of {} rounds of {} steps; all rounds:", a.rounds, a.steps)?;
        for r in &rows {
            let all: Vec<String> = r.rounds_ns.iter().map(|x| format!("{x:.1}")).collect();
            crate::outln!("  N = {} ({} thr, {}): {}", r.n, r.threads, r.neighbours, all.join(" "))?;
        }
    }
    for r in rows.iter().filter(|r| r.pores > 0) {
        let stage = r.stages.iter().find(|s| s.0 == "fluid").map_or(0.0, |s| s.1);
        let steps = a.rounds as f64 * a.steps as f64;
        crate::outln!(
            "  fluid, N = {}: {} pores; {} networks built, {:.1} ms each; {:.1} µs per step besides ({:.0} % of the step)",
            r.n,
            r.pores,
            r.fluid_rebuilds,
            1e3 * r.fluid_build_s / (r.fluid_rebuilds.max(1) as f64),
            1e6 * (stage - r.fluid_build_s) / steps,
            100.0 * stage / r.stages.iter().map(|s| s.1).sum::<f64>()
        )?;
        if let Some((warm, cold)) = r.fluid_iterations {
            crate::outln!(
                "    AMG-PCG: {warm:.1} iterations per warm-started solve, {cold:.1} from zero (last network)"
            )?;
        }
    }
    if a.neighbours.len() > 1 {
        let first = a.neighbours[0].kind_and_name().1;
        crate::outln!(
            "cost over {first} in the same round (median; rounds), and triangulations per neighbour-list build:"
        )?;
        for r in rows.iter().filter(|r| r.neighbours != first) {
            let all: Vec<String> = r.rounds_ratio.iter().map(|x| format!("{x:.3}")).collect();
            crate::outln!(
                "  N = {} ({} thr, {}): {:.3} ({}); {} triangulations / {} builds",
                r.n,
                r.threads,
                r.neighbours,
                sim_core::delaunay::rate::median(&r.rounds_ratio),
                all.join(" "),
                r.triangulations,
                r.rebuilds
            )?;
        }
    }
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::warm_strain;

    #[test]
    fn warm_strain_takes_a_strain_in_range_and_names_the_range_otherwise() {
        assert_eq!(warm_strain("0.5"), Ok(0.5));
        assert_eq!(warm_strain("0"), Ok(0.0));
        for bad in ["-0.1", "101", "NaN", "inf"] {
            let e = warm_strain(bad).unwrap_err();
            assert!(e.contains("[0, 100]"), "{bad}: {e}");
        }
        assert!(warm_strain("half").unwrap_err().contains("not a number"));
    }
}
