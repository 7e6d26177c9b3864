//! Storing a result: the fenced UPDATE that marks the job succeeded, the results row, the
//! point's running aggregates (`point_stats`) and value lists (`point_values`), and the specimen
//! picture, each one small named statement run by the caller inside one transaction. Beside
//! them, [`rebuild_point_stats`] recomputes the aggregates from the results rows, and must agree
//! with what the incremental statements keep.

use std::collections::HashMap;

use grainfrac_core::summary::Summary;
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
/// point, its sweep and the point's count n after it.
const ADD_TO_POINT_STATS: &str = "
INSERT INTO point_stats (point_id, sweep_id, n,
     peak_sum, peak_sum_sq, peak_min, peak_max, e_sum, e_sum_sq, e_min, e_max,
     nu_sum, nu_sum_sq, nu_min, nu_max,
     intraphase_mode_i, intraphase_mode_ii, intraphase_mixed,
     homophase_mode_i, homophase_mode_ii, homophase_mixed,
     interphase_mode_i, interphase_mode_ii, interphase_mixed)
 SELECT point_id, sweep_id, 1,
     peak_stress_mpa, peak_stress_mpa * peak_stress_mpa, peak_stress_mpa, peak_stress_mpa,
     youngs_modulus_gpa, youngs_modulus_gpa * youngs_modulus_gpa, youngs_modulus_gpa,
     youngs_modulus_gpa,
     poisson_ratio, poisson_ratio * poisson_ratio, poisson_ratio, poisson_ratio,
     intraphase_mode_i, intraphase_mode_ii, intraphase_mixed,
     homophase_mode_i, homophase_mode_ii, homophase_mixed,
     interphase_mode_i, interphase_mode_ii, interphase_mixed
 FROM results WHERE job_id = ?1
 ON CONFLICT (point_id) DO UPDATE SET
     n = n + 1,
     peak_sum = peak_sum + excluded.peak_sum,
     peak_sum_sq = peak_sum_sq + excluded.peak_sum_sq,
     peak_min = MIN(peak_min, excluded.peak_min),
     peak_max = MAX(peak_max, excluded.peak_max),
     e_sum = e_sum + excluded.e_sum,
     e_sum_sq = e_sum_sq + excluded.e_sum_sq,
     e_min = MIN(e_min, excluded.e_min),
     e_max = MAX(e_max, excluded.e_max),
     nu_sum = nu_sum + excluded.nu_sum,
     nu_sum_sq = nu_sum_sq + excluded.nu_sum_sq,
     nu_min = MIN(nu_min, excluded.nu_min),
     nu_max = MAX(nu_max, excluded.nu_max),
     intraphase_mode_i = intraphase_mode_i + excluded.intraphase_mode_i,
     intraphase_mode_ii = intraphase_mode_ii + excluded.intraphase_mode_ii,
     intraphase_mixed = intraphase_mixed + excluded.intraphase_mixed,
     homophase_mode_i = homophase_mode_i + excluded.homophase_mode_i,
     homophase_mode_ii = homophase_mode_ii + excluded.homophase_mode_ii,
     homophase_mixed = homophase_mixed + excluded.homophase_mixed,
     interphase_mode_i = interphase_mode_i + excluded.interphase_mode_i,
     interphase_mode_ii = interphase_mode_ii + excluded.interphase_mode_ii,
     interphase_mixed = interphase_mixed + excluded.interphase_mixed
 RETURNING point_id, sweep_id, n";

/// Values per chunk of a point's value lists (`point_values`, migration 0003): a stored result
/// rewrites at most 3 × 8 KB, and a sweep of up to 1,024 realizations per point reads one row
/// per point (smaller chunks made the 1,000,000-result statistics read 2.4× slower).
pub const VALUES_PER_CHUNK: usize = 1024;

/// Append a result's peak stress, E and ν (?4–?6, little-endian f64 bytes) to chunk ?3 of
/// point ?1 (sweep ?2): the point's last chunk, (n − 1) / [`VALUES_PER_CHUNK`] of its count n
/// just updated, so a new row every [`VALUES_PER_CHUNK`] results. `||` joins the bytes as text
/// and the CAST keeps them a BLOB.
const ADD_TO_POINT_VALUES: &str = "
INSERT INTO point_values (point_id, sweep_id, chunk, peak, e, nu)
 VALUES (?1, ?2, ?3, ?4, ?5, ?6)
 ON CONFLICT (point_id, chunk) DO UPDATE SET
     peak = CAST(peak || excluded.peak AS BLOB),
     e = CAST(e || excluded.e AS BLOB),
     nu = CAST(nu || excluded.nu AS BLOB)";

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
        .bind(summary.youngs_modulus_gpa.to_le_bytes().to_vec())
        .bind(summary.poisson_ratio.to_le_bytes().to_vec())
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
    ] {
        sqlx::query(delete).bind(sweep).execute(&mut *conn).await?;
    }
    // Counts, sums, extremes and crack sums are SQL's; the value lists are written below.
    sqlx::query(
        "INSERT INTO point_stats
         SELECT point_id, sweep_id, COUNT(*),
                SUM(peak_stress_mpa), SUM(peak_stress_mpa * peak_stress_mpa),
                MIN(peak_stress_mpa), MAX(peak_stress_mpa),
                SUM(youngs_modulus_gpa), SUM(youngs_modulus_gpa * youngs_modulus_gpa),
                MIN(youngs_modulus_gpa), MAX(youngs_modulus_gpa),
                SUM(poisson_ratio), SUM(poisson_ratio * poisson_ratio),
                MIN(poisson_ratio), MAX(poisson_ratio),
                SUM(intraphase_mode_i), SUM(intraphase_mode_ii), SUM(intraphase_mixed),
                SUM(homophase_mode_i), SUM(homophase_mode_ii), SUM(homophase_mixed),
                SUM(interphase_mode_i), SUM(interphase_mode_ii), SUM(interphase_mixed)
         FROM results WHERE sweep_id = ?1 GROUP BY point_id",
    )
    .bind(sweep)
    .execute(&mut *conn)
    .await?;
    let values: Vec<(i64, f64, f64, f64)> = sqlx::query_as(
        "SELECT point_id, peak_stress_mpa, youngs_modulus_gpa, poisson_ratio
         FROM results WHERE sweep_id = ?1 ORDER BY id",
    )
    .bind(sweep)
    .fetch_all(&mut *conn)
    .await?;
    // In storing order, in chunks of VALUES_PER_CHUNK, as the queue appends them.
    let mut lists: HashMap<i64, Vec<(f64, f64, f64)>> = HashMap::new();
    for (p, a, b, c) in values {
        lists.entry(p).or_default().push((a, b, c));
    }
    for (p, list) in lists {
        for (chunk, part) in list.chunks(VALUES_PER_CHUNK).enumerate() {
            let bytes = |f: fn(&(f64, f64, f64)) -> f64| -> Vec<u8> {
                part.iter().flat_map(|v| f(v).to_le_bytes()).collect()
            };
            sqlx::query(
                "INSERT INTO point_values (point_id, sweep_id, chunk, peak, e, nu)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
            )
            .bind(p)
            .bind(sweep)
            .bind(chunk as i64)
            .bind(bytes(|v| v.0))
            .bind(bytes(|v| v.1))
            .bind(bytes(|v| v.2))
            .execute(&mut *conn)
            .await?;
        }
    }
    Ok(())
}
