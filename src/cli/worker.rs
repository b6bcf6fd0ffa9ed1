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
}

/// Entry point of `sweep worker`.
pub fn worker_main(a: WorkerArgs) -> Result<u8> {
    let cfg = crate::pool::worker::WorkerConfig {
        checkpoint: a.checkpoint,
        checkpoint_every: Duration::from_secs_f64(a.checkpoint_seconds),
        progress_every: Duration::from_secs_f64(a.progress_seconds),
        faults: test_faults(),
    };
    Ok(crate::pool::worker::run(&cfg))
}

/// The kill tests' hook `SWEEP_TEST_FAULT` (see [`crate::pool::protocol`]):
/// read here, in the binary, and handed to the worker as a value; unset in
/// production (no faults).
fn test_faults() -> std::result::Result<crate::pool::protocol::Faults, String> {
    match std::env::var("SWEEP_TEST_FAULT") {
        Ok(t) => crate::pool::protocol::Faults::parse(&t),
        Err(_) => Ok(crate::pool::protocol::Faults::default()),
    }
}
