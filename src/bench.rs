//! `sweep bench` (being written).
use anyhow::Result;

/// Arguments of `sweep bench`.
#[derive(clap::Args, Debug)]
pub struct BenchArgs {}

/// Entry point of `sweep bench`.
pub fn main(_a: BenchArgs) -> Result<u8> {
    anyhow::bail!("not yet")
}
