//! The job queue: one small SQL statement per operation, run by the caller inside a
//! `BEGIN IMMEDIATE` transaction on the writer connection.
//!
//! Every operation takes `now` (epoch milliseconds) as a parameter, so tests drive a
//! controllable clock instead of sleeping. A lease is valid while the job is `running`, its
//! `lease_token` matches and `lease_expires_at > now`; anything else is refused without a change
//! (fencing). Attempts are 1-based: a job is claimed at its current attempt, and a retry (lease
//! expiry or retryable failure) returns it to the queue at attempt + 1 until `max_attempts`.
//!
//! Storing a result is several statements ([`store`]); the rest are one each, here.

pub mod store;

use grainfrac_api::JobState;
use sqlx::{Row, SqliteConnection};

pub use store::{
    CRACK_STATES, Completed, STATE_METRICS, StateContribution, StateCount, VALUES_PER_CHUNK,
    complete, complete_with_specimen, rebuild_point_stats, state_contribution,
};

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

/// Jobs a worker may still have to run: `queued` (backing off included) or `running` (leased),
/// in sweeps that are not cancelled. The 204 of a claim carries it (`Grainfrac-Pending`) so an
/// `--until-empty` worker waits for leases held elsewhere that may yet expire and be requeued.
/// One read-only statement; run it on a reader connection.
pub async fn pending<'c, E>(conn: E) -> Result<u64, sqlx::Error>
where
    E: sqlx::Executor<'c, Database = sqlx::Sqlite>,
{
    let (n,): (i64,) = sqlx::query_as(
        "SELECT COUNT(*) FROM jobs
         WHERE state IN ('queued', 'running')
           AND sweep_id NOT IN (SELECT id FROM sweeps WHERE cancelled_at IS NOT NULL)",
    )
    .fetch_one(conn)
    .await?;
    Ok(n.max(0) as u64)
}
