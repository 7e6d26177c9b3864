-- grainfrac sweep server schema, version 1. Results keep their scalars in columns (one row
-- per job, UNIQUE job_id) for aggregation, and the full summary and curve as the last columns.
-- Times are integer milliseconds since the Unix epoch (UTC). JSON is stored as TEXT.

CREATE TABLE sweeps (
    id            INTEGER PRIMARY KEY,
    name          TEXT    NOT NULL,
    base_scene    TEXT    NOT NULL,           -- the validated base scene, defaults filled in
    axes          TEXT    NOT NULL,           -- the submitted axes, as JSON
    realizations  INTEGER NOT NULL CHECK (realizations >= 1),
    seed          INTEGER NOT NULL,
    priority      INTEGER NOT NULL DEFAULT 0,
    points        INTEGER NOT NULL,
    jobs          INTEGER NOT NULL,
    cancelled_at  INTEGER,
    created_at    INTEGER NOT NULL,
    updated_at    INTEGER NOT NULL
);

CREATE TABLE points (
    id        INTEGER PRIMARY KEY,
    sweep_id  INTEGER NOT NULL REFERENCES sweeps(id) ON DELETE CASCADE,
    idx       INTEGER NOT NULL,                -- 0-based index within the sweep
    params    TEXT    NOT NULL,                -- {"axis path": value, ...}
    scene     TEXT    NOT NULL,                -- the point's scene; seed/realization set per job
    UNIQUE (sweep_id, idx)
);

CREATE TABLE jobs (
    id                INTEGER PRIMARY KEY,
    sweep_id          INTEGER NOT NULL REFERENCES sweeps(id) ON DELETE CASCADE,
    point_id          INTEGER NOT NULL REFERENCES points(id) ON DELETE CASCADE,
    realization       INTEGER NOT NULL,
    state             TEXT    NOT NULL DEFAULT 'queued'
                      CHECK (state IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
    priority          INTEGER NOT NULL DEFAULT 0,
    attempt           INTEGER NOT NULL DEFAULT 1 CHECK (attempt >= 1),
    max_attempts      INTEGER NOT NULL CHECK (max_attempts >= 1),
    lease_token       TEXT,
    lease_expires_at  INTEGER,
    not_before        INTEGER NOT NULL DEFAULT 0, -- retry backoff: not claimable before this
    progress          REAL,
    worker            TEXT,
    last_error        TEXT,
    created_at        INTEGER NOT NULL,
    started_at        INTEGER,
    finished_at       INTEGER,
    updated_at        INTEGER NOT NULL,
    CHECK (state <> 'running' OR (lease_token IS NOT NULL AND lease_expires_at IS NOT NULL)),
    UNIQUE (point_id, realization)
);

-- The claim scans queued jobs by priority, then age.
CREATE INDEX jobs_claim ON jobs (priority DESC, id) WHERE state = 'queued';
-- The reaper finds expired leases.
CREATE INDEX jobs_leases ON jobs (lease_expires_at) WHERE state = 'running';
-- Counts by state per sweep.
CREATE INDEX jobs_sweep_state ON jobs (sweep_id, state);

CREATE TABLE results (
    id                    INTEGER PRIMARY KEY,
    job_id                INTEGER NOT NULL UNIQUE REFERENCES jobs(id) ON DELETE CASCADE,
    sweep_id              INTEGER NOT NULL REFERENCES sweeps(id) ON DELETE CASCADE,
    point_id              INTEGER NOT NULL REFERENCES points(id) ON DELETE CASCADE,
    seed                  INTEGER NOT NULL,
    realization           INTEGER NOT NULL,
    attempt               INTEGER NOT NULL,
    worker                TEXT,
    peak_stress_mpa       REAL    NOT NULL,
    youngs_modulus_gpa    REAL    NOT NULL,
    poisson_ratio         REAL    NOT NULL,
    strain_at_peak        REAL    NOT NULL,
    crack_initiation_mpa  REAL,
    crack_damage_mpa      REAL,
    intraphase_mode_i     INTEGER NOT NULL,
    intraphase_mode_ii    INTEGER NOT NULL,
    intraphase_mixed      INTEGER NOT NULL,
    homophase_mode_i      INTEGER NOT NULL,
    homophase_mode_ii     INTEGER NOT NULL,
    homophase_mixed       INTEGER NOT NULL,
    interphase_mode_i     INTEGER NOT NULL,
    interphase_mode_ii    INTEGER NOT NULL,
    interphase_mixed      INTEGER NOT NULL,
    cracks_total          INTEGER NOT NULL,
    grains                INTEGER NOT NULL,
    triangles             INTEGER NOT NULL,
    cohesive_elements     INTEGER NOT NULL,
    steps                 INTEGER NOT NULL,
    wall_s                REAL    NOT NULL,
    element_steps_per_s   REAL    NOT NULL,
    energy_balance_error  REAL    NOT NULL,
    stopped_because       TEXT    NOT NULL,
    created_at            INTEGER NOT NULL,
    summary               TEXT    NOT NULL,   -- the full summary.json
    curve                 TEXT                -- curve.csv text
);

-- The export lists one sweep's results by job.
CREATE INDEX results_sweep ON results (sweep_id, job_id);
-- Recent result rate of a sweep (its ETA).
CREATE INDEX results_recent ON results (sweep_id, created_at);

-- Running per-point aggregates, maintained by SQL in each result's transaction, so statistics
-- read one row per point instead of every result: count, sums, sums of squares, extremes and
-- crack sums, plus every value as little-endian f64 bytes for order statistics and the Weibull fit.
CREATE TABLE point_stats (
    point_id            INTEGER PRIMARY KEY REFERENCES points(id) ON DELETE CASCADE,
    sweep_id            INTEGER NOT NULL REFERENCES sweeps(id) ON DELETE CASCADE,
    n                   INTEGER NOT NULL,
    peak_sum            REAL NOT NULL,
    peak_sum_sq         REAL NOT NULL,
    peak_min            REAL NOT NULL,
    peak_max            REAL NOT NULL,
    e_sum               REAL NOT NULL,
    e_sum_sq            REAL NOT NULL,
    e_min               REAL NOT NULL,
    e_max               REAL NOT NULL,
    nu_sum              REAL NOT NULL,
    nu_sum_sq           REAL NOT NULL,
    nu_min              REAL NOT NULL,
    nu_max              REAL NOT NULL,
    intraphase_mode_i   INTEGER NOT NULL,
    intraphase_mode_ii  INTEGER NOT NULL,
    intraphase_mixed    INTEGER NOT NULL,
    homophase_mode_i    INTEGER NOT NULL,
    homophase_mode_ii   INTEGER NOT NULL,
    homophase_mixed     INTEGER NOT NULL,
    interphase_mode_i   INTEGER NOT NULL,
    interphase_mode_ii  INTEGER NOT NULL,
    interphase_mixed    INTEGER NOT NULL,
    peak_values         BLOB NOT NULL,
    e_values            BLOB NOT NULL,
    nu_values           BLOB NOT NULL
);
CREATE INDEX point_stats_sweep ON point_stats (sweep_id);

CREATE TABLE workers (
    name        TEXT PRIMARY KEY,
    first_seen  INTEGER NOT NULL,
    last_seen   INTEGER NOT NULL,
    claims      INTEGER NOT NULL DEFAULT 0
);
