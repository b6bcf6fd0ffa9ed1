//! `sweep`: campaigns of `sim-core` simulations, their store and their fits.
//!
//! Modules:
//! - [`campaign`]: campaign TOML files, validation, grid expansion, canonical point keys;
//! - [`store`]: the SQLite results store (sqlx, migrations from `migrations/`);
//! - [`pool`]: the coordinator, the worker process protocol, retries, checkpoints;
//! - [`fit`]: φ_m methods and the constitutive laws of Eqs. 13–16;
//! - [`report`]: figures and the HTML report;
//! - [`runjob`]: the job file of `sweep run` (one simulation) and [`bench`]: `sweep bench`;
//! - [`cli`]: the command line (clap structs and each subcommand's `*_main`);
//! - [`text`]: text from files made safe to print; [`output`]: stdout and stderr that a closed pipe ends, never panics.

pub mod bench;
pub mod campaign;
pub mod cli;
pub mod fit;
pub mod output;
pub mod pool;
pub mod report;
pub mod runjob;
pub mod show;
pub mod store;
pub mod text;
pub mod vtk;

/// Git revision this binary was built from (set by `build.rs`), for provenance.
pub const GIT_REVISION: &str = env!("SWEEP_GIT_REVISION");
