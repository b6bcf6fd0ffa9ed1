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
//!
//! A store path is a path, never a URL: a text that contains `://` (with blanks
//! in the scheme, inside quotes, after a byte-order mark) or `password=` (a libpq
//! keyword string such as `host=h password=p`) is refused, its password
//! redacted; a SQLite file must be a regular file with one name (no hard link)
//! and a name of UTF-8 without control characters and without a trailing `/`.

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

/// The text without surrounding blanks, leading byte-order marks and one pair
/// of surrounding quotes (`'…'` or `"…"`): how a pasted URL may arrive.
fn unwrap_text(s: &str) -> &str {
    let mut t = s.trim().trim_start_matches('\u{feff}').trim();
    for q in ['\'', '"'] {
        if t.len() >= 2 && t.starts_with(q) && t.ends_with(q) {
            t = t[1..t.len() - 1].trim();
        }
    }
    t
}

/// Whether the authority part of a URL (`after_slashes` follows `scheme://`)
/// holds an `@` after a `/`, `?` or `#`: a raw delimiter in the user name or
/// password, which URL parsers would take for the start of the path.
fn raw_delimiter_in_userinfo(after_slashes: &str) -> bool {
    match (after_slashes.rfind('@'), after_slashes.find(['/', '?', '#'])) {
        (Some(at), Some(delim)) => delim < at,
        _ => false,
    }
}

/// Whether `text` starts like a libpq keyword/value connection string
/// (`host=… dbname=…`): a first word `KEY=` with a libpq keyword as KEY.
fn is_libpq_keywords(text: &str) -> bool {
    const KEYS: [&str; 10] =
        ["host", "hostaddr", "port", "dbname", "user", "password", "passfile", "sslmode", "service", "options"];
    let first = text.split_whitespace().next().unwrap_or("");
    match first.split_once('=') {
        Some((k, _)) => KEYS.contains(&k.to_ascii_lowercase().as_str()) && text.split_whitespace().count() > 1,
        None => false,
    }
}

impl DbLocation {
    /// A path, or (when the text looks like a URL, see the module documentation)
    /// a PostgreSQL URL or an [`DbLocation::Invalid`] one. Blanks, a leading
    /// byte-order mark and one pair of surrounding quotes are ignored when
    /// deciding; a text with `://` or `password=` that is not a usable URL is
    /// invalid, never a path. Never touches the file system.
    pub fn parse(text: &OsStr) -> DbLocation {
        let Some(s) = text.to_str() else { return DbLocation::Sqlite(PathBuf::from(text)) };
        let t = unwrap_text(s);
        if let Some((scheme, rest)) = url_scheme(t) {
            let lower = scheme.to_ascii_lowercase();
            return match lower.as_str() {
                "postgres" | "postgresql" if rest.starts_with("//") && rest.len() > 2 => {
                    if raw_delimiter_in_userinfo(&rest[2..]) {
                        DbLocation::Invalid(format!(
                            "`{}`: the user name or password holds a raw `/`, `?` or `#`: percent-encode it \
                             (%2F, %3F, %23)",
                            redact_url(t)
                        ))
                    } else {
                        DbLocation::Postgres(format!("{lower}:{rest}"))
                    }
                }
                "postgres" | "postgresql" => DbLocation::Invalid(format!(
                    "`{}` is not a PostgreSQL URL: write postgres://USER:PASSWORD@HOST:PORT/DATABASE",
                    redact_url(t)
                )),
                _ => DbLocation::Invalid(format!(
                    "`{}` is a URL of scheme `{scheme}:`, which sweep cannot use: give a SQLite file path or a postgres:// URL",
                    redact_url(t)
                )),
            };
        }
        let lower = s.to_ascii_lowercase();
        if lower.contains("://") {
            return DbLocation::Invalid(format!(
                "`{}` looks like a URL (it holds `://`) but is not one sweep can read: write \
                 postgres://USER:PASSWORD@HOST:PORT/DATABASE without blanks or quotes, or give a SQLite file path",
                redact_url(s.trim())
            ));
        }
        if lower.contains("password=") || is_libpq_keywords(t) {
            return DbLocation::Invalid(format!(
                "`{}` looks like a libpq connection string, not a store path: write \
                 postgres://USER:PASSWORD@HOST:PORT/DATABASE",
                redact_url(s.trim())
            ));
        }
        DbLocation::Sqlite(PathBuf::from(text))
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

/// `postgres://user:secret@host/db` → `postgres://user:***@host/db`: after the
/// scheme's colon and slashes, everything between the first `:` and the last
/// `@` of the text (so a raw `/`, `?` or `@` in the password is covered too),
/// and everything after a `password=` (any letter case: a query parameter or a
/// libpq keyword string).
pub fn redact_url(url: &str) -> String {
    let mut out = url.to_string();
    if let Some(colon) = out.find(':') {
        let rest_start = colon + 1 + out[colon + 1..].chars().take_while(|&c| c == '/').count();
        if let Some(at) = out[rest_start..].rfind('@') {
            if let Some(c) = out[rest_start..rest_start + at].find(':') {
                out.replace_range(rest_start + c + 1..rest_start + at, "***");
            }
        }
    }
    if let Some(i) = out.to_ascii_lowercase().find("password=") {
        out.truncate(i + "password=".len());
        out.push_str("***");
    }
    out
}

/// Why a SQLite store file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum SqliteFileError {
    #[error("the store {0} is a directory: give a file path (e.g. {0}/sweep.db)")]
    Directory(PathBuf),
    #[error("the store {0} ends with `/`: a store is a file; give its name without the slash")]
    TrailingSlash(PathBuf),
    #[error("the store {0} does not name a file (its last part is empty, `.` or `..`)")]
    NotAFileName(PathBuf),
    #[error("the store path {0} is not UTF-8 or holds a control character: SQLite needs a plain UTF-8 file name")]
    BadName(PathBuf),
    #[error(
        "the store {0} is not a regular file (a device, a pipe or a socket): give the path of a SQLite file; \
         nothing was created"
    )]
    NotRegular(PathBuf),
    #[error(
        "the store {path} has {links} names (hard links): SQLite cannot keep one database consistent through \
         two names and the coordinator lock would not cover them; keep one name and remove the others \
         (`find / -xdev -samefile {path}` lists them)"
    )]
    HardLinked { path: PathBuf, links: u64 },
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

/// Checks the spelling of a store path: UTF-8 without control characters, no
/// trailing `/`, a last part that names a file.
fn check_store_name(path: &Path) -> Result<(), SqliteFileError> {
    let Some(text) = path.to_str() else { return Err(SqliteFileError::BadName(path.to_path_buf())) };
    if text.chars().any(char::is_control) {
        return Err(SqliteFileError::BadName(path.to_path_buf()));
    }
    if text.ends_with('/') {
        return Err(SqliteFileError::TrailingSlash(path.to_path_buf()));
    }
    match path.components().next_back() {
        Some(std::path::Component::Normal(_)) => Ok(()),
        _ => Err(SqliteFileError::NotAFileName(path.to_path_buf())),
    }
}

/// Checks, without creating anything, that `path` can be a SQLite store: a
/// plain name (see [`check_store_name`]); an existing file must be a regular
/// file with one name (a hard link is refused: each name would get its own
/// `-wal` and `-shm`, and writers through two names lose results) and start
/// with the SQLite header (an empty file is accepted: SQLite initialises it);
/// a missing one needs `create` and an existing directory.
pub fn check_sqlite_file(path: &Path, create: bool) -> Result<(), SqliteFileError> {
    use std::os::unix::fs::MetadataExt;
    check_store_name(path)?;
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => Err(SqliteFileError::Directory(path.to_path_buf())),
        Ok(m) if !m.is_file() => Err(SqliteFileError::NotRegular(path.to_path_buf())),
        Ok(m) if m.nlink() > 1 => Err(SqliteFileError::HardLinked { path: path.to_path_buf(), links: m.nlink() }),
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
/// does not exist yet), absolute: the one name SQLite, the coordinator lock
/// and the default checkpoint directory all use, so every symbolic name of one
/// store shares them.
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
        _ => std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf()),
    }
}

/// How a SQLite store is opened.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SqliteMode {
    /// Read only: no write, no journal-mode change, nothing created beside a foreign file.
    ReadOnly,
    /// Read and write an existing file.
    ReadWrite,
    /// Read and write, creating the file if it is missing.
    Create,
}

/// The `sqlite://` URL of sqlx's `Any` driver for the file `path` (which must
/// pass [`check_store_name`]): the canonical path with every byte other than
/// `A–Z a–z 0–9 - . _ ~ /` percent-encoded, so that sqlx's decoder gives back
/// exactly the path (a `%41` in a name stays `%41`; `:`, `[`, `?`, `#` …
/// cannot break the URL). The `Any` driver takes nothing but a URL; this
/// encoding is its inverse (tested against sqlx's own parser).
pub fn sqlite_url(path: &Path, mode: SqliteMode) -> String {
    let canonical = canonical_sqlite_path(path);
    let mut url = String::from("sqlite://");
    for &b in canonical.as_os_str().as_encoded_bytes() {
        if b.is_ascii_alphanumeric() || b"-._~/".contains(&b) {
            url.push(b as char);
        } else {
            url.push_str(&format!("%{b:02X}"));
        }
    }
    url.push_str(match mode {
        SqliteMode::ReadOnly => "?mode=ro",
        SqliteMode::ReadWrite => "?mode=rw",
        SqliteMode::Create => "?mode=rwc",
    });
    url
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
        assert_eq!(redact_url("postgres://u:ab/S3cret?x@h:1/db"), "postgres://u:***@h:1/db");
        assert_eq!(redact_url("host=h password='a b' user=u"), "host=h password=***");
    }

    #[test]
    fn quoted_spaced_and_keyword_spellings_are_refused_without_their_password() {
        for bad in [
            "postgres://u:ab/S3cretPw@127.0.0.1:1/db",
            "postgres://u:ab?S3cretPw@127.0.0.1:1/db",
            "'postgres://u:S3cretPw@127.0.0.1:1/db'",
            "\"postgres://u:S3cretPw@127.0.0.1:1/db\"",
            "\u{feff}postgres://u:S3cretPw@127.0.0.1:1/db",
            "postgres ://u:S3cretPw@127.0.0.1:1/db",
            "host=127.0.0.1 port=1 user=u password=S3cretPw dbname=db",
            "dir/password=S3cretPw.db",
        ] {
            let d = parse(bad);
            assert!(!matches!(d, DbLocation::Sqlite(_)), "{bad:?} taken for a path");
            assert!(!d.display().contains("S3cretPw"), "{bad:?}: password shown: {}", d.display());
        }
        assert!(matches!(parse("'postgres://u:pw@h/db'"), DbLocation::Postgres(_)));
        assert!(matches!(parse("host=h dbname=x"), DbLocation::Invalid(_)));
        assert_eq!(parse("runs/host=1.db"), DbLocation::Sqlite("runs/host=1.db".into()));
    }

    #[test]
    fn sqlite_urls_decode_to_the_exact_path() {
        use sqlx::ConnectOptions;
        let dir = tempfile::tempdir().unwrap();
        let base = canonical_sqlite_path(dir.path());
        for name in ["x%41.db", "run-12:30.db", "a[1]^b|c.db", "q?x#y.db", "sp ace&é.db", "%2e%2e.db", "file:z.db"] {
            let path = dir.path().join(name);
            check_store_name(&path).unwrap();
            let url = sqlite_url(&path, SqliteMode::Create);
            let any: sqlx::any::AnyConnectOptions = url.parse().unwrap();
            let opts = sqlx::sqlite::SqliteConnectOptions::from_url(&any.database_url).unwrap();
            assert_eq!(opts.get_filename(), base.join(name), "{name}: {url}");
        }
        for bad in ["x\u{1b}y.db", "new.db/", "d/..", ""] {
            assert!(check_store_name(Path::new(bad)).is_err(), "{bad:?}");
        }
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
