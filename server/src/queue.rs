//! The job queue: one small SQL statement per operation, run by the caller inside a
//! `BEGIN IMMEDIATE` transaction on the writer connection.
//!
//! Every operation takes `now` (epoch milliseconds) as a parameter, so tests drive a
//! controllable clock instead of sleeping. A lease is valid while the job is `running`, its
//! `lease_token` matches and `lease_expires_at > now`; anything else is refused without a change
//! (fencing). Attempts are 1-based: a job is claimed at its current attempt, and a retry (lease
//! expiry or retryable failure) returns it to the queue at attempt + 1 until `max_attempts`.

use grainfrac_api::JobState;
use grainfrac_core::summary::{CrackCounts, Summary};
use sqlx::{Row, SqliteConnection};

/// Queue timing knobs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QueueConfig {
    /// Lease length granted by a claim or heartbeat, ms.
    pub lease_ms: i64,
    /// Backoff before an expired job may be claimed again: base · 2^(attempt − 1), ms.
    pub backoff_base_ms: i64,
    /// Upper bound of that backoff, ms.
    pub backoff_max_ms: i64,
}

impl Default for QueueConfig {
    fn default() -> Self {
        QueueConfig {
            lease_ms: 60_000,
            backoff_base_ms: 1_000,
            backoff_max_ms: 300_000,
        }
    }
}

/// A granted lease.
#[derive(Debug, Clone, PartialEq)]
pub struct Lease {
    /// Job id.
    pub job: i64,
    /// Sweep id.
    pub sweep: i64,
    /// Point id.
    pub point: i64,
    /// Attempt number of this lease.
    pub attempt: u32,
    /// Fencing token.
    pub lease_token: String,
    /// End of the lease, epoch ms.
    pub lease_expires_at: i64,
    /// The sweep's seed.
    pub seed: u64,
    /// The job's realization index.
    pub realization: u64,
    /// The point's scene as stored (JSON text, without this job's seed and realization):
    /// [`Lease::scene`] completes it. Kept as text so the writer's transaction does not parse it.
    pub point_scene: String,
}

impl Lease {
    /// The complete scene of the job: the point's scene with `seed` and `realization` set.
    pub fn scene(&self) -> Result<serde_json::Value, serde_json::Error> {
        let mut scene: serde_json::Value = serde_json::from_str(&self.point_scene)?;
        scene["seed"] = serde_json::Value::from(self.seed);
        scene["realization"] = serde_json::Value::from(self.realization);
        Ok(scene)
    }
}

/// Why an operation on a lease was refused (nothing was changed).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// No such job.
    NotFound,
    /// The token does not hold the job (expired, re-leased, finished by another lease).
    LeaseLost,
    /// The sweep was cancelled while this lease ran.
    Cancelled,
}

/// A fresh unguessable lease token (128 random bits, hex).
pub fn new_token() -> String {
    use rand::RngExt;
    format!("{:032x}", rand::rng().random::<u128>())
}

/// Lease the highest-priority, oldest claimable job to `worker`, or `None` when nothing is
/// claimable (empty queue, or every queued job is in its backoff). One statement.
pub async fn claim(
    conn: &mut SqliteConnection,
    cfg: &QueueConfig,
    worker: &str,
    token: &str,
    now: i64,
) -> Result<Option<Lease>, sqlx::Error> {
    let expires = now + cfg.lease_ms;
    let row = sqlx::query(
        "UPDATE jobs SET state = 'running', lease_token = ?1, lease_expires_at = ?2, worker = ?3,
                started_at = ?4, updated_at = ?4, progress = 0
         WHERE id = (SELECT id FROM jobs WHERE state = 'queued' AND not_before <= ?4
                     ORDER BY priority DESC, id LIMIT 1)
         RETURNING id, sweep_id, point_id, realization, attempt,
                   (SELECT scene FROM points WHERE points.id = jobs.point_id) AS scene,
                   (SELECT seed FROM sweeps WHERE sweeps.id = jobs.sweep_id) AS seed",
    )
    .bind(token)
    .bind(expires)
    .bind(worker)
    .bind(now)
    .fetch_optional(&mut *conn)
    .await?;
    Ok(row.map(|row| Lease {
        job: row.get("id"),
        sweep: row.get("sweep_id"),
        point: row.get("point_id"),
        attempt: row.get::<i64, _>("attempt") as u32,
        lease_token: token.to_string(),
        lease_expires_at: expires,
        seed: row.get::<i64, _>("seed") as u64,
        realization: row.get::<i64, _>("realization") as u64,
        point_scene: row.get("scene"),
    }))
}

/// Why a fenced statement touched no row: look at the job as it is.
async fn refusal(
    conn: &mut SqliteConnection,
    job: i64,
    token: &str,
) -> Result<Refusal, sqlx::Error> {
    let row: Option<(String, Option<String>)> =
        sqlx::query_as("SELECT state, lease_token FROM jobs WHERE id = ?1")
            .bind(job)
            .fetch_optional(&mut *conn)
            .await?;
    Ok(match row {
        None => Refusal::NotFound,
        Some((state, held)) if state == "cancelled" && held.as_deref() == Some(token) => {
            Refusal::Cancelled
        }
        Some(_) => Refusal::LeaseLost,
    })
}

/// Extend a valid lease to `now + lease` and record progress; the new expiry on success.
pub async fn heartbeat(
    conn: &mut SqliteConnection,
    cfg: &QueueConfig,
    job: i64,
    token: &str,
    progress: Option<f64>,
    now: i64,
) -> Result<Result<i64, Refusal>, sqlx::Error> {
    let expires = now + cfg.lease_ms;
    let done = sqlx::query(
        "UPDATE jobs SET lease_expires_at = ?1, progress = COALESCE(?2, progress), updated_at = ?3
         WHERE id = ?4 AND state = 'running' AND lease_token = ?5 AND lease_expires_at > ?3",
    )
    .bind(expires)
    .bind(progress.map(|p| p.clamp(0.0, 1.0)))
    .bind(now)
    .bind(job)
    .bind(token)
    .execute(&mut *conn)
    .await?;
    if done.rows_affected() == 1 {
        Ok(Ok(expires))
    } else {
        Ok(Err(refusal(conn, job, token).await?))
    }
}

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

/// The fenced UPDATE that marks a job succeeded, the first statement of [`STORE_RESULT`].
/// It matches only a valid lease of this job whose summary is this job's (seed, realization).
///
/// Parameters of the four statements (one argument list; see [`STORE_RESULT`] for why in this
/// order): ?1–?3 the peak stress, E and ν as little-endian f64 bytes, ?4 job, ?5 now, ?6 lease
/// token, ?7 realization, ?8 seed, ?9–?32 the results row's scalars in column order, ?33 the
/// summary JSON, ?34 the curve.
const MARK_SUCCEEDED: &str =
    "UPDATE jobs SET state = 'succeeded', progress = 1, finished_at = ?5, updated_at = ?5,
        lease_expires_at = NULL
 WHERE id = ?4 AND state = 'running' AND lease_token = ?6 AND lease_expires_at > ?5
       AND realization = ?7
       AND (SELECT seed FROM sweeps WHERE sweeps.id = jobs.sweep_id) = ?8
 RETURNING sweep_id;";

/// The results row, from the job row that the UPDATE before it just marked succeeded:
/// `changes() = 1` holds only right after that UPDATE touched the job (SQLite sets it when a
/// statement completes), so a refused post inserts nothing.
const INSERT_RESULT: &str = "
INSERT INTO results (job_id, sweep_id, point_id, seed, realization, attempt, worker,
     peak_stress_mpa, youngs_modulus_gpa, poisson_ratio, strain_at_peak,
     crack_initiation_mpa, crack_damage_mpa,
     intraphase_mode_i, intraphase_mode_ii, intraphase_mixed,
     homophase_mode_i, homophase_mode_ii, homophase_mixed,
     interphase_mode_i, interphase_mode_ii, interphase_mixed, cracks_total,
     grains, triangles, cohesive_elements, steps, wall_s, element_steps_per_s,
     energy_balance_error, stopped_because, created_at, summary, curve)
 SELECT id, sweep_id, point_id, ?8, ?7, attempt, worker, ?9, ?10, ?11, ?12, ?13, ?14,
     ?15, ?16, ?17, ?18, ?19, ?20, ?21, ?22, ?23, ?24, ?25, ?26, ?27, ?28, ?29, ?30, ?31, ?32,
     ?5, ?33, ?34
 FROM jobs WHERE id = ?4 AND changes() = 1;";

/// Fold the results row just inserted into its point's running aggregates (one UPSERT; nothing
/// when the statement before it inserted no row).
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
 FROM results WHERE job_id = ?4 AND changes() = 1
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
     interphase_mixed = interphase_mixed + excluded.interphase_mixed;";

/// Values per chunk of a point's value lists (`point_values`, migration 0003): a stored result
/// rewrites at most 3 × 8 KB, and a sweep of up to 1,024 realizations per point reads one row
/// per point (smaller chunks made the 1,000,000-result statistics read 2.4× slower).
pub const VALUES_PER_CHUNK: usize = 1024;

/// Append the result's peak stress, E and ν (?1–?3, little-endian f64 bytes) to its point's
/// last chunk of values: chunk (n − 1) / [`VALUES_PER_CHUNK`] of the point's count n just
/// updated, a new row every [`VALUES_PER_CHUNK`] results (substituted for `VALUES_PER_CHUNK`
/// in [`STORE_RESULT`]). Nothing when the UPSERT before it changed no row. `||` joins the bytes
/// as text and the CAST keeps them a BLOB.
const ADD_TO_POINT_VALUES: &str = "
INSERT INTO point_values (point_id, sweep_id, chunk, peak, e, nu)
 SELECT point_id, sweep_id, (n - 1) / VALUES_PER_CHUNK, ?1, ?2, ?3 FROM point_stats
 WHERE point_id = (SELECT point_id FROM results WHERE job_id = ?4) AND changes() = 1
 ON CONFLICT (point_id, chunk) DO UPDATE SET
     peak = CAST(peak || excluded.peak AS BLOB),
     e = CAST(e || excluded.e AS BLOB),
     nu = CAST(nu || excluded.nu AS BLOB);";

/// Everything a stored result writes, as one multi-statement query: one round trip to the
/// SQLite thread instead of one per statement (each costs two thread wake-ups).
///
/// sqlx binds a multi-statement query from one argument list: `?N` takes argument N, but a
/// parameter index a statement does not use (below its highest) takes the next argument of a
/// running count over all statements, and binding stops at the first such index past the end
/// of the list, leaving the rest NULL. Unused indices are therefore kept few and low: the
/// value lists use ?1–?4 with none unused, and the nine unused indices of the other three
/// statements (?1–?3 in each) stay far below the 34 arguments.
static STORE_RESULT: std::sync::LazyLock<String> = std::sync::LazyLock::new(|| {
    let values = ADD_TO_POINT_VALUES.replace("VALUES_PER_CHUNK", &VALUES_PER_CHUNK.to_string());
    [MARK_SUCCEEDED, INSERT_RESULT, ADD_TO_POINT_STATS, &values].concat()
});

/// Store the result of a valid lease and mark the job succeeded: the fenced UPDATE, the
/// results row and the point's aggregates in one query ([`STORE_RESULT`]), each insert
/// conditional on the statement before it having written its row; then the specimen picture,
/// when given. When the UPDATE matched nothing (refused, a repeat, or not this job's) nothing is
/// written and one read tells which. The caller runs it in a transaction, so an error part-way
/// leaves nothing behind.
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
    let c = &summary.cracks;
    let query = sqlx::query(STORE_RESULT.as_str())
        .bind(summary.peak_stress_mpa.to_le_bytes().to_vec())
        .bind(summary.youngs_modulus_gpa.to_le_bytes().to_vec())
        .bind(summary.poisson_ratio.to_le_bytes().to_vec())
        .bind(job)
        .bind(now)
        .bind(token)
        .bind(realization)
        .bind(seed)
        .bind(summary.peak_stress_mpa)
        .bind(summary.youngs_modulus_gpa)
        .bind(summary.poisson_ratio)
        .bind(summary.strain_at_peak)
        .bind(summary.crack_initiation_mpa)
        .bind(summary.crack_damage_mpa);
    // fetch_all, not fetch_optional: the statements after the UPDATE must run to the end.
    let rows = bind_crack_counts(query, c)
        .bind(c.total as i64)
        .bind(summary.grains as i64)
        .bind(summary.triangles as i64)
        .bind(summary.cohesive_elements as i64)
        .bind(summary.steps as i64)
        .bind(summary.wall_s)
        .bind(summary.element_steps_per_s)
        .bind(summary.energy.balance_error)
        .bind(&summary.stopped_because)
        .bind(summary_json)
        .bind(curve)
        .fetch_all(&mut *conn)
        .await?;
    let Some(row) = rows.first() else {
        return not_completed(conn, job, token, now).await;
    };
    if let Some(svg) = specimen_svg {
        sqlx::query("INSERT INTO specimens (job_id, svg) VALUES (?1, ?2)")
            .bind(job)
            .bind(svg)
            .execute(&mut *conn)
            .await?;
    }
    Ok(Ok(Completed::Stored(row.get("sweep_id"))))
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

/// Bind the nine crack counts, kind-major (intraphase, homophase, interphase) and mode-minor
/// (I, II, mixed): the column order of both `results` and `point_stats`.
fn bind_crack_counts<'q>(
    mut query: sqlx::query::Query<'q, sqlx::Sqlite, sqlx::sqlite::SqliteArguments>,
    c: &CrackCounts,
) -> sqlx::query::Query<'q, sqlx::Sqlite, sqlx::sqlite::SqliteArguments> {
    for kind in [&c.intraphase, &c.homophase, &c.interphase] {
        for n in [kind.mode_i, kind.mode_ii, kind.mixed] {
            query = query.bind(n as i64);
        }
    }
    query
}

/// Record that workers were seen: `(name, last seen, claims granted since the last flush)`.
pub async fn record_workers(
    conn: &mut SqliteConnection,
    seen: &[(String, i64, u64)],
) -> Result<(), sqlx::Error> {
    for (name, last_seen, claims) in seen {
        sqlx::query(
            "INSERT INTO workers (name, first_seen, last_seen, claims) VALUES (?1, ?2, ?2, ?3)
             ON CONFLICT (name) DO UPDATE SET last_seen = MAX(last_seen, excluded.last_seen),
                                              claims = claims + excluded.claims",
        )
        .bind(name)
        .bind(last_seen)
        .bind(*claims as i64)
        .execute(&mut *conn)
        .await?;
    }
    Ok(())
}

/// A worker gives up on its lease. Retryable failures go back to the queue at once with
/// attempt + 1 unless the job is at `max_attempts`; the rest become `failed`. Either way
/// `message` becomes the job's last error.
pub async fn fail(
    conn: &mut SqliteConnection,
    job: i64,
    token: &str,
    message: &str,
    retryable: bool,
    now: i64,
) -> Result<Result<(JobState, u32), Refusal>, sqlx::Error> {
    let row: Option<(String, i64)> = sqlx::query_as(
        "UPDATE jobs SET
             state = CASE WHEN ?1 AND attempt < max_attempts THEN 'queued' ELSE 'failed' END,
             attempt = CASE WHEN ?1 AND attempt < max_attempts THEN attempt + 1 ELSE attempt END,
             finished_at = CASE WHEN ?1 AND attempt < max_attempts THEN NULL ELSE ?2 END,
             not_before = ?2, last_error = ?3, lease_token = NULL, lease_expires_at = NULL,
             updated_at = ?2
         WHERE id = ?4 AND state = 'running' AND lease_token = ?5 AND lease_expires_at > ?2
         RETURNING state, attempt",
    )
    .bind(retryable)
    .bind(now)
    .bind(message)
    .bind(job)
    .bind(token)
    .fetch_optional(&mut *conn)
    .await?;
    match row {
        Some((state, attempt)) => Ok(Ok((
            JobState::parse(&state).unwrap_or(JobState::Failed),
            attempt as u32,
        ))),
        None => Ok(Err(refusal(conn, job, token).await?)),
    }
}

/// Outcome of one reaper pass.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Reaped {
    /// Expired leases returned to the queue.
    pub requeued: u64,
    /// Expired leases that were the job's last attempt.
    pub failed: u64,
}

/// Return every lease expired at `now` to the queue with attempt + 1 and an exponential
/// backoff, or mark the job failed when it was on its last attempt.
pub async fn reap(
    conn: &mut SqliteConnection,
    cfg: &QueueConfig,
    now: i64,
) -> Result<Reaped, sqlx::Error> {
    let states: Vec<(String,)> = sqlx::query_as(
        "UPDATE jobs SET
             state = CASE WHEN attempt < max_attempts THEN 'queued' ELSE 'failed' END,
             not_before = ?1 + MIN(?2, ?3 << MIN(attempt - 1, 30)),
             finished_at = CASE WHEN attempt < max_attempts THEN NULL ELSE ?1 END,
             last_error = 'lease expired on attempt ' || attempt || ' (worker '
                          || COALESCE(worker, '?') || ')',
             attempt = CASE WHEN attempt < max_attempts THEN attempt + 1 ELSE attempt END,
             lease_token = NULL, lease_expires_at = NULL, updated_at = ?1
         WHERE state = 'running' AND lease_expires_at <= ?1
         RETURNING state",
    )
    .bind(now)
    .bind(cfg.backoff_max_ms)
    .bind(cfg.backoff_base_ms)
    .fetch_all(&mut *conn)
    .await?;
    let failed = states.iter().filter(|(s,)| s == "failed").count() as u64;
    Ok(Reaped {
        requeued: states.len() as u64 - failed,
        failed,
    })
}

/// Cancel a sweep: queued and running jobs become `cancelled` (running ones learn it at their
/// next heartbeat, which gets 409). `None` when the sweep does not exist; else the number of
/// jobs cancelled now.
pub async fn cancel_sweep(
    conn: &mut SqliteConnection,
    sweep: i64,
    now: i64,
) -> Result<Option<u64>, sqlx::Error> {
    let found = sqlx::query(
        "UPDATE sweeps SET cancelled_at = COALESCE(cancelled_at, ?1), updated_at = ?1
         WHERE id = ?2",
    )
    .bind(now)
    .bind(sweep)
    .execute(&mut *conn)
    .await?;
    if found.rows_affected() == 0 {
        return Ok(None);
    }
    let done = sqlx::query(
        "UPDATE jobs SET state = 'cancelled', finished_at = ?1, updated_at = ?1,
                lease_expires_at = NULL
         WHERE sweep_id = ?2 AND state IN ('queued', 'running')",
    )
    .bind(now)
    .bind(sweep)
    .execute(&mut *conn)
    .await?;
    Ok(Some(done.rows_affected()))
}
