//! `sweep status` and `sweep export`: read-only views of a store.

use super::{runtime, ViewOpt};
use crate::pool::{export, slurm, status};
use anyhow::{Context, Result};
use std::path::PathBuf;

/// Arguments of `sweep status`.
#[derive(clap::Args, Debug)]
#[command(after_help = "Store: --db, else $SWEEP_DB, else <campaign>.db beside CAMPAIGN_FILE.")]
pub struct StatusArgs {
    #[command(flatten)]
    pub view: ViewOpt,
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
#[command(after_help = "Store: --db, else $SWEEP_DB, else <campaign>.db beside CAMPAIGN_FILE.")]
pub struct ExportArgs {
    #[command(flatten)]
    pub view: ViewOpt,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Csv)]
    pub format: Format,
    /// Output file [default: standard output].
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Entry point of `sweep status`.
pub fn status_main(a: StatusArgs) -> Result<u8> {
    let db = a.view.location()?;
    let all = runtime()?.block_on(async {
        let store = crate::store::Store::open_read_only(&db).await?;
        let mut all = status::collect(&store, a.view.campaign.as_deref()).await?;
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
        crate::outln!("{}", serde_json::to_string_pretty(&all)?)?;
    } else {
        crate::out!("{}", status::render(&all))?;
    }
    Ok(0)
}

/// Entry point of `sweep export`.
pub fn export_main(a: ExportArgs) -> Result<u8> {
    let db = a.view.location()?;
    if let Some(p) = &a.out {
        crate::pool::check_output_file(p)?;
    }
    let rows = runtime()?.block_on(async {
        let store = crate::store::Store::open_read_only(&db).await?;
        store.results_with_coords(a.view.campaign.as_deref()).await
    })?;
    let text = match a.format {
        Format::Csv => export::csv(&rows),
        Format::Json => export::json(&rows)?,
    };
    match &a.out {
        Some(p) => std::fs::write(p, text).with_context(|| format!("cannot write {}", p.display()))?,
        None => crate::out!("{text}")?,
    }
    Ok(0)
}
