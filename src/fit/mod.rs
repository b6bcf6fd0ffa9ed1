//! Constitutive-law fits (being written).
use anyhow::Result;

/// Arguments of `sweep fit`.
#[derive(clap::Args, Debug)]
pub struct FitArgs {}

/// Entry point of `sweep fit`.
pub fn main(_a: FitArgs) -> Result<u8> { anyhow::bail!("not yet") }
