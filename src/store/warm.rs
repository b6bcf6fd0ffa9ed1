//! The store's side of warm starts (`warm_start` in a campaign file): the
//! state of a point's predecessor at the claim, the provenance of how the
//! point started, and the points that still wait for theirs.

use super::{Store, StoreError};
use sqlx::Row;

/// The state of a warm point's predecessor when the point is claimed.
#[derive(Clone, Debug, PartialEq)]
pub struct Predecessor {
    /// Point state (`done`, `failed`, …).
    pub state: String,
    /// Outcome of its result (`steady`, `not_steady`, `unstable`), when done.
    pub outcome: Option<String>,
}

impl Store {
    /// The state and result outcome of a point of a campaign by key (`None`: not in the store).
    pub async fn predecessor(&self, campaign_id: i64, key: &str) -> Result<Option<Predecessor>, StoreError> {
        let row = sqlx::query(self.sql(
            "SELECT p.state, r.outcome FROM points p LEFT JOIN results r ON r.point_id = p.id \
             WHERE p.campaign_id = ? AND p.point_key = ?",
        ))
        .bind(campaign_id)
        .bind(key)
        .fetch_optional(self.pool())
        .await?;
        Ok(match row {
            Some(r) => Some(Predecessor { state: r.try_get(0)?, outcome: r.try_get(1)? }),
            None => None,
        })
    }

    /// Records how a point actually started (its first attempt that did not
    /// resume a checkpoint): the predecessor whose final state it took
    /// (`None`: cold) and why a planned warm start ran cold.
    pub async fn set_warm_provenance(
        &self,
        point_id: i64,
        source: Option<&str>,
        note: Option<&str>,
    ) -> Result<(), StoreError> {
        let mut tx = self.begin_write().await?;
        sqlx::query(self.sql("UPDATE points SET warm_source = ?, warm_note = ? WHERE id = ?"))
            .bind(source)
            .bind(note)
            .bind(point_id)
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(())
    }

    /// Pending points of a campaign that wait for a predecessor still running
    /// (a claimer with nothing to claim keeps polling while there are any).
    pub async fn count_waiting(&self, campaign_id: i64) -> Result<i64, StoreError> {
        Ok(sqlx::query_scalar(self.sql(
            "SELECT COUNT(*) FROM points p WHERE p.campaign_id = ? AND p.state IN ('pending', 'stale') \
             AND p.in_file = 1 AND EXISTS (SELECT 1 FROM points q WHERE q.campaign_id = p.campaign_id \
             AND q.point_key = p.warm_from AND q.in_file = 1 AND q.state NOT IN ('done', 'failed'))",
        ))
        .bind(campaign_id)
        .fetch_one(self.pool())
        .await?)
    }
}
