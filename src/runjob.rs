//! `sweep run`: one simulation from a job file (being written).
use anyhow::Result;
use std::path::PathBuf;

/// Arguments of `sweep run`.
#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// Job file: TOML with the keys of sim-core's `Params`.
    pub job: PathBuf,
}

/// Entry point of `sweep run`.
pub fn main(_a: RunArgs) -> Result<u8> {
    anyhow::bail!("not yet")
}
