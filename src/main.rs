//! The `sweep` command line. It only parses arguments, calls the library and
//! maps errors to exit codes:
//!
//! - 0: success;
//! - 1: error (bad input, I/O, database): the message names the file, key and allowed range;
//! - 2: command-line usage error (from clap);
//! - 3: `sweep run` finished but the outcome is not `steady` (result still written);
//! - 4: `sweep launch` finished with some points failed (after their retries);
//! - 130 / 143: `sweep launch` interrupted by SIGINT / SIGTERM (workers checkpointed).
//!

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(name = "sweep", version = concat!(env!("CARGO_PKG_VERSION"), " (git ", env!("SWEEP_GIT_REVISION"), ")"),
    about = "DEM campaigns of dense suspensions and their constitutive laws",
    after_help = "Exit codes: 0 ok; 1 error (bad input, I/O, database); 2 usage; 3 `run` finished not steady; 4 `launch` had failed points; 130/143 `launch` interrupted (SIGINT/SIGTERM).")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Run one simulation from a job file (TOML, the keys of sim-core's Params) and write its result as JSON.
    Run(sweep::runjob::RunArgs),
    /// Measure throughput: particle-steps per second, seconds per unit strain, per-stage timings.
    Bench(sweep::bench::BenchArgs),
    /// Expand a campaign file and run its points in a pool of worker processes.
    Launch(sweep::pool::LaunchArgs),
    /// List every point of a campaign as new, done, resumable or invalid (same as `launch --dry-run`).
    Plan(sweep::pool::PlanArgs),
    /// Show campaigns in a store: counts per state, grid, running points, failures, ETA.
    Status(sweep::pool::StatusArgs),
    /// Write the results table as CSV or JSON, with units in the header.
    Export(sweep::pool::ExportArgs),
    /// Fit the constitutive laws (Eqs. 13–16) to the steady results and write a report.
    Fit(sweep::fit::FitArgs),
    /// Run points of a launched campaign from a shared store (what each Slurm array task runs).
    Agent(sweep::pool::AgentArgs),
    /// Cancel the Slurm job arrays of a campaign (running points checkpoint and return to pending).
    Cancel(sweep::pool::CancelArgs),
    /// Internal: a worker process run by `launch` (one point, progress on stdout).
    #[command(hide = true)]
    Worker(sweep::pool::WorkerArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let res: Result<u8> = match cli.cmd {
        Cmd::Run(a) => sweep::runjob::main(a),
        Cmd::Bench(a) => sweep::bench::main(a),
        Cmd::Launch(a) => sweep::pool::launch_main(a),
        Cmd::Plan(a) => sweep::pool::plan_main(a),
        Cmd::Status(a) => sweep::pool::status_main(a),
        Cmd::Export(a) => sweep::pool::export_main(a),
        Cmd::Fit(a) => sweep::fit::main(a),
        Cmd::Agent(a) => sweep::pool::agent_main(a),
        Cmd::Cancel(a) => sweep::pool::cancel_main(a),
        Cmd::Worker(a) => sweep::pool::worker_main(a),
    };
    match res {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
