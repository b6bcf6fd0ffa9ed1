//! The `sweep` command line. It only parses arguments, dispatches to
//! [`sweep::cli`] and maps errors to exit codes:
//!
//! - 0: success;
//! - 1: error (bad input, I/O, database): the message names the file, key and allowed range;
//! - 2: command-line usage error (from clap);
//! - 3: `sweep run` finished but the outcome is not `steady` (result still written);
//! - 4: `sweep launch` finished with some points failed (after their retries);
//! - 130 / 143: `sweep launch` interrupted by SIGINT / SIGTERM (workers checkpointed).
//!
//! A reader that closes standard output early (`sweep export | head`) ends the
//! output: exit 0, no message ([`sweep::output`]).

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = sweep::cli::Cli::parse();
    match sweep::cli::dispatch(cli.cmd) {
        Ok(code) => ExitCode::from(code),
        Err(e) if e.chain().any(sweep::output::is_closed_output) => ExitCode::SUCCESS,
        Err(e) => {
            sweep::errln!("error: {}", sweep::cli::error_text(&e));
            ExitCode::from(1)
        }
    }
}
