//! The coordinator: the only writer of the store. It syncs the campaign into
//! the store, runs the runnable points in a pool of worker processes, stores
//! their results and attempts, retries infrastructure failures and stops
//! cleanly on SIGINT / SIGTERM.

use super::console::{coords_label, error_lines, short, summary, with_driving, Ui};
use super::paths::{checkpoint_file, final_checkpoint_file, hostname, CoordinatorLock};
use super::protocol::{Job, Msg, WarmJob};
use super::{PoolError, Result};
use crate::campaign::Campaign;
use crate::store::ops::{AttemptEnd, CampaignSpec, NewResult, PointSpec, ProgressUpdate, QueuedPoint};
use crate::store::{Backend, DbLocation, Store};
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::collections::{HashMap, VecDeque};
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};
use tokio::io::{AsyncBufReadExt, AsyncWriteExt, BufReader};
use tokio::process::{ChildStdin, Command};
use tokio::signal::unix::{signal, SignalKind};
use tokio::sync::mpsc;

/// Lines of a worker's stderr kept for the attempt record.
const STDERR_TAIL_LINES: usize = 20;
/// Interval between progress writes to the store.
const PROGRESS_FLUSH: Duration = Duration::from_secs(2);
/// Interval between WAL checkpoints during a launch.
const WAL_CHECKPOINT: Duration = Duration::from_secs(300);
/// Time workers get to checkpoint and exit after SIGTERM before SIGKILL.
const STOP_GRACE: Duration = Duration::from_secs(60);

/// How a launch is run (from the command line).
#[derive(Clone, Debug)]
pub struct LaunchConfig {
    pub db: DbLocation,
    /// Directory of the point checkpoints (shared by every host on PostgreSQL).
    pub checkpoint_dir: PathBuf,
    pub workers: usize,
    pub checkpoint_seconds: f64,
    pub progress_seconds: f64,
    pub summary_seconds: f64,
    pub retry_failed: bool,
    pub bars: bool,
    /// Stop claiming new points once this many seconds have passed minus the
    /// expected length of one more point (an agent packing points into a Slurm task).
    pub time_budget: Option<f64>,
    /// Lease of a claimed point, in seconds (renewed every quarter of it; on
    /// PostgreSQL, a point whose holder stops renewing is requeued after it).
    pub lease_seconds: f64,
    /// The kill tests' faults, handed to every worker (`--test-fault`); `None` in production.
    pub test_fault: Option<String>,
}

/// What a launch did.
#[derive(Clone, Debug, Default)]
pub struct LaunchReport {
    pub finished: usize,
    pub failed: usize,
    pub interrupted_by: Option<i32>,
}

/// The store's view of a campaign.
pub fn campaign_spec(c: &Campaign, workers: usize) -> Result<CampaignSpec> {
    let mut axes: Vec<String> = Vec::new();
    let mut points = Vec::with_capacity(c.points.len());
    for p in &c.points {
        for k in p.coords.keys() {
            if !axes.iter().any(|a| a == k) {
                axes.push(k.clone());
            }
        }
        // Through a `Value`: the keys in sorted order.
        let params = serde_json::to_value(&p.params)
            .and_then(|v| serde_json::to_string(&v))
            .map_err(PoolError::json("cannot encode a point's parameters"))?;
        points.push(PointSpec {
            key: p.key.clone(),
            replica: p.replica,
            block: p.block.clone(),
            coords: serde_json::to_string(&p.coords).map_err(PoolError::json("cannot encode a point's coordinates"))?,
            params,
            invalid: p.params.validate().err().map(|e| e.to_string()),
            warm_from: p.warm_from.clone(),
        });
    }
    // Display order: the paper's grid (I_v or φ down, μ_m across) first.
    axes.sort_by_key(|a| match a.as_str() {
        "iv" => 0,
        "phi" => 1,
        "mu_m" => 2,
        _ => 3,
    });
    Ok(CampaignSpec {
        name: c.name.clone(),
        path: c.path.display().to_string(),
        version: c.version,
        axes,
        max_attempts: c.settings.max_attempts.max(1),
        workers: workers as u32,
        points,
    })
}

enum Event {
    Line(usize, Msg),
    BadLine(usize, String),
    Exit(usize, std::io::Result<std::process::ExitStatus>, String),
}

struct Slot {
    point: QueuedPoint,
    /// Why this point's planned warm start runs cold (decided at the claim), if it does.
    cold_note: Option<String>,
    params: sim_core::Params,
    attempt_id: i64,
    restored: bool,
    pid: Option<u32>,
    started: Instant,
    _stdin: Option<ChildStdin>,
    terminal: Option<Msg>,
    progress: Option<(sim_core::Progress, f64)>,
    progress_dirty: bool,
    bar: Option<ProgressBar>,
}

fn kill(pid: Option<u32>, sig: i32) {
    if let Some(pid) = pid {
        // SAFETY: sending a signal to a child process we spawned.
        unsafe {
            libc::kill(pid as libc::pid_t, sig);
        }
    }
}

fn exit_class(status: &std::io::Result<std::process::ExitStatus>) -> (String, String) {
    use std::os::unix::process::ExitStatusExt;
    match status {
        Err(e) => ("protocol".into(), format!("cannot wait for the worker: {e}")),
        Ok(s) => match (s.code(), s.signal()) {
            (_, Some(libc::SIGKILL)) => ("killed".into(), "killed by SIGKILL".into()),
            (_, Some(sig)) => ("signal".into(), format!("killed by signal {sig}")),
            (Some(101), _) => ("panic".into(), "panicked (exit status 101)".into()),
            (Some(0), _) => ("protocol".into(), "exited 0 without a terminal message".into()),
            (Some(c), _) => ("exit_code".into(), format!("exit status {c}")),
            (None, None) => ("protocol".into(), "unknown exit status".into()),
        },
    }
}

/// Runs a campaign to completion (or until interrupted): syncs the file into
/// the store, requeues what dead processes left, then runs points.
pub async fn launch(campaign: &Campaign, cfg: &LaunchConfig) -> Result<LaunchReport> {
    // SQLite: one coordinator per store. PostgreSQL: any number (claims are atomic).
    Store::check_location(&cfg.db, true)?;
    let _lock = match cfg.db.sqlite_path() {
        Some(p) => Some(CoordinatorLock::acquire(p)?),
        None => None,
    };
    // A checkpoint directory that cannot be written fails here, before any point
    // runs (and, on PostgreSQL, only once the server has answered: a wrong URL creates nothing).
    let check_dir = || {
        if cfg.workers > 0 {
            super::prepare_checkpoint_dir_undoable(&cfg.checkpoint_dir)
        } else {
            Ok(Vec::new())
        }
    };
    let mut created = if cfg.db.is_postgres() { Vec::new() } else { check_dir()? };
    // What this launch created goes again if it fails before its first point.
    let undo = |created: &[PathBuf]| super::remove_empty_dirs(created);
    let mut store = Store::open(&cfg.db).await.inspect_err(|_| undo(&created))?;
    store.set_lease_seconds(cfg.lease_seconds);
    if cfg.db.is_postgres() {
        created = check_dir()?;
    }
    let spec = campaign_spec(campaign, cfg.workers).inspect_err(|_| undo(&created))?;
    let sync = store.sync_campaign(&spec).await.inspect_err(|_| undo(&created))?;
    let stale = match store.backend() {
        // We hold the lock: every `running` point belongs to a coordinator that is gone.
        Backend::Sqlite => store.recover_stale().await?,
        // Others may be alive: only points whose lease ran out.
        Backend::Postgres => store.requeue_expired().await?,
    };
    if !stale.is_empty() {
        crate::errln!(
            "{} point(s) were left running by a coordinator that is gone: marked stale, resuming them",
            stale.len()
        );
    }
    if cfg.retry_failed {
        let n = store.reset_failed(sync.campaign_id).await?;
        if n > 0 {
            crate::errln!("{n} failed point(s) put back to pending (--retry-failed)");
        }
    }
    store.set_checkpoint_dir(sync.campaign_id, &cfg.checkpoint_dir.display().to_string()).await?;
    remove_finished_checkpoints(&store, &cfg.checkpoint_dir, &campaign.name).await;
    let runnable = store.count_runnable(sync.campaign_id).await? as usize;
    let (already_done, resuming) = done_and_resumable(&store, campaign, &cfg.checkpoint_dir).await?;
    crate::errln!(
        "campaign `{}`: {} point(s) in the file ({} new{}), {} already done, {} to run now ({} resuming from a checkpoint) with {} worker(s); store {}",
        campaign.name,
        spec.points.len(),
        sync.added,
        if sync.not_in_file > 0 {
            format!(", {} in the store but not in the file", sync.not_in_file)
        } else {
            String::new()
        },
        already_done,
        runnable,
        resuming,
        cfg.workers,
        cfg.db.display()
    );
    if cfg.workers == 0 {
        // `--no-run`: synced only.
        store.close().await;
        return Ok(LaunchReport::default());
    }
    let report = run_points(&store, sync.campaign_id, spec.max_attempts, (already_done, runnable), cfg).await;
    if let (Some(budget), Ok(r)) = (cfg.time_budget, &report) {
        let left = store.count_runnable(sync.campaign_id).await?;
        if left > 0 && r.interrupted_by.is_none() {
            crate::errln!(
                "time budget of {budget:.0} s reached: {left} point(s) left to run (launch again to go on; they resume from their checkpoints)"
            );
        }
    }
    store.close().await;
    report
}

/// Points of the campaign's file already `done`, and runnable ones whose checkpoint exists.
async fn done_and_resumable(store: &Store, campaign: &Campaign, checkpoint_dir: &Path) -> Result<(usize, usize)> {
    let states = store.point_states(&campaign.name).await?;
    let (mut done, mut resumable) = (0, 0);
    for p in &campaign.points {
        match states.get(&p.key).map(|(s, _)| s.as_str()) {
            Some("done") => done += 1,
            Some("pending" | "stale") if checkpoint_file(checkpoint_dir, &p.key).exists() => resumable += 1,
            _ => {}
        }
    }
    Ok((done, resumable))
}

/// An agent: runs the runnable points of a campaign already in the store
/// (`sweep agent`, what each Slurm array task runs), claiming them one at a
/// time so that any number of agents and coordinators share the work.
///
/// On a SQLite store the agent takes the coordinator lock like `launch`: one
/// claimer per SQLite store (a `launch` beside it would take the agent's
/// running points for orphans and run them again).
pub async fn agent(campaign: &str, cfg: &LaunchConfig) -> Result<LaunchReport> {
    Store::check_location(&cfg.db, false)?;
    let _lock = match cfg.db.sqlite_path() {
        Some(p) => Some(CoordinatorLock::acquire(p)?),
        None => None,
    };
    let mut store = Store::open_existing(&cfg.db).await?;
    store.set_lease_seconds(cfg.lease_seconds);
    let (campaign_id, max_attempts) = store.campaign_attempts(campaign).await?;
    let runnable = store.count_runnable(campaign_id).await? as usize;
    crate::errln!(
        "agent {} on campaign `{campaign}`: {runnable} runnable point(s), {} worker(s){}; store {}",
        store.owner(),
        cfg.workers,
        cfg.time_budget.map(|b| format!(", time budget {b:.0} s")).unwrap_or_default(),
        cfg.db.display()
    );
    let report = run_points(&store, campaign_id, max_attempts, (0, runnable), cfg).await;
    store.close().await;
    report
}

/// `12.3 s`, or `203.7 s over all attempts (15.3 s this one)` for a resumed point.
fn wall_text(total: f64, this_attempt: f64) -> String {
    if total > this_attempt + 0.05 {
        format!("{total:.1} s over all attempts ({this_attempt:.1} s this one)")
    } else {
        format!("{this_attempt:.1} s")
    }
}

/// `iv=0.01 mu_m=0.4`: a point's coordinates with its I_v (or φ).
fn label(p: &QueuedPoint) -> String {
    coords_label(&with_driving(&p.coords, &p.params))
}

/// Seconds between claim attempts when nothing was runnable (others may requeue points).
const RECLAIM: Duration = Duration::from_secs(1);

/// The worker pool: claims points from the store while slots are free, runs
/// each in a `sweep worker` process, stores what they report, renews the
/// leases, and stops cleanly on SIGINT / SIGTERM.
async fn run_points(
    store: &Store,
    campaign_id: i64,
    max_attempts: u32,
    (before, runnable): (usize, usize),
    cfg: &LaunchConfig,
) -> Result<LaunchReport> {
    let mut report = LaunchReport::default();
    if runnable == 0 && store.backend() == Backend::Sqlite {
        return Ok(report);
    }
    let exe = std::env::current_exe().map_err(PoolError::io("cannot find the sweep executable to spawn workers"))?;
    let host = hostname();
    let multi = if cfg.bars { Some(MultiProgress::with_draw_target(ProgressDrawTarget::stderr())) } else { None };
    let overall = multi.as_ref().map(|m| {
        let b = m.add(ProgressBar::new((before + runnable) as u64));
        b.set_position(before as u64);
        b.set_style(
            ProgressStyle::with_template("{prefix:>8} [{bar:40}] {pos}/{len} points  {elapsed} elapsed, {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        b.set_prefix("overall");
        b.set_message("ETA —");
        b
    });
    let mean_point_seconds = store.mean_point_seconds(campaign_id).await?;
    let mut ui =
        Ui { multi, overall, total: runnable, done: 0, before, workers: cfg.workers, mean_point_seconds, campaign_id };

    let (tx, mut rx) = mpsc::unbounded_channel::<Event>();
    let mut slots: HashMap<usize, Slot> = HashMap::new();
    let mut next_slot = 0usize;
    let mut sigint = signal(SignalKind::interrupt()).map_err(PoolError::io("cannot handle SIGINT"))?;
    let mut sigterm = signal(SignalKind::terminate()).map_err(PoolError::io("cannot handle SIGTERM"))?;
    let mut stopping: Option<(i32, Instant)> = None;
    let mut tick = tokio::time::interval(Duration::from_millis(250));
    let mut last_flush = Instant::now();
    let mut last_wal = Instant::now();
    let mut last_summary = Instant::now();
    let launch_start = Instant::now();
    let heartbeat = Duration::from_secs_f64(store.lease_seconds() / 4.0);
    let mut last_heartbeat = Instant::now();
    // None: claim now; Some(t): nothing was runnable at t.
    let mut exhausted: Option<Instant> = None;
    let mut point_seconds: Vec<f64> = Vec::new();

    loop {
        while stopping.is_none()
            && slots.len() < cfg.workers
            && exhausted.is_none_or(|t| t.elapsed() >= RECLAIM)
            && within_budget(cfg.time_budget, launch_start, &point_seconds)
        {
            let Some((point, attempt_id)) = store.claim(campaign_id, &host).await? else {
                exhausted = Some(Instant::now());
                break;
            };
            exhausted = None;
            let slot = next_slot;
            next_slot += 1;
            let (warm, cold_note) = warm_plan(store, campaign_id, &point, &cfg.checkpoint_dir).await?;
            match spawn_worker(&exe, &cfg.checkpoint_dir, cfg, &point, warm, slot, tx.clone()).await {
                Ok((pid, stdin, params, restored)) => {
                    store.attempt_started(point.id, attempt_id, pid, restored).await?;
                    let bar = ui.multi.as_ref().map(|m| {
                        let b = m.insert_from_back(1, ProgressBar::new(1000));
                        b.set_style(
                            ProgressStyle::with_template("{prefix:>8} [{bar:40}] {percent:>3}% {msg}")
                                .unwrap_or_else(|_| ProgressStyle::default_bar())
                                .progress_chars("=> "),
                        );
                        b.set_prefix(point.key.chars().take(8).collect::<String>());
                        b.set_message(label(&point));
                        b
                    });
                    slots.insert(
                        slot,
                        Slot {
                            point,
                            cold_note,
                            params,
                            attempt_id,
                            restored,
                            pid,
                            started: Instant::now(),
                            _stdin: Some(stdin),
                            terminal: None,
                            progress: None,
                            progress_dirty: false,
                            bar,
                        },
                    );
                }
                Err(e) => {
                    // Cannot even start a worker (bad params JSON, exec failure): fail the point.
                    let end = AttemptEnd {
                        class: "spawn".into(),
                        detail: format!("{e}"),
                        stderr_tail: String::new(),
                        seconds: 0.0,
                        next_state: "failed",
                        counts_as_failure: true,
                        last_error: Some(format!("cannot start a worker: {e}")),
                    };
                    store.end_attempt(point.id, attempt_id, &end).await?;
                    report.failed += 1;
                    ui.line(&format!("failed {} {}: cannot start a worker: {e}", short(&point.key), label(&point)));
                }
            }
        }
        let may_claim = stopping.is_none() && within_budget(cfg.time_budget, launch_start, &point_seconds);
        // Points waiting for a predecessor that another claimer runs (PostgreSQL) keep us polling.
        let waiting =
            may_claim && exhausted.is_some() && slots.is_empty() && store.count_waiting(campaign_id).await? > 0;
        if slots.is_empty() && (exhausted.is_some() || !may_claim) && !waiting {
            break;
        }
        tokio::select! {
            ev = rx.recv() => {
                let Some(ev) = ev else { break };
                if let Some(secs) = handle_event(ev, store, &mut slots, &mut ui, &mut report, max_attempts, stopping.is_some(), &cfg.checkpoint_dir).await? {
                    point_seconds.push(secs);
                    // A slot is free, or a point went back to the queue: claim again now.
                    exhausted = None;
                }
            }
            _ = sigint.recv() => on_signal(libc::SIGINT, &mut stopping, &slots, &ui),
            _ = sigterm.recv() => on_signal(libc::SIGTERM, &mut stopping, &slots, &ui),
            _ = tick.tick() => {
                if let Some(o) = &ui.overall {
                    // Redraws the elapsed time too, between point completions.
                    o.set_message(ui.eta());
                }
                for s in slots.values() {
                    if let (Some(bar), Some((p, f))) = (&s.bar, &s.progress) {
                        bar.set_position((f * 1000.0) as u64);
                        bar.set_message(format!("{}  {:?}  strain {:.3}/{}", label(&s.point), p.phase, p.strain, p.max_strain).to_lowercase());
                    }
                }
                if last_heartbeat.elapsed() >= heartbeat {
                    store.renew_leases().await?;
                    last_heartbeat = Instant::now();
                }
                if last_flush.elapsed() >= PROGRESS_FLUSH {
                    flush_progress(store, &mut slots).await?;
                    last_flush = Instant::now();
                }
                if last_wal.elapsed() >= WAL_CHECKPOINT {
                    let _ = store.checkpoint_wal().await;
                    last_wal = Instant::now();
                }
                if ui.multi.is_none() && cfg.summary_seconds > 0.0 && last_summary.elapsed().as_secs_f64() >= cfg.summary_seconds {
                    summary(&ui, slots.len(), launch_start);
                    last_summary = Instant::now();
                }
                if let Some((_, since)) = stopping {
                    if since.elapsed() > STOP_GRACE {
                        for s in slots.values() { kill(s.pid, libc::SIGKILL); }
                    }
                }
            }
        }
    }
    report.interrupted_by = stopping.map(|(sig, _)| sig);
    if let Some(o) = &ui.overall {
        o.finish_and_clear();
    }
    if ui.multi.is_none() {
        summary(&ui, 0, launch_start);
    }
    Ok(report)
}

/// Whether there is time for one more point: always without a budget; else
/// elapsed + the mean length of the points finished so far (none yet: 0) fits in it.
fn within_budget(budget: Option<f64>, start: Instant, point_seconds: &[f64]) -> bool {
    let Some(budget) = budget else { return true };
    let mean =
        if point_seconds.is_empty() { 0.0 } else { point_seconds.iter().sum::<f64>() / point_seconds.len() as f64 };
    start.elapsed().as_secs_f64() + mean <= budget
}

fn on_signal(sig: i32, stopping: &mut Option<(i32, Instant)>, slots: &HashMap<usize, Slot>, ui: &Ui) {
    match stopping {
        None => {
            ui.line(&format!(
                "{}: asking {} worker(s) to checkpoint and exit; run `sweep launch` again to resume (again to kill them now)",
                if sig == libc::SIGINT { "interrupted" } else { "terminated" },
                slots.len()
            ));
            for s in slots.values() {
                kill(s.pid, libc::SIGTERM);
            }
            *stopping = Some((sig, Instant::now()));
        }
        Some(_) => {
            ui.line("second signal: killing the workers (their last checkpoints remain)");
            for s in slots.values() {
                kill(s.pid, libc::SIGKILL);
            }
        }
    }
}

/// Whether a claimed point starts warm: its planned predecessor finished
/// `steady` and left its final state. Returns the worker's warm job, or the
/// reason the point runs cold (`None` for a point planned cold).
async fn warm_plan(
    store: &Store,
    campaign_id: i64,
    point: &QueuedPoint,
    checkpoint_dir: &Path,
) -> Result<(Option<WarmJob>, Option<String>)> {
    let Some(pk) = &point.warm_from else { return Ok((None, None)) };
    let pred = store.predecessor(campaign_id, pk).await?;
    let file = final_checkpoint_file(checkpoint_dir, pk);
    let cold = |why: String| Ok((None, Some(format!("cold start: predecessor {} {why}", short(pk)))));
    match pred {
        None => cold("is not in the store".into()),
        Some(p) if p.state == "failed" => cold("failed".into()),
        Some(p) if p.state != "done" => cold(format!("is {} (not in the campaign file?)", p.state)),
        Some(p) if p.outcome.as_deref() != Some("steady") => {
            cold(format!("ended {}", p.outcome.as_deref().unwrap_or("without a result")))
        }
        Some(_) if !file.exists() => cold(format!("left no final state ({} is missing)", file.display())),
        Some(_) => Ok((Some(WarmJob { key: pk.clone(), checkpoint: file }), None)),
    }
}

#[allow(clippy::too_many_arguments)]
async fn spawn_worker(
    exe: &Path,
    checkpoint_dir: &Path,
    cfg: &LaunchConfig,
    point: &QueuedPoint,
    warm: Option<WarmJob>,
    slot: usize,
    tx: mpsc::UnboundedSender<Event>,
) -> Result<(Option<u32>, ChildStdin, sim_core::Params, bool)> {
    let params: sim_core::Params =
        serde_json::from_str(&point.params).map_err(PoolError::json("stored parameters are not valid"))?;
    let ckpt = checkpoint_file(checkpoint_dir, &point.key);
    let restored = ckpt.exists();
    let mut child = Command::new(exe)
        .arg("worker")
        .arg("--checkpoint")
        .arg(&ckpt)
        .arg("--checkpoint-seconds")
        .arg(cfg.checkpoint_seconds.to_string())
        .arg("--progress-seconds")
        .arg(cfg.progress_seconds.to_string())
        .args(cfg.test_fault.iter().flat_map(|f| ["--test-fault", f.as_str()]))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(PoolError::io(format!("cannot spawn {}", exe.display())))?;
    let pid = child.id();
    let mut stdin = child.stdin.take().ok_or(PoolError::WorkerPipe("stdin"))?;
    let stdout = child.stdout.take().ok_or(PoolError::WorkerPipe("stdout"))?;
    let stderr = child.stderr.take().ok_or(PoolError::WorkerPipe("stderr"))?;
    let mut line = serde_json::to_string(&Job { key: point.key.clone(), params: params.clone(), warm })
        .map_err(PoolError::json("cannot encode the worker's job"))?;
    line.push('\n');
    // A worker that dies at once shows up as its exit below; ignore the write error.
    let _ = stdin.write_all(line.as_bytes()).await;
    let _ = stdin.flush().await;
    tokio::spawn(async move {
        let err_task = tokio::spawn(async move {
            let mut tail: VecDeque<String> = VecDeque::new();
            let mut lines = BufReader::new(stderr).lines();
            while let Ok(Some(l)) = lines.next_line().await {
                if tail.len() == STDERR_TAIL_LINES {
                    tail.pop_front();
                }
                tail.push_back(l);
            }
            Vec::from(tail).join("\n")
        });
        let mut lines = BufReader::new(stdout).lines();
        while let Ok(Some(l)) = lines.next_line().await {
            let ev = match serde_json::from_str::<Msg>(&l) {
                Ok(m) => Event::Line(slot, m),
                Err(_) => Event::BadLine(slot, l),
            };
            let _ = tx.send(ev);
        }
        let status = child.wait().await;
        let tail = err_task.await.unwrap_or_default();
        let _ = tx.send(Event::Exit(slot, status, tail));
    });
    Ok((pid, stdin, params, restored))
}

/// Handles one worker event; returns `Some(seconds)` when a worker exited
/// (with the attempt's length), so the pool claims again.
#[allow(clippy::too_many_arguments)]
async fn handle_event(
    ev: Event,
    store: &Store,
    slots: &mut HashMap<usize, Slot>,
    ui: &mut Ui,
    report: &mut LaunchReport,
    max_attempts: u32,
    stopping: bool,
    checkpoint_dir: &Path,
) -> Result<Option<f64>> {
    match ev {
        Event::BadLine(slot, l) => {
            if let Some(s) = slots.get(&slot) {
                ui.line(&format!("worker {} printed a non-protocol line: {l}", short(&s.point.key)));
            }
        }
        Event::Line(slot, msg) => {
            let Some(s) = slots.get_mut(&slot) else { return Ok(None) };
            match msg {
                Msg::Progress { progress, fraction } => {
                    s.progress = Some((progress, fraction));
                    s.progress_dirty = true;
                }
                Msg::Hello { restored, warning, warm_from, cold_reason, .. } => {
                    if restored != s.restored {
                        s.restored = restored;
                        store.set_attempt_restored(s.attempt_id, restored).await?;
                    }
                    // How the run started (a resumed attempt keeps what its first attempt recorded).
                    if !restored {
                        let note = s.cold_note.clone().or(cold_reason);
                        if let Some(n) = &note {
                            ui.line(&format!("note   {}: {}", short(&s.point.key), crate::text::escape_controls(n)));
                        } else if let Some(w) = &warm_from {
                            ui.line(&format!(
                                "warm   {}: starts from the final state of {}",
                                short(&s.point.key),
                                short(w)
                            ));
                        }
                        store.set_warm_provenance(s.point.id, warm_from.as_deref(), note.as_deref()).await?;
                    }
                    if let Some(w) = warning {
                        ui.line(&format!("warning {}: {}", short(&s.point.key), crate::text::escape_controls(&w)));
                        store.set_attempt_warning(s.attempt_id, &w).await?;
                    }
                }
                Msg::Checkpoint { .. } => {}
                Msg::Result { result, stages } => {
                    let secs = s.started.elapsed().as_secs_f64();
                    let nr = NewResult {
                        point_id: s.point.id,
                        attempt_id: s.attempt_id,
                        attempt_seconds: secs,
                        params: &s.params,
                        result: &result,
                        stages: &stages,
                    };
                    let inserted = store.finish_with_result(&nr).await?;
                    if !inserted {
                        ui.line(&format!("point {} already had a result: kept the first", short(&s.point.key)));
                    }
                    ui.done += 1;
                    report.finished += 1;
                    if let Some(o) = &ui.overall {
                        o.inc(1);
                    }
                    ui.mean_point_seconds = store.mean_point_seconds(ui.campaign_id).await?;
                    let total = store.point_wall_seconds(s.point.id).await?;
                    ui.line(&format!(
                        "done   {} {}: {} (strain {:.3}, {})",
                        short(&s.point.key),
                        label(&s.point),
                        result.outcome.as_str(),
                        result.strain,
                        wall_text(total, secs)
                    ));
                    s.terminal = Some(Msg::Result { result, stages });
                }
                m @ (Msg::Interrupted { .. } | Msg::Invalid { .. } | Msg::Error { .. }) => s.terminal = Some(m),
            }
        }
        Event::Exit(slot, status, tail) => {
            let Some(s) = slots.remove(&slot) else { return Ok(None) };
            if let Some(b) = &s.bar {
                b.finish_and_clear();
            }
            let secs = s.started.elapsed().as_secs_f64();
            let key = short(&s.point.key);
            let label = label(&s.point);
            let ckpt = checkpoint_file(checkpoint_dir, &s.point.key);
            let mut end = AttemptEnd {
                class: String::new(),
                detail: String::new(),
                stderr_tail: tail.clone(),
                seconds: secs,
                next_state: "pending",
                counts_as_failure: false,
                last_error: None,
            };
            match s.terminal {
                Some(Msg::Result { .. }) => {
                    let _ = std::fs::remove_file(&ckpt);
                    return Ok(Some(secs));
                }
                Some(Msg::Interrupted { steps, .. }) => {
                    end.class = "interrupted".into();
                    end.detail = format!("checkpointed at step {steps}");
                }
                Some(Msg::Invalid { error }) => {
                    end.class = "invalid".into();
                    end.detail = error.clone();
                    end.next_state = "failed";
                    end.last_error = Some(format!("invalid parameters: {error}"));
                }
                _ if stopping
                    && matches!(&status, Ok(st) if std::os::unix::process::ExitStatusExt::signal(st).is_some()) =>
                {
                    end.class = "interrupted".into();
                    end.detail = "stopped by a signal during shutdown".into();
                }
                other => {
                    let (class, detail) = exit_class(&status);
                    end.class = class;
                    end.detail = match other {
                        Some(Msg::Error { error }) => format!("{detail}: {error}"),
                        _ => detail,
                    };
                    end.counts_as_failure = true;
                    let failures = s.point.failures + 1;
                    end.last_error =
                        Some(format!("{}; attempt {failures}/{max_attempts}\n{}", end.detail, error_lines(&tail)));
                    end.next_state = if failures >= max_attempts { "failed" } else { "pending" };
                }
            }
            let failures = store.end_attempt(s.point.id, s.attempt_id, &end).await?;
            match (end.class.as_str(), end.next_state) {
                ("interrupted", _) => {}
                (_, "failed") => {
                    report.failed += 1;
                    ui.done += 1;
                    if let Some(o) = &ui.overall {
                        o.inc(1);
                    }
                    ui.line(&format!("FAILED {key} {label}: {} ({} attempt(s))", end.detail, failures));
                }
                _ => {
                    ui.line(&format!(
                        "retry  {key} {label}: {} (attempt {failures}/{max_attempts}); resuming from its checkpoint",
                        end.detail
                    ));
                    // The point is `pending` again in the store: the next claim takes it.
                }
            }
            return Ok(Some(secs));
        }
    }
    Ok(None)
}

async fn flush_progress(store: &Store, slots: &mut HashMap<usize, Slot>) -> Result<()> {
    let mut ups = Vec::new();
    for s in slots.values_mut() {
        if let (true, Some((p, f))) = (s.progress_dirty, &s.progress) {
            let phase = serde_json::to_value(p.phase)
                .map_err(PoolError::json("cannot encode a phase"))?
                .as_str()
                .unwrap_or("")
                .to_string();
            ups.push(ProgressUpdate {
                point_id: s.point.id,
                fraction: *f,
                phase,
                strain: p.strain,
                max_strain: p.max_strain,
            });
            s.progress_dirty = false;
        }
    }
    store.record_progress(&ups).await?;
    Ok(())
}

async fn remove_finished_checkpoints(store: &Store, checkpoint_dir: &Path, campaign: &str) {
    let Ok(states) = store.point_states(campaign).await else { return };
    for (key, (state, _)) in states {
        if state == "done" {
            let p = checkpoint_file(checkpoint_dir, &key);
            if p.exists() {
                let _ = std::fs::remove_file(p);
            }
        }
    }
}
