//! Read-only aggregate queries for `sweep status`: everything is counted in SQL
//! (indexes on `points(campaign_id, state)`), so a store of 100 000 points
//! answers in well under a second.

use super::{json_err, Store, StoreError};
use serde::Serialize;
use sqlx::Row;
use std::collections::BTreeMap;

/// Counts and timings of one campaign.
#[derive(Clone, Debug, Serialize)]
pub struct CampaignSummary {
    #[serde(skip)]
    pub id: i64,
    pub name: String,
    pub path: String,
    pub version: u32,
    pub axes: Vec<String>,
    pub workers: u32,
    /// Points in the current file, by state.
    pub states: BTreeMap<String, i64>,
    /// Results of points in the current file, by outcome.
    pub outcomes: BTreeMap<String, i64>,
    /// Points in the store that are not in the current file.
    pub not_in_file: i64,
    /// Mean wall seconds of the finished points.
    pub mean_wall_seconds: Option<f64>,
    /// Estimated seconds to finish the pending / stale / running points with `workers` workers.
    pub eta_seconds: Option<f64>,
    /// Warm starts of the points in the current file.
    pub warm: WarmCounts,
}

/// Warm starts (`warm_start`) of a campaign's points in the current file.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct WarmCounts {
    /// Points with a predecessor fixed at expansion.
    pub planned: i64,
    /// Points that started from their predecessor's final state.
    pub warm: i64,
    /// Planned warm points that ran cold (the reason is in `sweep export`'s result JSON).
    pub ran_cold: i64,
}

/// The coordinates JSON of a point with its I_v (or φ) added from its
/// parameters JSON when a block fixes it instead of a grid axis (so every line
/// about a point of `paper-small` names its I_v).
pub fn with_driving(coords: &str, params: &str) -> String {
    let Ok(mut m) = serde_json::from_str::<serde_json::Map<String, serde_json::Value>>(coords) else {
        return coords.to_string();
    };
    if let Ok(p) = serde_json::from_str::<serde_json::Map<String, serde_json::Value>>(params) {
        for k in ["iv", "phi"] {
            if let Some(v) = p.get(k).filter(|v| !v.is_null()) {
                m.entry(k.to_string()).or_insert_with(|| v.clone());
            }
        }
    }
    serde_json::Value::Object(m).to_string()
}

/// The ETA of `sweep launch` and `sweep status` alike: the points left (running
/// ones included) times the mean wall seconds of the campaign's finished points
/// (all attempts of each), shared among the workers.
pub fn eta_seconds(points_left: u64, mean_point_seconds: f64, workers: u32) -> f64 {
    points_left as f64 * mean_point_seconds / f64::from(workers.max(1))
}

/// One cell of the status grid: points at (a, b), aggregated over the other axes.
#[derive(Clone, Debug, Serialize)]
pub struct GridCell {
    pub a: Option<f64>,
    pub b: Option<f64>,
    pub state: String,
    pub outcome: Option<String>,
    pub count: i64,
}

/// A running point with its last reported progress.
#[derive(Clone, Debug, Serialize)]
pub struct RunningPoint {
    pub key: String,
    pub coords: serde_json::Value,
    pub fraction: Option<f64>,
    pub phase: Option<String>,
    pub strain: Option<f64>,
    pub max_strain: Option<f64>,
    pub progress_at: Option<String>,
    pub worker_pid: Option<i64>,
    pub attempts: i64,
}

/// A failed point with its last error lines.
#[derive(Clone, Debug, Serialize)]
pub struct FailedPoint {
    pub key: String,
    pub coords: serde_json::Value,
    pub attempts: i64,
    pub last_error: Option<String>,
}

impl Store {
    /// Summaries of every campaign, or of the one named.
    pub async fn summaries(&self, campaign: Option<&str>) -> Result<Vec<CampaignSummary>, StoreError> {
        if let Some(name) = campaign {
            self.campaign_id(name).await?;
        }
        let rows = sqlx::query(self.sql("SELECT id, name, path, version, axes, workers FROM campaigns WHERE (CAST(?1 AS TEXT) IS NULL OR name = ?1) ORDER BY name"))
        .bind(campaign)
        .fetch_all(self.pool())
        .await?;
        let mut out = Vec::new();
        for r in rows {
            let id: i64 = r.try_get(0)?;
            let axes: String = r.try_get(4)?;
            let mut s = CampaignSummary {
                id,
                name: r.try_get(1)?,
                path: r.try_get(2)?,
                version: r.try_get::<i64, _>(3)? as u32,
                axes: serde_json::from_str(&axes).map_err(json_err("axes"))?,
                workers: r.try_get::<i64, _>(5)?.max(1) as u32,
                states: BTreeMap::new(),
                outcomes: BTreeMap::new(),
                not_in_file: 0,
                mean_wall_seconds: None,
                eta_seconds: None,
                warm: WarmCounts::default(),
            };
            let w = sqlx::query(self.sql(
                "SELECT COUNT(warm_from), COUNT(warm_source), \
                 COALESCE(SUM(CASE WHEN warm_from IS NOT NULL AND warm_note IS NOT NULL THEN 1 ELSE 0 END), 0) \
                 FROM points WHERE campaign_id = ? AND in_file = 1",
            ))
            .bind(id)
            .fetch_one(self.pool())
            .await?;
            s.warm = WarmCounts { planned: w.try_get(0)?, warm: w.try_get(1)?, ran_cold: w.try_get(2)? };
            for r in sqlx::query(
                self.sql("SELECT state, in_file, COUNT(*) FROM points WHERE campaign_id = ? GROUP BY state, in_file"),
            )
            .bind(id)
            .fetch_all(self.pool())
            .await?
            {
                let n: i64 = r.try_get(2)?;
                if r.try_get::<i64, _>(1)? == 1 {
                    *s.states.entry(r.try_get(0)?).or_insert(0) += n;
                } else {
                    s.not_in_file += n;
                }
            }
            for r in sqlx::query(self.sql(
                "SELECT r.outcome, COUNT(*) FROM results r JOIN points p ON p.id = r.point_id \
                 WHERE r.campaign_id = ? AND p.in_file = 1 GROUP BY r.outcome",
            ))
            .bind(id)
            .fetch_all(self.pool())
            .await?
            {
                s.outcomes.insert(r.try_get(0)?, r.try_get(1)?);
            }
            s.mean_wall_seconds =
                sqlx::query_scalar(self.sql("SELECT AVG(wall_seconds) FROM results WHERE campaign_id = ?"))
                    .bind(id)
                    .fetch_one(self.pool())
                    .await?;
            if let Some(mean) = s.mean_wall_seconds {
                let left: f64 = ["pending", "stale"].iter().map(|k| *s.states.get(*k).unwrap_or(&0) as f64).sum();
                let running: f64 = sqlx::query_scalar(self.sql("SELECT COALESCE(SUM(1.0 - COALESCE(fraction, 0.0)), 0.0) FROM points WHERE campaign_id = ? AND state = 'running'"))
                .bind(id)
                .fetch_one(self.pool())
                .await?;
                s.eta_seconds = Some(eta_seconds((left + running) as u64, mean, s.workers));
            }
            out.push(s);
        }
        Ok(out)
    }

    /// The grid of a campaign over two parameters (values read from each point's
    /// parameters JSON, so that a value fixed per block, such as the `iv` of
    /// `paper-small`'s blocks, counts like a grid axis), counted per (a, b,
    /// state, outcome) for the points in the current file.
    pub async fn grid(
        &self,
        campaign_id: i64,
        axis_a: &str,
        axis_b: Option<&str>,
    ) -> Result<Vec<GridCell>, StoreError> {
        // SQLite reads the coords JSON with json_extract and a path, PostgreSQL with ->> and a key.
        let (pa, pb, sql) = match self.backend() {
            super::Backend::Sqlite => (
                format!("$.\"{}\"", axis_a.replace('"', "")),
                axis_b.map(|b| format!("$.\"{}\"", b.replace('"', ""))),
                "SELECT json_extract(p.params, ?1) AS a, CASE WHEN ?2 IS NULL THEN NULL ELSE json_extract(p.params, ?2) END AS b, \
                 p.state, r.outcome, COUNT(*) FROM points p LEFT JOIN results r ON r.point_id = p.id \
                 WHERE p.campaign_id = ?3 AND p.in_file = 1 GROUP BY a, b, p.state, r.outcome",
            ),
            super::Backend::Postgres => (
                axis_a.to_string(),
                axis_b.map(str::to_string),
                "SELECT CAST(CAST(p.params AS JSON) ->> $1 AS DOUBLE PRECISION) AS a, \
                 CAST(CAST(p.params AS JSON) ->> CAST($2 AS TEXT) AS DOUBLE PRECISION) AS b, \
                 p.state, r.outcome, COUNT(*) FROM points p LEFT JOIN results r ON r.point_id = p.id \
                 WHERE p.campaign_id = $3 AND p.in_file = 1 GROUP BY 1, 2, p.state, r.outcome",
            ),
        };
        let rows =
            sqlx::query(sqlx::AssertSqlSafe(sql)).bind(pa).bind(pb).bind(campaign_id).fetch_all(self.pool()).await?;
        rows.into_iter()
            .map(|r| {
                Ok(GridCell {
                    a: r.try_get(0)?,
                    b: r.try_get(1)?,
                    state: r.try_get(2)?,
                    outcome: r.try_get(3)?,
                    count: r.try_get(4)?,
                })
            })
            .collect()
    }

    /// Running points of a campaign (at most `limit`).
    pub async fn running(&self, campaign_id: i64, limit: i64) -> Result<Vec<RunningPoint>, StoreError> {
        let rows = sqlx::query(self.sql("SELECT point_key, coords, fraction, phase, strain, max_strain, progress_at, worker_pid, attempts, params FROM points \
             WHERE campaign_id = ? AND state = 'running' ORDER BY id LIMIT ?"))
        .bind(campaign_id)
        .bind(limit)
        .fetch_all(self.pool())
        .await?;
        rows.into_iter()
            .map(|r| {
                let coords: String = r.try_get(1)?;
                let params: String = r.try_get(9)?;
                let coords = with_driving(&coords, &params);
                Ok(RunningPoint {
                    key: r.try_get(0)?,
                    coords: serde_json::from_str(&coords).map_err(json_err("coords"))?,
                    fraction: r.try_get(2)?,
                    phase: r.try_get(3)?,
                    strain: r.try_get(4)?,
                    max_strain: r.try_get(5)?,
                    progress_at: r.try_get(6)?,
                    worker_pid: r.try_get(7)?,
                    attempts: r.try_get(8)?,
                })
            })
            .collect()
    }

    /// Failed points of a campaign in the current file (at most `limit`).
    pub async fn failed(&self, campaign_id: i64, limit: i64) -> Result<Vec<FailedPoint>, StoreError> {
        let rows = sqlx::query(self.sql(
            "SELECT point_key, coords, attempts, last_error FROM points \
             WHERE campaign_id = ? AND state = 'failed' AND in_file = 1 ORDER BY id LIMIT ?",
        ))
        .bind(campaign_id)
        .bind(limit)
        .fetch_all(self.pool())
        .await?;
        rows.into_iter()
            .map(|r| {
                let coords: String = r.try_get(1)?;
                Ok(FailedPoint {
                    key: r.try_get(0)?,
                    coords: serde_json::from_str(&coords).map_err(json_err("coords"))?,
                    attempts: r.try_get(2)?,
                    last_error: r.try_get(3)?,
                })
            })
            .collect()
    }

    /// Attempts of a campaign that resumed from a checkpoint.
    pub async fn restored_attempts(&self, campaign_id: i64) -> Result<i64, StoreError> {
        Ok(sqlx::query_scalar(self.sql("SELECT COUNT(*) FROM attempts a JOIN points p ON p.id = a.point_id WHERE p.campaign_id = ? AND a.restored = 1"))
        .bind(campaign_id)
        .fetch_one(self.pool())
        .await?)
    }

    /// Exit classes of the attempts of a campaign, counted (for tests and `status --json`).
    pub async fn attempt_classes(&self, campaign_id: i64) -> Result<BTreeMap<String, i64>, StoreError> {
        let rows = sqlx::query(self.sql(
            "SELECT COALESCE(a.exit_class, 'running'), COUNT(*) FROM attempts a JOIN points p ON p.id = a.point_id \
             WHERE p.campaign_id = ? GROUP BY 1",
        ))
        .bind(campaign_id)
        .fetch_all(self.pool())
        .await?;
        let mut out = BTreeMap::new();
        for r in rows {
            out.insert(r.try_get(0)?, r.try_get(1)?);
        }
        Ok(out)
    }
}
