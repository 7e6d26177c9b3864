-- grainfrac sweep server schema, version 5: E and ν where measured, statistics at each crack
-- state, stop reasons per point.
--
-- 1. `results.youngs_modulus_gpa` and `poisson_ratio` become nullable: a Brazilian disc does not
--    measure them (summary.json gives null). SQLite cannot drop NOT NULL in place, so the table
--    is rebuilt with the same columns in the same order, its rows copied with their ids (the
--    `seq` cursor of the export) and its two indexes recreated. No other table, view or trigger
--    references `results`, so dropping the old table cascades nowhere.
-- 2. `point_stats` counts E and ν apart from the peak (`e_n`, `nu_n`, backfilled from the
--    results rows: every stored row had both until now); their extremes become nullable (null
--    until one is measured). The table is rebuilt for that, the two counts appended at the end.
--    The value lists of `point_values` hold E and ν only where measured, so those two lists
--    may be shorter than the peak list of the same chunk.
-- 3. `point_state_stats`: running sums per (point, crack state) of the statistics at crack
--    initiation, crack damage, the peak and the stop (docs/design.md §7), and
--    `point_stop_reasons`: realizations per (point, stop reason). Both are maintained in each
--    result's transaction and rebuilt by `rebuild_point_stats`. Summaries stored under
--    schema 4 predate `crack_states` (the server stores a summary re-serialised from its own
--    type, which had no such field then), so no existing result has a state to fold in: an
--    absent row is n = 0. The stop reasons are backfilled below.

CREATE TABLE results_new (
    id                    INTEGER PRIMARY KEY,
    job_id                INTEGER NOT NULL UNIQUE REFERENCES jobs(id) ON DELETE CASCADE,
    sweep_id              INTEGER NOT NULL REFERENCES sweeps(id) ON DELETE CASCADE,
    point_id              INTEGER NOT NULL REFERENCES points(id) ON DELETE CASCADE,
    seed                  INTEGER NOT NULL,
    realization           INTEGER NOT NULL,
    attempt               INTEGER NOT NULL,
    worker                TEXT,
    peak_stress_mpa       REAL    NOT NULL,
    youngs_modulus_gpa    REAL,               -- null where the test does not measure it
    poisson_ratio         REAL,               -- null where the test does not measure it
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
INSERT INTO results_new SELECT * FROM results;
DROP TABLE results;
ALTER TABLE results_new RENAME TO results;
CREATE INDEX results_sweep ON results (sweep_id, job_id);
CREATE INDEX results_recent ON results (sweep_id, created_at);

CREATE TABLE point_stats_new (
    point_id            INTEGER PRIMARY KEY REFERENCES points(id) ON DELETE CASCADE,
    sweep_id            INTEGER NOT NULL REFERENCES sweeps(id) ON DELETE CASCADE,
    n                   INTEGER NOT NULL,
    peak_sum            REAL NOT NULL,
    peak_sum_sq         REAL NOT NULL,
    peak_min            REAL NOT NULL,
    peak_max            REAL NOT NULL,
    e_sum               REAL NOT NULL,     -- over the e_n measured values
    e_sum_sq            REAL NOT NULL,
    e_min               REAL,              -- null while e_n = 0
    e_max               REAL,
    nu_sum              REAL NOT NULL,     -- over the nu_n measured values
    nu_sum_sq           REAL NOT NULL,
    nu_min              REAL,              -- null while nu_n = 0
    nu_max              REAL,
    intraphase_mode_i   INTEGER NOT NULL,
    intraphase_mode_ii  INTEGER NOT NULL,
    intraphase_mixed    INTEGER NOT NULL,
    homophase_mode_i    INTEGER NOT NULL,
    homophase_mode_ii   INTEGER NOT NULL,
    homophase_mixed     INTEGER NOT NULL,
    interphase_mode_i   INTEGER NOT NULL,
    interphase_mode_ii  INTEGER NOT NULL,
    interphase_mixed    INTEGER NOT NULL,
    e_n                 INTEGER NOT NULL,  -- results with a measured E
    nu_n                INTEGER NOT NULL   -- results with a measured ν
);
INSERT INTO point_stats_new
SELECT s.point_id, s.sweep_id, s.n, s.peak_sum, s.peak_sum_sq, s.peak_min, s.peak_max,
       s.e_sum, s.e_sum_sq, s.e_min, s.e_max, s.nu_sum, s.nu_sum_sq, s.nu_min, s.nu_max,
       s.intraphase_mode_i, s.intraphase_mode_ii, s.intraphase_mixed,
       s.homophase_mode_i, s.homophase_mode_ii, s.homophase_mixed,
       s.interphase_mode_i, s.interphase_mode_ii, s.interphase_mixed,
       (SELECT COUNT(r.youngs_modulus_gpa) FROM results r WHERE r.point_id = s.point_id),
       (SELECT COUNT(r.poisson_ratio) FROM results r WHERE r.point_id = s.point_id)
FROM point_stats s;
DROP TABLE point_stats;
ALTER TABLE point_stats_new RENAME TO point_stats;
CREATE INDEX point_stats_sweep ON point_stats (sweep_id);

-- Per (point, state): n realizations with the state; stress ratio (state stress / peak
-- stress, over ratio_n with a positive peak), broken joints and Kranz cracks (over n); kind
-- and mode fractions of the joints (over frac_n: the state has joints); Kranz type fractions
-- of the cracks (over kranz_n: the state has cracks). Each metric keeps its sum and sum of
-- squares; the fractions are per realization.
CREATE TABLE point_state_stats (
    point_id        INTEGER NOT NULL REFERENCES points(id) ON DELETE CASCADE,
    sweep_id        INTEGER NOT NULL REFERENCES sweeps(id) ON DELETE CASCADE,
    state           TEXT    NOT NULL
                    CHECK (state IN ('crack_initiation', 'crack_damage', 'peak', 'stop')),
    n               INTEGER NOT NULL,
    ratio_n         INTEGER NOT NULL,
    frac_n          INTEGER NOT NULL,
    kranz_n         INTEGER NOT NULL,
    ratio_sum REAL NOT NULL, ratio_sum_sq REAL NOT NULL,
    joints_sum REAL NOT NULL, joints_sum_sq REAL NOT NULL,
    cracks_sum REAL NOT NULL, cracks_sum_sq REAL NOT NULL,
    intraphase_sum REAL NOT NULL, intraphase_sum_sq REAL NOT NULL,
    homophase_sum REAL NOT NULL, homophase_sum_sq REAL NOT NULL,
    interphase_sum REAL NOT NULL, interphase_sum_sq REAL NOT NULL,
    mode_i_sum REAL NOT NULL, mode_i_sum_sq REAL NOT NULL,
    mode_ii_sum REAL NOT NULL, mode_ii_sum_sq REAL NOT NULL,
    mixed_sum REAL NOT NULL, mixed_sum_sq REAL NOT NULL,
    grain_boundary_sum REAL NOT NULL, grain_boundary_sum_sq REAL NOT NULL,
    intragranular_sum REAL NOT NULL, intragranular_sum_sq REAL NOT NULL,
    intergranular_sum REAL NOT NULL, intergranular_sum_sq REAL NOT NULL,
    transgranular_sum REAL NOT NULL, transgranular_sum_sq REAL NOT NULL,
    PRIMARY KEY (point_id, state)
);
CREATE INDEX point_state_stats_sweep ON point_state_stats (sweep_id);

CREATE TABLE point_stop_reasons (
    point_id  INTEGER NOT NULL REFERENCES points(id) ON DELETE CASCADE,
    sweep_id  INTEGER NOT NULL REFERENCES sweeps(id) ON DELETE CASCADE,
    reason    TEXT    NOT NULL,
    n         INTEGER NOT NULL,
    PRIMARY KEY (point_id, reason)
);
CREATE INDEX point_stop_reasons_sweep ON point_stop_reasons (sweep_id);
INSERT INTO point_stop_reasons (point_id, sweep_id, reason, n)
SELECT point_id, sweep_id, stopped_because, COUNT(*) FROM results
GROUP BY point_id, stopped_because;
