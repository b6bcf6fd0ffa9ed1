//! The results store: one SQLite file (WAL mode), schema in `migrations/`
//! (embedded with `sqlx::migrate!` and applied on open).
//!
//! Interface fixed for the other modules (fit/report read through it):
//! - [`ResultRow`]: one stored result with its parameters and provenance;
//! - [`Store::open`], [`Store::results`], [`Store::save_fit`].
//!
//! The coordinator (`pool`) is the only writer: every write runs in a
//! `BEGIN IMMEDIATE` transaction, so concurrent readers (`sweep status`,
//! `sweep export`, fits) never make it fail. The write operations of the
//! coordinator are in [`ops`], the aggregate queries of `sweep status` in
//! [`query`].

pub mod ops;
pub mod query;

use serde::{Deserialize, Serialize};
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePool, SqlitePoolOptions, SqliteSynchronous};
use sqlx::Row;
use std::path::{Path, PathBuf};
use std::time::Duration;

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
}

/// Errors of the store.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// The database file could not be opened or created.
    #[error("cannot open the store {path}: {source}")]
    Open { path: PathBuf, source: sqlx::Error },
    /// `open_existing` on a path with no database.
    #[error("no store at {0} (run `sweep launch` first, or give --db)")]
    NotFound(PathBuf),
    /// Applying the embedded migrations failed.
    #[error("cannot apply the store's migrations: {0}")]
    Migrate(#[from] sqlx::migrate::MigrateError),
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

/// A handle on one store file. Cheap to clone (a connection pool).
#[derive(Clone, Debug)]
pub struct Store {
    pool: SqlitePool,
    path: PathBuf,
}

static MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("./migrations");

impl Store {
    /// Opens (creating it if missing) the store at `path`, in WAL mode, and
    /// applies the embedded migrations.
    pub async fn open(path: &Path) -> Result<Store, StoreError> {
        Self::open_with(path, true).await
    }

    /// Like [`Store::open`] but fails with [`StoreError::NotFound`] instead of
    /// creating a new file (for `status`, `export`, `plan`).
    pub async fn open_existing(path: &Path) -> Result<Store, StoreError> {
        if !path.exists() {
            return Err(StoreError::NotFound(path.to_path_buf()));
        }
        Self::open_with(path, false).await
    }

    async fn open_with(path: &Path, create: bool) -> Result<Store, StoreError> {
        let opts = SqliteConnectOptions::new()
            .filename(path)
            .create_if_missing(create)
            .journal_mode(SqliteJournalMode::Wal)
            // NORMAL in WAL mode: a commit survives a process crash; a power cut
            // may lose the last commits but never corrupts the file.
            .synchronous(SqliteSynchronous::Normal)
            .busy_timeout(Duration::from_secs(30))
            .foreign_keys(true);
        let pool = SqlitePoolOptions::new()
            .max_connections(4)
            .connect_with(opts)
            .await
            .map_err(|source| StoreError::Open { path: path.to_path_buf(), source })?;
        MIGRATOR.run(&pool).await?;
        Ok(Store { pool, path: path.to_path_buf() })
    }

    /// The database file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    pub(crate) fn pool(&self) -> &SqlitePool {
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
        let rows = sqlx::query(
            "SELECT c.name, r.point_key, r.replica, r.params, r.result_json, r.git_revision, r.wall_seconds, p.coords \
             FROM results r JOIN campaigns c ON c.id = r.campaign_id JOIN points p ON p.id = r.point_id \
             WHERE p.in_file = 1 AND (?1 IS NULL OR c.name = ?1) ORDER BY c.name, r.id",
        )
        .bind(campaign)
        .fetch_all(&self.pool)
        .await?;
        let mut out = Vec::with_capacity(rows.len());
        for row in rows {
            let params: String = row.try_get(3)?;
            let result: String = row.try_get(4)?;
            let replica: i64 = row.try_get(2)?;
            out.push((
                ResultRow {
                    campaign: row.try_get(0)?,
                    point_key: row.try_get(1)?,
                    replica: replica as u32,
                    params: serde_json::from_str(&params).map_err(json_err("params"))?,
                    result: serde_json::from_str(&result).map_err(json_err("result_json"))?,
                    git_revision: row.try_get(5)?,
                    wall_seconds: row.try_get(6)?,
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
        let mut tx = self.pool.begin_with("BEGIN IMMEDIATE").await?;
        let id: i64 = sqlx::query_scalar("SELECT COALESCE(MAX(id), 0) + 1 FROM fits").fetch_one(&mut *tx).await?;
        sqlx::query(
            "INSERT INTO fits (id, campaign, created_at, git_revision, model_version, name, result_json, row_keys) \
             VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
        )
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

    /// The id of a campaign by name.
    pub async fn campaign_id(&self, name: &str) -> Result<i64, StoreError> {
        sqlx::query_scalar("SELECT id FROM campaigns WHERE name = ?")
            .bind(name)
            .fetch_optional(&self.pool)
            .await?
            .ok_or_else(|| StoreError::UnknownCampaign(name.to_string()))
    }

    /// Folds the write-ahead log back into the database file (it otherwise grows
    /// under sustained writes while readers hold old snapshots).
    pub async fn checkpoint_wal(&self) -> Result<(), StoreError> {
        sqlx::query("PRAGMA wal_checkpoint(TRUNCATE)").execute(&self.pool).await?;
        Ok(())
    }

    /// Closes every connection (after a final WAL checkpoint).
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
