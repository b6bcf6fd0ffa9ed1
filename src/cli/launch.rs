//! `sweep launch` and `sweep plan`.

use super::{cores, env_seconds, lease_seconds, runtime, store_location, JobsOpt, StoreOpt, WorkerTiming};
use crate::pool::{coordinator, paths, slurm, status};
use anyhow::Result;
use std::path::PathBuf;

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
Store: --db, else $SWEEP_DB, else <campaign>.db beside the campaign file.\n\
Environment: SWEEP_DB (store path or postgres:// URL), SWEEP_CHECKPOINT_SECONDS (checkpoint interval override, seconds in (0, 1e9]), SWEEP_LEASE_SECONDS (lease of a claimed point, seconds in (0, 1e9], default 120)."
)]
pub struct LaunchArgs {
    /// Campaign file (TOML).
    pub campaign: PathBuf,
    #[command(flatten)]
    pub store: StoreOpt,
    #[command(flatten)]
    pub jobs: JobsOpt,
    /// Only list what would run (same as `sweep plan`).
    #[arg(long)]
    pub dry_run: bool,
    /// Seconds between checkpoints, in (0, 1e9], overriding the campaign's `checkpoint_minutes`
    /// [env: SWEEP_CHECKPOINT_SECONDS].
    #[arg(long, value_parser = super::parse_seconds)]
    pub checkpoint_seconds: Option<f64>,
    /// Directory of the checkpoints, shared by every host [default: the campaign's
    /// [cluster] checkpoint_dir, else <db>.d/checkpoints for SQLite, else
    /// <campaign dir>/<name>.checkpoints].
    #[arg(long)]
    pub checkpoint_dir: Option<PathBuf>,
    /// Run failed points again (their failure count reset; invalid ones stay failed).
    #[arg(long)]
    pub retry_failed: bool,
    #[command(flatten)]
    pub timing: WorkerTiming,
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
    /// Stop claiming new points once the elapsed time plus the mean point time would
    /// pass this many seconds (running points finish; launch again to go on).
    #[arg(long, value_parser = super::parse_seconds)]
    pub time_budget: Option<f64>,
    /// Slurm: after submitting, follow the campaign until no point is runnable or running and the array is gone.
    #[arg(long)]
    pub wait: bool,
}

/// Arguments of `sweep plan`.
#[derive(clap::Args, Debug)]
#[command(after_help = "Store: --db, else $SWEEP_DB, else <campaign>.db beside the campaign file.")]
pub struct PlanArgs {
    /// Campaign file (TOML).
    pub campaign: PathBuf,
    #[command(flatten)]
    pub store: StoreOpt,
    /// JSON output (one object per point).
    #[arg(long)]
    pub json: bool,
}

/// Entry point of `sweep launch`.
pub fn launch_main(a: LaunchArgs) -> Result<u8> {
    if a.dry_run {
        return plan_main(PlanArgs { campaign: a.campaign, store: a.store, json: a.json });
    }
    let env_ckpt = env_seconds("SWEEP_CHECKPOINT_SECONDS")?;
    let lease_seconds = lease_seconds()?;
    let campaign = crate::campaign::load(&a.campaign)?;
    let db = store_location(a.store.db.as_deref(), Some(&a.campaign))?;
    crate::store::Store::check_location(&db, true)?;
    let cluster = &campaign.settings.cluster;
    let checkpoint_dir = paths::checkpoint_dir(
        a.checkpoint_dir.as_deref(),
        cluster.checkpoint_dir.as_deref(),
        &db,
        &a.campaign,
        &campaign.name,
    );
    let checkpoint_dir = std::path::absolute(&checkpoint_dir).unwrap_or(checkpoint_dir);
    let workers = a.jobs.jobs.unwrap_or_else(cores);
    let est = crate::campaign::estimate::campaign(&campaign.points);
    if let Some(w) = est.warning(workers, campaign.points.len()) {
        let _ = crate::errln!("warning: {w}");
    }
    let checkpoint_seconds = match a.checkpoint_seconds.or(env_ckpt) {
        Some(s) => s,
        None => super::check_seconds(campaign.settings.checkpoint_minutes * 60.0, false)
            .map_err(|e| anyhow::anyhow!("{}: checkpoint_minutes: {e}", a.campaign.display()))?,
    };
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
            test_fault: a.timing.test_fault.clone(),
        };
        return Ok(runtime()?.block_on(crate::pool::launch_slurm(
            &campaign,
            &db,
            &checkpoint_dir,
            &o,
            a.wait,
            a.retry_failed,
        ))?);
    }
    let cfg = coordinator::LaunchConfig {
        db,
        checkpoint_dir,
        workers: if a.no_run { 0 } else { workers },
        checkpoint_seconds,
        progress_seconds: a.timing.progress_seconds,
        summary_seconds: a.timing.summary_seconds,
        retry_failed: a.retry_failed,
        bars: crate::pool::console::stderr_is_tty(),
        time_budget: a.time_budget,
        lease_seconds,
        test_fault: a.timing.test_fault.clone(),
    };
    let report = runtime()?.block_on(coordinator::launch(&campaign, &cfg))?;
    Ok(crate::pool::exit_code(&report, &cfg.db))
}

/// Entry point of `sweep plan`.
pub fn plan_main(a: PlanArgs) -> Result<u8> {
    let campaign = crate::campaign::load(&a.campaign)?;
    let db = store_location(a.store.db.as_deref(), Some(&a.campaign))?;
    let ckpt = paths::checkpoint_dir(
        None,
        campaign.settings.cluster.checkpoint_dir.as_deref(),
        &db,
        &a.campaign,
        &campaign.name,
    );
    let rows = runtime()?.block_on(status::plan(&campaign, &db, &ckpt))?;
    if a.json {
        crate::outln!("{}", serde_json::to_string_pretty(&rows)?)?;
        return Ok(0);
    }
    let mut counts = std::collections::BTreeMap::<&str, usize>::new();
    for r in &rows {
        *counts.entry(r.status.as_str()).or_default() += 1;
        let coords: Vec<String> = r.coords.iter().map(|(k, v)| format!("{k}={v}")).collect();
        crate::outln!(
            "{:<9} {}  {} #{}  {}",
            r.status,
            &r.key[..r.key.len().min(12)],
            r.block,
            r.replica,
            coords.join(" ")
        )?;
    }
    let summary: Vec<String> = counts.iter().map(|(k, n)| format!("{n} {k}")).collect();
    crate::outln!(
        "campaign `{}`: {} point(s): {} (store {})",
        campaign.name,
        rows.len(),
        summary.join(", "),
        db.display()
    )?;
    Ok(0)
}
