//! The coordinator ⇄ worker protocol.
//!
//! A worker is `sweep worker --checkpoint FILE [--checkpoint-seconds S]
//! [--progress-seconds S]`, spawned by the coordinator from
//! `std::env::current_exe()`, one point per process.
//!
//! **Coordinator → worker (stdin).** The first line is one JSON [`Job`]:
//! `{"key": "<point key>", "params": {<sim_core::Params, seed filled>}}`, with
//! `"warm": {"key": "<predecessor>", "checkpoint": "<its final checkpoint>"}` for a
//! warm start (`sim_core::Simulation::warm_start`).
//! The coordinator then keeps stdin open: end of file on stdin means the
//! coordinator is gone, and the worker checkpoints and exits (as on SIGTERM).
//!
//! **Signals.** SIGTERM or SIGINT make the worker stop at the next chunk
//! boundary (≲ 0.1 s of simulation), write its checkpoint, print
//! `interrupted` and exit 0. The coordinator forwards SIGTERM to every worker
//! when it is itself interrupted.
//!
//! **Worker → coordinator (stdout).** One JSON [`Msg`] per line, tagged by
//! `"type"`, in this order:
//! 1. `hello` once: `{"type":"hello","key":…,"pid":…,"restored":bool,"steps":…}`, with
//!    `"warning":"…"` when the point's checkpoint was unusable and the point restarts,
//!    `"warm_from":"<key>"` when it started from that predecessor's final state (the
//!    job's `warm`), `"cold_reason":"…"` when the job asked for a warm start that
//!    could not be made (the point then starts cold);
//! 2. any number of `progress` (at most every `--progress-seconds`) and
//!    `checkpoint` (after each checkpoint file is renamed into place) lines;
//! 3. exactly one terminal line: `result` (the full `sim_core::RunResult`; the final
//!    state is written first, as `<key>.final.ckpt` beside the checkpoint, for the
//!    points that warm-start from it and for `sweep snapshot`),
//!    `interrupted` (checkpoint written), `invalid` (parameters rejected:
//!    not retried) or `error` (I/O and the like).
//!
//! **Exit status.** 0 after `result` or `interrupted`; 4 after `invalid`; 1
//! after `error`; 101 on a panic (Rust's default). A worker that dies without
//! a terminal line (SIGKILL, panic, out of memory) is an infrastructure
//! failure: the coordinator records the attempt with its exit class and the
//! last lines of its stderr and retries the point from its last checkpoint up
//! to the campaign's `max_attempts`.
//!
//! **Checkpoints** are written atomically (temporary file in the same
//! directory, fsync, rename, fsync of the directory), so the file is always a
//! complete checkpoint, and carry a SHA-256 of their content
//! ([`super::checkpoint`]): a damaged one is not restored; a worker started for a point whose checkpoint exists
//! restores it and continues, which gives the result of an uninterrupted run
//! bit for bit (a `sim_core` guarantee).
//!
//! **Test hook** `--test-fault FAULTS`, a hidden flag of `sweep launch`, `sweep agent` and
//! `sweep worker` for the kill tests (never for production): `launch` and `agent` pass it on to
//! their workers (and a Slurm array to its agents), `sweep worker`'s glue (`cli/worker.rs`)
//! parses it and hands it to [`super::worker::run`] as a value; comma-separated:
//! - `panic_after_steps:N`: panic at the first chunk boundary at or after step N
//!   (every attempt, so the point is retried then failed);
//! - `pause_after_steps:N`: when a run crosses step N in this process, write a
//!   checkpoint, print `checkpoint`, then sleep until signalled (so a test can
//!   kill the worker mid-run at a known state); a run restored past N does not pause;
//! - `sleep_ms_per_chunk:M` with `chunk_steps:K`: sleep M ms after every chunk
//!   of at most K steps (slows a tiny run down without changing its result).

use serde::{Deserialize, Serialize};

/// The job line a worker reads from stdin.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Job {
    pub key: String,
    pub params: sim_core::Params,
    /// Start from this predecessor's final state (`warm_start`) unless the
    /// point's own checkpoint is restored; absent: a cold start.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warm: Option<WarmJob>,
}

/// The predecessor of a warm point: its key and its final checkpoint file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WarmJob {
    pub key: String,
    pub checkpoint: std::path::PathBuf,
}

/// One line of worker output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Msg {
    /// The worker is running the point; `restored` if it resumed a checkpoint at `steps`;
    /// `warning` when a checkpoint existed but was unusable (the point restarted from scratch).
    Hello {
        key: String,
        pid: u32,
        restored: bool,
        steps: u64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        warning: Option<String>,
        /// The predecessor whose final state this run started from (not restored, warm start done).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        warm_from: Option<String>,
        /// Why a warm start that was asked for ran cold (unusable or incompatible final state).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        cold_reason: Option<String>,
    },
    /// Where the run is.
    Progress { progress: sim_core::Progress, fraction: f64 },
    /// A checkpoint at `steps` has been renamed into place.
    Checkpoint { steps: u64, strain: f64, bytes: u64 },
    /// The run finished (any physics outcome); `stages`: the wall-clock seconds of
    /// each step stage in this attempt (`sim_core::StageTimings`, the order they run).
    Result {
        result: sim_core::RunResult,
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        stages: Vec<(String, f64)>,
    },
    /// Stopped by a signal or by the end of stdin, after writing a checkpoint at `steps`.
    Interrupted { steps: u64, strain: f64 },
    /// The parameters were rejected: the point fails, it is not retried.
    Invalid { error: String },
    /// Any other error of the worker (I/O, unreadable job).
    Error { error: String },
}

/// Exit status of a worker after [`Msg::Invalid`].
pub const EXIT_INVALID: u8 = 4;

/// Parsed `--test-fault` (see the module documentation).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Faults {
    pub panic_after_steps: Option<u64>,
    pub pause_after_steps: Option<u64>,
    pub sleep_ms_per_chunk: Option<u64>,
    pub chunk_steps: Option<u64>,
}

impl Faults {
    /// Parses the hook's text; unknown items are an error (a typo must not pass silently).
    pub fn parse(text: &str) -> Result<Faults, String> {
        let mut f = Faults::default();
        for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let (name, value) =
                item.split_once(':').ok_or_else(|| format!("--test-fault item `{item}`: want name:N"))?;
            let n: u64 = value.parse().map_err(|_| format!("--test-fault item `{item}`: N must be an integer"))?;
            match name {
                "panic_after_steps" => f.panic_after_steps = Some(n),
                "pause_after_steps" => f.pause_after_steps = Some(n),
                "sleep_ms_per_chunk" => f.sleep_ms_per_chunk = Some(n),
                "chunk_steps" => f.chunk_steps = Some(n.max(1)),
                _ => return Err(format!("--test-fault: unknown item `{name}`")),
            }
        }
        Ok(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_are_one_tagged_json_object() {
        let m = Msg::Interrupted { steps: 3, strain: 0.5 };
        let s = serde_json::to_string(&m).unwrap();
        assert_eq!(s, r#"{"type":"interrupted","steps":3,"strain":0.5}"#);
        assert_eq!(serde_json::from_str::<Msg>(&s).unwrap(), m);
    }

    #[test]
    fn fault_hook_parses_and_rejects_typos() {
        let f = Faults::parse("panic_after_steps:10, chunk_steps:5").unwrap();
        assert_eq!(f.panic_after_steps, Some(10));
        assert_eq!(f.chunk_steps, Some(5));
        assert!(Faults::parse("panik_after_steps:1").is_err());
    }
}
