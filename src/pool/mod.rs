//! Coordinator and worker processes: `sweep launch`, `plan`, `status`,
//! `export` and the hidden `worker`.
//!
//! - [`coordinator`]: the only writer of the store; runs points in worker
//!   processes (one per core by default), retries, stops cleanly on signals;
//! - [`worker`]: one point per process, progress and result as JSON lines on
//!   stdout, atomic checkpoints ([`protocol`] documents the protocol and the
//!   `SWEEP_TEST_FAULT` test hook);
//! - [`status`] and [`export`]: read-only views of the store;
//! - [`paths`]: where the store, the checkpoints (`<db>.d/checkpoints/`, or a
//!   shared directory) and the coordinator lock (`<db>.d/lock`) live;
//! - [`slurm`]: the Slurm executor (one job array of `sweep agent` tasks
//!   against a PostgreSQL store), its `squeue` view and `sweep cancel`.

pub mod coordinator;
pub mod export;
pub mod paths;
pub mod protocol;
pub mod slurm;
pub mod status;
pub mod worker;

use anyhow::{Context, Result};
use std::path::PathBuf;
use std::time::Duration;

/// Where `sweep launch` runs the points.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Executor {
    /// Worker processes on this machine.
    Local,
    /// One Slurm job array of `sweep agent` tasks (needs a PostgreSQL store).
    Slurm,
}

/// Arguments of `sweep launch`.
///
/// Exit status: 0 every runnable point finished (any physics outcome); 1 error
/// (bad campaign file, store, another coordinator running); 4 some points
/// failed (see `sweep status`); 130 / 143 stopped by SIGINT / SIGTERM after
/// the workers checkpointed (launch again to resume).
#[derive(clap::Args, Debug)]
#[command(
    after_help = "Exit status: 0 done (slurm: submitted, or with --wait done); 1 error; 4 some points failed or were left unfinished; 130/143 interrupted by SIGINT/SIGTERM (launch again to resume).\n\
Environment: SWEEP_DB (store path or postgres:// URL), SWEEP_CHECKPOINT_SECONDS (checkpoint interval override), SWEEP_LEASE_SECONDS (lease of a claimed point, default 120)."
)]
pub struct LaunchArgs {
    /// Campaign file (TOML).
    pub campaign: PathBuf,
    /// Store: a SQLite file, or a postgres:// URL [default: $SWEEP_DB, else sweep.db beside the campaign file].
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
    /// Directory of the checkpoints, shared by every host [default: the campaign's
    /// [cluster] checkpoint_dir, else <db>.d/checkpoints for SQLite, else
    /// <campaign dir>/<name>.checkpoints].
    #[arg(long)]
    pub checkpoint_dir: Option<PathBuf>,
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
    /// Where the points run.
    #[arg(long, value_enum, default_value_t = Executor::Local)]
    pub executor: Executor,
    /// Slurm: partition [default: the campaign's [cluster] partition, else Slurm's default].
    #[arg(long)]
    pub partition: Option<String>,
    /// Slurm: time limit of one array task, minutes [default: [cluster] time_minutes, else the partition's].
    #[arg(long)]
    pub time_minutes: Option<f64>,
    /// Slurm: CPUs per array task = points run at once by one task [default: [cluster] cpus_per_task, else 1].
    #[arg(long)]
    pub cpus_per_task: Option<u32>,
    /// Slurm: array tasks running at once, the `%` of --array [default: [cluster] max_concurrent, else 64].
    #[arg(long)]
    pub max_concurrent: Option<u32>,
    /// Slurm: minutes of points packed into one task [default: [cluster] pack_minutes, else 90 % of the time limit].
    #[arg(long)]
    pub pack_minutes: Option<f64>,
    /// Slurm: array size [default: runnable points / (CPUs × points that fit in the packing budget)].
    #[arg(long)]
    pub tasks: Option<u32>,
    /// Slurm: extra argument for sbatch (repeatable), e.g. --sbatch-arg=--account=proj.
    #[arg(long = "sbatch-arg", allow_hyphen_values = true)]
    pub sbatch_args: Vec<String>,
    /// Only sync the campaign into the store (new points added, vanished workers'
    /// points requeued) and exit: for `sweep agent`s started by hand on other hosts.
    #[arg(long)]
    pub no_run: bool,
    /// Slurm: after submitting, follow the campaign until no point is runnable or running and the array is gone.
    #[arg(long)]
    pub wait: bool,
}

/// Arguments of `sweep agent`: what one Slurm array task runs (also usable by
/// hand on any host that reaches the store and the checkpoint directory).
#[derive(clap::Args, Debug)]
pub struct AgentArgs {
    /// Store URL [default: $SWEEP_DB].
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// Campaign name (already launched into the store).
    #[arg(long)]
    pub campaign: String,
    /// Worker processes [default: $SLURM_CPUS_PER_TASK, else one per core].
    #[arg(short = 'j', long = "jobs")]
    pub jobs: Option<usize>,
    /// Directory of the checkpoints [default: the one recorded by `sweep launch`].
    #[arg(long)]
    pub checkpoint_dir: Option<PathBuf>,
    /// Seconds between checkpoints.
    #[arg(long, default_value_t = 300.0)]
    pub checkpoint_seconds: f64,
    /// Stop claiming points when elapsed + mean point time exceeds this many seconds.
    #[arg(long)]
    pub time_budget: Option<f64>,
    /// Seconds between summary lines (0: none).
    #[arg(long, default_value_t = 30.0)]
    pub summary_seconds: f64,
    /// Seconds between progress reports of a worker.
    #[arg(long, default_value_t = 0.5, hide = true)]
    pub progress_seconds: f64,
}

/// Arguments of `sweep cancel`.
#[derive(clap::Args, Debug)]
pub struct CancelArgs {
    /// Store URL [default: $SWEEP_DB].
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// Only this campaign's arrays.
    #[arg(long)]
    pub campaign: Option<String>,
}

/// Arguments of `sweep plan`.
#[derive(clap::Args, Debug)]
pub struct PlanArgs {
    /// Campaign file (TOML).
    pub campaign: PathBuf,
    /// Store: a SQLite file or a postgres:// URL [default: $SWEEP_DB, else sweep.db beside the campaign file].
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// JSON output (one object per point).
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `sweep status`.
#[derive(clap::Args, Debug)]
pub struct StatusArgs {
    /// Store: a SQLite file or a postgres:// URL [default: $SWEEP_DB, else ./sweep.db].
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
    /// Store: a SQLite file or a postgres:// URL [default: $SWEEP_DB, else ./sweep.db].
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

fn env_checkpoint_seconds() -> Result<Option<f64>> {
    match std::env::var("SWEEP_CHECKPOINT_SECONDS") {
        Ok(v) if !v.is_empty() => {
            Ok(Some(v.parse::<f64>().with_context(|| format!("SWEEP_CHECKPOINT_SECONDS = `{v}` is not a number"))?))
        }
        _ => Ok(None),
    }
}

fn cores() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

/// Entry point of `sweep launch`.
pub fn launch_main(a: LaunchArgs) -> Result<u8> {
    if a.dry_run {
        return plan_main(PlanArgs { campaign: a.campaign, db: a.db, json: a.json });
    }
    let campaign = crate::campaign::load(&a.campaign)?;
    let db = paths::db_location(a.db.as_deref(), Some(&a.campaign));
    let cluster = &campaign.settings.cluster;
    let checkpoint_dir = paths::checkpoint_dir(
        a.checkpoint_dir.as_deref(),
        cluster.checkpoint_dir.as_deref(),
        &db,
        &a.campaign,
        &campaign.name,
    );
    let checkpoint_dir = std::path::absolute(&checkpoint_dir).unwrap_or(checkpoint_dir);
    let workers = a.jobs.unwrap_or_else(cores).max(1);
    let checkpoint_seconds =
        a.checkpoint_seconds.or(env_checkpoint_seconds()?).unwrap_or(campaign.settings.checkpoint_minutes * 60.0);
    secs(checkpoint_seconds, "--checkpoint-seconds")?;
    secs(a.progress_seconds, "--progress-seconds")?;
    if a.executor == Executor::Slurm {
        for (flag, v) in [("--time-minutes", a.time_minutes), ("--pack-minutes", a.pack_minutes)] {
            if let Some(x) = v {
                if !(x > 0.0 && x.is_finite()) {
                    anyhow::bail!("{flag} = {x}: must be a number of minutes > 0");
                }
            }
        }
        let o = slurm::SlurmOptions {
            partition: a.partition.clone().or(cluster.partition.clone()),
            time_minutes: a.time_minutes.or(cluster.time_minutes),
            cpus_per_task: a.cpus_per_task.or(cluster.cpus_per_task).unwrap_or(1).max(1),
            max_concurrent: a.max_concurrent.or(cluster.max_concurrent).unwrap_or(64).max(1),
            pack_minutes: a.pack_minutes.or(cluster.pack_minutes),
            tasks: a.tasks,
            sbatch_args: a.sbatch_args.clone(),
            checkpoint_seconds,
        };
        return runtime()?.block_on(launch_slurm(&campaign, &db, &checkpoint_dir, &o, a.wait, a.retry_failed));
    }
    let cfg = coordinator::LaunchConfig {
        db,
        checkpoint_dir,
        workers: if a.no_run { 0 } else { workers },
        checkpoint_seconds,
        progress_seconds: a.progress_seconds,
        summary_seconds: a.summary_seconds,
        retry_failed: a.retry_failed,
        bars: coordinator::stderr_is_tty(),
        time_budget: None,
    };
    let report = runtime()?.block_on(coordinator::launch(&campaign, &cfg))?;
    Ok(exit_code(&report, &cfg.db))
}

fn exit_code(report: &coordinator::LaunchReport, db: &crate::store::DbLocation) -> u8 {
    match report.interrupted_by {
        Some(sig) => (128 + sig) as u8,
        None if report.failed > 0 => {
            eprintln!("{} point(s) failed: see `sweep status --db {}`", report.failed, db.display());
            4
        }
        None => 0,
    }
}

/// `sweep launch --executor slurm`: sync, submit one array, optionally follow it.
async fn launch_slurm(
    campaign: &crate::campaign::Campaign,
    db: &crate::store::DbLocation,
    checkpoint_dir: &std::path::Path,
    o: &slurm::SlurmOptions,
    wait: bool,
    retry_failed: bool,
) -> Result<u8> {
    if !db.is_postgres() {
        anyhow::bail!(
            "--executor slurm needs a store that every node can reach: give --db postgres://… or SWEEP_DB \
             (the store {} is a SQLite file, for one machine)",
            db.display()
        );
    }
    let store = crate::store::Store::open(db).await?;
    let spec = coordinator::campaign_spec(campaign, o.cpus_per_task as usize)?;
    let sync = store.sync_campaign(&spec).await?;
    let stale = store.requeue_expired().await?;
    if retry_failed {
        store.reset_failed(sync.campaign_id).await?;
    }
    std::fs::create_dir_all(checkpoint_dir)
        .with_context(|| format!("cannot create the checkpoint directory {}", checkpoint_dir.display()))?;
    store.set_checkpoint_dir(sync.campaign_id, &checkpoint_dir.display().to_string()).await?;
    eprintln!(
        "campaign `{}`: {} point(s) in the file ({} new{}); store {}; checkpoints {}",
        campaign.name,
        spec.points.len(),
        sync.added,
        if stale.is_empty() { String::new() } else { format!(", {} requeued from vanished workers", stale.len()) },
        db.display(),
        checkpoint_dir.display()
    );
    match slurm::submit(&store, &campaign.name, sync.campaign_id, checkpoint_dir, o).await? {
        None => eprintln!("nothing to run: every point is done, failed or running"),
        Some(s) => eprintln!(
            "submitted Slurm array {} ({} task(s), at most {} at once, {} CPU(s) each) for {} runnable point(s); \
             script {}; `sweep status` follows it, `sweep cancel` cancels it",
            s.job_id,
            s.tasks,
            o.max_concurrent,
            o.cpus_per_task,
            s.runnable,
            s.script.display()
        ),
    }
    if !wait {
        store.close().await;
        return Ok(0);
    }
    let code = follow(&store, &campaign.name, sync.campaign_id).await?;
    store.close().await;
    Ok(code)
}

/// Polls the store and `squeue` until no point is runnable or running and no
/// array task of the campaign is queued or running. 0: every point done; 4: some
/// failed or left runnable.
async fn follow(store: &crate::store::Store, name: &str, campaign_id: i64) -> Result<u8> {
    let mut last = std::time::Instant::now() - Duration::from_secs(3600);
    loop {
        let s = store.summaries(Some(name)).await?.remove(0);
        let get = |k: &str| *s.states.get(k).unwrap_or(&0);
        let live = slurm::view(store.active_slurm_jobs(Some(name)).await?.into_iter().map(|(_, j)| j).collect());
        let queued_tasks: u32 = live
            .tasks
            .iter()
            .filter(|(st, _)| {
                matches!(st.as_str(), "PENDING" | "RUNNING" | "CONFIGURING" | "COMPLETING" | "REQUEUED" | "SUSPENDED")
            })
            .map(|(_, n)| n)
            .sum();
        if last.elapsed() >= Duration::from_secs(10) {
            eprintln!(
                "[slurm] points: {} done, {} running, {} pending, {} failed; array tasks: {:?}",
                get("done"),
                get("running"),
                get("pending") + get("stale"),
                get("failed"),
                live.tasks
            );
            last = std::time::Instant::now();
        }
        if let Some(e) = &live.error {
            anyhow::bail!("cannot follow the array: {e}");
        }
        if queued_tasks == 0 && get("running") == 0 {
            let left = store.count_runnable(campaign_id).await?;
            eprintln!(
                "[slurm] array finished: {} done, {} failed, {left} still runnable{}",
                get("done"),
                get("failed"),
                if left > 0 { " (launch again to submit them; they resume from their checkpoints)" } else { "" }
            );
            return Ok(if get("failed") > 0 || left > 0 { 4 } else { 0 });
        }
        tokio::time::sleep(Duration::from_secs(2)).await;
    }
}

/// Entry point of `sweep agent`.
pub fn agent_main(a: AgentArgs) -> Result<u8> {
    let db = paths::db_location(a.db.as_deref(), None);
    let workers = a
        .jobs
        .or_else(|| std::env::var("SLURM_CPUS_PER_TASK").ok().and_then(|v| v.parse().ok()))
        .unwrap_or_else(cores)
        .max(1);
    secs(a.checkpoint_seconds, "--checkpoint-seconds")?;
    runtime()?.block_on(async {
        let checkpoint_dir = match a.checkpoint_dir {
            Some(d) => d,
            None => {
                let store = crate::store::Store::open_existing(&db).await?;
                let (id, _) = store.campaign_attempts(&a.campaign).await?;
                let dir = store.checkpoint_dir(id).await?;
                store.close().await;
                PathBuf::from(dir.with_context(|| {
                    format!("campaign `{}` has no checkpoint directory recorded: give --checkpoint-dir", a.campaign)
                })?)
            }
        };
        std::fs::create_dir_all(&checkpoint_dir)
            .with_context(|| format!("cannot create the checkpoint directory {}", checkpoint_dir.display()))?;
        let cfg = coordinator::LaunchConfig {
            db,
            checkpoint_dir,
            workers,
            checkpoint_seconds: a.checkpoint_seconds,
            progress_seconds: a.progress_seconds,
            summary_seconds: a.summary_seconds,
            retry_failed: false,
            bars: false,
            time_budget: a.time_budget,
        };
        let report = coordinator::agent(&a.campaign, &cfg).await?;
        Ok(exit_code(&report, &cfg.db))
    })
}

/// Entry point of `sweep cancel`.
pub fn cancel_main(a: CancelArgs) -> Result<u8> {
    let db = paths::db_location(a.db.as_deref(), None);
    runtime()?.block_on(async {
        let store = crate::store::Store::open_existing(&db).await?;
        let jobs = slurm::cancel(&store, a.campaign.as_deref()).await?;
        store.close().await;
        if jobs.is_empty() {
            eprintln!("no Slurm array to cancel");
        } else {
            eprintln!("cancelled Slurm array(s) {}: running points checkpoint and return to pending", jobs.join(", "));
        }
        Ok(0)
    })
}

/// Entry point of `sweep plan`.
pub fn plan_main(a: PlanArgs) -> Result<u8> {
    let campaign = crate::campaign::load(&a.campaign)?;
    let db = paths::db_location(a.db.as_deref(), Some(&a.campaign));
    let ckpt = paths::checkpoint_dir(
        None,
        campaign.settings.cluster.checkpoint_dir.as_deref(),
        &db,
        &a.campaign,
        &campaign.name,
    );
    let rows = runtime()?.block_on(status::plan(&campaign, &db, &ckpt))?;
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
    let db = paths::db_location(a.db.as_deref(), None);
    let all = runtime()?.block_on(async {
        let store = crate::store::Store::open_existing(&db).await?;
        let mut all = status::collect(&store, a.campaign.as_deref()).await?;
        for c in &mut all {
            let jobs: Vec<String> =
                store.active_slurm_jobs(Some(&c.summary.name)).await?.into_iter().map(|(_, j)| j).collect();
            if !jobs.is_empty() {
                c.slurm = Some(slurm::view(jobs));
            }
        }
        Ok::<_, crate::store::StoreError>(all)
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
    let db = paths::db_location(a.db.as_deref(), None);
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
