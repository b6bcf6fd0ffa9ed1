//! The command line: one module per group of subcommands, each with its clap
//! structs and its `*_main` (the binary, `src/main.rs`, only parses,
//! dispatches and maps errors to exit codes). Options shared by several
//! subcommands are defined once here and `#[command(flatten)]`-ed:
//! [`StoreOpt`] (`--db`), [`JobsOpt`] (`-j`), [`WorkerTiming`].
//!
//! Library modules (`pool`, `store`, `campaign`) carry no clap types; the
//! environment (`SWEEP_DB`, `SWEEP_CHECKPOINT_SECONDS`, `SWEEP_LEASE_SECONDS`)
//! is read here and passed in as values.

pub mod cluster;
pub mod fit;
pub mod inspect;
pub mod launch;
pub mod run;
pub mod view;
pub mod worker;

use crate::store::DbLocation;
use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};

/// The store rule, as shown in `--help`.
pub const STORE_RULE: &str = "Store: --db PATH|URL, else $SWEEP_DB, else <campaign>.db beside the campaign file \
(campaigns/smoke.toml -> campaigns/smoke.db). A postgres:// URL (any letter case) selects PostgreSQL; its password is never shown.";

#[derive(Parser, Debug)]
#[command(name = "sweep", version = concat!(env!("CARGO_PKG_VERSION"), " (git ", env!("SWEEP_GIT_REVISION"), ")"),
    about = "DEM campaigns of dense suspensions and their constitutive laws",
    after_help = concat!("Exit codes: 0 ok; 1 error (bad input, I/O, database); 2 usage; 3 `run` finished not steady; 4 `launch` had failed points; 130/143 `launch` interrupted (SIGINT/SIGTERM).\n",
        "Store: --db PATH|URL, else $SWEEP_DB, else <campaign>.db beside the campaign file (campaigns/smoke.toml -> campaigns/smoke.db), for every subcommand."))]
pub struct Cli {
    #[command(subcommand)]
    pub cmd: Cmd,
}

#[derive(Subcommand, Debug)]
pub enum Cmd {
    /// Run one simulation from a job file (TOML, the keys of sim-core's Params) and write its result as JSON.
    Run(run::RunArgs),
    /// Measure throughput: particle-steps per second, seconds per unit strain, per-stage timings.
    Bench(crate::bench::BenchArgs),
    /// Expand a campaign file and run its points in a pool of worker processes.
    Launch(launch::LaunchArgs),
    /// List every point of a campaign as new, done, resumable, failed or invalid (same as `launch --dry-run`).
    Plan(launch::PlanArgs),
    /// Show campaigns in a store: counts per state, grid, running points, failures, ETA.
    Status(view::StatusArgs),
    /// Write the results table as CSV or JSON, with units in the header.
    Export(view::ExportArgs),
    /// Fit the constitutive laws (Eqs. 13–16) to the steady results and write a report.
    #[command(mut_arg("db", |a| a.required_unless_present(clap::builder::Resettable::<clap::Id>::Reset).value_name("PATH|URL")
        .help("Store [default: $SWEEP_DB, else <campaign>.db beside CAMPAIGN_FILE]")))]
    Fit(FitCmd),
    /// Draw the figures behind one stored result: series with the averaging window, blocking curves, profiles.
    Show(inspect::ShowArgs),
    /// Write a checkpoint's spheres and pair network as VTK files for ParaView.
    Snapshot(inspect::SnapshotArgs),
    /// Propose the next points of a campaign where they shrink the uncertainty of φ_m most, and append them.
    Refine(inspect::RefineArgs),
    /// Run points of a launched campaign from a shared store (what each Slurm array task runs).
    #[command(mut_arg("db", |a| a.help("Store: a SQLite file or a postgres:// URL [default: $SWEEP_DB]")))]
    Agent(cluster::AgentArgs),
    /// Cancel the Slurm job arrays of a campaign (running points checkpoint and return to pending).
    #[command(mut_arg("db", |a| a.help("Store: a SQLite file or a postgres:// URL [default: $SWEEP_DB]")))]
    Cancel(cluster::CancelArgs),
    /// Internal: a worker process run by `launch` (one point, progress on stdout).
    #[command(hide = true)]
    Worker(worker::WorkerArgs),
}

/// `sweep fit`: the fit's own options, and the campaign file whose store it reads.
#[derive(clap::Args, Debug)]
pub struct FitCmd {
    /// Campaign file whose store (<campaign>.db beside it) is read, when neither --db nor $SWEEP_DB is given.
    pub campaign_file: Option<PathBuf>,
    #[command(flatten)]
    pub fit: fit::FitArgs,
}

/// Runs one subcommand; `Ok` carries the exit status.
pub fn dispatch(cmd: Cmd) -> Result<u8> {
    match cmd {
        Cmd::Run(a) => run::main(a),
        Cmd::Bench(a) => Ok(crate::bench::main(a)?),
        Cmd::Launch(a) => launch::launch_main(a),
        Cmd::Plan(a) => launch::plan_main(a),
        Cmd::Status(a) => view::status_main(a),
        Cmd::Export(a) => view::export_main(a),
        Cmd::Fit(a) => fit::main(a.fit, a.campaign_file.as_deref()),
        Cmd::Show(a) => inspect::show_main(a),
        Cmd::Snapshot(a) => inspect::snapshot_main(a),
        Cmd::Refine(a) => inspect::refine_main(a),
        Cmd::Agent(a) => cluster::agent_main(a),
        Cmd::Cancel(a) => cluster::cancel_main(a),
        Cmd::Worker(a) => worker::worker_main(a),
    }
}

/// The store a read-only view looks at: the optional campaign file (its store is
/// `<campaign>.db` beside it), `--db`, and `--campaign` to keep one campaign of the store.
/// Shared by `status`, `export` and `show`.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ViewOpt {
    /// Campaign file whose store (<campaign>.db beside it) is read, when neither --db nor $SWEEP_DB is given.
    pub campaign_file: Option<PathBuf>,
    #[command(flatten)]
    pub store: StoreOpt,
    /// Only this campaign.
    #[arg(long)]
    pub campaign: Option<String>,
}

impl ViewOpt {
    /// The store by the one rule.
    pub fn location(&self) -> Result<DbLocation> {
        store_location(self.store.db.as_deref(), self.campaign_file.as_deref())
    }
}

/// `--db`, shared by every subcommand that reads or writes a store.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct StoreOpt {
    /// Store: a SQLite file or a postgres:// URL [default: $SWEEP_DB, else <campaign>.db beside the campaign file].
    #[arg(long, value_name = "PATH|URL")]
    pub db: Option<PathBuf>,
}

/// The store by the one rule ([`crate::store::location::resolve`]), `SWEEP_DB` read here.
pub fn store_location(flag: Option<&Path>, campaign_file: Option<&Path>) -> Result<DbLocation> {
    let env = std::env::var_os("SWEEP_DB");
    Ok(crate::store::location::resolve(flag.map(Path::as_os_str), env.as_deref(), campaign_file)?)
}

/// `-j`, shared by `launch` and `agent`.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct JobsOpt {
    /// Worker processes, at least 1 [default: one per core].
    #[arg(short = 'j', long = "jobs", value_parser = parse_jobs)]
    pub jobs: Option<usize>,
}

/// Timing of the workers' reports, shared by `launch` and `agent`.
#[derive(clap::Args, Debug, Clone)]
pub struct WorkerTiming {
    /// Seconds between summary lines when stderr is not a terminal (0: none).
    #[arg(long, default_value_t = 30.0, value_parser = parse_seconds_or_zero)]
    pub summary_seconds: f64,
    /// Seconds between progress reports of a worker.
    #[arg(long, default_value_t = 0.5, hide = true, value_parser = parse_seconds)]
    pub progress_seconds: f64,
    /// Test hook of the kill tests (hidden, never for production): faults that every worker
    /// injects, `name:N,…` (panic_after_steps, pause_after_steps, sleep_ms_per_chunk with
    /// chunk_steps; see `pool::protocol`), handed on to `sweep worker --test-fault`.
    #[arg(long, hide = true, value_name = "FAULTS", value_parser = parse_faults)]
    pub test_fault: Option<String>,
}

/// A `--test-fault` text that [`crate::pool::protocol::Faults::parse`] accepts (clap value parser).
pub fn parse_faults(s: &str) -> Result<String, String> {
    crate::pool::protocol::Faults::parse(s).map(|_| s.to_string())
}

/// Largest accepted number of seconds for an interval (about 31 years).
pub const MAX_SECONDS: f64 = 1e9;

fn check_seconds(x: f64, allow_zero: bool) -> Result<f64, String> {
    let low = if allow_zero { x >= 0.0 } else { x > 0.0 };
    if x.is_finite() && low && x <= MAX_SECONDS {
        Ok(x)
    } else {
        let range = if allow_zero { "[0, 1e9]" } else { "(0, 1e9]" };
        Err(format!("{} is not a number of seconds in {range}", show_f64(x)))
    }
}

/// `nan`, `inf`, `-inf` or the number as written by Rust.
fn show_f64(x: f64) -> String {
    if x.is_nan() {
        "NaN".into()
    } else {
        x.to_string()
    }
}

fn parse_f64(s: &str) -> Result<f64, String> {
    s.trim().parse::<f64>().map_err(|_| format!("`{}` is not a number", crate::text::shorten(s)))
}

/// A number of seconds in (0, 1e9] (clap value parser).
pub fn parse_seconds(s: &str) -> Result<f64, String> {
    check_seconds(parse_f64(s)?, false)
}

/// A number of seconds in [0, 1e9] (clap value parser).
pub fn parse_seconds_or_zero(s: &str) -> Result<f64, String> {
    check_seconds(parse_f64(s)?, true)
}

/// Most worker processes one coordinator runs: 64 per core, and never more
/// than 4096 (each worker is a process with its own simulation in memory).
pub fn max_jobs() -> usize {
    (64 * cores()).min(4096)
}

/// A number of worker processes in [1, [`max_jobs`]] (clap value parser).
pub fn parse_jobs(s: &str) -> Result<usize, String> {
    let max = max_jobs();
    match s.trim().parse::<usize>() {
        Ok(0) => Err("0 workers would run nothing: give at least 1 (or leave -j out for one per core)".into()),
        Ok(n) if n > max => Err(format!(
            "{n} workers is more than this machine can run: give 1 to {max} (64 per core, at most 4096; {} core(s) here)",
            cores()
        )),
        Ok(n) => Ok(n),
        Err(_) => Err(format!("`{}` is not a whole number of workers in [1, {max}]", crate::text::shorten(s))),
    }
}

/// A number of seconds from an environment variable (unset or empty: `None`),
/// in (0, 1e9]; an error names the variable and the range.
pub fn env_seconds(name: &str) -> Result<Option<f64>> {
    match std::env::var(name) {
        Ok(v) if !v.trim().is_empty() => {
            Ok(Some(parse_seconds(&v).map_err(|e| anyhow::anyhow!("environment variable {name}: {e}"))?))
        }
        Ok(_) | Err(std::env::VarError::NotPresent) => Ok(None),
        Err(std::env::VarError::NotUnicode(_)) => anyhow::bail!("environment variable {name} is not UTF-8"),
    }
}

/// The lease of a claimed point: `SWEEP_LEASE_SECONDS` (a number of seconds in (0, 1e9],
/// checked before anything starts), else [`crate::store::ops::DEFAULT_LEASE_SECONDS`].
pub fn lease_seconds() -> Result<f64> {
    Ok(env_seconds("SWEEP_LEASE_SECONDS")?.unwrap_or(crate::store::ops::DEFAULT_LEASE_SECONDS))
}

/// An error and its causes as one line, each cause shown once (an error whose
/// message already includes its source's is not followed by it again), with
/// control bytes escaped.
pub fn error_text(e: &anyhow::Error) -> String {
    let mut parts: Vec<String> = Vec::new();
    for cause in e.chain() {
        let msg = cause.to_string();
        if parts.last().is_some_and(|prev| prev.contains(&msg)) {
            continue;
        }
        parts.push(msg);
    }
    crate::text::escape_controls(&parts.join(": "))
}

/// One point per core.
pub fn cores() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

/// The async runtime of the store-using subcommands.
pub fn runtime() -> Result<tokio::runtime::Runtime> {
    Ok(crate::pool::runtime()?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn the_command_line_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn error_chains_show_each_cause_once() {
        #[derive(Debug, thiserror::Error)]
        #[error("cannot open x: {0}")]
        struct Outer(#[source] std::io::Error);
        let io = std::io::Error::other("disk on fire");
        let e = anyhow::Error::new(Outer(io)).context("launching c.toml");
        assert_eq!(error_text(&e), "launching c.toml: cannot open x: disk on fire");
        let e = anyhow::anyhow!("bad \u{1b}[2J name");
        assert_eq!(error_text(&e), "bad \\u{1b}[2J name");
    }

    #[test]
    fn seconds_and_jobs_reject_what_would_panic_or_run_nothing() {
        for bad in ["nan", "NaN", "-1", "inf", "1e300", "-5", "x", "0"] {
            let e = parse_seconds(bad).unwrap_err();
            assert!(e.contains("(0, 1e9]") || e.contains("not a number"), "{bad}: {e}");
        }
        assert!(parse_seconds("nan").unwrap_err().contains("NaN"));
        assert_eq!(parse_seconds("0.2"), Ok(0.2));
        assert_eq!(parse_seconds_or_zero("0"), Ok(0.0));
        assert!(parse_jobs("0").unwrap_err().contains("at least 1"));
        assert_eq!(parse_jobs("3"), Ok(3));
        assert!(parse_jobs("100000").unwrap_err().contains(&format!("1 to {}", max_jobs())));
    }
}
