//! Write operations of the coordinator (the store's only writer). Each is one
//! `BEGIN IMMEDIATE` transaction, so the store is consistent after any crash.
//!
//! Point states: `pending` (never run or interrupted), `running` (a worker of
//! the live coordinator has it), `stale` (was `running` under a coordinator that
//! died; resumed like `pending`), `done` (a result row exists — any physics
//! outcome), `failed` (invalid parameters, or `max_attempts` crashes).

use super::{json_err, now_rfc3339, Backend, Store, StoreError};
use sqlx::Row;
use std::collections::HashMap;

/// A campaign as the store sees it (built by the pool from `campaign::Campaign`).
#[derive(Clone, Debug)]
pub struct CampaignSpec {
    pub name: String,
    pub path: String,
    pub version: u32,
    /// Axis names (keys of the points' coords), in display order.
    pub axes: Vec<String>,
    pub max_attempts: u32,
    pub workers: u32,
    pub points: Vec<PointSpec>,
}

/// One point of a [`CampaignSpec`].
#[derive(Clone, Debug)]
pub struct PointSpec {
    pub key: String,
    pub replica: u32,
    pub block: String,
    /// JSON object text, axis -> value.
    pub coords: String,
    /// Canonical JSON text of the full `sim_core::Params`.
    pub params: String,
    /// `Err(message)` if the parameters do not validate.
    pub invalid: Option<String>,
    /// The predecessor's key with `warm_start` (fixed at expansion), else `None`.
    pub warm_from: Option<String>,
}

/// What [`Store::sync_campaign`] changed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SyncReport {
    pub campaign_id: i64,
    /// Points inserted now.
    pub added: usize,
    /// Of those, invalid (inserted as `failed`).
    pub invalid: usize,
    /// Points already stored that are in the file.
    pub known: usize,
    /// Stored points no longer in the file (kept, marked `in_file = 0`).
    pub not_in_file: usize,
}

/// A point to hand to a worker.
#[derive(Clone, Debug)]
pub struct QueuedPoint {
    pub id: i64,
    pub key: String,
    pub coords: String,
    pub params: String,
    pub attempts: u32,
    pub failures: u32,
    /// The planned predecessor (`warm_start`), if any.
    pub warm_from: Option<String>,
}

/// A finished simulation to store.
#[derive(Clone, Debug)]
pub struct NewResult<'a> {
    pub point_id: i64,
    pub attempt_id: i64,
    /// Wall seconds of this attempt (earlier attempts are summed in the points row).
    pub attempt_seconds: f64,
    pub params: &'a sim_core::Params,
    pub result: &'a sim_core::RunResult,
    /// Wall seconds per step stage of the finishing attempt (kept in the result JSON
    /// as `"stages": [[name, seconds], …]`; empty: not recorded).
    pub stages: &'a [(String, f64)],
}

/// How an attempt ended (other than with a result).
#[derive(Clone, Debug)]
pub struct AttemptEnd {
    /// `invalid`, `interrupted`, `killed`, `signal`, `panic`, `exit_code`, `protocol`.
    pub class: String,
    pub detail: String,
    pub stderr_tail: String,
    pub seconds: f64,
    /// Next point state: `pending` or `failed`.
    pub next_state: &'static str,
    /// Whether this attempt counts against `max_attempts`.
    pub counts_as_failure: bool,
    pub last_error: Option<String>,
}

/// Progress of one running point, for [`Store::record_progress`].
#[derive(Clone, Debug)]
pub struct ProgressUpdate {
    pub point_id: i64,
    pub fraction: f64,
    pub phase: String,
    pub strain: f64,
    pub max_strain: f64,
}

pub(super) async fn next_id(tx: &mut sqlx::AnyConnection, table: &'static str) -> Result<i64, StoreError> {
    let sql = match table {
        "campaigns" => "SELECT COALESCE(MAX(id), 0) + 1 FROM campaigns",
        "points" => "SELECT COALESCE(MAX(id), 0) + 1 FROM points",
        "attempts" => "SELECT COALESCE(MAX(id), 0) + 1 FROM attempts",
        "slurm_jobs" => "SELECT COALESCE(MAX(id), 0) + 1 FROM slurm_jobs",
        _ => "SELECT COALESCE(MAX(id), 0) + 1 FROM results",
    };
    Ok(sqlx::query_scalar(sql).fetch_one(&mut *tx).await?)
}

impl Store {
    /// Inserts the campaign (or updates its metadata) and its new points; points
    /// already stored keep their state; stored points missing from the file are
    /// kept and marked `in_file = 0`.
    pub async fn sync_campaign(&self, spec: &CampaignSpec) -> Result<SyncReport, StoreError> {
        let now = now_rfc3339();
        let axes = serde_json::to_string(&spec.axes).map_err(json_err("axes"))?;
        let mut tx = self.begin_write().await?;
        let existing: Option<i64> = sqlx::query_scalar(self.sql("SELECT id FROM campaigns WHERE name = ?"))
            .bind(&spec.name)
            .fetch_optional(&mut *tx)
            .await?;
        let campaign_id = match existing {
            Some(id) => {
                sqlx::query(self.sql("UPDATE campaigns SET path = ?, version = ?, axes = ?, max_attempts = ?, workers = ?, updated_at = ? WHERE id = ?"))
                .bind(&spec.path)
                .bind(i64::from(spec.version))
                .bind(&axes)
                .bind(i64::from(spec.max_attempts))
                .bind(i64::from(spec.workers))
                .bind(&now)
                .bind(id)
                .execute(&mut *tx)
                .await?;
                id
            }
            None => {
                let id = next_id(&mut tx, "campaigns").await?;
                sqlx::query(self.sql("INSERT INTO campaigns (id, name, path, version, axes, max_attempts, workers, created_at, updated_at) \
                     VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)"))
                .bind(id)
                .bind(&spec.name)
                .bind(&spec.path)
                .bind(i64::from(spec.version))
                .bind(&axes)
                .bind(i64::from(spec.max_attempts))
                .bind(i64::from(spec.workers))
                .bind(&now)
                .bind(&now)
                .execute(&mut *tx)
                .await?;
                id
            }
        };
        let rows = sqlx::query(
            self.sql("SELECT id, point_key, in_file, file_order, warm_from FROM points WHERE campaign_id = ?"),
        )
        .bind(campaign_id)
        .fetch_all(&mut *tx)
        .await?;
        let mut stored: HashMap<String, (i64, bool, Option<i64>, Option<String>)> = HashMap::with_capacity(rows.len());
        for r in rows {
            stored.insert(r.try_get(1)?, (r.try_get(0)?, r.try_get::<i64, _>(2)? == 1, r.try_get(3)?, r.try_get(4)?));
        }
        let mut report = SyncReport { campaign_id, ..SyncReport::default() };
        let mut id = next_id(&mut tx, "points").await?;
        let mut seen = std::collections::HashSet::with_capacity(spec.points.len());
        for (order, p) in spec.points.iter().enumerate() {
            if !seen.insert(p.key.as_str()) {
                continue;
            }
            let order = order as i64;
            match stored.get(&p.key) {
                Some((pid, in_file, stored_order, warm_from)) => {
                    report.known += 1;
                    // The file decides the plan: its order and the predecessor (warm_start may be toggled).
                    if !in_file || *stored_order != Some(order) || *warm_from != p.warm_from {
                        sqlx::query(self.sql(
                            "UPDATE points SET in_file = 1, file_order = ?, warm_from = ?, updated_at = ? WHERE id = ?",
                        ))
                        .bind(order)
                        .bind(&p.warm_from)
                        .bind(&now)
                        .bind(*pid)
                        .execute(&mut *tx)
                        .await?;
                    }
                }
                None => {
                    report.added += 1;
                    let (state, err) = match &p.invalid {
                        Some(e) => {
                            report.invalid += 1;
                            ("failed", Some(format!("invalid parameters: {e}")))
                        }
                        None => ("pending", None),
                    };
                    sqlx::query(self.sql("INSERT INTO points (id, campaign_id, point_key, replica, block, coords, params, state, in_file, \
                         last_error, created_at, updated_at, file_order, warm_from) VALUES (?, ?, ?, ?, ?, ?, ?, ?, 1, ?, ?, ?, ?, ?)"))
                    .bind(id)
                    .bind(campaign_id)
                    .bind(&p.key)
                    .bind(i64::from(p.replica))
                    .bind(&p.block)
                    .bind(&p.coords)
                    .bind(&p.params)
                    .bind(state)
                    .bind(err)
                    .bind(&now)
                    .bind(&now)
                    .bind(order)
                    .bind(&p.warm_from)
                    .execute(&mut *tx)
                    .await?;
                    id += 1;
                }
            }
        }
        for (key, &(pid, in_file, _, _)) in &stored {
            if !seen.contains(key.as_str()) {
                report.not_in_file += 1;
                if in_file {
                    sqlx::query(self.sql("UPDATE points SET in_file = 0, updated_at = ? WHERE id = ?"))
                        .bind(&now)
                        .bind(pid)
                        .execute(&mut *tx)
                        .await?;
                }
            }
        }
        tx.commit().await?;
        Ok(report)
    }

    /// Marks every `running` point `stale` and closes its open attempts with class
    /// `stale`. Called by a coordinator that holds the store's lock, so any
    /// `running` point belongs to a coordinator that is gone. Returns the keys.
    pub async fn recover_stale(&self) -> Result<Vec<String>, StoreError> {
        let now = now_rfc3339();
        let mut tx = self.begin_write().await?;
        let keys: Vec<String> =
            sqlx::query_scalar(self.sql("SELECT point_key FROM points WHERE state = 'running' ORDER BY id"))
                .fetch_all(&mut *tx)
                .await?;
        sqlx::query(self.sql(
            "UPDATE attempts SET ended_at = ?, exit_class = 'stale', exit_detail = 'its coordinator was gone' \
             WHERE ended_at IS NULL",
        ))
        .bind(&now)
        .execute(&mut *tx)
        .await?;
        sqlx::query(self.sql("UPDATE points SET state = 'stale', worker_pid = NULL, fraction = NULL, lease_owner = NULL, updated_at = ?, \
             last_error = 'left running by a coordinator that is gone' WHERE state = 'running'"))
        .bind(&now)
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(keys)
    }

    /// Puts `failed` points of a campaign whose parameters are valid back to
    /// `pending` with their failure count reset (`launch --retry-failed`).
    pub async fn reset_failed(&self, campaign_id: i64) -> Result<u64, StoreError> {
        let mut tx = self.begin_write().await?;
        let n = sqlx::query(self.sql("UPDATE points SET state = 'pending', failures = 0, updated_at = ? WHERE campaign_id = ? AND state = 'failed' \
             AND in_file = 1 AND (last_error IS NULL OR last_error NOT LIKE 'invalid parameters:%')"))
        .bind(now_rfc3339())
        .bind(campaign_id)
        .execute(&mut *tx)
        .await?
        .rows_affected();
        tx.commit().await?;
        Ok(n)
    }

    /// The points of a campaign to run: `pending` or `stale`, in the file, in id order.
    pub async fn runnable(&self, campaign_id: i64) -> Result<Vec<QueuedPoint>, StoreError> {
        let rows = sqlx::query(self.sql(
            "SELECT id, point_key, coords, params, attempts, failures, warm_from FROM points \
             WHERE campaign_id = ? AND state IN ('pending', 'stale') AND in_file = 1 ORDER BY file_order, id",
        ))
        .bind(campaign_id)
        .fetch_all(self.pool())
        .await?;
        rows.into_iter()
            .map(|r| {
                Ok(QueuedPoint {
                    id: r.try_get(0)?,
                    key: r.try_get(1)?,
                    coords: r.try_get(2)?,
                    params: r.try_get(3)?,
                    attempts: r.try_get::<i64, _>(4)? as u32,
                    failures: r.try_get::<i64, _>(5)? as u32,
                    warm_from: r.try_get(6)?,
                })
            })
            .collect()
    }

    /// State and attempt count of every point of a campaign, by key (for `plan`).
    pub async fn point_states(&self, campaign: &str) -> Result<HashMap<String, (String, u32)>, StoreError> {
        let rows = sqlx::query(self.sql("SELECT p.point_key, p.state, p.attempts FROM points p JOIN campaigns c ON c.id = p.campaign_id WHERE c.name = ?"))
        .bind(campaign)
        .fetch_all(self.pool())
        .await?;
        let mut out = HashMap::with_capacity(rows.len());
        for r in rows {
            out.insert(r.try_get(0)?, (r.try_get(1)?, r.try_get::<i64, _>(2)? as u32));
        }
        Ok(out)
    }

    /// Records the start of a worker attempt and marks the point `running`
    /// under this process's lease. Returns the attempt id. (The coordinator
    /// uses [`Store::claim`], which also picks the point atomically.)
    pub async fn start_attempt(
        &self,
        point_id: i64,
        pid: Option<u32>,
        host: &str,
        restored: bool,
    ) -> Result<i64, StoreError> {
        let mut tx = self.begin_write().await?;
        let id = self.insert_attempt(&mut tx, point_id, pid, host, restored).await?;
        tx.commit().await?;
        Ok(id)
    }

    async fn insert_attempt(
        &self,
        tx: &mut sqlx::AnyConnection,
        point_id: i64,
        pid: Option<u32>,
        host: &str,
        restored: bool,
    ) -> Result<i64, StoreError> {
        let now = now_rfc3339();
        let id = next_id(tx, "attempts").await?;
        let number: i64 = sqlx::query_scalar(self.sql("SELECT attempts + 1 FROM points WHERE id = ?"))
            .bind(point_id)
            .fetch_one(&mut *tx)
            .await?;
        sqlx::query(self.sql(
            "INSERT INTO attempts (id, point_id, number, started_at, host, pid, coordinator_pid, restored, owner) \
             VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
        ))
        .bind(id)
        .bind(point_id)
        .bind(number)
        .bind(&now)
        .bind(host)
        .bind(pid.map(i64::from))
        .bind(i64::from(std::process::id()))
        .bind(i64::from(restored))
        .bind(self.owner())
        .execute(&mut *tx)
        .await?;
        sqlx::query(self.sql(
            "UPDATE points SET state = 'running', attempts = ?, worker_pid = ?, fraction = 0, phase = NULL, \
             strain = NULL, progress_at = ?, updated_at = ?, lease_owner = ?, lease_until = ? WHERE id = ?",
        ))
        .bind(number)
        .bind(pid.map(i64::from))
        .bind(&now)
        .bind(&now)
        .bind(self.owner())
        .bind(unix_now() + self.lease_seconds())
        .bind(point_id)
        .execute(&mut *tx)
        .await?;
        Ok(id)
    }

    /// Atomically picks the next runnable point of a campaign (`pending` or
    /// `stale`, in the file, first in the file's order), marks it `running` under this
    /// process's lease and opens its attempt; `None` when nothing is runnable.
    /// On PostgreSQL it first requeues the points of other holders whose lease
    /// ran out ([`Store::requeue_expired`]) and picks with `FOR UPDATE SKIP
    /// LOCKED`, so any number of claimers on any hosts never get the same point.
    pub async fn claim(&self, campaign_id: i64, host: &str) -> Result<Option<(QueuedPoint, i64)>, StoreError> {
        let mut tx = self.begin_write().await?;
        if self.backend() == Backend::Postgres {
            self.requeue_expired_in(&mut tx).await?;
        }
        // A warm point waits while its predecessor is in the file and unfinished.
        let sql = match self.backend() {
            Backend::Sqlite => {
                "SELECT p.id, p.point_key, p.coords, p.params, p.attempts, p.failures, p.warm_from FROM points p \
                 WHERE p.campaign_id = ? AND p.state IN ('pending', 'stale') AND p.in_file = 1 AND NOT EXISTS \
                 (SELECT 1 FROM points q WHERE q.campaign_id = p.campaign_id AND q.point_key = p.warm_from \
                 AND q.in_file = 1 AND q.state NOT IN ('done', 'failed')) ORDER BY p.file_order, p.id LIMIT 1"
            }
            Backend::Postgres => {
                "SELECT p.id, p.point_key, p.coords, p.params, p.attempts, p.failures, p.warm_from FROM points p \
                 WHERE p.campaign_id = ? AND p.state IN ('pending', 'stale') AND p.in_file = 1 AND NOT EXISTS \
                 (SELECT 1 FROM points q WHERE q.campaign_id = p.campaign_id AND q.point_key = p.warm_from \
                 AND q.in_file = 1 AND q.state NOT IN ('done', 'failed')) ORDER BY p.file_order, p.id LIMIT 1 \
                 FOR UPDATE OF p SKIP LOCKED"
            }
        };
        let Some(r) = sqlx::query(self.sql(sql)).bind(campaign_id).fetch_optional(&mut *tx).await? else {
            tx.commit().await?;
            return Ok(None);
        };
        let point = QueuedPoint {
            id: r.try_get(0)?,
            key: r.try_get(1)?,
            coords: r.try_get(2)?,
            params: r.try_get(3)?,
            attempts: r.try_get::<i64, _>(4)? as u32,
            failures: r.try_get::<i64, _>(5)? as u32,
            warm_from: r.try_get(6)?,
        };
        let attempt = self.insert_attempt(&mut tx, point.id, None, host, false).await?;
        tx.commit().await?;
        Ok(Some((point, attempt)))
    }

    /// Records the worker process of a claimed attempt and whether it resumes from a checkpoint.
    pub async fn attempt_started(
        &self,
        point_id: i64,
        attempt_id: i64,
        pid: Option<u32>,
        restored: bool,
    ) -> Result<(), StoreError> {
        let mut tx = self.begin_write().await?;
        sqlx::query(self.sql("UPDATE attempts SET pid = ?, restored = ? WHERE id = ?"))
            .bind(pid.map(i64::from))
            .bind(i64::from(restored))
            .bind(attempt_id)
            .execute(&mut *tx)
            .await?;
        sqlx::query(self.sql("UPDATE points SET worker_pid = ? WHERE id = ? AND lease_owner = ?"))
            .bind(pid.map(i64::from))
            .bind(point_id)
            .bind(self.owner())
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(())
    }

    /// Extends the leases of every point this process holds (the heartbeat).
    /// Returns how many it still holds.
    pub async fn renew_leases(&self) -> Result<u64, StoreError> {
        let mut tx = self.begin_write().await?;
        let n = sqlx::query(self.sql("UPDATE points SET lease_until = ? WHERE state = 'running' AND lease_owner = ?"))
            .bind(unix_now() + self.lease_seconds())
            .bind(self.owner())
            .execute(&mut *tx)
            .await?
            .rows_affected();
        tx.commit().await?;
        Ok(n)
    }

    /// Requeues (`stale`) the running points of *other* holders whose lease ran
    /// out, closing their open attempts with class `stale`. Returns the keys.
    pub async fn requeue_expired(&self) -> Result<Vec<String>, StoreError> {
        let mut tx = self.begin_write().await?;
        let keys = self.requeue_expired_in(&mut tx).await?;
        tx.commit().await?;
        Ok(keys)
    }

    async fn requeue_expired_in(&self, tx: &mut sqlx::AnyConnection) -> Result<Vec<String>, StoreError> {
        let now = unix_now();
        let keys: Vec<String> = sqlx::query_scalar(self.sql(
            "SELECT point_key FROM points WHERE state = 'running' AND lease_until < ? \
             AND (lease_owner IS NULL OR lease_owner <> ?) ORDER BY id",
        ))
        .bind(now)
        .bind(self.owner())
        .fetch_all(&mut *tx)
        .await?;
        if keys.is_empty() {
            return Ok(keys);
        }
        let stamp = now_rfc3339();
        sqlx::query(self.sql(
            "UPDATE attempts SET ended_at = ?, exit_class = 'stale', exit_detail = 'lease expired: its holder vanished' \
             WHERE ended_at IS NULL AND point_id IN (SELECT id FROM points WHERE state = 'running' AND lease_until < ? \
             AND (lease_owner IS NULL OR lease_owner <> ?))",
        ))
        .bind(&stamp)
        .bind(now)
        .bind(self.owner())
        .execute(&mut *tx)
        .await?;
        sqlx::query(self.sql(
            "UPDATE points SET state = 'stale', worker_pid = NULL, fraction = NULL, lease_owner = NULL, \
             lease_until = NULL, updated_at = ?, last_error = 'lease expired: its holder vanished' \
             WHERE state = 'running' AND lease_until < ? AND (lease_owner IS NULL OR lease_owner <> ?)",
        ))
        .bind(&stamp)
        .bind(now)
        .bind(self.owner())
        .execute(&mut *tx)
        .await?;
        Ok(keys)
    }

    /// The points whose key starts with `prefix` (hex digits), of one campaign or
    /// of all: (campaign, key, the campaign's checkpoint directory).
    pub async fn points_by_prefix(
        &self,
        prefix: &str,
        campaign: Option<&str>,
    ) -> Result<Vec<(String, String, Option<String>)>, StoreError> {
        let pattern = format!("{}%", prefix.chars().filter(char::is_ascii_hexdigit).collect::<String>());
        let rows = sqlx::query(self.sql(
            "SELECT c.name, p.point_key, c.checkpoint_dir FROM points p JOIN campaigns c ON c.id = p.campaign_id \
             WHERE p.point_key LIKE ?1 AND (CAST(?2 AS TEXT) IS NULL OR c.name = ?2) ORDER BY c.name, p.id",
        ))
        .bind(pattern)
        .bind(campaign)
        .fetch_all(self.pool())
        .await?;
        rows.iter().map(|r| Ok((r.try_get(0)?, r.try_get(1)?, r.try_get(2)?))).collect()
    }

    /// Mean wall seconds of the finished points of a campaign (None before the first).
    pub async fn mean_point_seconds(&self, campaign_id: i64) -> Result<Option<f64>, StoreError> {
        Ok(sqlx::query_scalar(self.sql("SELECT AVG(wall_seconds) FROM results WHERE campaign_id = ?"))
            .bind(campaign_id)
            .fetch_one(self.pool())
            .await?)
    }

    /// Wall seconds a point took over all its attempts (what its result records).
    pub async fn point_wall_seconds(&self, point_id: i64) -> Result<f64, StoreError> {
        Ok(sqlx::query_scalar(self.sql("SELECT wall_seconds FROM points WHERE id = ?"))
            .bind(point_id)
            .fetch_one(self.pool())
            .await?)
    }

    /// Counts the runnable points of a campaign (`pending` or `stale`, in the file).
    pub async fn count_runnable(&self, campaign_id: i64) -> Result<i64, StoreError> {
        Ok(sqlx::query_scalar(self.sql(
            "SELECT COUNT(*) FROM points WHERE campaign_id = ? AND state IN ('pending', 'stale') AND in_file = 1",
        ))
        .bind(campaign_id)
        .fetch_one(self.pool())
        .await?)
    }

    /// Records where a campaign's checkpoints live (every host must reach it).
    pub async fn set_checkpoint_dir(&self, campaign_id: i64, dir: &str) -> Result<(), StoreError> {
        let mut tx = self.begin_write().await?;
        sqlx::query(self.sql("UPDATE campaigns SET checkpoint_dir = ? WHERE id = ?"))
            .bind(dir)
            .bind(campaign_id)
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(())
    }

    /// The checkpoint directory recorded for a campaign, if any.
    pub async fn checkpoint_dir(&self, campaign_id: i64) -> Result<Option<String>, StoreError> {
        Ok(sqlx::query_scalar(self.sql("SELECT checkpoint_dir FROM campaigns WHERE id = ?"))
            .bind(campaign_id)
            .fetch_one(self.pool())
            .await?)
    }

    /// Corrects an attempt's `restored` flag from the worker's `hello` (the
    /// worker may have found its checkpoint unusable and started afresh).
    pub async fn set_attempt_restored(&self, attempt_id: i64, restored: bool) -> Result<(), StoreError> {
        let mut tx = self.begin_write().await?;
        sqlx::query(self.sql("UPDATE attempts SET restored = ? WHERE id = ?"))
            .bind(i64::from(restored))
            .bind(attempt_id)
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(())
    }

    /// Records why an attempt did not resume its checkpoint (the point restarted from scratch).
    pub async fn set_attempt_warning(&self, attempt_id: i64, warning: &str) -> Result<(), StoreError> {
        let mut tx = self.begin_write().await?;
        sqlx::query(self.sql("UPDATE attempts SET warning = ? WHERE id = ?"))
            .bind(warning)
            .bind(attempt_id)
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(())
    }

    /// The warnings of a campaign's attempts, oldest first: `(point key, warning)`.
    pub async fn attempt_warnings(&self, campaign: &str) -> Result<Vec<(String, String)>, StoreError> {
        let id = self.campaign_id(campaign).await?;
        let rows = sqlx::query(self.sql(
            "SELECT p.point_key, a.warning FROM attempts a JOIN points p ON p.id = a.point_id \
             WHERE p.campaign_id = ? AND a.warning IS NOT NULL ORDER BY a.id",
        ))
        .bind(id)
        .fetch_all(self.pool())
        .await?;
        rows.iter().map(|r| Ok((r.try_get(0)?, r.try_get(1)?))).collect()
    }

    /// Writes the progress of running points (one transaction for all).
    pub async fn record_progress(&self, updates: &[ProgressUpdate]) -> Result<(), StoreError> {
        if updates.is_empty() {
            return Ok(());
        }
        let now = now_rfc3339();
        let mut tx = self.begin_write().await?;
        for u in updates {
            sqlx::query(self.sql(
                "UPDATE points SET fraction = ?, phase = ?, strain = ?, max_strain = ?, progress_at = ? \
                 WHERE id = ? AND state = 'running'",
            ))
            .bind(u.fraction)
            .bind(&u.phase)
            .bind(u.strain)
            .bind(u.max_strain)
            .bind(&now)
            .bind(u.point_id)
            .bind(self.owner())
            .execute(&mut *tx)
            .await?;
        }
        tx.commit().await?;
        Ok(())
    }

    /// Stores a finished simulation: the result row, the point's state `done` and
    /// the attempt's end, in one transaction. A second result for the same point
    /// is ignored (UNIQUE on the point); returns whether a row was inserted.
    pub async fn finish_with_result(&self, r: &NewResult<'_>) -> Result<bool, StoreError> {
        let now = now_rfc3339();
        let params_json = serde_json::to_string(&serde_json::to_value(r.params).map_err(json_err("params"))?)
            .map_err(json_err("params"))?;
        let obs_json = serde_json::to_string(&r.result.observables).map_err(json_err("observables"))?;
        let mut result_value = serde_json::to_value(r.result).map_err(json_err("result"))?;
        let obs = |name: &str| r.result.observables.get(name).map(|e| (e.mean, e.sem));
        let (iv, iv_sem) = obs(sim_core::outcome::names::IV).unzip();
        let (phi, phi_sem) = obs(sim_core::outcome::names::PHI).unzip();
        let (eta_r, eta_r_sem) = obs(sim_core::outcome::names::ETA_R).unzip();
        let (mu, mu_sem) = obs(sim_core::outcome::names::MU).unzip();

        let mut tx = self.begin_write().await?;
        let row = sqlx::query(self.sql(
            "SELECT campaign_id, point_key, replica, wall_seconds, warm_source, warm_note FROM points WHERE id = ?",
        ))
        .bind(r.point_id)
        .fetch_one(&mut *tx)
        .await?;
        let campaign_id: i64 = row.try_get(0)?;
        let key: String = row.try_get(1)?;
        let replica: i64 = row.try_get(2)?;
        let wall: f64 = row.try_get::<f64, _>(3)? + r.attempt_seconds;
        let warm_from: Option<String> = row.try_get(4)?;
        let warm_note: Option<String> = row.try_get(5)?;
        // The result JSON carries the provenance too: `"warm_start": {"from": key | null, "note": …}`.
        if let serde_json::Value::Object(m) = &mut result_value {
            m.insert("warm_start".into(), serde_json::json!({ "from": warm_from, "note": warm_note }));
            if !r.stages.is_empty() {
                m.insert("stages".into(), serde_json::json!(r.stages));
            }
        }
        let result_json = serde_json::to_string(&result_value).map_err(json_err("result"))?;
        let id = next_id(&mut tx, "results").await?;
        let inserted = sqlx::query(self.sql("INSERT INTO results (id, campaign_id, point_id, point_key, replica, outcome, reason, strain, transient_strain, \
             steps, dt, samples, wall_seconds, git_revision, model_version, seed, params, observables, result_json, \
             iv_imposed, phi_imposed, mu_m, iv, iv_sem, phi, phi_sem, eta_r, eta_r_sem, mu, mu_sem, created_at, \
             warm_from, warm_note) \
             VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?) \
             ON CONFLICT DO NOTHING"))
        .bind(id)
        .bind(campaign_id)
        .bind(r.point_id)
        .bind(&key)
        .bind(replica)
        .bind(r.result.outcome.as_str())
        .bind(&r.result.reason)
        .bind(r.result.strain)
        .bind(r.result.transient_strain)
        .bind(r.result.steps as i64)
        .bind(r.result.dt)
        .bind(r.result.samples as i64)
        .bind(wall)
        .bind(crate::GIT_REVISION)
        .bind(&r.result.model_version)
        .bind(r.params.seed.to_string())
        .bind(params_json)
        .bind(obs_json)
        .bind(result_json)
        .bind(r.params.iv)
        .bind(r.params.phi)
        .bind(r.params.mu_m)
        .bind(iv)
        .bind(iv_sem)
        .bind(phi)
        .bind(phi_sem)
        .bind(eta_r)
        .bind(eta_r_sem)
        .bind(mu)
        .bind(mu_sem)
        .bind(&now)
        .bind(&warm_from)
        .bind(&warm_note)
        .execute(&mut *tx)
        .await?
        .rows_affected()
            == 1;
        sqlx::query(self.sql(
            "UPDATE points SET state = 'done', wall_seconds = ?, worker_pid = NULL, fraction = 1, phase = 'done', \
             strain = ?, progress_at = ?, updated_at = ?, last_error = NULL WHERE id = ?",
        ))
        .bind(wall)
        .bind(r.result.strain)
        .bind(&now)
        .bind(&now)
        .bind(r.point_id)
        .execute(&mut *tx)
        .await?;
        sqlx::query(self.sql("UPDATE attempts SET ended_at = ?, exit_class = 'ok', wall_seconds = ? WHERE id = ?"))
            .bind(&now)
            .bind(r.attempt_seconds)
            .bind(r.attempt_id)
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(inserted)
    }

    /// Records an attempt that ended without a result and moves the point to
    /// `end.next_state`. Returns the point's failure count after it.
    pub async fn end_attempt(&self, point_id: i64, attempt_id: i64, end: &AttemptEnd) -> Result<u32, StoreError> {
        let now = now_rfc3339();
        let mut tx = self.begin_write().await?;
        sqlx::query(self.sql("UPDATE attempts SET ended_at = ?, exit_class = ?, exit_detail = ?, stderr_tail = ?, wall_seconds = ? WHERE id = ?"))
        .bind(&now)
        .bind(&end.class)
        .bind(&end.detail)
        .bind(&end.stderr_tail)
        .bind(end.seconds)
        .bind(attempt_id)
        .execute(&mut *tx)
        .await?;
        sqlx::query(self.sql("UPDATE points SET state = ?, failures = failures + ?, wall_seconds = wall_seconds + ?, worker_pid = NULL, \
             last_error = COALESCE(?, last_error), updated_at = ? WHERE id = ?"))
        .bind(end.next_state)
        .bind(i64::from(end.counts_as_failure))
        .bind(end.seconds)
        .bind(&end.last_error)
        .bind(&now)
        .bind(point_id)
        .bind(self.owner())
        .execute(&mut *tx)
        .await?;
        let failures: i64 = sqlx::query_scalar(self.sql("SELECT failures FROM points WHERE id = ?"))
            .bind(point_id)
            .fetch_one(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(failures as u32)
    }
}

/// Seconds since the Unix epoch (lease times; the holders' clocks must agree
/// to well within the lease, as NTP gives on a cluster).
pub fn unix_now() -> f64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default().as_secs_f64()
}

/// Lease length of a claimed point unless the holder sets another
/// ([`Store::set_lease_seconds`]; the command line's `SWEEP_LEASE_SECONDS`).
/// Holders renew at a quarter of it.
pub const DEFAULT_LEASE_SECONDS: f64 = 120.0;
