//! Writing the binary's output where the reader may go away (`sweep export | head`,
//! `sweep launch 2>&1 | head`). A closed pipe is the end of the output, as in
//! ripgrep and cargo, never a panic:
//! - standard output ([`out!`](crate::out), [`outln!`](crate::outln)): the write
//!   returns [`OutputError::Closed`], which `main` turns into a silent exit 0;
//! - standard error ([`errln!`](crate::errln)): the message and every later one
//!   are dropped and the program carries on (a coordinator keeps running its
//!   points, stores their results and exits as it would have).

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};

/// Why standard output could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The reader closed the pipe (EPIPE): the end of the output, not a failure.
    #[error("standard output was closed by its reader")]
    Closed,
    /// Any other write error (a full disk behind a redirection).
    #[error("cannot write to standard output: {0}")]
    Io(std::io::Error),
}

/// Set once standard error could not be written: later messages are dropped.
static STDERR_CLOSED: AtomicBool = AtomicBool::new(false);

/// Writes to standard output.
pub fn stdout_write(args: std::fmt::Arguments<'_>) -> Result<(), OutputError> {
    let mut out = std::io::stdout().lock();
    match out.write_fmt(args).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(OutputError::Closed),
        Err(e) => Err(OutputError::Io(e)),
    }
}

/// Writes one line to standard error; after a failed write (a closed pipe),
/// drops it and every later line.
pub fn stderr_line(args: std::fmt::Arguments<'_>) {
    if STDERR_CLOSED.load(Ordering::Relaxed) {
        return;
    }
    let mut err = std::io::stderr().lock();
    if err.write_fmt(args).and_then(|()| err.write_all(b"\n")).is_err() {
        STDERR_CLOSED.store(true, Ordering::Relaxed);
    }
}

/// Whether an error is the end of the output ([`OutputError::Closed`]) somewhere in its chain.
pub fn is_closed_output(e: &(dyn std::error::Error + 'static)) -> bool {
    let mut cur = Some(e);
    while let Some(c) = cur {
        if matches!(c.downcast_ref::<OutputError>(), Some(OutputError::Closed)) {
            return true;
        }
        cur = c.source();
    }
    false
}

/// `print!` that returns `Result<(), OutputError>` instead of panicking on a closed pipe.
#[macro_export]
macro_rules! out {
    ($($arg:tt)*) => { $crate::output::stdout_write(format_args!($($arg)*)) };
}

/// `println!` that returns `Result<(), OutputError>` instead of panicking on a closed pipe.
#[macro_export]
macro_rules! outln {
    () => { $crate::output::stdout_write(format_args!("\n")) };
    ($($arg:tt)*) => { $crate::output::stdout_write(format_args!("{}\n", format_args!($($arg)*))) };
}

/// `eprintln!` that never panics: a closed standard error drops the line (and every later one).
#[macro_export]
macro_rules! errln {
    ($($arg:tt)*) => { $crate::output::stderr_line(format_args!($($arg)*)) };
}
