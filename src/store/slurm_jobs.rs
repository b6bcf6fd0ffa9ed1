//! The Slurm job arrays a campaign submitted (`slurm_jobs` table), which
//! `sweep status` follows and `sweep cancel` cancels.

use super::ops::next_id;
use super::{now_rfc3339, Store, StoreError};
use sqlx::Row;

impl Store {
    /// Records a submitted Slurm job array.
    #[allow(clippy::too_many_arguments)]
    pub async fn record_slurm_job(
        &self,
        campaign_id: i64,
        job_id: &str,
        tasks: u32,
        throttle: u32,
        partition: Option<&str>,
        time_minutes: Option<f64>,
        script: &str,
    ) -> Result<i64, StoreError> {
        let mut tx = self.begin_write().await?;
        let id = next_id(&mut tx, "slurm_jobs").await?;
        sqlx::query(self.sql(
            "INSERT INTO slurm_jobs (id, campaign_id, job_id, tasks, throttle, partition, time_minutes, script, submitted_at) \
             VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
        ))
        .bind(id)
        .bind(campaign_id)
        .bind(job_id)
        .bind(i64::from(tasks))
        .bind(i64::from(throttle))
        .bind(partition)
        .bind(time_minutes)
        .bind(script)
        .bind(now_rfc3339())
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(id)
    }

    /// The recorded, not cancelled Slurm arrays (row id, job id) of a campaign or of all.
    pub async fn active_slurm_jobs(&self, campaign: Option<&str>) -> Result<Vec<(i64, String)>, StoreError> {
        let rows = sqlx::query(self.sql(
            "SELECT s.id, s.job_id FROM slurm_jobs s JOIN campaigns c ON c.id = s.campaign_id \
             WHERE s.cancelled_at IS NULL AND (CAST(?1 AS TEXT) IS NULL OR c.name = ?1) ORDER BY s.id",
        ))
        .bind(campaign)
        .fetch_all(self.pool())
        .await?;
        rows.into_iter().map(|r| Ok((r.try_get(0)?, r.try_get(1)?))).collect()
    }

    /// Marks a recorded Slurm array cancelled.
    pub async fn mark_slurm_cancelled(&self, id: i64) -> Result<(), StoreError> {
        let mut tx = self.begin_write().await?;
        sqlx::query(self.sql("UPDATE slurm_jobs SET cancelled_at = ? WHERE id = ?"))
            .bind(now_rfc3339())
            .bind(id)
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(())
    }
}
