//! `sweep worker`: the hidden worker process of `launch` (see [`crate::pool::protocol`]).

use anyhow::Result;
use std::path::PathBuf;
use std::time::Duration;

/// Arguments of `sweep worker` (internal; see [`crate::pool::protocol`]).
#[derive(clap::Args, Debug)]
pub struct WorkerArgs {
    /// Checkpoint file of the point (restored if it exists and its checksum holds).
    #[arg(long)]
    pub checkpoint: PathBuf,
    /// Seconds between checkpoints, in (0, 1e9].
    #[arg(long, default_value_t = 300.0, value_parser = super::parse_seconds)]
    pub checkpoint_seconds: f64,
    /// Seconds between progress lines, in (0, 1e9].
    #[arg(long, default_value_t = 0.5, value_parser = super::parse_seconds)]
    pub progress_seconds: f64,
    /// Test hook of the kill tests (hidden, never for production): faults to inject, `name:N,…`
    /// (see `pool::protocol`); `launch` and `agent` pass on their own `--test-fault`.
    #[arg(long, hide = true, value_name = "FAULTS")]
    pub test_fault: Option<String>,
}

/// Entry point of `sweep worker`.
pub fn worker_main(a: WorkerArgs) -> Result<u8> {
    let cfg = crate::pool::worker::WorkerConfig {
        checkpoint: a.checkpoint,
        checkpoint_every: Duration::from_secs_f64(a.checkpoint_seconds),
        progress_every: Duration::from_secs_f64(a.progress_seconds),
        // An unreadable `--test-fault` is reported by the worker on its protocol.
        faults: a.test_fault.as_deref().map_or(Ok(Default::default()), crate::pool::protocol::Faults::parse),
    };
    Ok(crate::pool::worker::run(&cfg))
}
