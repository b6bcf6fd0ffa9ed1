//! Where a campaign's checkpoints and coordinator lock live (the store itself:
//! [`crate::store::location`]).

pub use crate::store::location::hostname;
use crate::store::DbLocation;
use std::fs::File;
use std::path::{Path, PathBuf};

/// The store by the rule of [`crate::store::location::resolve`], reading
/// `SWEEP_DB` itself; with neither flag, variable nor campaign file, `sweep.db`
/// in the current directory. Kept for callers that predate
/// `store::location::resolve` (which the command line uses).
pub fn db_location(flag: Option<&Path>, campaign: Option<&Path>) -> DbLocation {
    DbLocation::from(db_path(flag, campaign))
}

/// The store's text as given (a path or a URL): see [`db_location`].
pub fn db_path(flag: Option<&Path>, campaign: Option<&Path>) -> PathBuf {
    if let Some(p) = flag {
        return p.to_path_buf();
    }
    if let Some(p) = std::env::var_os("SWEEP_DB").filter(|s| !s.is_empty()) {
        return PathBuf::from(p);
    }
    match campaign {
        Some(c) => crate::store::location::default_store_path(c),
        None => PathBuf::from("sweep.db"),
    }
}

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
        DbLocation::Sqlite(path) => data_dir(path).join("checkpoints"),
        DbLocation::Postgres(_) | DbLocation::Invalid(_) => {
            let dir = campaign_file.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
            dir.join(format!("{campaign_name}.checkpoints"))
        }
    }
}

/// The coordinator lock of a store: an `flock`ed file `<db>.d/lock` holding the
/// pid and host of the coordinator. The kernel releases it when the process
/// dies, however it dies, so a stale lock never blocks a relaunch.
#[derive(Debug)]
pub struct CoordinatorLock {
    _file: File,
}

/// Why the lock could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    #[error("another coordinator is running on this store ({holder}); lock file {path}")]
    Held { holder: String, path: PathBuf },
    #[error("cannot create the lock file {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error(transparent)]
    Store(#[from] crate::store::SqliteFileError),
}

impl CoordinatorLock {
    /// Takes the lock of the store at `db` without waiting. The path is first
    /// checked (nothing is created for a directory, a file that is not a SQLite
    /// database or a missing directory), then its symbolic links are resolved,
    /// so every name of one store takes the same lock.
    pub fn acquire(db: &Path) -> Result<CoordinatorLock, LockError> {
        use std::io::{Read, Seek, Write};
        use std::os::unix::io::AsRawFd;
        crate::store::location::check_sqlite_file(db, true)?;
        let db = &crate::store::location::canonical_sqlite_path(db);
        let path = data_dir(db).join("lock");
        let io = |source| LockError::Io { path: path.clone(), source };
        std::fs::create_dir_all(data_dir(db)).map_err(io)?;
        let mut file =
            std::fs::OpenOptions::new().read(true).write(true).create(true).truncate(false).open(&path).map_err(io)?;
        // SAFETY: flock on a file descriptor we own.
        let rc = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
        if rc != 0 {
            let mut holder = String::new();
            let _ = file.read_to_string(&mut holder);
            let holder = if holder.trim().is_empty() { "unknown pid".to_string() } else { holder.trim().to_string() };
            return Err(LockError::Held { holder, path });
        }
        file.set_len(0).map_err(io)?;
        file.rewind().map_err(io)?;
        write!(file, "pid {} on {}", std::process::id(), hostname()).map_err(io)?;
        file.flush().map_err(io)?;
        Ok(CoordinatorLock { _file: file })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn db_defaults_beside_the_campaign() {
        if std::env::var_os("SWEEP_DB").is_none() {
            assert_eq!(db_path(None, Some(Path::new("a/b/c.toml"))), PathBuf::from("a/b/c.db"));
            assert_eq!(db_path(None, Some(Path::new("c.toml"))), PathBuf::from("c.db"));
        }
        assert_eq!(db_path(Some(Path::new("x.db")), None), PathBuf::from("x.db"));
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
}
