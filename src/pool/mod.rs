//! Coordinator and worker processes: `sweep launch`, `plan`, `status`,
//! `export` and the hidden `worker`.
//!
//! - [`coordinator`]: the only writer of the store; runs points in worker
//!   processes (one per core by default), retries, stops cleanly on signals;
//! - [`worker`]: one point per process, progress and result as JSON lines on
//!   stdout, atomic checkpoints ([`protocol`] documents the protocol and the
//!   `SWEEP_TEST_FAULT` test hook);
//! - [`status`] and [`export`]: read-only views of the store;
//! - [`paths`]: where the store, the checkpoints (`<db>.d/checkpoints/`) and
//!   the coordinator lock (`<db>.d/lock`) live.

pub mod coordinator;
pub mod export;
pub mod paths;
pub mod protocol;
pub mod status;
pub mod worker;

use anyhow::{Context, Result};
use std::path::PathBuf;
use std::time::Duration;

/// Arguments of `sweep launch`.
///
/// Exit status: 0 every runnable point finished (any physics outcome); 1 error
/// (bad campaign file, store, another coordinator running); 4 some points
/// failed (see `sweep status`); 130 / 143 stopped by SIGINT / SIGTERM after
/// the workers checkpointed (launch again to resume).
#[derive(clap::Args, Debug)]
#[command(
    after_help = "Exit status: 0 done; 1 error; 4 some points failed; 130/143 interrupted by SIGINT/SIGTERM (launch again to resume).\n\
Environment: SWEEP_DB (store path), SWEEP_CHECKPOINT_SECONDS (checkpoint interval override)."
)]
pub struct LaunchArgs {
    /// Campaign file (TOML).
    pub campaign: PathBuf,
    /// Store file [default: $SWEEP_DB, else sweep.db beside the campaign file].
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// Worker processes [default: one per core].
    #[arg(short = 'j', long = "jobs")]
    pub jobs: Option<usize>,
    /// Only list what would run (same as `sweep plan`).
    #[arg(long)]
    pub dry_run: bool,
    /// Seconds between checkpoints, overriding the campaign's `checkpoint_minutes`
    /// [env: SWEEP_CHECKPOINT_SECONDS].
    #[arg(long)]
    pub checkpoint_seconds: Option<f64>,
    /// Run failed points again (their failure count reset; invalid ones stay failed).
    #[arg(long)]
    pub retry_failed: bool,
    /// Seconds between summary lines when stderr is not a terminal (0: none).
    #[arg(long, default_value_t = 30.0)]
    pub summary_seconds: f64,
    /// Seconds between progress reports of a worker.
    #[arg(long, default_value_t = 0.5, hide = true)]
    pub progress_seconds: f64,
    /// With --dry-run: JSON output.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `sweep plan`.
#[derive(clap::Args, Debug)]
pub struct PlanArgs {
    /// Campaign file (TOML).
    pub campaign: PathBuf,
    /// Store file [default: $SWEEP_DB, else sweep.db beside the campaign file].
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// JSON output (one object per point).
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `sweep status`.
#[derive(clap::Args, Debug)]
pub struct StatusArgs {
    /// Store file [default: $SWEEP_DB, else ./sweep.db].
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// Only this campaign.
    #[arg(long)]
    pub campaign: Option<String>,
    /// JSON output, for scripts.
    #[arg(long)]
    pub json: bool,
}

/// Output format of `sweep export`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Csv,
    Json,
}

/// Arguments of `sweep export`.
#[derive(clap::Args, Debug)]
pub struct ExportArgs {
    /// Store file [default: $SWEEP_DB, else ./sweep.db].
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// Only this campaign.
    #[arg(long)]
    pub campaign: Option<String>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Csv)]
    pub format: Format,
    /// Output file [default: standard output].
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Arguments of `sweep worker` (internal; see [`protocol`]).
#[derive(clap::Args, Debug)]
pub struct WorkerArgs {
    /// Checkpoint file of the point (restored if it exists).
    #[arg(long)]
    pub checkpoint: PathBuf,
    /// Seconds between checkpoints.
    #[arg(long, default_value_t = 300.0)]
    pub checkpoint_seconds: f64,
    /// Seconds between progress lines.
    #[arg(long, default_value_t = 0.5)]
    pub progress_seconds: f64,
}

fn runtime() -> Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("cannot start the async runtime")
}

fn secs(x: f64, what: &str) -> Result<Duration> {
    Duration::try_from_secs_f64(x.max(0.0)).with_context(|| format!("{what} = {x} is not a valid number of seconds"))
}

/// Entry point of `sweep launch`.
pub fn launch_main(a: LaunchArgs) -> Result<u8> {
    if a.dry_run {
        return plan_main(PlanArgs { campaign: a.campaign, db: a.db, json: a.json });
    }
    let campaign = crate::campaign::load(&a.campaign)?;
    let db = paths::db_path(a.db.as_deref(), Some(&a.campaign));
    let workers = a.jobs.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)).max(1);
    let env_ckpt = match std::env::var("SWEEP_CHECKPOINT_SECONDS") {
        Ok(v) if !v.is_empty() => {
            Some(v.parse::<f64>().with_context(|| format!("SWEEP_CHECKPOINT_SECONDS = `{v}` is not a number"))?)
        }
        _ => None,
    };
    let checkpoint_seconds = a.checkpoint_seconds.or(env_ckpt).unwrap_or(campaign.settings.checkpoint_minutes * 60.0);
    secs(checkpoint_seconds, "--checkpoint-seconds")?;
    secs(a.progress_seconds, "--progress-seconds")?;
    let cfg = coordinator::LaunchConfig {
        db,
        workers,
        checkpoint_seconds,
        progress_seconds: a.progress_seconds,
        summary_seconds: a.summary_seconds,
        retry_failed: a.retry_failed,
        bars: coordinator::stderr_is_tty(),
    };
    let report = runtime()?.block_on(coordinator::launch(&campaign, &cfg))?;
    Ok(match report.interrupted_by {
        Some(sig) => (128 + sig) as u8,
        None if report.failed > 0 => {
            eprintln!("{} point(s) failed: see `sweep status --db {}`", report.failed, cfg.db.display());
            4
        }
        None => 0,
    })
}

/// Entry point of `sweep plan`.
pub fn plan_main(a: PlanArgs) -> Result<u8> {
    let campaign = crate::campaign::load(&a.campaign)?;
    let db = paths::db_path(a.db.as_deref(), Some(&a.campaign));
    let rows = runtime()?.block_on(status::plan(&campaign, &db))?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(0);
    }
    let mut counts = std::collections::BTreeMap::<&str, usize>::new();
    for r in &rows {
        *counts.entry(r.status.as_str()).or_default() += 1;
        let coords: Vec<String> = r.coords.iter().map(|(k, v)| format!("{k}={v}")).collect();
        println!("{:<9} {}  {} #{}  {}", r.status, &r.key[..r.key.len().min(12)], r.block, r.replica, coords.join(" "));
    }
    let summary: Vec<String> = counts.iter().map(|(k, n)| format!("{n} {k}")).collect();
    println!("campaign `{}`: {} point(s): {} (store {})", campaign.name, rows.len(), summary.join(", "), db.display());
    Ok(0)
}

/// Entry point of `sweep status`.
pub fn status_main(a: StatusArgs) -> Result<u8> {
    let db = paths::db_path(a.db.as_deref(), None);
    let all = runtime()?.block_on(async {
        let store = crate::store::Store::open_existing(&db).await?;
        status::collect(&store, a.campaign.as_deref()).await
    })?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&all)?);
    } else {
        print!("{}", status::render(&all));
    }
    Ok(0)
}

/// Entry point of `sweep export`.
pub fn export_main(a: ExportArgs) -> Result<u8> {
    let db = paths::db_path(a.db.as_deref(), None);
    let rows = runtime()?.block_on(async {
        let store = crate::store::Store::open_existing(&db).await?;
        store.results_with_coords(a.campaign.as_deref()).await
    })?;
    let text = match a.format {
        Format::Csv => export::csv(&rows),
        Format::Json => export::json(&rows)?,
    };
    match &a.out {
        Some(p) => std::fs::write(p, text).with_context(|| format!("cannot write {}", p.display()))?,
        None => {
            use std::io::Write;
            std::io::stdout().write_all(text.as_bytes())?;
        }
    }
    Ok(0)
}

/// Entry point of `sweep worker`.
pub fn worker_main(a: WorkerArgs) -> Result<u8> {
    let cfg = worker::WorkerConfig {
        checkpoint: a.checkpoint,
        checkpoint_every: secs(a.checkpoint_seconds, "--checkpoint-seconds")?,
        progress_every: secs(a.progress_seconds, "--progress-seconds")?,
    };
    Ok(worker::run(&cfg))
}
