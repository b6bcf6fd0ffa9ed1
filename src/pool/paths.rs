//! Where a campaign's checkpoints and coordinator lock live (the store itself:
//! [`crate::store::location`]).

pub use crate::store::location::hostname;
use crate::store::DbLocation;
use std::fs::File;
use std::path::{Path, PathBuf};

/// The data directory beside the database: `<db>.d/`.
pub fn data_dir(db: &Path) -> PathBuf {
    let mut s = db.as_os_str().to_owned();
    s.push(".d");
    PathBuf::from(s)
}

/// The checkpoint file of a point: `<db>.d/checkpoints/<key>.ckpt` for a SQLite store.
pub fn checkpoint_path(db: &Path, key: &str) -> PathBuf {
    checkpoint_file(&data_dir(db).join("checkpoints"), key)
}

/// The checkpoint file of a point in a checkpoint directory: `<dir>/<key>.ckpt`.
pub fn checkpoint_file(dir: &Path, key: &str) -> PathBuf {
    dir.join(format!("{key}.ckpt"))
}

/// The final state of a finished point in a checkpoint directory:
/// `<dir>/<key>.final.ckpt` (same framing as [`checkpoint_file`]; kept, unlike
/// the running checkpoint, for warm starts and `sweep snapshot`).
pub fn final_checkpoint_file(dir: &Path, key: &str) -> PathBuf {
    dir.join(format!("{key}.final.ckpt"))
}

/// The final-state file beside a point's running checkpoint `<dir>/<key>.ckpt`.
pub fn final_beside(checkpoint: &Path) -> PathBuf {
    let name = checkpoint.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let stem = name.strip_suffix(".ckpt").unwrap_or(&name);
    checkpoint.with_file_name(format!("{stem}.final.ckpt"))
}

/// The checkpoint directory of a campaign: the flag, else the campaign's
/// `[cluster] checkpoint_dir`, else `<db>.d/checkpoints` for a SQLite store or
/// `<campaign file's directory>/<campaign name>.checkpoints` for PostgreSQL
/// (`<db>` is the canonical path, as for the lock: [`CoordinatorLock`])
/// (that directory must be shared by every host that runs points).
pub fn checkpoint_dir(
    flag: Option<&Path>,
    from_campaign: Option<&Path>,
    db: &DbLocation,
    campaign_file: &Path,
    campaign_name: &str,
) -> PathBuf {
    if let Some(p) = flag.or(from_campaign) {
        return p.to_path_buf();
    }
    match db {
        DbLocation::Sqlite(path) => data_dir(&crate::store::location::canonical_sqlite_path(path)).join("checkpoints"),
        DbLocation::Postgres(_) | DbLocation::Invalid(_) => {
            let dir = campaign_file.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
            dir.join(format!("{campaign_name}.checkpoints"))
        }
    }
}

/// The coordinator lock of a SQLite store, taken by `launch` and `agent`:
/// - an `flock`ed file `<db>.d/lock` (of the canonical path: every symbolic
///   name shares it) holding the pid and host of the holder;
/// - an open-file-description lock on one byte of the database file itself,
///   far beyond the bytes SQLite locks (so it never meets SQLite's own locks),
///   which every name of the file shares, whatever the path.
///
/// The kernel releases both when the process dies, however it dies, so a stale
/// lock never blocks a relaunch. Dropped normally, the lock removes the lock
/// file, and the `<db>.d/` directory and the database file when they are
/// empty and this lock created them: a launch that fails leaves nothing.
#[derive(Debug)]
pub struct CoordinatorLock {
    _file: File,
    path: PathBuf,
    _db_file: File,
    /// What this lock created, removed on drop if still empty: `<db>.d/`, the database file.
    created_dir: Option<PathBuf>,
    created_db: Option<PathBuf>,
}

/// Why the lock could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    #[error("another coordinator is running on this store ({holder}); lock file {path}")]
    Held { holder: String, path: PathBuf },
    #[error(
        "another coordinator is running on the store {path} (it holds the database file's lock, through another name)"
    )]
    HeldFile { path: PathBuf },
    #[error("cannot create the lock file {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error(transparent)]
    Store(#[from] crate::store::SqliteFileError),
}

/// Offset of the byte locked in the database file: beyond SQLite's lock bytes
/// (around 2^30) and any real file length.
const DB_LOCK_BYTE: i64 = 1 << 62;

/// Takes a write lock on [`DB_LOCK_BYTE`] of `file` without waiting (an
/// open-file-description lock on Linux, a process lock elsewhere); `false` if
/// another holder has it.
fn lock_db_byte(file: &File) -> std::io::Result<bool> {
    use std::os::unix::io::AsRawFd;
    // SAFETY: a zeroed flock is a valid value of this plain C struct.
    let mut fl: libc::flock = unsafe { std::mem::zeroed() };
    fl.l_type = libc::F_WRLCK as _;
    fl.l_whence = libc::SEEK_SET as _;
    fl.l_start = DB_LOCK_BYTE as _;
    fl.l_len = 1;
    #[cfg(target_os = "linux")]
    let cmd = libc::F_OFD_SETLK;
    #[cfg(not(target_os = "linux"))]
    let cmd = libc::F_SETLK;
    // SAFETY: fcntl on a file descriptor we own, with a valid flock.
    let rc = unsafe { libc::fcntl(file.as_raw_fd(), cmd, &fl) };
    if rc == 0 {
        return Ok(true);
    }
    let e = std::io::Error::last_os_error();
    match e.raw_os_error() {
        Some(libc::EAGAIN) | Some(libc::EACCES) => Ok(false),
        _ => Err(e),
    }
}

impl CoordinatorLock {
    /// Takes the lock of the store at `db` without waiting. The path is first
    /// checked (nothing is created for a bad name, a directory, a device, a
    /// hard-linked file, a file that is not a SQLite database or a missing
    /// directory), then its symbolic links are resolved, so every name of one
    /// store takes the same lock.
    pub fn acquire(db: &Path) -> Result<CoordinatorLock, LockError> {
        use std::io::{Read, Seek, Write};
        use std::os::unix::fs::MetadataExt;
        use std::os::unix::io::AsRawFd;
        crate::store::location::check_sqlite_file(db, true)?;
        let db = &crate::store::location::canonical_sqlite_path(db);
        let dir = data_dir(db);
        let path = dir.join("lock");
        let io = |source| LockError::Io { path: path.clone(), source };
        let created_dir = (!dir.exists()).then(|| dir.clone());
        let created_db = (!db.exists()).then(|| db.clone());
        // From here on, `partial` removes what was created if a step fails.
        let mut partial = CleanUp { dir: created_dir.clone(), db: created_db.clone(), lock: None };
        std::fs::create_dir_all(&dir).map_err(io)?;
        let mut file = loop {
            let file = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
                .map_err(io)?;
            // SAFETY: flock on a file descriptor we own.
            let rc = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
            if rc != 0 {
                let mut holder = String::new();
                let mut f = &file;
                let _ = f.read_to_string(&mut holder);
                let holder =
                    if holder.trim().is_empty() { "unknown pid".to_string() } else { holder.trim().to_string() };
                return Err(LockError::Held { holder, path });
            }
            // A holder that was releasing removes the file before it unlocks: a lock
            // on a file no longer at `path` is no lock; open the new one.
            let same = match (file.metadata(), std::fs::metadata(&path)) {
                (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
                _ => false,
            };
            if same {
                break file;
            }
        };
        partial.lock = Some(path.clone());
        // The database file itself: a holder through another name (a bind mount) has it.
        let db_file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(db)
            .map_err(|source| LockError::Io { path: db.clone(), source })?;
        if !lock_db_byte(&db_file).map_err(|source| LockError::Io { path: db.clone(), source })? {
            return Err(LockError::HeldFile { path: db.clone() });
        }
        file.set_len(0).map_err(io)?;
        file.rewind().map_err(io)?;
        write!(file, "pid {} on {}", std::process::id(), hostname()).map_err(io)?;
        file.flush().map_err(io)?;
        // Taken: from now on the lock's own drop cleans up.
        (partial.dir, partial.db, partial.lock) = (None, None, None);
        Ok(CoordinatorLock { _file: file, path, _db_file: db_file, created_dir, created_db })
    }
}

/// Removes, on drop, what a lock created: the lock file, then `<db>.d/` and
/// the database file if they are empty.
struct CleanUp {
    dir: Option<PathBuf>,
    db: Option<PathBuf>,
    lock: Option<PathBuf>,
}

impl Drop for CleanUp {
    fn drop(&mut self) {
        if let Some(l) = &self.lock {
            let _ = std::fs::remove_file(l);
        }
        if let Some(d) = &self.dir {
            let _ = std::fs::remove_dir(d);
        }
        if let Some(db) = &self.db {
            if std::fs::metadata(db).is_ok_and(|m| m.len() == 0) {
                let _ = std::fs::remove_file(db);
            }
        }
    }
}

impl Drop for CoordinatorLock {
    fn drop(&mut self) {
        // Removed while still locked (a waiting opener then sees another inode and retries).
        let _ = std::fs::remove_file(&self.path);
        drop(CleanUp { dir: self.created_dir.take(), db: self.created_db.take(), lock: None });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checkpoints_live_beside_the_store() {
        assert_eq!(checkpoint_path(Path::new("d/s.db"), "ab"), PathBuf::from("d/s.db.d/checkpoints/ab.ckpt"));
        let dir = Path::new("d/s.db.d/checkpoints");
        assert_eq!(final_beside(&checkpoint_file(dir, "ab")), final_checkpoint_file(dir, "ab"));
        assert_eq!(final_checkpoint_file(dir, "ab"), PathBuf::from("d/s.db.d/checkpoints/ab.final.ckpt"));
    }

    #[test]
    fn lock_refuses_a_second_holder_and_frees_on_drop() {
        let dir = tempfile::tempdir().unwrap();
        let db = dir.path().join("s.db");
        let a = CoordinatorLock::acquire(&db).unwrap();
        let e = CoordinatorLock::acquire(&db).unwrap_err();
        assert!(e.to_string().contains(&format!("pid {}", std::process::id())), "{e}");
        drop(a);
        CoordinatorLock::acquire(&db).unwrap();
    }

    #[test]
    fn lock_is_shared_by_a_symlinked_name_and_never_made_for_a_bad_path() {
        let dir = tempfile::tempdir().unwrap();
        let db = dir.path().join("s.db");
        std::fs::write(&db, "").unwrap();
        let link = dir.path().join("link.db");
        std::os::unix::fs::symlink(&db, &link).unwrap();
        let _a = CoordinatorLock::acquire(&db).unwrap();
        assert!(matches!(CoordinatorLock::acquire(&link), Err(LockError::Held { .. })));
        let text = dir.path().join("notes.txt");
        std::fs::write(&text, "not a database").unwrap();
        assert!(CoordinatorLock::acquire(&text).is_err());
        assert!(CoordinatorLock::acquire(dir.path()).is_err());
        assert!(CoordinatorLock::acquire(&dir.path().join("none/x.db")).is_err());
        assert!(!data_dir(&text).exists() && !dir.path().join("none").exists());
        assert!(!data_dir(dir.path()).exists());
    }

    #[test]
    fn a_dropped_lock_leaves_nothing_it_created_and_the_file_lock_covers_every_name() {
        let dir = tempfile::tempdir().unwrap();
        let db = dir.path().join("s.db");
        drop(CoordinatorLock::acquire(&db).unwrap());
        assert!(!db.exists() && !data_dir(&db).exists());
        std::fs::write(&db, "").unwrap();
        let _a = CoordinatorLock::acquire(&db).unwrap();
        let other = std::fs::OpenOptions::new().read(true).write(true).open(&db).unwrap();
        assert!(!lock_db_byte(&other).unwrap(), "a second description of the file got the lock");
    }
}
