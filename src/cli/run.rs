//! `sweep run`: one simulation from a job file, with a progress bar, periodic
//! checkpoints (resumed when present) and the steady-state averages as JSON
//! (the job file format: [`crate::runjob`]).

use crate::pool::checkpoint;
use crate::runjob::{load_job, write_atomic};
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use sim_core::{Phase, Simulation};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Arguments of `sweep run`.
#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// Job file: TOML (or JSON if named `*.json`) with the keys of sim-core's `Params`
    /// (e.g. `iv = 0.01`, `mu_m = 0.4`, `n = 1000`, `boundary = "lees_edwards"`).
    pub job: PathBuf,
    /// Override a key: `--set iv=0.1 --set n=500`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Where to write the result JSON (default: the job path with `.result.json`). The same
    /// document goes to standard output when it is not a terminal (`sweep run job.toml | jq`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Checkpoint file: resumed from if it exists, rewritten every `--checkpoint-seconds`.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// Seconds between checkpoints, in (0, 1e9].
    #[arg(long, default_value_t = 300.0, value_parser = super::parse_seconds)]
    pub checkpoint_seconds: f64,
    /// Threads of the pair stage (overrides the job's `threads`; results do not depend on it).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Write snapshots for ParaView into this directory while shearing: `snap_NNNN.spheres.vtu`,
    /// `snap_NNNN.pairs.vtu` and the time index `run.pvd` (time = strain).
    #[arg(long, value_name = "DIR")]
    pub vtk: Option<PathBuf>,
    /// Strain between snapshots (with --vtk).
    #[arg(long, value_name = "STRAIN", default_value_t = 1.0, value_parser = parse_strain)]
    pub vtk_every: f64,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

fn parse_strain(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 && x <= 1e6 => Ok(x),
        _ => Err(format!("`{s}` is not a strain in (0, 1e6]")),
    }
}

/// Snapshots of a run every `every` strain into `dir`, indexed by `run.pvd`.
struct Snapshots {
    dir: PathBuf,
    every: f64,
    next: f64,
    count: usize,
    index: crate::vtk::Collection,
}

impl Snapshots {
    fn new(dir: &std::path::Path, every: f64) -> Result<Snapshots> {
        if dir.exists() && !dir.is_dir() {
            bail!("--vtk {}: not a directory", dir.display());
        }
        std::fs::create_dir_all(dir)
            .with_context(|| format!("--vtk {}: cannot create the directory", dir.display()))?;
        Ok(Snapshots { dir: dir.to_path_buf(), every, next: 0.0, count: 0, index: Default::default() })
    }

    /// Writes a snapshot when shear has reached the next snapshot strain (or `force`).
    fn maybe(&mut self, sim: &Simulation, force: bool) -> Result<()> {
        let p = sim.progress();
        if p.phase == Phase::Preparing || (!force && p.strain < self.next) {
            return Ok(());
        }
        let stem = format!("snap_{:04}", self.count);
        let files = crate::vtk::write(&sim.snapshot(), &self.dir, &stem)?;
        for f in files {
            self.index.push(p.strain, f.file_name().map(PathBuf::from).unwrap_or(f));
        }
        self.index.write(&self.dir.join("run.pvd"))?;
        self.count += 1;
        self.next = (p.strain / self.every).floor() * self.every + self.every;
        Ok(())
    }
}

/// Entry point of `sweep run`. Exit code 0 when steady, 3 otherwise.
pub fn main(a: RunArgs) -> Result<u8> {
    let mut params = load_job(&a.job, &a.set)?;
    if let Some(t) = a.threads {
        params.threads = t;
    }
    let out = a.out.clone().unwrap_or_else(|| a.job.with_extension("result.json"));
    // Before simulating: a result that cannot be written is lost work.
    crate::pool::check_output_file(&out)?;
    if let Some(c) = &a.checkpoint {
        if c.is_dir() {
            bail!("the checkpoint {} is a directory: give a file name", c.display());
        }
    }
    let checkpoint_every = Duration::from_secs_f64(a.checkpoint_seconds);
    let mut snaps = a.vtk.as_deref().map(|d| Snapshots::new(d, a.vtk_every)).transpose()?;
    let mut sim = match &a.checkpoint {
        Some(c) if c.exists() => {
            let file = std::fs::read(c).with_context(|| format!("cannot read checkpoint {}", c.display()))?;
            let payload = checkpoint::unframe(&file).map_err(|e| {
                anyhow::anyhow!("checkpoint {} is unusable: {e} (delete it to start afresh)", c.display())
            })?;
            let mut s = Simulation::restore(payload).with_context(|| format!("checkpoint {}", c.display()))?;
            if s.params() != &params {
                // A checkpoint only continues the job it was written for.
                let mut without_threads = s.params().clone();
                without_threads.threads = params.threads;
                if without_threads != params {
                    bail!("checkpoint {} was written for other parameters than {}", c.display(), a.job.display());
                }
            }
            s.set_threads(params.threads);
            crate::errln!("resuming from {} at strain {:.3}", c.display(), s.progress().strain);
            s
        }
        _ => Simulation::new(params.clone()).map_err(|e| anyhow::anyhow!("{}: {}", a.job.display(), e))?,
    };
    let bar = if a.quiet { ProgressBar::hidden() } else { ProgressBar::new(1000) };
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:40} {msg} (ETA {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let chunk = 200u64;
    let mut last_ckpt = Instant::now();
    let t0 = Instant::now();
    loop {
        let p = sim.advance(chunk);
        bar.set_position((p.fraction() * 1000.0) as u64);
        let err = match (p.rel_err_mu, p.rel_err_phi) {
            (Some(m), Some(f)) => format!(" err μ {:.1}% φ {:.1}%", 100.0 * m, 100.0 * f),
            _ => String::new(),
        };
        bar.set_message(format!("{:?} strain {:.2}/{:.0}{err}", p.phase, p.strain, p.max_strain));
        if let Some(s) = snaps.as_mut() {
            s.maybe(&sim, p.phase == Phase::Done)?;
        }
        if p.phase == Phase::Done {
            break;
        }
        if let Some(c) = &a.checkpoint {
            if last_ckpt.elapsed() >= checkpoint_every {
                write_atomic(c, &checkpoint::frame(&sim.checkpoint()))?;
                last_ckpt = Instant::now();
            }
        }
    }
    bar.finish_and_clear();
    let result = sim.result().context("finished without a result")?.clone();
    let doc = serde_json::json!({
        "params": sim.params(),
        "result": result,
        "wall_seconds": t0.elapsed().as_secs_f64(),
        "stages": sim.timings().stages,
        "git_revision": crate::GIT_REVISION,
        "model_version": sim_core::MODEL_VERSION,
    });
    let json = serde_json::to_string_pretty(&doc)?;
    write_atomic(&out, json.as_bytes())?;
    if let Some(c) = &a.checkpoint {
        let _ = std::fs::remove_file(c);
    }
    let get = |k: &str| {
        result.observables.get(k).map(|e| format!("{:.4} ± {:.4}", e.mean, e.sem)).unwrap_or_else(|| "-".into())
    };
    crate::errln!(
        "{}: {} ({})\n  μ = {}  φ = {}  I_v = {}  η_r = {}\n  result written to {}",
        a.job.display(),
        result.outcome.as_str(),
        result.reason,
        get("mu"),
        get("phi"),
        get("iv"),
        get("eta_r"),
        out.display()
    );
    if !std::io::IsTerminal::is_terminal(&std::io::stdout()) {
        crate::outln!("{json}")?;
    }
    Ok(if result.outcome == sim_core::Outcome::Steady { 0 } else { 3 })
}
