//! Coordinator and worker processes behind `sweep launch`, `plan`, `status`,
//! `export`, `agent`, `cancel` and the hidden `worker` (their command lines:
//! [`crate::cli`]).
//!
//! - [`coordinator`]: the only writer of the store; runs points in worker
//!   processes (one per core by default), retries, stops cleanly on signals;
//!   [`console`] draws its progress bars, summary lines and ETA;
//! - [`worker`]: one point per process, progress and result as JSON lines on
//!   stdout, atomic checkpoints ([`protocol`] documents the protocol and the
//!   `--test-fault` test hook);
//! - [`status`] and [`export`]: read-only views of the store;
//! - [`paths`]: where the store, the checkpoints (`<db>.d/checkpoints/`, or a
//!   shared directory) and the coordinator lock (`<db>.d/lock`) live;
//! - [`slurm`]: the Slurm executor (one job array of `sweep agent` tasks
//!   against a PostgreSQL store), its `squeue` view and `sweep cancel`.

pub mod checkpoint;
pub mod console;
pub mod coordinator;
pub mod export;
pub mod paths;
pub mod protocol;
pub mod slurm;
pub mod status;
pub mod worker;

use std::path::PathBuf;
use std::time::Duration;

/// Why a launch, an agent, a Slurm submission or a check of its files failed;
/// messages name the file, the command or the store.
#[derive(Debug, thiserror::Error)]
pub enum PoolError {
    #[error(transparent)]
    Store(#[from] crate::store::StoreError),
    #[error(transparent)]
    Lock(#[from] paths::LockError),
    /// An I/O step that failed (`what`: "cannot create …", "cannot spawn …").
    #[error("{what}: {source}")]
    Io { what: String, source: std::io::Error },
    /// A value that could not be encoded or decoded as JSON (`what`: which one).
    #[error("{what}: {source}")]
    Json { what: String, source: serde_json::Error },
    #[error("the checkpoint directory {} is not a directory (a file is in its place)", .0.display())]
    CheckpointDirIsFile(PathBuf),
    #[error("the output {} is a directory: give a file name", .0.display())]
    OutputIsDir(PathBuf),
    #[error("cannot write {}: the directory {} does not exist", path.display(), dir.display())]
    OutputDirMissing { path: PathBuf, dir: PathBuf },
    /// The Slurm executor with a SQLite store (shown as `store`).
    #[error(
        "--executor slurm needs a store that every node can reach: give --db postgres://… or SWEEP_DB \
         (the store {store} is a SQLite file, for one machine)"
    )]
    SlurmNeedsSharedStore { store: String },
    /// A Slurm client command that ran and failed.
    #[error("`{command}` failed ({status}): {stderr}")]
    SlurmCommand { command: String, status: std::process::ExitStatus, stderr: String },
    #[error("sbatch printed `{0}`, not a job id")]
    NoJobId(String),
    #[error("cannot follow the array: {0}")]
    FollowArray(String),
    /// A pipe of a worker process that was not there (`which`: stdin, stdout, stderr).
    #[error("worker {0}: not piped")]
    WorkerPipe(&'static str),
}

impl PoolError {
    /// [`PoolError::Io`] with its `what`.
    pub(crate) fn io(what: impl Into<String>) -> impl FnOnce(std::io::Error) -> PoolError {
        let what = what.into();
        move |source| PoolError::Io { what, source }
    }

    /// [`PoolError::Json`] with its `what`.
    pub(crate) fn json(what: impl Into<String>) -> impl FnOnce(serde_json::Error) -> PoolError {
        let what = what.into();
        move |source| PoolError::Json { what, source }
    }
}

pub(crate) type Result<T, E = PoolError> = std::result::Result<T, E>;

/// The async runtime of the store-using subcommands.
pub fn runtime() -> Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(PoolError::io("cannot start the async runtime"))
}

/// The exit status of a finished launch (4 with failed points, 128 + signal when interrupted).
pub fn exit_code(report: &coordinator::LaunchReport, db: &crate::store::DbLocation) -> u8 {
    match report.interrupted_by {
        Some(sig) => (128 + sig) as u8,
        None if report.failed > 0 => {
            crate::errln!("{} point(s) failed: see `sweep status --db {}`", report.failed, db.display());
            4
        }
        None => 0,
    }
}

/// `sweep launch --executor slurm`: sync, submit one array, optionally follow it.
pub async fn launch_slurm(
    campaign: &crate::campaign::Campaign,
    db: &crate::store::DbLocation,
    checkpoint_dir: &std::path::Path,
    o: &slurm::SlurmOptions,
    wait: bool,
    retry_failed: bool,
) -> Result<u8> {
    if !db.is_postgres() {
        return Err(PoolError::SlurmNeedsSharedStore { store: db.display().to_string() });
    }
    let store = crate::store::Store::open(db).await?;
    let spec = coordinator::campaign_spec(campaign, o.cpus_per_task as usize)?;
    let sync = store.sync_campaign(&spec).await?;
    let stale = store.requeue_expired().await?;
    if retry_failed {
        store.reset_failed(sync.campaign_id).await?;
    }
    prepare_checkpoint_dir(checkpoint_dir)?;
    store.set_checkpoint_dir(sync.campaign_id, &checkpoint_dir.display().to_string()).await?;
    crate::errln!(
        "campaign `{}`: {} point(s) in the file ({} new{}); store {}; checkpoints {}",
        campaign.name,
        spec.points.len(),
        sync.added,
        if stale.is_empty() { String::new() } else { format!(", {} requeued from vanished workers", stale.len()) },
        db.display(),
        checkpoint_dir.display()
    );
    match slurm::submit(&store, &campaign.name, sync.campaign_id, checkpoint_dir, o).await? {
        None => crate::errln!("nothing to run: every point is done, failed or running"),
        Some(s) => crate::errln!(
            "submitted Slurm array {} ({} task(s), at most {} at once, {} CPU(s) each) for {} runnable point(s); \
             script {}; `sweep status` follows it, `sweep cancel` cancels it",
            s.job_id,
            s.tasks,
            o.max_concurrent,
            o.cpus_per_task,
            s.runnable,
            s.script.display()
        ),
    }
    if !wait {
        store.close().await;
        return Ok(0);
    }
    let code = follow(&store, &campaign.name, sync.campaign_id).await?;
    store.close().await;
    Ok(code)
}

/// Polls the store and `squeue` until no point is runnable or running and no
/// array task of the campaign is queued or running. 0: every point done; 4: some
/// failed or left runnable.
async fn follow(store: &crate::store::Store, name: &str, campaign_id: i64) -> Result<u8> {
    let mut last = std::time::Instant::now() - Duration::from_secs(3600);
    loop {
        let s = store.summaries(Some(name)).await?.remove(0);
        let get = |k: &str| *s.states.get(k).unwrap_or(&0);
        let live = slurm::view(store.active_slurm_jobs(Some(name)).await?.into_iter().map(|(_, j)| j).collect());
        let queued_tasks: u32 = live
            .tasks
            .iter()
            .filter(|(st, _)| {
                matches!(st.as_str(), "PENDING" | "RUNNING" | "CONFIGURING" | "COMPLETING" | "REQUEUED" | "SUSPENDED")
            })
            .map(|(_, n)| n)
            .sum();
        if last.elapsed() >= Duration::from_secs(10) {
            crate::errln!(
                "[slurm] points: {} done, {} running, {} pending, {} failed; array tasks: {:?}",
                get("done"),
                get("running"),
                get("pending") + get("stale"),
                get("failed"),
                live.tasks
            );
            last = std::time::Instant::now();
        }
        if let Some(e) = &live.error {
            return Err(PoolError::FollowArray(e.clone()));
        }
        if queued_tasks == 0 && get("running") == 0 {
            let left = store.count_runnable(campaign_id).await?;
            crate::errln!(
                "[slurm] array finished: {} done, {} failed, {left} still runnable{}",
                get("done"),
                get("failed"),
                if left > 0 { " (launch again to submit them; they resume from their checkpoints)" } else { "" }
            );
            return Ok(if get("failed") > 0 || left > 0 { 4 } else { 0 });
        }
        tokio::time::sleep(Duration::from_secs(2)).await;
    }
}

/// Creates the checkpoint directory if needed and checks that a file can be
/// written in it (a file in its place, a read-only directory or a full disk
/// fail here, before any point runs, instead of burning every point's attempts).
pub fn prepare_checkpoint_dir(dir: &std::path::Path) -> Result<()> {
    prepare_checkpoint_dir_undoable(dir).map(|_| ())
}

/// [`prepare_checkpoint_dir`], returning the directories it created (deepest
/// first), so that a launch that fails afterwards can remove them
/// ([`remove_empty_dirs`]).
pub fn prepare_checkpoint_dir_undoable(dir: &std::path::Path) -> Result<Vec<std::path::PathBuf>> {
    let created: Vec<std::path::PathBuf> =
        dir.ancestors().take_while(|d| !d.as_os_str().is_empty() && !d.exists()).map(|d| d.to_path_buf()).collect();
    prepare_checkpoint_dir_inner(dir).inspect_err(|_| remove_empty_dirs(&created))?;
    Ok(created)
}

/// Removes the directories of `dirs` (deepest first) that are empty.
pub fn remove_empty_dirs(dirs: &[std::path::PathBuf]) {
    for d in dirs {
        let _ = std::fs::remove_dir(d);
    }
}

fn prepare_checkpoint_dir_inner(dir: &std::path::Path) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        return Err(PoolError::CheckpointDirIsFile(dir.to_path_buf()));
    }
    std::fs::create_dir_all(dir)
        .map_err(PoolError::io(format!("cannot create the checkpoint directory {}", dir.display())))?;
    let probe = dir.join(format!(".sweep-write-test.{}", std::process::id()));
    let r = worker::write_atomic(&probe, b"sweep");
    let _ = std::fs::remove_file(&probe);
    r.map_err(PoolError::io(format!("cannot write in the checkpoint directory {}", dir.display())))
}

/// Checks, before any work, that `path` can be an output file: not a directory,
/// in an existing directory, writable (the file is not created).
pub fn check_output_file(path: &std::path::Path) -> Result<()> {
    if path.is_dir() {
        return Err(PoolError::OutputIsDir(path.to_path_buf()));
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => std::path::Path::new("."),
    };
    if !dir.is_dir() {
        return Err(PoolError::OutputDirMissing { path: path.to_path_buf(), dir: dir.to_path_buf() });
    }
    let existed = path.exists();
    let r = std::fs::OpenOptions::new().append(true).create(true).open(path);
    if !existed {
        let _ = std::fs::remove_file(path);
    }
    r.map(|_| ()).map_err(PoolError::io(format!("cannot write {}", path.display())))
}
