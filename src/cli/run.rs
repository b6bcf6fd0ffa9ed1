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
    /// Where to write the result JSON (default: the job path with `.result.json`).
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
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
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
            eprintln!("resuming from {} at strain {:.3}", c.display(), s.progress().strain);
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
        "git_revision": crate::GIT_REVISION,
        "model_version": sim_core::MODEL_VERSION,
    });
    write_atomic(&out, serde_json::to_string_pretty(&doc)?.as_bytes())?;
    if let Some(c) = &a.checkpoint {
        let _ = std::fs::remove_file(c);
    }
    let get = |k: &str| {
        result.observables.get(k).map(|e| format!("{:.4} ± {:.4}", e.mean, e.sem)).unwrap_or_else(|| "-".into())
    };
    eprintln!(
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
    Ok(if result.outcome == sim_core::Outcome::Steady { 0 } else { 3 })
}
