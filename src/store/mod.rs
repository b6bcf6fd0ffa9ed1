//! The results store: one SQLite file (WAL mode) or one PostgreSQL database,
//! selected by the location ([`DbLocation`]: a path, or a `postgres://` URL),
//! through sqlx's `Any` driver. The schema in `migrations/` is one portable set
//! (BIGINT / DOUBLE PRECISION / TEXT, application-assigned ids), embedded with
//! `sqlx::migrate!` and applied on open to either backend.
//!
//! Interface fixed for the other modules (fit/report read through it):
//! - [`ResultRow`]: one stored result with its parameters and provenance;
//! - [`Store::open`], [`Store::results`], [`Store::save_fit`].
//!
//! Writers. SQLite: one coordinator per store (the pool's flock) and every
//! write in a `BEGIN IMMEDIATE` transaction, so readers never make it fail.
//! PostgreSQL: any number of coordinators and agents on any hosts; every write
//! transaction first takes one transaction-scoped advisory lock
//! (`pg_advisory_xact_lock`), the equivalent of `BEGIN IMMEDIATE` (ids are
//! `MAX(id) + 1`, so writers must be serialised), and points are claimed with
//! `FOR UPDATE SKIP LOCKED` under a lease that the claimer renews
//! ([`ops`]: `claim`, `renew_leases`). The write operations are in [`ops`],
//! the aggregate queries of `sweep status` in [`query`]; [`warm`] and
//! [`slurm_jobs`] hold the writes and reads of warm starts and Slurm arrays.
//!
//! Credentials: a PostgreSQL URL comes from `--db` or `SWEEP_DB` only; it is
//! shown everywhere through [`DbLocation::display`] (password replaced by `***`).

pub mod location;
pub mod ops;
pub mod query;
pub mod slurm_jobs;
pub mod warm;

pub use location::{hostname, redact_url, DbLocation, LocationError, SqliteFileError, SqliteMode};

use serde::{Deserialize, Serialize};
use sqlx::any::AnyConnectOptions;
use sqlx::pool::PoolOptions;
type AnyPool = sqlx::Pool<sqlx::Any>;
use sqlx::{AssertSqlSafe, ConnectOptions, Connection, Executor, Row};
use std::borrow::Cow;
use std::path::PathBuf;
use std::time::Duration;

/// The backend behind a [`Store`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    Sqlite,
    Postgres,
}

/// The advisory-lock key that serialises PostgreSQL writers (`sweep` in ASCII).
const PG_WRITE_LOCK: i64 = 0x7377_6565_70;

/// One stored result of one point: what the fits read.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResultRow {
    /// Campaign name.
    pub campaign: String,
    /// The point's canonical key (hex hash of its parameters, replica and model version).
    pub point_key: String,
    /// Replica number of the point.
    pub replica: u32,
    /// Full parameters the simulation ran with (seed included).
    pub params: sim_core::Params,
    /// What the simulation reported (outcome, observables with standard errors).
    pub result: sim_core::RunResult,
    /// Git revision of the binary that produced it.
    pub git_revision: String,
    /// Wall-clock seconds the point took (all attempts).
    pub wall_seconds: f64,
    /// The key of the point whose final state this one started from
    /// (`warm_start`); `None` for a cold start.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warm_from: Option<String>,
    /// Wall seconds per step stage of the attempt that finished the point (empty
    /// for results stored before they were recorded); [`ResultRow::stage_shares`].
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub stages: Vec<(String, f64)>,
}

impl ResultRow {
    /// Each stage's share of the stages' total time (e.g. the `fluid` stage's
    /// cost share of a `pore_pressure` run), in the order they run.
    pub fn stage_shares(&self) -> Vec<(&str, f64)> {
        let total: f64 = self.stages.iter().map(|s| s.1).sum();
        self.stages.iter().map(|(n, t)| (n.as_str(), if total > 0.0 { t / total } else { 0.0 })).collect()
    }
}

/// Errors of the store.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// The database could not be opened or created (the location is shown redacted).
    #[error("cannot open the store {location}: {source}")]
    Open { location: String, source: sqlx::Error },
    /// `open_existing` on a path with no database.
    #[error("no store at {0} (run `sweep launch` first, or give --db)")]
    NotFound(PathBuf),
    /// The location is not a usable SQLite file (a directory, another kind of file, no such directory).
    #[error(transparent)]
    File(SqliteFileError),
    /// The location is a URL this program cannot use.
    #[error("{0}")]
    BadLocation(String),
    /// The file is a database of another program (or an empty one): nothing was changed.
    #[error(
        "{location} is not a sweep store (it has no sweep tables{detail}): nothing was changed; give the store of a \
         campaign (--db, or <campaign>.db beside the campaign file)"
    )]
    NotSweep { location: String, detail: String },
    /// A read-only command on a store of an older schema (which only a writer upgrades).
    #[error(
        "the store {location} has an older schema (migration {version} is missing): `sweep launch` upgrades it; \
         nothing was changed"
    )]
    OlderSchema { location: String, version: i64 },
    /// Applying the embedded migrations failed.
    #[error("cannot apply the store's migrations: {0}")]
    Migrate(#[from] sqlx::migrate::MigrateError),
    /// The store has a migration this binary does not know: it was opened by a newer `sweep`.
    #[error(
        "the store {location} was upgraded by a newer sweep (its schema has migration {version}, unknown to this \
         binary): use the newer binary (nothing was changed)"
    )]
    NewerSchema { location: String, version: i64 },
    /// A query failed.
    #[error("store query failed: {0}")]
    Db(#[from] sqlx::Error),
    /// A stored JSON column could not be decoded (or a value encoded).
    #[error("stored {what} is not valid JSON for its type: {source}")]
    Json { what: &'static str, source: serde_json::Error },
    /// No campaign of that name in the store.
    #[error("no campaign named `{0}` in the store")]
    UnknownCampaign(String),
}

pub(crate) fn json_err(what: &'static str) -> impl FnOnce(serde_json::Error) -> StoreError {
    move |source| StoreError::Json { what, source }
}

/// A handle on one store. Cheap to clone (a connection pool).
#[derive(Clone, Debug)]
pub struct Store {
    pool: AnyPool,
    location: DbLocation,
    backend: Backend,
    /// This process's identity as a lease holder: `host:pid:start-nanos`.
    owner: String,
    /// Length of the leases this holder takes and renews, in seconds.
    lease_seconds: f64,
}

static MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("./migrations");

fn migrate_err(e: sqlx::migrate::MigrateError, location: &DbLocation) -> StoreError {
    match e {
        sqlx::migrate::MigrateError::VersionMissing(version) => {
            StoreError::NewerSchema { location: location.display(), version }
        }
        e => StoreError::Migrate(e),
    }
}

/// Attempts of [`migrate_sqlite`] before its error is final.
const SQLITE_MIGRATE_TRIES: u32 = 10;

/// Applies the migrations to a SQLite store that another process may be
/// migrating at the same moment (`sweep status` beside the `launch` that
/// creates the file). Each process reads the applied versions, then applies the
/// rest one transaction each, so the slower one can fail on a table the other
/// has just created; its transaction is rolled back, and the next attempt reads
/// the versions again and skips what the other applied. A store of a newer
/// schema (`VersionMissing`) fails at once; any other error after
/// [`SQLITE_MIGRATE_TRIES`] attempts (≈ 2.7 s in all).
async fn migrate_sqlite(pool: &AnyPool) -> Result<(), sqlx::migrate::MigrateError> {
    let mut tries = 1;
    loop {
        match MIGRATOR.run(pool).await {
            Err(e) if tries < SQLITE_MIGRATE_TRIES && !matches!(e, sqlx::migrate::MigrateError::VersionMissing(_)) => {
                tokio::time::sleep(Duration::from_millis(50 * u64::from(tries))).await;
                tries += 1;
            }
            r => return r,
        }
    }
}

/// Seconds a first connection may take (a filtered port never answers).
const CONNECT_TIMEOUT: Duration = Duration::from_secs(10);

/// Opens one connection and reads the schema table: the real cause of a bad
/// store, within [`CONNECT_TIMEOUT`]. Returns the names of a SQLite file's
/// tables (read before anything is written: no pragma has run on this connection).
async fn probe(opts: &AnyConnectOptions, backend: Backend) -> Result<Vec<String>, sqlx::Error> {
    let check = async {
        let mut conn = opts.connect().await?;
        let tables = match backend {
            Backend::Sqlite => {
                sqlx::query_scalar("SELECT name FROM sqlite_master WHERE type = 'table'").fetch_all(&mut conn).await?
            }
            Backend::Postgres => {
                conn.execute("SELECT 1").await?;
                Vec::new()
            }
        };
        conn.close().await?;
        Ok(tables)
    };
    match tokio::time::timeout(CONNECT_TIMEOUT, check).await {
        Ok(r) => r,
        Err(_) => Err(sqlx::Error::Io(std::io::Error::new(
            std::io::ErrorKind::TimedOut,
            format!("no answer within {} s", CONNECT_TIMEOUT.as_secs()),
        ))),
    }
}

/// [`StoreError::NotSweep`] for a database with these tables.
fn not_sweep_store(location: &DbLocation, tables: &[String]) -> StoreError {
    let detail = if tables.is_empty() {
        ": it is empty".to_string()
    } else {
        let mut shown: Vec<String> = tables.iter().take(5).map(|t| crate::text::escape_controls(t)).collect();
        if tables.len() > 5 {
            shown.push("…".into());
        }
        format!("; its tables: {}", shown.join(", "))
    };
    StoreError::NotSweep { location: location.display(), detail }
}

/// Tables every sweep store has (besides sqlx's `_sqlx_migrations`).
const SWEEP_TABLES: [&str; 3] = ["campaigns", "points", "results"];

/// Checks, reading only, that the store is a sweep store of this binary's
/// schema: sqlx's migration table and sweep's tables exist, and the applied
/// migrations are exactly the embedded ones. The flag of an error says whether
/// it may be a store being created (empty, or with part of its migrations).
async fn check_schema(pool: &AnyPool, backend: Backend, location: &DbLocation) -> Result<(), (StoreError, bool)> {
    let db = |e: sqlx::Error| (StoreError::Db(e), false);
    let tables: Vec<String> = match backend {
        Backend::Sqlite => sqlx::query_scalar("SELECT name FROM sqlite_master WHERE type = 'table'")
            .fetch_all(pool)
            .await
            .map_err(db)?,
        Backend::Postgres => sqlx::query_scalar(
            "SELECT table_name::TEXT FROM information_schema.tables WHERE table_schema = current_schema()",
        )
        .fetch_all(pool)
        .await
        .map_err(db)?,
    };
    let has_migrations = tables.iter().any(|t| t == "_sqlx_migrations");
    if !has_migrations || SWEEP_TABLES.iter().any(|t| !tables.iter().any(|x| x == t)) {
        return Err((not_sweep_store(location, &tables), tables.is_empty() || has_migrations));
    }
    let applied: Vec<i64> =
        sqlx::query_scalar("SELECT version FROM _sqlx_migrations WHERE success").fetch_all(pool).await.map_err(db)?;
    if let Some(&v) = applied.iter().find(|v| !MIGRATOR.iter().any(|m| m.version == **v)) {
        return Err((StoreError::NewerSchema { location: location.display(), version: v }, false));
    }
    if let Some(m) = MIGRATOR.iter().find(|m| !applied.contains(&m.version)) {
        return Err((StoreError::OlderSchema { location: location.display(), version: m.version }, true));
    }
    Ok(())
}

/// Rewrites `?` / `?N` placeholders as PostgreSQL's `$N` (outside string literals).
fn to_dollar_placeholders(sql: &str) -> String {
    let mut out = String::with_capacity(sql.len() + 8);
    let mut n = 0;
    let mut in_str = false;
    let mut chars = sql.chars().peekable();
    while let Some(c) = chars.next() {
        if c == '\'' {
            in_str = !in_str;
            out.push(c);
        } else if c == '?' && !in_str {
            let mut digits = String::new();
            while let Some(d) = chars.peek().copied().filter(char::is_ascii_digit) {
                digits.push(d);
                chars.next();
            }
            if digits.is_empty() {
                n += 1;
                out.push_str(&format!("${n}"));
            } else {
                out.push('$');
                out.push_str(&digits);
            }
        } else {
            out.push(c);
        }
    }
    out
}

impl Store {
    /// Opens (creating a SQLite file if missing) the store and applies the
    /// embedded migrations. SQLite runs in WAL mode. For `launch`.
    pub async fn open(db: impl Into<DbLocation>) -> Result<Store, StoreError> {
        Self::open_with(db.into(), SqliteMode::Create).await
    }

    /// Opens an existing store for writing (`agent`, `cancel`, `fit`'s record of
    /// its fits): fails with [`StoreError::NotFound`] instead of creating a SQLite
    /// file, and with [`StoreError::NotSweep`] for a database of another program
    /// (checked before anything is written: such a file is never migrated); a sweep store
    /// of an older schema is upgraded.
    pub async fn open_existing(db: impl Into<DbLocation>) -> Result<Store, StoreError> {
        Self::open_with(db.into(), SqliteMode::ReadWrite).await
    }

    /// Opens an existing store read-only (`status`, `export`, `plan`, `fit`, `show`):
    /// no migration, no write, no journal-mode change, so a SQLite file of another
    /// program is left as it was (no tables added, no `-wal` or `-shm` beside it:
    /// SQLite reads a rollback-journal database without them) and is reported as
    /// [`StoreError::NotSweep`]; a store of another schema version is an error.
    pub async fn open_read_only(db: impl Into<DbLocation>) -> Result<Store, StoreError> {
        Self::open_with(db.into(), SqliteMode::ReadOnly).await
    }

    /// Checks the location without creating anything: a URL of a known scheme,
    /// or a SQLite file that exists and starts with the SQLite header (or, with
    /// `create`, is missing in an existing directory). `launch` calls it before
    /// taking the coordinator lock.
    pub fn check_location(db: &DbLocation, create: bool) -> Result<(), StoreError> {
        match db {
            DbLocation::Invalid(why) => Err(StoreError::BadLocation(why.clone())),
            DbLocation::Postgres(_) => Ok(()),
            DbLocation::Sqlite(p) => location::check_sqlite_file(p, create).map_err(|e| match e {
                SqliteFileError::NotFound(p) => StoreError::NotFound(p),
                e => StoreError::File(e),
            }),
        }
    }

    async fn open_with(location: DbLocation, mode: SqliteMode) -> Result<Store, StoreError> {
        sqlx::any::install_default_drivers();
        Self::check_location(&location, mode == SqliteMode::Create)?;
        let open_err = |source| StoreError::Open { location: location.display(), source };
        let (opts, backend) = match &location {
            DbLocation::Sqlite(path) => {
                let url = location::sqlite_url(path, mode);
                (url.parse::<AnyConnectOptions>().map_err(open_err)?, Backend::Sqlite)
            }
            DbLocation::Postgres(url) => (url.parse::<AnyConnectOptions>().map_err(open_err)?, Backend::Postgres),
            DbLocation::Invalid(why) => return Err(StoreError::BadLocation(why.clone())),
        };
        // One connection first, so that a file that is not a database, a corrupted
        // one or a server that refuses connections fails at once with its own
        // message (the pool would retry until its acquire timeout and report only that).
        let tables = probe(&opts, backend).await.map_err(open_err)?;
        if backend == Backend::Sqlite && mode != SqliteMode::ReadOnly {
            // A writer never migrates a database of another program (nor, unless it
            // creates the store, an empty file).
            let fresh = tables.is_empty() && mode == SqliteMode::Create;
            if !fresh && !tables.iter().any(|t| t == "_sqlx_migrations") {
                return Err(not_sweep_store(&location, &tables));
            }
        }
        let read_only = mode == SqliteMode::ReadOnly;
        let pool = PoolOptions::<sqlx::Any>::new()
            .max_connections(4)
            .acquire_timeout(Duration::from_secs(60))
            .after_connect(move |conn, _meta| {
                Box::pin(async move {
                    if backend == Backend::Sqlite {
                        // NORMAL in WAL mode: a commit survives a process crash; a power cut
                        // may lose the last commits but never corrupts the file. A reader
                        // changes nothing (the journal mode is written in the file's header).
                        let pragmas: &[&str] = if read_only {
                            &["PRAGMA busy_timeout = 30000"]
                        } else {
                            &[
                                "PRAGMA journal_mode = WAL",
                                "PRAGMA synchronous = NORMAL",
                                "PRAGMA busy_timeout = 30000",
                                "PRAGMA foreign_keys = ON",
                            ]
                        };
                        for pragma in pragmas {
                            conn.execute(*pragma).await?;
                        }
                    }
                    Ok(())
                })
            })
            .connect_with(opts)
            .await
            .map_err(open_err)?;
        if read_only {
            // A store that a launch is creating at this moment has an empty schema or only part
            // of its migrations for a few hundred milliseconds: look again before concluding.
            let mut tries = 1;
            loop {
                match check_schema(&pool, backend, &location).await {
                    Err((_, true)) if tries < SQLITE_MIGRATE_TRIES => {
                        tokio::time::sleep(Duration::from_millis(50 * u64::from(tries))).await;
                        tries += 1;
                    }
                    r => break r.map_err(|(e, _)| e)?,
                }
            }
        } else if backend == Backend::Postgres {
            // Two processes migrating a fresh database at once would race on the
            // migrations table: serialise them on the writers' advisory lock.
            let mut conn = pool.acquire().await?;
            sqlx::query("SELECT pg_advisory_lock($1)").bind(PG_WRITE_LOCK).execute(&mut *conn).await?;
            let r = MIGRATOR.run(&mut *conn).await;
            sqlx::query("SELECT pg_advisory_unlock($1)").bind(PG_WRITE_LOCK).execute(&mut *conn).await?;
            r.map_err(|e| migrate_err(e, &location))?;
        } else {
            migrate_sqlite(&pool).await.map_err(|e| migrate_err(e, &location))?;
        }
        let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default().as_nanos();
        let owner = format!("{}:{}:{nanos}", hostname(), std::process::id());
        Ok(Store { pool, location, backend, owner, lease_seconds: ops::DEFAULT_LEASE_SECONDS })
    }

    /// The statement text for this backend (placeholders rewritten for PostgreSQL).
    pub(crate) fn sql(&self, sql: &'static str) -> AssertSqlSafe<Cow<'static, str>> {
        match self.backend {
            Backend::Sqlite => AssertSqlSafe(Cow::Borrowed(sql)),
            Backend::Postgres => AssertSqlSafe(Cow::Owned(to_dollar_placeholders(sql))),
        }
    }

    /// Starts a write transaction: `BEGIN IMMEDIATE` on SQLite; `BEGIN` plus the
    /// writers' advisory lock on PostgreSQL (released at commit or rollback).
    pub(crate) async fn begin_write(&self) -> Result<sqlx::Transaction<'static, sqlx::Any>, StoreError> {
        match self.backend {
            Backend::Sqlite => Ok(self.pool.begin_with("BEGIN IMMEDIATE").await?),
            Backend::Postgres => {
                let mut tx = self.pool.begin().await?;
                sqlx::query("SELECT pg_advisory_xact_lock($1)").bind(PG_WRITE_LOCK).execute(&mut *tx).await?;
                Ok(tx)
            }
        }
    }

    /// Where the store is.
    pub fn location(&self) -> &DbLocation {
        &self.location
    }

    /// The backend.
    pub fn backend(&self) -> Backend {
        self.backend
    }

    /// This process's lease-holder identity.
    pub fn owner(&self) -> &str {
        &self.owner
    }

    /// Length of the leases this holder takes ([`Store::claim`]) and renews, in seconds
    /// ([`ops::DEFAULT_LEASE_SECONDS`] unless set).
    pub fn lease_seconds(&self) -> f64 {
        self.lease_seconds
    }

    /// Sets the lease length, in (0, 1e9] seconds (anything else keeps the current one).
    pub fn set_lease_seconds(&mut self, seconds: f64) {
        if seconds.is_finite() && seconds > 0.0 && seconds <= 1e9 {
            self.lease_seconds = seconds;
        }
    }

    pub(crate) fn pool(&self) -> &AnyPool {
        &self.pool
    }

    /// Every stored result of the points in their campaign's current file
    /// (points removed from the file are left out), of one campaign or of all,
    /// ordered by campaign and insertion.
    pub async fn results(&self, campaign: Option<&str>) -> Result<Vec<ResultRow>, StoreError> {
        Ok(self.results_with_coords(campaign).await?.into_iter().map(|(r, _)| r).collect())
    }

    /// [`Store::results`] with each point's campaign coordinates (JSON object text).
    pub async fn results_with_coords(&self, campaign: Option<&str>) -> Result<Vec<(ResultRow, String)>, StoreError> {
        if let Some(name) = campaign {
            self.campaign_id(name).await?;
        }
        let rows = sqlx::query(self.sql(
            "SELECT c.name, r.point_key, r.replica, r.params, r.result_json, r.git_revision, r.wall_seconds, p.coords, \
             r.warm_from \
             FROM results r JOIN campaigns c ON c.id = r.campaign_id JOIN points p ON p.id = r.point_id \
             WHERE p.in_file = 1 AND (CAST(?1 AS TEXT) IS NULL OR c.name = ?1) ORDER BY c.name, r.id",
        ))
        .bind(campaign)
        .fetch_all(&self.pool)
        .await?;
        let mut out = Vec::with_capacity(rows.len());
        for row in rows {
            let params: String = row.try_get(3)?;
            let result: String = row.try_get(4)?;
            let replica: i64 = row.try_get(2)?;
            let value: serde_json::Value = serde_json::from_str(&result).map_err(json_err("result_json"))?;
            let stages = value.get("stages").and_then(|s| serde_json::from_value(s.clone()).ok()).unwrap_or_default();
            out.push((
                ResultRow {
                    campaign: row.try_get(0)?,
                    point_key: row.try_get(1)?,
                    replica: replica as u32,
                    params: serde_json::from_str(&params).map_err(json_err("params"))?,
                    result: serde_json::from_value(value).map_err(json_err("result_json"))?,
                    git_revision: row.try_get(5)?,
                    wall_seconds: row.try_get(6)?,
                    warm_from: row.try_get(8)?,
                    stages,
                },
                row.try_get(7)?,
            ));
        }
        Ok(out)
    }

    /// Records a fit: its name, its result (JSON text) and the point keys it used.
    /// Returns the fit's id.
    pub async fn save_fit(
        &self,
        campaign: Option<&str>,
        name: &str,
        result_json: &str,
        row_keys: &[String],
    ) -> Result<i64, StoreError> {
        let keys = serde_json::to_string(row_keys).map_err(json_err("row_keys"))?;
        let mut tx = self.begin_write().await?;
        let id: i64 = sqlx::query_scalar("SELECT COALESCE(MAX(id), 0) + 1 FROM fits").fetch_one(&mut *tx).await?;
        sqlx::query(self.sql(
            "INSERT INTO fits (id, campaign, created_at, git_revision, model_version, name, result_json, row_keys) \
             VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
        ))
        .bind(id)
        .bind(campaign)
        .bind(now_rfc3339())
        .bind(crate::GIT_REVISION)
        .bind(sim_core::MODEL_VERSION)
        .bind(name)
        .bind(result_json)
        .bind(keys)
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(id)
    }

    /// The id and `max_attempts` of a campaign by name.
    pub async fn campaign_attempts(&self, name: &str) -> Result<(i64, u32), StoreError> {
        let row = sqlx::query(self.sql("SELECT id, max_attempts FROM campaigns WHERE name = ?"))
            .bind(name)
            .fetch_optional(&self.pool)
            .await?
            .ok_or_else(|| StoreError::UnknownCampaign(name.to_string()))?;
        Ok((row.try_get(0)?, row.try_get::<i64, _>(1)?.max(1) as u32))
    }

    /// The id of a campaign by name.
    pub async fn campaign_id(&self, name: &str) -> Result<i64, StoreError> {
        sqlx::query_scalar(self.sql("SELECT id FROM campaigns WHERE name = ?"))
            .bind(name)
            .fetch_optional(&self.pool)
            .await?
            .ok_or_else(|| StoreError::UnknownCampaign(name.to_string()))
    }

    /// Folds the write-ahead log back into the database file (it otherwise grows
    /// under sustained writes while readers hold old snapshots).
    pub async fn checkpoint_wal(&self) -> Result<(), StoreError> {
        if self.backend == Backend::Sqlite {
            sqlx::query("PRAGMA wal_checkpoint(TRUNCATE)").execute(&self.pool).await?;
        }
        Ok(())
    }

    /// Closes every connection (after a final WAL checkpoint on SQLite).
    pub async fn close(self) {
        let _ = self.checkpoint_wal().await;
        self.pool.close().await;
    }
}

/// Current UTC time as RFC 3339 text with millisecond precision (`2026-12-13T20:31:00.123Z`).
pub fn now_rfc3339() -> String {
    let d = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
    rfc3339(d.as_secs() as i64, d.subsec_millis())
}

fn rfc3339(secs: i64, millis: u32) -> String {
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let days = secs.div_euclid(86_400);
    let rem = secs.rem_euclid(86_400);
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}.{millis:03}Z", rem / 3600, rem % 3600 / 60, rem % 60)
}

#[cfg(test)]
mod tests;
