//! The worker process: runs one point with `sim_core`, reports on stdout,
//! checkpoints atomically. See [`super::protocol`] for the protocol.

use super::protocol::{Faults, Job, Msg, WarmJob, EXIT_INVALID};
use sim_core::{Phase, Simulation};
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Set by SIGTERM / SIGINT (async-signal-safe: an atomic store only).
static SIGNALLED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_sig: libc::c_int) {
    SIGNALLED.store(true, Ordering::SeqCst);
}

fn install_signal_handlers() {
    let handler = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGTERM, handler);
        libc::signal(libc::SIGINT, handler);
    }
}

/// Worker settings (from the command line).
#[derive(Clone, Debug)]
pub struct WorkerConfig {
    pub checkpoint: PathBuf,
    pub checkpoint_every: Duration,
    pub progress_every: Duration,
    /// The kill tests' fault injection ([`super::protocol`]'s test hook, read
    /// by the binary's glue; none in production), or why its text is invalid.
    pub faults: Result<Faults, String>,
}

/// Writes `bytes` to `path` atomically: temporary file beside it, fsync, rename,
/// fsync of the directory. On an error (disk full, …) the temporary file is removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(dir)?;
    let name = path.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp.{}", std::process::id()));
    let written = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// Restores the checkpoint file at `path` for `params`: `Ok(None)` when there
/// is none, `Err(reason)` when it is unusable (damaged, of other parameters).
pub fn restore_checkpoint(path: &Path, params: &sim_core::Params) -> Result<Option<Simulation>, String> {
    let file = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(format!("checkpoint {} cannot be read ({e})", path.display())),
    };
    let payload =
        super::checkpoint::unframe(&file).map_err(|e| format!("checkpoint {} is unusable: {e}", path.display()))?;
    match Simulation::restore(payload) {
        Ok(s) if s.params() == params => Ok(Some(s)),
        Ok(_) => Err(format!("checkpoint {} is of other parameters", path.display())),
        Err(e) => Err(format!("checkpoint {} is unusable ({e})", path.display())),
    }
}

fn emit(msg: &Msg) {
    let line = serde_json::to_string(msg).expect("protocol messages serialise");
    let mut out = std::io::stdout().lock();
    // A closed stdout means the coordinator is gone; the stdin watcher stops us.
    let _ = writeln!(out, "{line}");
    let _ = out.flush();
}

/// Runs the worker; returns its exit status.
pub fn run(cfg: &WorkerConfig) -> u8 {
    install_signal_handlers();
    let stop = Arc::new(AtomicBool::new(false));
    let stdin = std::io::stdin();
    let mut first = String::new();
    if let Err(e) = stdin.lock().read_line(&mut first) {
        emit(&Msg::Error { error: format!("cannot read the job from stdin: {e}") });
        return 1;
    }
    let job: Job = match serde_json::from_str(first.trim()) {
        Ok(j) => j,
        Err(e) => {
            emit(&Msg::Error { error: format!("the job line is not valid: {e}") });
            return 1;
        }
    };
    {
        // End of stdin = the coordinator is gone: checkpoint and exit.
        let stop = stop.clone();
        std::thread::spawn(move || {
            let mut sink = String::new();
            let mut lock = std::io::stdin().lock();
            while matches!(lock.read_line(&mut sink), Ok(n) if n > 0) {
                sink.clear();
            }
            stop.store(true, Ordering::SeqCst);
        });
    }
    let faults = match &cfg.faults {
        Ok(f) => f.clone(),
        Err(e) => {
            emit(&Msg::Error { error: e.clone() });
            return 1;
        }
    };

    let (restored_sim, warning) = match restore_checkpoint(&cfg.checkpoint, &job.params) {
        Ok(s) => (s, None),
        Err(why) => {
            let w = format!("{why}; the point restarts from scratch");
            crate::errln!("{w}");
            (None, Some(w))
        }
    };
    let restored = restored_sim.is_some();
    let (mut warm_from, mut cold_reason) = (None, None);
    let mut sim = match restored_sim {
        Some(s) => s,
        None => {
            let warm = match &job.warm {
                Some(w) => match warm_start(w, &job.params) {
                    Ok(s) => Some(s),
                    Err(why) => {
                        crate::errln!("{why}");
                        cold_reason = Some(why);
                        None
                    }
                },
                None => None,
            };
            match warm {
                Some(s) => {
                    warm_from = job.warm.as_ref().map(|w| w.key.clone());
                    s
                }
                None => match fresh(&job) {
                    Some(s) => s,
                    None => return EXIT_INVALID,
                },
            }
        }
    };
    let start_steps = sim.progress().steps;
    emit(&Msg::Hello {
        key: job.key.clone(),
        pid: std::process::id(),
        restored,
        steps: start_steps,
        warning,
        warm_from,
        cold_reason,
    });

    let checkpoint = |sim: &Simulation| -> Result<(), String> {
        let bytes = super::checkpoint::frame(&sim.checkpoint());
        write_atomic(&cfg.checkpoint, &bytes)
            .map_err(|e| format!("cannot write checkpoint {}: {e}", cfg.checkpoint.display()))?;
        let p = sim.progress();
        emit(&Msg::Checkpoint { steps: p.steps, strain: p.strain, bytes: bytes.len() as u64 });
        Ok(())
    };
    let stopped = || SIGNALLED.load(Ordering::SeqCst) || stop.load(Ordering::SeqCst);

    let mut chunk: u64 = 1;
    let mut last_ckpt = Instant::now();
    let mut last_progress = Instant::now();
    let mut paused = false;
    loop {
        if stopped() {
            let p = sim.progress();
            if let Err(e) = checkpoint(&sim) {
                emit(&Msg::Error { error: e });
                return 1;
            }
            emit(&Msg::Interrupted { steps: p.steps, strain: p.strain });
            return 0;
        }
        if paused {
            std::thread::sleep(Duration::from_millis(10));
            continue;
        }
        let steps = sim.progress().steps;
        let mut n = chunk;
        if let Some(k) = faults.chunk_steps {
            n = n.min(k);
        }
        for limit in [faults.panic_after_steps, faults.pause_after_steps].into_iter().flatten() {
            if steps < limit {
                n = n.min(limit - steps);
            }
        }
        let t = Instant::now();
        let p = sim.advance(n.max(1));
        let took = t.elapsed();
        // Chunks of ~20–100 ms: quick to stop, cheap to report.
        if took < Duration::from_millis(20) {
            chunk = (chunk * 2).min(1 << 24);
        } else if took > Duration::from_millis(100) {
            chunk = (chunk / 2).max(1);
        }
        if let Some(ms) = faults.sleep_ms_per_chunk {
            std::thread::sleep(Duration::from_millis(ms));
        }
        if p.phase == Phase::Done {
            // The final state first: a successor may start from it once the result is stored.
            let last = super::paths::final_beside(&cfg.checkpoint);
            if let Err(e) = write_atomic(&last, &super::checkpoint::frame(&sim.checkpoint())) {
                emit(&Msg::Error { error: format!("cannot write the final state {}: {e}", last.display()) });
                return 1;
            }
            match sim.result() {
                Some(r) => emit(&Msg::Result { result: r.clone(), stages: sim.timings().stages }),
                None => {
                    emit(&Msg::Error { error: "simulation is done but reports no result".into() });
                    return 1;
                }
            }
            return 0;
        }
        if let Some(limit) = faults.panic_after_steps {
            if p.steps >= limit {
                panic!("--test-fault: injected panic at step {} (panic_after_steps:{limit})", p.steps);
            }
        }
        if let Some(limit) = faults.pause_after_steps {
            if start_steps < limit && p.steps >= limit {
                if let Err(e) = checkpoint(&sim) {
                    emit(&Msg::Error { error: e });
                    return 1;
                }
                crate::errln!("--test-fault: paused at step {} (pause_after_steps:{limit})", p.steps);
                paused = true;
                continue;
            }
        }
        if last_progress.elapsed() >= cfg.progress_every {
            emit(&Msg::Progress { fraction: p.fraction(), progress: p });
            last_progress = Instant::now();
        }
        if last_ckpt.elapsed() >= cfg.checkpoint_every {
            if let Err(e) = checkpoint(&sim) {
                emit(&Msg::Error { error: e });
                return 1;
            }
            last_ckpt = Instant::now();
        }
    }
}

/// The run of `params` started from the final state of the predecessor `w`
/// ([`Simulation::warm_start`]), or why it cannot be (the point then starts cold).
pub fn warm_start(w: &WarmJob, params: &sim_core::Params) -> Result<Simulation, String> {
    let short: String = w.key.chars().take(12).collect();
    let file = std::fs::read(&w.checkpoint).map_err(|e| {
        format!("cold start: the final state {} of {short} cannot be read ({e})", w.checkpoint.display())
    })?;
    let payload = super::checkpoint::unframe(&file)
        .map_err(|e| format!("cold start: the final state {} of {short} is unusable: {e}", w.checkpoint.display()))?;
    let from = Simulation::restore(payload)
        .map_err(|e| format!("cold start: the final state {} of {short} is unusable ({e})", w.checkpoint.display()))?;
    Simulation::warm_start(&from, params.clone()).map_err(|e| format!("cold start: predecessor {short}: {e}"))
}

fn fresh(job: &Job) -> Option<Simulation> {
    match Simulation::new(job.params.clone()) {
        Ok(s) => Some(s),
        Err(e) => {
            emit(&Msg::Invalid { error: e.to_string() });
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_atomic_write_leaves_no_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        // The rename onto a non-empty directory fails after the temporary file was written.
        let target = dir.path().join("k.ckpt");
        std::fs::create_dir(&target).unwrap();
        std::fs::write(target.join("inside"), "x").unwrap();
        assert!(write_atomic(&target, b"payload").is_err());
        let names: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["k.ckpt"], "no .k.ckpt.tmp.PID left behind");
        write_atomic(&dir.path().join("ok.ckpt"), b"payload").unwrap();
        assert_eq!(std::fs::read(dir.path().join("ok.ckpt")).unwrap(), b"payload");
    }
}
