//! Storing a result: the fenced UPDATE that marks the job succeeded, the results row, the
//! point's running aggregates (`point_stats`) and value lists (`point_values`), and the specimen
//! picture, each one small named statement run by the caller inside one transaction. Beside
//! them, [`rebuild_point_stats`] recomputes the aggregates from the results rows, and must agree
//! with what the incremental statements keep.

use std::collections::HashMap;

use grainfrac_core::summary::{CrackState, CrackStates, Summary};
use sqlx::SqliteConnection;

use super::Refusal;

/// What a result post did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Completed {
    /// Stored; the job's sweep.
    Stored(i64),
    /// This same lease had already stored its result (a retried post): nothing new.
    Repeat,
    /// The summary's (seed, realization) are not the job's, which are given; nothing was
    /// changed.
    WrongJob(u64, u64),
}

/// Store the result of a valid lease and mark the job succeeded: [`complete_with_specimen`]
/// without a picture.
pub async fn complete(
    conn: &mut SqliteConnection,
    job: i64,
    token: &str,
    summary: &Summary,
    summary_json: &str,
    curve: Option<&str>,
    now: i64,
) -> Result<Result<Completed, Refusal>, sqlx::Error> {
    complete_with_specimen(conn, job, token, summary, summary_json, curve, None, now).await
}

/// The fenced UPDATE that marks a job succeeded, the first statement of a stored result; its
/// job's sweep. It matches only a valid lease of this job whose summary is this job's (seed,
/// realization); when it matches nothing, nothing else is written.
///
/// ?1 job, ?2 now, ?3 lease token, ?4 realization, ?5 seed.
const MARK_SUCCEEDED: &str = "
UPDATE jobs SET state = 'succeeded', progress = 1, finished_at = ?2, updated_at = ?2,
     lease_expires_at = NULL
 WHERE id = ?1 AND state = 'running' AND lease_token = ?3 AND lease_expires_at > ?2
       AND realization = ?4
       AND (SELECT seed FROM sweeps WHERE sweeps.id = jobs.sweep_id) = ?5
 RETURNING sweep_id";

/// The results row, from the job row [`MARK_SUCCEEDED`] just marked (its sweep, point,
/// attempt and worker) and the summary. `results.job_id` is UNIQUE: a job stores at most one.
///
/// ?1 job, ?2 now, ?3 seed, ?4 realization, ?5–?28 the summary's scalars in column order
/// (the nine crack counts kind-major, as [`crack_counts`] gives them), ?29 the summary JSON,
/// ?30 the curve.
const INSERT_RESULT: &str = "
INSERT INTO results (job_id, sweep_id, point_id, seed, realization, attempt, worker,
     peak_stress_mpa, youngs_modulus_gpa, poisson_ratio, strain_at_peak,
     crack_initiation_mpa, crack_damage_mpa,
     intraphase_mode_i, intraphase_mode_ii, intraphase_mixed,
     homophase_mode_i, homophase_mode_ii, homophase_mixed,
     interphase_mode_i, interphase_mode_ii, interphase_mixed, cracks_total,
     grains, triangles, cohesive_elements, steps, wall_s, element_steps_per_s,
     energy_balance_error, stopped_because, created_at, summary, curve)
 SELECT id, sweep_id, point_id, ?3, ?4, attempt, worker, ?5, ?6, ?7, ?8, ?9, ?10,
     ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18, ?19, ?20, ?21, ?22, ?23, ?24, ?25, ?26, ?27, ?28,
     ?2, ?29, ?30
 FROM jobs WHERE id = ?1";

/// Fold the results row of job ?1 into its point's running aggregates (one UPSERT); the
/// point, its sweep and the point's count n after it. E and ν count only where measured
/// (`e_n`, `nu_n`): a null adds 0 to the sums and leaves the extremes (null until the first
/// measured value: `MIN(COALESCE(a, b), COALESCE(b, a))` is the smaller of the two present).
const ADD_TO_POINT_STATS: &str = "
INSERT INTO point_stats (point_id, sweep_id, n,
     peak_sum, peak_sum_sq, peak_min, peak_max, e_sum, e_sum_sq, e_min, e_max,
     nu_sum, nu_sum_sq, nu_min, nu_max,
     intraphase_mode_i, intraphase_mode_ii, intraphase_mixed,
     homophase_mode_i, homophase_mode_ii, homophase_mixed,
     interphase_mode_i, interphase_mode_ii, interphase_mixed, e_n, nu_n)
 SELECT point_id, sweep_id, 1,
     peak_stress_mpa, peak_stress_mpa * peak_stress_mpa, peak_stress_mpa, peak_stress_mpa,
     COALESCE(youngs_modulus_gpa, 0), COALESCE(youngs_modulus_gpa * youngs_modulus_gpa, 0),
     youngs_modulus_gpa, youngs_modulus_gpa,
     COALESCE(poisson_ratio, 0), COALESCE(poisson_ratio * poisson_ratio, 0),
     poisson_ratio, poisson_ratio,
     intraphase_mode_i, intraphase_mode_ii, intraphase_mixed,
     homophase_mode_i, homophase_mode_ii, homophase_mixed,
     interphase_mode_i, interphase_mode_ii, interphase_mixed,
     youngs_modulus_gpa IS NOT NULL, poisson_ratio IS NOT NULL
 FROM results WHERE job_id = ?1
 ON CONFLICT (point_id) DO UPDATE SET
     n = n + 1,
     peak_sum = peak_sum + excluded.peak_sum,
     peak_sum_sq = peak_sum_sq + excluded.peak_sum_sq,
     peak_min = MIN(peak_min, excluded.peak_min),
     peak_max = MAX(peak_max, excluded.peak_max),
     e_sum = e_sum + excluded.e_sum,
     e_sum_sq = e_sum_sq + excluded.e_sum_sq,
     e_min = MIN(COALESCE(e_min, excluded.e_min), COALESCE(excluded.e_min, e_min)),
     e_max = MAX(COALESCE(e_max, excluded.e_max), COALESCE(excluded.e_max, e_max)),
     nu_sum = nu_sum + excluded.nu_sum,
     nu_sum_sq = nu_sum_sq + excluded.nu_sum_sq,
     nu_min = MIN(COALESCE(nu_min, excluded.nu_min), COALESCE(excluded.nu_min, nu_min)),
     nu_max = MAX(COALESCE(nu_max, excluded.nu_max), COALESCE(excluded.nu_max, nu_max)),
     intraphase_mode_i = intraphase_mode_i + excluded.intraphase_mode_i,
     intraphase_mode_ii = intraphase_mode_ii + excluded.intraphase_mode_ii,
     intraphase_mixed = intraphase_mixed + excluded.intraphase_mixed,
     homophase_mode_i = homophase_mode_i + excluded.homophase_mode_i,
     homophase_mode_ii = homophase_mode_ii + excluded.homophase_mode_ii,
     homophase_mixed = homophase_mixed + excluded.homophase_mixed,
     interphase_mode_i = interphase_mode_i + excluded.interphase_mode_i,
     interphase_mode_ii = interphase_mode_ii + excluded.interphase_mode_ii,
     interphase_mixed = interphase_mixed + excluded.interphase_mixed,
     e_n = e_n + excluded.e_n,
     nu_n = nu_n + excluded.nu_n
 RETURNING point_id, sweep_id, n";

/// Values per chunk of a point's value lists (`point_values`, migration 0003): a stored result
/// rewrites at most 3 × 8 KB, and a sweep of up to 1,024 realizations per point reads one row
/// per point (smaller chunks made the 1,000,000-result statistics read 2.4× slower).
pub const VALUES_PER_CHUNK: usize = 1024;

/// Append a result's peak stress, E and ν (?4–?6, little-endian f64 bytes; E and ν empty
/// where not measured, so those two lists hold only measured values and may be shorter than
/// the peak list) to chunk ?3 of point ?1 (sweep ?2): the point's last chunk,
/// (n − 1) / [`VALUES_PER_CHUNK`] of its count n just updated, so a new row every
/// [`VALUES_PER_CHUNK`] results. `||` joins the bytes as text and the CAST keeps them a BLOB.
const ADD_TO_POINT_VALUES: &str = "
INSERT INTO point_values (point_id, sweep_id, chunk, peak, e, nu)
 VALUES (?1, ?2, ?3, ?4, COALESCE(?5, X''), COALESCE(?6, X''))
 ON CONFLICT (point_id, chunk) DO UPDATE SET
     peak = CAST(peak || excluded.peak AS BLOB),
     e = CAST(e || excluded.e AS BLOB),
     nu = CAST(nu || excluded.nu AS BLOB)";

/// Count one more realization of point ?1 (sweep ?2) that stopped for reason ?3.
const ADD_TO_STOP_REASONS: &str = "
INSERT INTO point_stop_reasons (point_id, sweep_id, reason, n) VALUES (?1, ?2, ?3, 1)
 ON CONFLICT (point_id, reason) DO UPDATE SET n = n + 1";

/// The crack states of `point_state_stats.state`, in order (the order of
/// [`grainfrac_core::summary::CrackStates::named`]).
pub const CRACK_STATES: [&str; 4] = ["crack_initiation", "crack_damage", "peak", "stop"];

/// Which count of `point_state_stats` a metric is averaged over.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StateCount {
    /// `n`: realizations where the state is defined.
    All,
    /// `ratio_n`: of those, the ones with a positive finite peak stress.
    Ratio,
    /// `frac_n`: of those, the ones with at least one broken joint at the state.
    Joints,
    /// `kranz_n`: of those, the ones with at least one connected crack at the state.
    Kranz,
}

impl StateCount {
    /// The four counts in column order (`n, ratio_n, frac_n, kranz_n`).
    pub const ALL: [StateCount; 4] = [
        StateCount::All,
        StateCount::Ratio,
        StateCount::Joints,
        StateCount::Kranz,
    ];

    /// Its column in `point_state_stats`.
    pub fn column(self) -> &'static str {
        match self {
            StateCount::All => "n",
            StateCount::Ratio => "ratio_n",
            StateCount::Joints => "frac_n",
            StateCount::Kranz => "kranz_n",
        }
    }
}

/// The metrics of `point_state_stats` in column order, each with the count it is over: its
/// columns are `<name>_sum` and `<name>_sum_sq`.
pub const STATE_METRICS: [(&str, StateCount); 13] = [
    ("ratio", StateCount::Ratio),
    ("joints", StateCount::All),
    ("cracks", StateCount::All),
    ("intraphase", StateCount::Joints),
    ("homophase", StateCount::Joints),
    ("interphase", StateCount::Joints),
    ("mode_i", StateCount::Joints),
    ("mode_ii", StateCount::Joints),
    ("mixed", StateCount::Joints),
    ("grain_boundary", StateCount::Kranz),
    ("intragranular", StateCount::Kranz),
    ("intergranular", StateCount::Kranz),
    ("transgranular", StateCount::Kranz),
];

/// What one realization adds to its point's row of one state: the four counts (0 or 1, in
/// [`StateCount::ALL`] order) and the 13 metric values ([`STATE_METRICS`] order; 0 where the
/// metric's count is 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateContribution {
    /// `n, ratio_n, frac_n, kranz_n`.
    pub counts: [i64; 4],
    /// The metric values.
    pub values: [f64; 13],
}

/// The contribution of one defined crack state of a realization whose peak stress is `peak`:
/// the stress ratio (state stress / peak, where the peak is positive and finite), the broken
/// joints and Kranz cracks, the joints' kind and mode fractions (where a joint broke) and the
/// cracks' Kranz type fractions (where a crack formed), each per realization.
pub fn state_contribution(peak: f64, state: &CrackState) -> StateContribution {
    let j = state.joints.with_total();
    let kinds = [&j.intraphase, &j.homophase, &j.interphase];
    let joints = j.total as f64;
    let cracks = state.kranz.total() as f64;
    let ratio_ok = peak.is_finite() && peak > 0.0 && state.stress_mpa.is_finite();
    let frac_ok = j.total > 0;
    let kranz_ok = state.kranz.total() > 0;
    let mut values = [0.0; 13];
    if ratio_ok {
        values[0] = state.stress_mpa / peak;
    }
    values[1] = joints;
    values[2] = cracks;
    if frac_ok {
        for (k, m) in kinds.iter().enumerate() {
            values[3 + k] = m.total() as f64 / joints;
        }
        let modes = j.by_mode();
        values[6] = modes.mode_i as f64 / joints;
        values[7] = modes.mode_ii as f64 / joints;
        values[8] = modes.mixed as f64 / joints;
    }
    if kranz_ok {
        for (k, t) in state.kranz.all().iter().enumerate() {
            values[9 + k] = t.cracks as f64 / cracks;
        }
    }
    StateContribution {
        counts: [1, ratio_ok as i64, frac_ok as i64, kranz_ok as i64],
        values,
    }
}

/// The UPSERT of one (point, state) row of `point_state_stats`: ?1 point, ?2 sweep, ?3 state,
/// ?4–?7 the counts, then each metric's value and square in [`STATE_METRICS`] order. The rebuild
/// inserts its totals through the same statement.
static ADD_TO_STATE_STATS: std::sync::LazyLock<String> = std::sync::LazyLock::new(|| {
    let counts: Vec<&str> = StateCount::ALL.iter().map(|c| c.column()).collect();
    let mut cols: Vec<String> = counts.iter().map(|c| c.to_string()).collect();
    for (m, _) in STATE_METRICS {
        cols.push(format!("{m}_sum"));
        cols.push(format!("{m}_sum_sq"));
    }
    let params: Vec<String> = (4..4 + cols.len()).map(|i| format!("?{i}")).collect();
    let sets: Vec<String> = cols
        .iter()
        .map(|c| format!("{c} = {c} + excluded.{c}"))
        .collect();
    format!(
        "INSERT INTO point_state_stats (point_id, sweep_id, state, {}) VALUES (?1, ?2, ?3, {})
         ON CONFLICT (point_id, state) DO UPDATE SET {}",
        cols.join(", "),
        params.join(", "),
        sets.join(", ")
    )
});

/// Add `c` (or, from the rebuild, totals: `sums` are the metric sums and `sums_sq` their
/// squares' sums) to the row of (point, state).
async fn upsert_state_stats(
    conn: &mut SqliteConnection,
    point: i64,
    sweep: i64,
    state: &str,
    counts: &[i64; 4],
    sums: &[f64; 13],
    sums_sq: &[f64; 13],
) -> Result<(), sqlx::Error> {
    let mut q = sqlx::query(ADD_TO_STATE_STATS.as_str())
        .bind(point)
        .bind(sweep)
        .bind(state);
    for c in counts {
        q = q.bind(*c);
    }
    for (s, sq) in sums.iter().zip(sums_sq) {
        q = q.bind(*s).bind(*sq);
    }
    q.execute(&mut *conn).await?;
    Ok(())
}

/// Fold the defined crack states of a stored result into its point's `point_state_stats`
/// rows (one UPSERT per defined state).
async fn add_to_state_stats(
    conn: &mut SqliteConnection,
    point: i64,
    sweep: i64,
    summary: &Summary,
) -> Result<(), sqlx::Error> {
    for (name, state) in summary.crack_states.named() {
        let Some(state) = state else { continue };
        let c = state_contribution(summary.peak_stress_mpa, state);
        upsert_state_stats(
            conn,
            point,
            sweep,
            name,
            &c.counts,
            &c.values,
            &c.values.map(|v| v * v),
        )
        .await?;
    }
    Ok(())
}

/// Little-endian bytes of a measured value; none where it was not measured.
fn le_bytes(v: Option<f64>) -> Option<Vec<u8>> {
    v.map(|x| x.to_le_bytes().to_vec())
}

/// The specimen picture of a newly stored result. ?1 job, ?2 the SVG text.
const INSERT_SPECIMEN: &str = "INSERT INTO specimens (job_id, svg) VALUES (?1, ?2)";

/// Store the result of a valid lease and mark the job succeeded: the fenced UPDATE
/// (`MARK_SUCCEEDED`) first; only when it marked the job, the results row, the point's
/// aggregates and value lists, and the specimen picture when given. When the UPDATE matched
/// nothing (refused, a repeat, or not this job's) nothing is written and one read tells which.
/// The caller runs it in a transaction, so an error part-way leaves nothing behind.
pub async fn complete_with_specimen(
    conn: &mut SqliteConnection,
    job: i64,
    token: &str,
    summary: &Summary,
    summary_json: &str,
    curve: Option<&str>,
    specimen_svg: Option<&str>,
    now: i64,
) -> Result<Result<Completed, Refusal>, sqlx::Error> {
    // Seeds above i64::MAX never match: sweeps refuse them.
    let (seed, realization) = (summary.seed as i64, summary.realization as i64);
    let sweep: Option<i64> = sqlx::query_scalar(MARK_SUCCEEDED)
        .bind(job)
        .bind(now)
        .bind(token)
        .bind(realization)
        .bind(seed)
        .fetch_optional(&mut *conn)
        .await?;
    let Some(sweep) = sweep else {
        return not_completed(conn, job, token, now).await;
    };
    let mut insert = sqlx::query(INSERT_RESULT)
        .bind(job)
        .bind(now)
        .bind(seed)
        .bind(realization)
        .bind(summary.peak_stress_mpa)
        .bind(summary.youngs_modulus_gpa)
        .bind(summary.poisson_ratio)
        .bind(summary.strain_at_peak)
        .bind(summary.crack_initiation_mpa)
        .bind(summary.crack_damage_mpa);
    for n in crack_counts(summary) {
        insert = insert.bind(n);
    }
    insert
        .bind(summary.cracks.total as i64)
        .bind(summary.grains as i64)
        .bind(summary.triangles as i64)
        .bind(summary.cohesive_elements as i64)
        .bind(summary.steps as i64)
        .bind(summary.wall_s)
        .bind(summary.element_steps_per_s)
        .bind(summary.energy.balance_error)
        .bind(summary.stopped_because.as_str())
        .bind(summary_json)
        .bind(curve)
        .execute(&mut *conn)
        .await?;
    let (point, point_sweep, n): (i64, i64, i64) = sqlx::query_as(ADD_TO_POINT_STATS)
        .bind(job)
        .fetch_one(&mut *conn)
        .await?;
    sqlx::query(ADD_TO_POINT_VALUES)
        .bind(point)
        .bind(point_sweep)
        .bind((n - 1) / VALUES_PER_CHUNK as i64)
        .bind(summary.peak_stress_mpa.to_le_bytes().to_vec())
        .bind(le_bytes(summary.youngs_modulus_gpa))
        .bind(le_bytes(summary.poisson_ratio))
        .execute(&mut *conn)
        .await?;
    add_to_state_stats(conn, point, point_sweep, summary).await?;
    sqlx::query(ADD_TO_STOP_REASONS)
        .bind(point)
        .bind(point_sweep)
        .bind(summary.stopped_because.as_str())
        .execute(&mut *conn)
        .await?;
    if let Some(svg) = specimen_svg {
        sqlx::query(INSERT_SPECIMEN)
            .bind(job)
            .bind(svg)
            .execute(&mut *conn)
            .await?;
    }
    Ok(Ok(Completed::Stored(sweep)))
}

/// A job's state, lease token, lease expiry (ms), realization and its sweep's seed.
type LeaseRow = (String, Option<String>, Option<i64>, i64, i64);

/// Why a result post changed nothing: a repeat of this lease's stored result, a summary of
/// another realization, or a refusal. One read.
async fn not_completed(
    conn: &mut SqliteConnection,
    job: i64,
    token: &str,
    now: i64,
) -> Result<Result<Completed, Refusal>, sqlx::Error> {
    let row: Option<LeaseRow> = sqlx::query_as(
        "SELECT jobs.state, jobs.lease_token, jobs.lease_expires_at, jobs.realization, sweeps.seed
         FROM jobs JOIN sweeps ON sweeps.id = jobs.sweep_id WHERE jobs.id = ?1",
    )
    .bind(job)
    .fetch_optional(&mut *conn)
    .await?;
    let Some((state, held, expires, realization, seed)) = row else {
        return Ok(Err(Refusal::NotFound));
    };
    let mine = held.as_deref() == Some(token);
    Ok(match state.as_str() {
        "succeeded" if mine => Ok(Completed::Repeat),
        "running" if mine && expires.is_some_and(|e| e > now) => {
            Ok(Completed::WrongJob(seed as u64, realization as u64))
        }
        "cancelled" if mine => Err(Refusal::Cancelled),
        _ => Err(Refusal::LeaseLost),
    })
}

/// The nine crack counts, kind-major (intraphase, homophase, interphase) and mode-minor
/// (I, II, mixed): the column order of both `results` and `point_stats`.
fn crack_counts(summary: &Summary) -> impl Iterator<Item = i64> + '_ {
    let c = &summary.cracks;
    [&c.intraphase, &c.homophase, &c.interphase]
        .into_iter()
        .flat_map(|kind| [kind.mode_i, kind.mode_ii, kind.mixed])
        .map(|n| n as i64)
}

/// Rebuild the per-point aggregates of a sweep from its results rows (inside the caller's
/// write transaction): for repairs, and for loading results written by other means. It must
/// agree with what [`complete_with_specimen`] keeps, result by result: the same counts,
/// extremes and crack sums, the sums up to the order of floating-point addition, and the same
/// value chunks byte for byte.
pub async fn rebuild_point_stats(
    conn: &mut sqlx::SqliteConnection,
    sweep: i64,
) -> Result<(), sqlx::Error> {
    for delete in [
        "DELETE FROM point_stats WHERE sweep_id = ?1",
        "DELETE FROM point_values WHERE sweep_id = ?1",
        "DELETE FROM point_state_stats WHERE sweep_id = ?1",
        "DELETE FROM point_stop_reasons WHERE sweep_id = ?1",
    ] {
        sqlx::query(delete).bind(sweep).execute(&mut *conn).await?;
    }
    // Counts, sums, extremes and crack sums are SQL's; the value lists are written below. E
    // and ν count where measured (COUNT and MIN/MAX skip nulls; TOTAL of none is 0).
    sqlx::query(
        "INSERT INTO point_stats (point_id, sweep_id, n,
             peak_sum, peak_sum_sq, peak_min, peak_max, e_sum, e_sum_sq, e_min, e_max,
             nu_sum, nu_sum_sq, nu_min, nu_max,
             intraphase_mode_i, intraphase_mode_ii, intraphase_mixed,
             homophase_mode_i, homophase_mode_ii, homophase_mixed,
             interphase_mode_i, interphase_mode_ii, interphase_mixed, e_n, nu_n)
         SELECT point_id, sweep_id, COUNT(*),
                SUM(peak_stress_mpa), SUM(peak_stress_mpa * peak_stress_mpa),
                MIN(peak_stress_mpa), MAX(peak_stress_mpa),
                TOTAL(youngs_modulus_gpa), TOTAL(youngs_modulus_gpa * youngs_modulus_gpa),
                MIN(youngs_modulus_gpa), MAX(youngs_modulus_gpa),
                TOTAL(poisson_ratio), TOTAL(poisson_ratio * poisson_ratio),
                MIN(poisson_ratio), MAX(poisson_ratio),
                SUM(intraphase_mode_i), SUM(intraphase_mode_ii), SUM(intraphase_mixed),
                SUM(homophase_mode_i), SUM(homophase_mode_ii), SUM(homophase_mixed),
                SUM(interphase_mode_i), SUM(interphase_mode_ii), SUM(interphase_mixed),
                COUNT(youngs_modulus_gpa), COUNT(poisson_ratio)
         FROM results WHERE sweep_id = ?1 GROUP BY point_id",
    )
    .bind(sweep)
    .execute(&mut *conn)
    .await?;
    sqlx::query(
        "INSERT INTO point_stop_reasons (point_id, sweep_id, reason, n)
         SELECT point_id, sweep_id, stopped_because, COUNT(*) FROM results
         WHERE sweep_id = ?1 GROUP BY point_id, stopped_because",
    )
    .bind(sweep)
    .execute(&mut *conn)
    .await?;
    /// A result's point, peak, E, ν and crack states (JSON, null in older summaries).
    type ValueRow = (i64, f64, Option<f64>, Option<f64>, Option<String>);
    let values: Vec<ValueRow> = sqlx::query_as(
        "SELECT point_id, peak_stress_mpa, youngs_modulus_gpa, poisson_ratio,
                json_extract(summary, '$.crack_states')
         FROM results WHERE sweep_id = ?1 ORDER BY id",
    )
    .bind(sweep)
    .fetch_all(&mut *conn)
    .await?;
    // In storing order, in chunks of VALUES_PER_CHUNK, as the queue appends them; the state
    // sums in the same order, so they equal the kept ones exactly.
    /// Peak, E and ν of one result.
    type Values = (f64, Option<f64>, Option<f64>);
    type Point = (Vec<Values>, StateTotals);
    let mut lists: HashMap<i64, Point> = HashMap::new();
    for (p, peak, e, nu, states) in values {
        let entry = lists.entry(p).or_default();
        entry.0.push((peak, e, nu));
        let states: CrackStates = match states {
            Some(json) => serde_json::from_str(&json).map_err(|e| {
                sqlx::Error::Decode(format!("crack_states of a result of point {p}: {e}").into())
            })?,
            None => CrackStates::default(),
        };
        for (k, (_, state)) in states.named().into_iter().enumerate() {
            if let Some(state) = state {
                entry.1[k].add(&state_contribution(peak, state));
            }
        }
    }
    for (p, (list, totals)) in lists {
        for (chunk, part) in list.chunks(VALUES_PER_CHUNK).enumerate() {
            let bytes = |f: fn(&Values) -> Option<f64>| -> Vec<u8> {
                part.iter()
                    .filter_map(f)
                    .flat_map(f64::to_le_bytes)
                    .collect()
            };
            sqlx::query(
                "INSERT INTO point_values (point_id, sweep_id, chunk, peak, e, nu)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
            )
            .bind(p)
            .bind(sweep)
            .bind(chunk as i64)
            .bind(bytes(|v| Some(v.0)))
            .bind(bytes(|v| v.1))
            .bind(bytes(|v| v.2))
            .execute(&mut *conn)
            .await?;
        }
        for (name, t) in CRACK_STATES.iter().zip(&totals) {
            if t.counts[0] > 0 {
                upsert_state_stats(conn, p, sweep, name, &t.counts, &t.sums, &t.sums_sq).await?;
            }
        }
    }
    Ok(())
}

/// Running totals of one (point, state), as the rebuild adds them up.
#[derive(Debug, Clone, Copy, Default)]
struct StateTotal {
    counts: [i64; 4],
    sums: [f64; 13],
    sums_sq: [f64; 13],
}

impl StateTotal {
    fn add(&mut self, c: &StateContribution) {
        for (t, x) in self.counts.iter_mut().zip(c.counts) {
            *t += x;
        }
        for k in 0..13 {
            self.sums[k] += c.values[k];
            self.sums_sq[k] += c.values[k] * c.values[k];
        }
    }
}

/// The four states' totals of a point, in [`CRACK_STATES`] order.
type StateTotals = [StateTotal; 4];
