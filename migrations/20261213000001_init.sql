-- Campaign store schema. Portable to PostgreSQL: ids are assigned by the
-- application (one writer: the coordinator), columns are BIGINT / DOUBLE
-- PRECISION / TEXT, timestamps are RFC 3339 UTC text, JSON is stored as TEXT.

-- One row per campaign name.
CREATE TABLE campaigns (
    id            BIGINT PRIMARY KEY,
    name          TEXT NOT NULL UNIQUE,
    path          TEXT NOT NULL,           -- campaign file of the last launch
    version       BIGINT NOT NULL,         -- campaign file's `version`
    axes          TEXT NOT NULL,           -- JSON array of the axis names (coords keys)
    max_attempts  BIGINT NOT NULL,
    workers       BIGINT NOT NULL,         -- -j of the last launch (for the ETA)
    created_at    TEXT NOT NULL,
    updated_at    TEXT NOT NULL
);

-- One row per point ever seen in a campaign (identity: the campaign's point key).
CREATE TABLE points (
    id            BIGINT PRIMARY KEY,
    campaign_id   BIGINT NOT NULL REFERENCES campaigns (id),
    point_key     TEXT NOT NULL,
    replica       BIGINT NOT NULL,
    block         TEXT NOT NULL,
    coords        TEXT NOT NULL,           -- JSON object axis -> value
    params        TEXT NOT NULL,           -- canonical JSON of sim_core::Params (seed included)
    state         TEXT NOT NULL,           -- pending | running | stale | done | failed
    in_file       BIGINT NOT NULL,         -- 1 if the point is in the campaign file of the last launch
    attempts      BIGINT NOT NULL DEFAULT 0,   -- worker attempts started
    failures      BIGINT NOT NULL DEFAULT 0,   -- attempts that crashed (count against max_attempts)
    wall_seconds  DOUBLE PRECISION NOT NULL DEFAULT 0,  -- summed over ended attempts
    fraction      DOUBLE PRECISION,        -- progress of the running attempt, [0, 1]
    phase         TEXT,
    strain        DOUBLE PRECISION,
    max_strain    DOUBLE PRECISION,
    progress_at   TEXT,
    worker_pid    BIGINT,
    last_error    TEXT,
    created_at    TEXT NOT NULL,
    updated_at    TEXT NOT NULL,
    UNIQUE (campaign_id, point_key)
);
CREATE INDEX points_campaign_state ON points (campaign_id, state);
CREATE INDEX points_state ON points (state);

-- One row per worker process started for a point.
CREATE TABLE attempts (
    id              BIGINT PRIMARY KEY,
    point_id        BIGINT NOT NULL REFERENCES points (id),
    number          BIGINT NOT NULL,       -- 1, 2, ... per point
    started_at      TEXT NOT NULL,
    ended_at        TEXT,                  -- NULL while running
    host            TEXT NOT NULL,
    pid             BIGINT,
    coordinator_pid BIGINT NOT NULL,
    restored        BIGINT NOT NULL,       -- 1 if the worker resumed from a checkpoint
    exit_class      TEXT,                  -- ok | invalid | interrupted | killed | signal | panic | exit_code | protocol | stale
    exit_detail     TEXT,
    stderr_tail     TEXT,                  -- last lines of the worker's stderr
    wall_seconds    DOUBLE PRECISION
);
CREATE INDEX attempts_point ON attempts (point_id);

-- One row per finished point (any physics outcome). Written in the same
-- transaction as the point's state change to `done`.
CREATE TABLE results (
    id               BIGINT PRIMARY KEY,
    campaign_id      BIGINT NOT NULL REFERENCES campaigns (id),
    point_id         BIGINT NOT NULL UNIQUE REFERENCES points (id),
    point_key        TEXT NOT NULL,
    replica          BIGINT NOT NULL,
    outcome          TEXT NOT NULL,        -- steady | not_steady | unstable
    reason           TEXT NOT NULL,
    strain           DOUBLE PRECISION NOT NULL,
    transient_strain DOUBLE PRECISION,
    steps            BIGINT NOT NULL,
    dt               DOUBLE PRECISION NOT NULL,
    samples          BIGINT NOT NULL,
    wall_seconds     DOUBLE PRECISION NOT NULL,
    git_revision     TEXT NOT NULL,
    model_version    TEXT NOT NULL,
    seed             TEXT NOT NULL,        -- u64 as decimal text (does not fit BIGINT)
    params           TEXT NOT NULL,        -- canonical JSON of sim_core::Params
    observables      TEXT NOT NULL,        -- JSON object name -> {mean, sem}
    result_json      TEXT NOT NULL,        -- full sim_core::RunResult as JSON
    iv_imposed       DOUBLE PRECISION,
    phi_imposed      DOUBLE PRECISION,
    mu_m             DOUBLE PRECISION NOT NULL,
    iv               DOUBLE PRECISION,     -- measured, with standard error
    iv_sem           DOUBLE PRECISION,
    phi              DOUBLE PRECISION,
    phi_sem          DOUBLE PRECISION,
    eta_r            DOUBLE PRECISION,
    eta_r_sem        DOUBLE PRECISION,
    mu               DOUBLE PRECISION,
    mu_sem           DOUBLE PRECISION,
    created_at       TEXT NOT NULL,
    UNIQUE (campaign_id, point_key)
);
CREATE INDEX results_campaign_outcome ON results (campaign_id, outcome);

-- Fits of the constitutive laws (written by `sweep fit`).
CREATE TABLE fits (
    id            BIGINT PRIMARY KEY,
    campaign      TEXT,                    -- NULL: all campaigns
    created_at    TEXT NOT NULL,
    git_revision  TEXT NOT NULL,
    model_version TEXT NOT NULL,
    name          TEXT NOT NULL,
    result_json   TEXT NOT NULL,
    row_keys      TEXT NOT NULL            -- JSON array of the point keys used
);
