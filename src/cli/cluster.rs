//! `sweep agent` and `sweep cancel`: the cluster side of a PostgreSQL store.

use super::{cores, lease_seconds, runtime, store_location, JobsOpt, StoreOpt, WorkerTiming};
use crate::pool::{coordinator, slurm};
use anyhow::{Context, Result};
use std::path::PathBuf;

/// Arguments of `sweep agent`: what one Slurm array task runs (also usable by
/// hand on any host that reaches the store and the checkpoint directory).
#[derive(clap::Args, Debug)]
pub struct AgentArgs {
    #[command(flatten)]
    pub store: StoreOpt,
    /// Campaign name (already launched into the store).
    #[arg(long)]
    pub campaign: String,
    #[command(flatten)]
    pub jobs: JobsOpt,
    /// Directory of the checkpoints [default: the one recorded by `sweep launch`].
    #[arg(long)]
    pub checkpoint_dir: Option<PathBuf>,
    /// Seconds between checkpoints, in (0, 1e9].
    #[arg(long, default_value_t = 300.0, value_parser = super::parse_seconds)]
    pub checkpoint_seconds: f64,
    /// Stop claiming points when elapsed + mean point time exceeds this many seconds.
    #[arg(long, value_parser = super::parse_seconds)]
    pub time_budget: Option<f64>,
    #[command(flatten)]
    pub timing: WorkerTiming,
}

/// Arguments of `sweep cancel`.
#[derive(clap::Args, Debug)]
pub struct CancelArgs {
    #[command(flatten)]
    pub store: StoreOpt,
    /// Only this campaign's arrays.
    #[arg(long)]
    pub campaign: Option<String>,
}

/// Entry point of `sweep agent`.
pub fn agent_main(a: AgentArgs) -> Result<u8> {
    let lease_seconds = lease_seconds()?;
    let db = store_location(a.store.db.as_deref(), None)?;
    let workers = a
        .jobs
        .jobs
        .or_else(|| std::env::var("SLURM_CPUS_PER_TASK").ok().and_then(|v| v.parse().ok()))
        .unwrap_or_else(cores)
        .max(1);
    runtime()?.block_on(async {
        let checkpoint_dir = match a.checkpoint_dir {
            Some(d) => d,
            None => {
                let store = crate::store::Store::open_read_only(&db).await?;
                let (id, _) = store.campaign_attempts(&a.campaign).await?;
                let dir = store.checkpoint_dir(id).await?;
                store.close().await;
                PathBuf::from(dir.with_context(|| {
                    format!("campaign `{}` has no checkpoint directory recorded: give --checkpoint-dir", a.campaign)
                })?)
            }
        };
        crate::pool::prepare_checkpoint_dir(&checkpoint_dir)?;
        let cfg = coordinator::LaunchConfig {
            db,
            checkpoint_dir,
            workers,
            checkpoint_seconds: a.checkpoint_seconds,
            progress_seconds: a.timing.progress_seconds,
            summary_seconds: a.timing.summary_seconds,
            retry_failed: false,
            bars: false,
            time_budget: a.time_budget,
            lease_seconds,
            test_fault: a.timing.test_fault.clone(),
        };
        let report = coordinator::agent(&a.campaign, &cfg).await?;
        Ok(crate::pool::exit_code(&report, &cfg.db))
    })
}

/// Entry point of `sweep cancel`.
pub fn cancel_main(a: CancelArgs) -> Result<u8> {
    let db = store_location(a.store.db.as_deref(), None)?;
    runtime()?.block_on(async {
        let store = crate::store::Store::open_existing(&db).await?;
        let jobs = slurm::cancel(&store, a.campaign.as_deref()).await?;
        store.close().await;
        if jobs.is_empty() {
            crate::errln!("no Slurm array to cancel");
        } else {
            crate::errln!(
                "cancelled Slurm array(s) {}: running points checkpoint and return to pending",
                jobs.join(", ")
            );
        }
        Ok(0)
    })
}
