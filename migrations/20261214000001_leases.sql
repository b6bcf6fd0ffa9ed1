-- Many coordinators and agents on one store (PostgreSQL): a point claimed by a
-- process carries a lease that the process renews; a point whose lease ran
-- out (its process vanished) is requeued by the next claimer.
ALTER TABLE points ADD COLUMN lease_owner TEXT;              -- host:pid:start of the holder
ALTER TABLE points ADD COLUMN lease_until DOUBLE PRECISION;  -- Unix seconds (holder's clock)
ALTER TABLE attempts ADD COLUMN owner TEXT;                  -- lease holder that ran the attempt

-- Where the checkpoints of a campaign live (a directory every host can reach).
ALTER TABLE campaigns ADD COLUMN checkpoint_dir TEXT;

-- Slurm job arrays submitted for a campaign (`sweep launch --executor slurm`).
CREATE TABLE slurm_jobs (
    id            BIGINT PRIMARY KEY,
    campaign_id   BIGINT NOT NULL REFERENCES campaigns (id),
    job_id        TEXT NOT NULL,          -- Slurm's array job id
    tasks         BIGINT NOT NULL,        -- array size
    throttle      BIGINT NOT NULL,        -- the `%` of --array
    partition     TEXT,
    time_minutes  DOUBLE PRECISION,
    script        TEXT NOT NULL,          -- path of the batch script
    submitted_at  TEXT NOT NULL,
    cancelled_at  TEXT
);
CREATE INDEX slurm_jobs_campaign ON slurm_jobs (campaign_id);
