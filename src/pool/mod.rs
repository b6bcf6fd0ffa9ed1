//! Coordinator and worker processes (being written).
use anyhow::Result;

/// Arguments of `sweep launch`.
#[derive(clap::Args, Debug)]
pub struct LaunchArgs {}
/// Arguments of `sweep plan`.
#[derive(clap::Args, Debug)]
pub struct PlanArgs {}
/// Arguments of `sweep status`.
#[derive(clap::Args, Debug)]
pub struct StatusArgs {}
/// Arguments of `sweep export`.
#[derive(clap::Args, Debug)]
pub struct ExportArgs {}
/// Arguments of `sweep worker`.
#[derive(clap::Args, Debug)]
pub struct WorkerArgs {}

pub fn launch_main(_a: LaunchArgs) -> Result<u8> { anyhow::bail!("not yet") }
pub fn plan_main(_a: PlanArgs) -> Result<u8> { anyhow::bail!("not yet") }
pub fn status_main(_a: StatusArgs) -> Result<u8> { anyhow::bail!("not yet") }
pub fn export_main(_a: ExportArgs) -> Result<u8> { anyhow::bail!("not yet") }
pub fn worker_main(_a: WorkerArgs) -> Result<u8> { anyhow::bail!("not yet") }
