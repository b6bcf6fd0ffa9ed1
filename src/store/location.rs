//! Where a store lives ([`DbLocation`]) and the one rule every subcommand uses
//! to find it ([`resolve`]):
//!
//! 1. `--db PATH|URL`;
//! 2. else the `SWEEP_DB` environment variable (read by the command line and passed in);
//! 3. else `<campaign stem>.db` beside the campaign file (`campaigns/smoke.toml` →
//!    `campaigns/smoke.db`): one store per campaign file;
//! 4. else an error saying which of the three to give.
//!
//! A text that looks like a URL (`scheme:` then `/`, any letter case, leading
//! and trailing blanks ignored) is never taken for a file path: `postgres://`
//! and `postgresql://` select PostgreSQL, every other scheme (or a malformed
//! `postgres:` URL) is an error that creates nothing. URLs are shown only
//! through [`DbLocation::display`], with the password replaced by `***`.

use std::ffi::OsStr;
use std::io::Read;
use std::path::{Path, PathBuf};

/// Where a store lives: a SQLite file or a PostgreSQL database URL.
#[derive(Clone, PartialEq, Eq)]
pub enum DbLocation {
    /// A SQLite file (created on first launch).
    Sqlite(PathBuf),
    /// A `postgres://` URL, scheme in lower case (credentials inside: never print it, use `display`).
    Postgres(String),
    /// A URL this program cannot use: the reason, with the password already redacted.
    Invalid(String),
}

/// The store could not be located.
#[derive(Debug, thiserror::Error)]
pub enum LocationError {
    /// No `--db`, no `SWEEP_DB` and no campaign file.
    #[error(
        "no store given: name the campaign file (its store is <campaign>.db beside it), or give --db PATH|URL, or set SWEEP_DB"
    )]
    NoStore,
    /// The text is a URL of an unknown scheme, or a malformed PostgreSQL URL.
    #[error("{0}")]
    Invalid(String),
}

/// `(scheme, rest)` when `text` looks like a URL: a scheme of two or more
/// characters (a letter, then letters, digits, `+`, `-`, `.`), a colon, then a
/// slash (`postgres:/…`, `POSTGRES://…`); also any `postgres:` / `postgresql:` prefix.
fn url_scheme(text: &str) -> Option<(&str, &str)> {
    let (scheme, rest) = text.split_once(':')?;
    let mut chars = scheme.chars();
    let first_ok = chars.next().is_some_and(|c| c.is_ascii_alphabetic());
    let ok = first_ok && scheme.len() >= 2 && chars.all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c));
    let pg = scheme.eq_ignore_ascii_case("postgres") || scheme.eq_ignore_ascii_case("postgresql");
    (ok && (rest.starts_with('/') || pg)).then_some((scheme, rest))
}

impl DbLocation {
    /// A path, or (when the text looks like a URL, see the module documentation)
    /// a PostgreSQL URL or an [`DbLocation::Invalid`] one. Never touches the file system.
    pub fn parse(text: &OsStr) -> DbLocation {
        let Some(s) = text.to_str() else { return DbLocation::Sqlite(PathBuf::from(text)) };
        let t = s.trim();
        let Some((scheme, rest)) = url_scheme(t) else { return DbLocation::Sqlite(PathBuf::from(text)) };
        let lower = scheme.to_ascii_lowercase();
        match lower.as_str() {
            "postgres" | "postgresql" if rest.starts_with("//") && rest.len() > 2 => {
                DbLocation::Postgres(format!("{lower}:{rest}"))
            }
            "postgres" | "postgresql" => DbLocation::Invalid(format!(
                "`{}` is not a PostgreSQL URL: write postgres://USER:PASSWORD@HOST:PORT/DATABASE",
                redact_url(t)
            )),
            _ => DbLocation::Invalid(format!(
                "`{}` is a URL of scheme `{scheme}:`, which sweep cannot use: give a SQLite file path or a postgres:// URL",
                redact_url(t)
            )),
        }
    }

    /// Text safe to print: the path, the URL with its password replaced by `***`, or the reason it is invalid.
    pub fn display(&self) -> String {
        match self {
            DbLocation::Sqlite(p) => p.display().to_string(),
            DbLocation::Postgres(url) => redact_url(url),
            DbLocation::Invalid(why) => why.clone(),
        }
    }

    /// The SQLite file, if this is one.
    pub fn sqlite_path(&self) -> Option<&Path> {
        match self {
            DbLocation::Sqlite(p) => Some(p),
            _ => None,
        }
    }

    /// Whether this is a PostgreSQL URL.
    pub fn is_postgres(&self) -> bool {
        matches!(self, DbLocation::Postgres(_))
    }

    /// `Err` for an [`DbLocation::Invalid`] location.
    pub fn valid(self) -> Result<DbLocation, LocationError> {
        match self {
            DbLocation::Invalid(why) => Err(LocationError::Invalid(why)),
            d => Ok(d),
        }
    }
}

/// The default store of a campaign file: `<stem>.db` in the file's directory.
pub fn default_store_path(campaign_file: &Path) -> PathBuf {
    let stem = campaign_file.file_stem().map(|s| s.to_os_string()).unwrap_or_else(|| "sweep".into());
    let mut name = stem;
    name.push(".db");
    match campaign_file.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.join(name),
        _ => PathBuf::from(name),
    }
}

/// The store rule (module documentation): `flag`, else `env` (the value of
/// `SWEEP_DB`, empty = unset), else `<stem>.db` beside `campaign_file`.
pub fn resolve(
    flag: Option<&OsStr>,
    env: Option<&OsStr>,
    campaign_file: Option<&Path>,
) -> Result<DbLocation, LocationError> {
    if let Some(text) = flag.or(env.filter(|s| !s.is_empty())) {
        return DbLocation::parse(text).valid();
    }
    match campaign_file {
        Some(c) => Ok(DbLocation::Sqlite(default_store_path(c))),
        None => Err(LocationError::NoStore),
    }
}

impl std::fmt::Debug for DbLocation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "DbLocation({})", self.display())
    }
}

impl From<&Path> for DbLocation {
    fn from(p: &Path) -> Self {
        DbLocation::parse(p.as_os_str())
    }
}
impl From<&PathBuf> for DbLocation {
    fn from(p: &PathBuf) -> Self {
        DbLocation::parse(p.as_os_str())
    }
}
impl From<PathBuf> for DbLocation {
    fn from(p: PathBuf) -> Self {
        DbLocation::parse(p.as_os_str())
    }
}
impl From<&DbLocation> for DbLocation {
    fn from(d: &DbLocation) -> Self {
        d.clone()
    }
}

/// `postgres://user:secret@host/db` → `postgres://user:***@host/db` (also after
/// `scheme:/`, and the query string's `password=`).
pub fn redact_url(url: &str) -> String {
    let mut out = url.to_string();
    if let Some(colon) = out.find(':') {
        let rest_start = colon + 1 + out[colon + 1..].chars().take_while(|&c| c == '/').count();
        let auth_end = out[rest_start..].find(['/', '?']).map_or(out.len(), |i| rest_start + i);
        if let Some(at) = out[rest_start..auth_end].rfind('@') {
            let userinfo = &out[rest_start..rest_start + at];
            if let Some(c) = userinfo.find(':') {
                out.replace_range(rest_start + c + 1..rest_start + at, "***");
            }
        }
    }
    if let Some(q) = out.find('?') {
        let (head, query) = out.split_at(q + 1);
        let parts: Vec<String> = query
            .split('&')
            .map(|kv| if kv.to_ascii_lowercase().starts_with("password=") { "password=***".into() } else { kv.into() })
            .collect();
        out = format!("{head}{}", parts.join("&"));
    }
    out
}

/// Why a SQLite store file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum SqliteFileError {
    #[error("the store {0} is a directory: give a file path (e.g. {0}/sweep.db)")]
    Directory(PathBuf),
    #[error(
        "the store {path} is not a SQLite database (its first bytes are not `SQLite format 3`): nothing was changed"
    )]
    NotSqlite { path: PathBuf },
    #[error("cannot create the store {path}: the directory {dir} does not exist (create it first)")]
    NoDirectory { path: PathBuf, dir: PathBuf },
    #[error("no store at {0} (run `sweep launch` first, or give --db)")]
    NotFound(PathBuf),
    #[error("cannot read the store {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
}

/// Checks, without creating anything, that `path` can be a SQLite store: an
/// existing file must start with the SQLite header (an empty file is accepted:
/// SQLite initialises it); a missing one needs `create` and an existing directory.
pub fn check_sqlite_file(path: &Path, create: bool) -> Result<(), SqliteFileError> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => Err(SqliteFileError::Directory(path.to_path_buf())),
        Ok(m) => {
            if m.len() == 0 {
                return Ok(());
            }
            let io = |source| SqliteFileError::Io { path: path.to_path_buf(), source };
            let mut head = [0u8; 16];
            let mut f = std::fs::File::open(path).map_err(io)?;
            let n = f.read(&mut head).map_err(io)?;
            if &head[..n] != b"SQLite format 3\0" {
                return Err(SqliteFileError::NotSqlite { path: path.to_path_buf() });
            }
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            if !create {
                return Err(SqliteFileError::NotFound(path.to_path_buf()));
            }
            let dir = match path.parent() {
                Some(d) if !d.as_os_str().is_empty() => d,
                _ => Path::new("."),
            };
            if dir.is_dir() {
                Ok(())
            } else {
                Err(SqliteFileError::NoDirectory { path: path.to_path_buf(), dir: dir.to_path_buf() })
            }
        }
        Err(source) => Err(SqliteFileError::Io { path: path.to_path_buf(), source }),
    }
}

/// The path with symbolic links resolved (the file's directory when the file
/// does not exist yet), so that every name of one store shares one lock.
pub fn canonical_sqlite_path(path: &Path) -> PathBuf {
    if let Ok(p) = std::fs::canonicalize(path) {
        return p;
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    match (std::fs::canonicalize(dir), path.file_name()) {
        (Ok(d), Some(name)) => d.join(name),
        _ => path.to_path_buf(),
    }
}

/// This machine's host name.
pub fn hostname() -> String {
    let mut buf = [0u8; 256];
    // SAFETY: the buffer is valid for its length; gethostname NUL-terminates on success.
    let rc = unsafe { libc::gethostname(buf.as_mut_ptr().cast(), buf.len()) };
    if rc != 0 {
        return "unknown".into();
    }
    let end = buf.iter().position(|&b| b == 0).unwrap_or(buf.len());
    String::from_utf8_lossy(&buf[..end]).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> DbLocation {
        DbLocation::parse(OsStr::new(s))
    }

    #[test]
    fn url_schemes_are_case_insensitive_and_never_paths() {
        assert_eq!(parse("POSTGRES://u:pw@h/db"), DbLocation::Postgres("postgres://u:pw@h/db".into()));
        assert_eq!(parse("Postgres://u:pw@h/db"), DbLocation::Postgres("postgres://u:pw@h/db".into()));
        assert_eq!(parse(" postgresql://u:pw@h/db "), DbLocation::Postgres("postgresql://u:pw@h/db".into()));
        for bad in
            ["postgres:/u:pw@h/db", "Postgres:u:pw@h/db", "mysql://u:pw@h/db", "SQLITE:///tmp/x.db", "postgres://"]
        {
            let d = parse(bad);
            assert!(matches!(d, DbLocation::Invalid(_)), "{bad}: {d:?}");
            assert!(!d.display().contains("pw@"), "{bad}: password shown: {}", d.display());
        }
        assert_eq!(parse("runs/x.db"), DbLocation::Sqlite("runs/x.db".into()));
        assert_eq!(parse("a:b.db"), DbLocation::Sqlite("a:b.db".into()));
    }

    #[test]
    fn redaction_covers_single_slash_and_query_passwords() {
        assert_eq!(redact_url("postgres:/u:pw@h/db"), "postgres:/u:***@h/db");
        assert_eq!(redact_url("POSTGRES://u:pw@h/db?password=x"), "POSTGRES://u:***@h/db?password=***");
    }

    #[test]
    fn the_store_rule_is_flag_then_env_then_beside_the_campaign() {
        let c = Some(Path::new("campaigns/smoke.toml"));
        assert_eq!(resolve(None, None, c).unwrap(), DbLocation::Sqlite("campaigns/smoke.db".into()));
        assert_eq!(
            resolve(None, None, Some(Path::new("paper-small.toml"))).unwrap(),
            DbLocation::Sqlite("paper-small.db".into())
        );
        assert_eq!(resolve(None, Some(OsStr::new("e.db")), c).unwrap(), DbLocation::Sqlite("e.db".into()));
        assert_eq!(resolve(None, Some(OsStr::new("")), c).unwrap(), DbLocation::Sqlite("campaigns/smoke.db".into()));
        assert_eq!(
            resolve(Some(OsStr::new("f.db")), Some(OsStr::new("e.db")), c).unwrap(),
            DbLocation::Sqlite("f.db".into())
        );
        assert!(matches!(resolve(None, None, None), Err(LocationError::NoStore)));
        assert!(matches!(resolve(Some(OsStr::new("mysql://x/y")), None, c), Err(LocationError::Invalid(_))));
    }

    #[test]
    fn sqlite_file_check_creates_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let text = dir.path().join("notes.txt");
        std::fs::write(&text, "hello, not a database").unwrap();
        assert!(matches!(check_sqlite_file(&text, true), Err(SqliteFileError::NotSqlite { .. })));
        assert!(matches!(check_sqlite_file(dir.path(), true), Err(SqliteFileError::Directory(_))));
        let deep = dir.path().join("no/such/dir/x.db");
        assert!(matches!(check_sqlite_file(&deep, true), Err(SqliteFileError::NoDirectory { .. })));
        assert!(!dir.path().join("no").exists());
        assert!(matches!(check_sqlite_file(&dir.path().join("x.db"), false), Err(SqliteFileError::NotFound(_))));
        check_sqlite_file(&dir.path().join("x.db"), true).unwrap();
    }

    #[test]
    fn symlinked_stores_canonicalise_to_one_path() {
        let dir = tempfile::tempdir().unwrap();
        let real = dir.path().join("real.db");
        std::fs::write(&real, "").unwrap();
        let link = dir.path().join("link.db");
        std::os::unix::fs::symlink(&real, &link).unwrap();
        assert_eq!(canonical_sqlite_path(&link), canonical_sqlite_path(&real));
        let fresh = dir.path().join("fresh.db");
        assert_eq!(canonical_sqlite_path(&fresh), std::fs::canonicalize(dir.path()).unwrap().join("fresh.db"));
    }
}
