//! Sweeps: submission (axes × realizations expanded into jobs in one transaction), status,
//! listing and cancellation (`/api/v1/sweeps`).

use axum::extract::State;
use axum::http::{HeaderMap, StatusCode};
use axum::routing::{get, post};
use axum::{Json, Router};
use grainfrac_api::{ErrorBody, JobState, StateCounts, SweepCreated, SweepRequest, SweepStatus};
use sqlx::SqlitePool;

use crate::canonical;
use crate::db::{now_ms, rfc3339};
use crate::error::{AppError, AppResult};
use crate::expand::{self, MAX_JOBS};
use crate::extract::{ApiJson, ApiPath, ApiQuery};
use crate::queue;
use crate::state::AppState;

/// The sweep routes.
pub fn routes() -> Router<AppState> {
    Router::new()
        .route("/sweeps", post(submit).get(list))
        .route("/sweeps/{id}", get(status))
        .route("/sweeps/{id}/cancel", post(cancel))
        .route("/sweeps/{id}/jobs", get(jobs))
}

/// `?state=` filter of the job listing.
#[derive(Debug, serde::Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct JobFilter {
    /// Only jobs in this state (`queued`, `running`, `succeeded`, `failed`, `cancelled`);
    /// anything else is a 422 naming `state`.
    #[param(value_type = JobState, required = false)]
    pub state: Option<String>,
}

/// One job of a sweep, as the queue sees it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct JobInfo {
    /// Job id.
    pub job: i64,
    /// Point id.
    pub point: i64,
    /// Realization index.
    pub realization: i64,
    /// Queue state.
    pub state: String,
    /// Current (1-based) attempt.
    pub attempt: i64,
    /// Attempts allowed.
    pub max_attempts: i64,
    /// Worker of the last lease.
    pub worker: Option<String>,
    /// Last reported progress in [0, 1].
    pub progress: Option<f64>,
    /// Last failure message or lease expiry.
    pub last_error: Option<String>,
    /// End of the current lease (RFC 3339), while running.
    pub lease_expires_at: Option<String>,
}

/// The jobs of a sweep with their state, attempt and last error.
#[utoipa::path(get, path = "/api/v1/sweeps/{id}/jobs", tag = "sweeps",
    params(("id" = i64, Path, description = "sweep id"), JobFilter),
    security(("submitter" = [])),
    responses((status = 200, description = "the sweep's jobs, by id", body = [JobInfo]),
              (status = 401, description = "missing or wrong submitter token", body = ErrorBody),
              (status = 404, description = "no such sweep", body = ErrorBody),
              (status = 422, description = "id is not an integer, or state is not a job state (naming the parameter)", body = ErrorBody)))]
#[tracing::instrument(name = "sweep_jobs", skip(state, filter))]
pub async fn jobs(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    ApiQuery(filter): ApiQuery<JobFilter>,
) -> AppResult<Json<Vec<JobInfo>>> {
    if let Some(s) = filter.state.as_deref()
        && JobState::parse(s).is_none()
    {
        return Err(AppError::invalid(
            "invalid_value",
            "state",
            format!(
                "unknown state {s:?}, expected queued, running, succeeded, failed or cancelled"
            ),
        ));
    }
    let exists: Option<i64> = sqlx::query_scalar("SELECT id FROM sweeps WHERE id = ?1")
        .bind(id)
        .fetch_optional(&state.db.reader)
        .await?;
    if exists.is_none() {
        return Err(AppError::NotFound(format!("sweep {id} does not exist")));
    }
    #[allow(clippy::type_complexity)]
    let rows: Vec<(
        i64,
        i64,
        i64,
        String,
        i64,
        i64,
        Option<String>,
        Option<f64>,
        Option<String>,
        Option<i64>,
    )> = sqlx::query_as(
        "SELECT id, point_id, realization, state, attempt, max_attempts, worker, progress,
                    last_error, lease_expires_at
             FROM jobs WHERE sweep_id = ?1 AND (?2 IS NULL OR state = ?2) ORDER BY id",
    )
    .bind(id)
    .bind(filter.state)
    .fetch_all(&state.db.reader)
    .await?;
    Ok(Json(
        rows.into_iter()
            .map(|r| JobInfo {
                job: r.0,
                point: r.1,
                realization: r.2,
                state: r.3,
                attempt: r.4,
                max_attempts: r.5,
                worker: r.6,
                progress: r.7,
                last_error: r.8,
                lease_expires_at: r.9.map(rfc3339),
            })
            .collect(),
    ))
}

/// The header that makes a submission idempotent.
pub const IDEMPOTENCY_KEY: &str = "Idempotency-Key";

/// The `Idempotency-Key` of a request: `None` when absent; a 422 naming the header unless it is
/// 1 to 200 visible ASCII characters.
fn idempotency_key(headers: &HeaderMap) -> AppResult<Option<String>> {
    let mut values = headers.get_all(IDEMPOTENCY_KEY).iter();
    let Some(v) = values.next() else {
        return Ok(None);
    };
    let bad = || {
        AppError::invalid(
            "invalid_value",
            IDEMPOTENCY_KEY,
            "give one key of 1 to 200 visible ASCII characters (0x21 to 0x7E)",
        )
    };
    if values.next().is_some() {
        return Err(bad());
    }
    let key = v.to_str().map_err(|_| bad())?;
    if key.is_empty() || key.len() > 200 || !key.bytes().all(|b| (0x21..=0x7e).contains(&b)) {
        return Err(bad());
    }
    Ok(Some(key.to_string()))
}

/// SHA-256 (hex) of a sweep request's canonical JSON (keys sorted, no whitespace), so that the
/// same request with its keys in another order or laid out differently is the same request.
fn request_sha256(req: &SweepRequest) -> AppResult<String> {
    let v = serde_json::to_value(req).map_err(|e| AppError::Internal(e.to_string()))?;
    Ok(canonical::sha256_hex(&canonical::json(&v)))
}

/// The sweep already created under `key`, if any: 200 with it when its request hash is `hash`,
/// a 409 naming `Idempotency-Key` when it is another request's.
async fn replay(
    conn: &mut sqlx::SqliteConnection,
    key: &str,
    hash: &str,
) -> AppResult<Option<SweepCreated>> {
    let row: Option<(i64, i64, i64, Option<String>)> = sqlx::query_as(
        "SELECT id, points, jobs, request_sha256 FROM sweeps WHERE idempotency_key = ?1",
    )
    .bind(key)
    .fetch_optional(&mut *conn)
    .await?;
    match row {
        None => Ok(None),
        Some((id, points, jobs, stored)) if stored.as_deref() == Some(hash) => {
            Ok(Some(SweepCreated {
                id,
                points: points as u64,
                jobs: jobs as u64,
            }))
        }
        Some((id, ..)) => Err(AppError::ConflictOn {
            code: "idempotency_key_reused",
            field: IDEMPOTENCY_KEY.into(),
            message: format!(
                "this Idempotency-Key was used for sweep {id} with a different request body; \
                 use a new key for a new sweep"
            ),
        }),
    }
}

/// Submit a sweep: validate the base scene and every point, then write the sweep, its points
/// and all its jobs in one transaction. With an `Idempotency-Key`, a repeated submission of the
/// same request answers the sweep it created (200) and queues nothing.
#[utoipa::path(post, path = "/api/v1/sweeps", tag = "sweeps",
    request_body = SweepRequest,
    params(("Idempotency-Key" = Option<String>, Header, min_length = 1, max_length = 200, pattern = r"^[!-~]{1,200}$",
        description = "Optional. 1 to 200 visible ASCII characters naming this submission. The sweep keeps \
            the key and a hash of the request (its canonical JSON). The same key with the same request \
            answers 200 with the sweep it created and queues nothing; the same key with another request \
            is a 409 naming `Idempotency-Key`. `grainfrac-server --submit` sends a SHA-256 of the sweep \
            file's request, so restarting it on the same database does not queue the sweep twice.")),
    security(("submitter" = [])),
    responses((status = 201, description = "the sweep and its jobs are queued", body = SweepCreated),
              (status = 200, description = "a sweep was already created with this Idempotency-Key and the same request: that sweep, nothing new queued", body = SweepCreated),
              (status = 409, description = "this Idempotency-Key was used with a different request (code `idempotency_key_reused`, field `Idempotency-Key`)", body = ErrorBody),
              (status = 422, description = "invalid scene, unknown axis path or rejected value, or a malformed Idempotency-Key, naming the field", body = ErrorBody),
              (status = 400, description = "malformed JSON", body = ErrorBody),
              (status = 401, description = "missing or wrong submitter token", body = ErrorBody),
              (status = 413, description = "body too large", body = ErrorBody)))]
#[tracing::instrument(name = "submit_sweep", skip_all, fields(sweep, name = %req.name))]
pub async fn submit(
    State(state): State<AppState>,
    headers: HeaderMap,
    ApiJson(req): ApiJson<SweepRequest>,
) -> AppResult<(StatusCode, Json<SweepCreated>)> {
    let key = idempotency_key(&headers)?;
    let hash = key.as_ref().map(|_| request_sha256(&req)).transpose()?;
    if let (Some(key), Some(hash)) = (&key, &hash) {
        let mut conn = state.db.reader.acquire().await?;
        if let Some(done) = replay(&mut conn, key, hash).await? {
            tracing::Span::current().record("sweep", done.id);
            tracing::info!("sweep already submitted under this Idempotency-Key");
            return Ok((StatusCode::OK, Json(done)));
        }
    }
    if req.name.trim().is_empty() || req.name.chars().count() > 200 {
        return Err(AppError::invalid(
            "invalid_field",
            "name",
            "give a name of 1 to 200 characters",
        ));
    }
    if req.realizations == 0 {
        return Err(AppError::invalid(
            "invalid_field",
            "realizations",
            "must be at least 1",
        ));
    }
    if req.seed > i64::MAX as u64 {
        return Err(AppError::invalid(
            "invalid_field",
            "seed",
            format!("must be at most {}", i64::MAX),
        ));
    }
    let base = expand::base_scene(&req.scene)?;
    // Expansion validates every point through the scene parser: CPU work off the runtime.
    let (axes, seed) = (req.axes.clone(), req.seed);
    let base_for_points = base.clone();
    let points = tokio::task::spawn_blocking(move || expand::expand(&base_for_points, &axes, seed))
        .await
        .map_err(|e| AppError::Internal(format!("expansion task: {e}")))??;
    let n_points = points.len() as u64;
    let n_jobs = n_points * u64::from(req.realizations);
    if n_jobs > MAX_JOBS {
        return Err(AppError::invalid(
            "too_large",
            "realizations",
            format!(
                "{n_points} points × {} realizations = {n_jobs} jobs; at most {MAX_JOBS} per sweep",
                req.realizations
            ),
        ));
    }
    let axes_json =
        serde_json::to_string(&req.axes).map_err(|e| AppError::Internal(e.to_string()))?;
    let new = NewSweep {
        name: &req.name,
        base_scene: &base,
        axes_json: &axes_json,
        points: &points,
        realizations: req.realizations,
        seed: req.seed,
        priority: req.priority.unwrap_or(0),
        max_attempts: state.max_attempts,
    };
    let mut tx = state.db.begin_write().await?;
    if let (Some(key), Some(hash)) = (&key, &hash) {
        // A concurrent submission with the same key may have committed since the check above;
        // the write lock is held from here on, so this second look is the final one.
        if let Some(done) = replay(&mut tx, key, hash).await? {
            tx.rollback().await?;
            tracing::Span::current().record("sweep", done.id);
            tracing::info!("sweep already submitted under this Idempotency-Key");
            return Ok((StatusCode::OK, Json(done)));
        }
    }
    let id = insert_sweep(&mut tx, &new, now_ms()).await?;
    if key.is_some() {
        sqlx::query("UPDATE sweeps SET idempotency_key = ?2, request_sha256 = ?3 WHERE id = ?1")
            .bind(id)
            .bind(&key)
            .bind(&hash)
            .execute(&mut *tx)
            .await?;
    }
    tx.commit().await?;
    tracing::Span::current().record("sweep", id);
    tracing::info!(points = n_points, jobs = n_jobs, "sweep submitted");
    Ok((
        StatusCode::CREATED,
        Json(SweepCreated {
            id,
            points: n_points,
            jobs: n_jobs,
        }),
    ))
}

/// A validated, expanded sweep ready to be written.
#[derive(Debug, Clone, Copy)]
pub struct NewSweep<'a> {
    /// Name.
    pub name: &'a str,
    /// The full base scene.
    pub base_scene: &'a serde_json::Value,
    /// The submitted axes as JSON text.
    pub axes_json: &'a str,
    /// The expanded points.
    pub points: &'a [expand::Point],
    /// Realizations per point.
    pub realizations: u32,
    /// Seed of every job's scene.
    pub seed: u64,
    /// Claim priority (higher first).
    pub priority: i64,
    /// Attempts per job.
    pub max_attempts: u32,
}

/// Write a sweep, its points and all its jobs (inside the caller's write transaction).
pub async fn insert_sweep(
    conn: &mut sqlx::SqliteConnection,
    new: &NewSweep<'_>,
    now: i64,
) -> Result<i64, sqlx::Error> {
    let n_points = new.points.len() as i64;
    let id: i64 = sqlx::query_scalar(
        "INSERT INTO sweeps (name, base_scene, axes, realizations, seed, priority, points, jobs,
                             created_at, updated_at)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?9) RETURNING id",
    )
    .bind(new.name)
    .bind(new.base_scene.to_string())
    .bind(new.axes_json)
    .bind(i64::from(new.realizations))
    .bind(new.seed as i64)
    .bind(new.priority)
    .bind(n_points)
    .bind(n_points * i64::from(new.realizations))
    .bind(now)
    .fetch_one(&mut *conn)
    .await?;
    for (idx, p) in new.points.iter().enumerate() {
        let params: serde_json::Map<String, serde_json::Value> = p.params.iter().cloned().collect();
        sqlx::query("INSERT INTO points (sweep_id, idx, params, scene) VALUES (?1, ?2, ?3, ?4)")
            .bind(id)
            .bind(idx as i64)
            .bind(serde_json::Value::Object(params).to_string())
            .bind(p.scene.to_string())
            .execute(&mut *conn)
            .await?;
    }
    // Realization-major order: every point gets its first realization before any its second,
    // so a partly done sweep already covers the whole parameter space.
    sqlx::query(
        "INSERT INTO jobs (sweep_id, point_id, realization, priority, max_attempts, created_at,
                           updated_at)
         WITH RECURSIVE r(k) AS (SELECT 0 UNION ALL SELECT k + 1 FROM r WHERE k + 1 < ?2)
         SELECT ?1, p.id, r.k, ?3, ?4, ?5, ?5 FROM r, points p WHERE p.sweep_id = ?1
         ORDER BY r.k, p.idx",
    )
    .bind(id)
    .bind(i64::from(new.realizations))
    .bind(new.priority)
    .bind(i64::from(new.max_attempts))
    .bind(now)
    .execute(&mut *conn)
    .await?;
    Ok(id)
}

/// name, points, jobs, created, updated, cancelled, last result, last running update.
type StatusRow = (
    String,
    i64,
    i64,
    i64,
    i64,
    Option<i64>,
    Option<i64>,
    Option<i64>,
);

/// The status of one sweep from the read pool, or `None` when it does not exist.
pub async fn load_status(
    pool: &SqlitePool,
    id: i64,
    now: i64,
) -> Result<Option<SweepStatus>, sqlx::Error> {
    let row: Option<StatusRow> = sqlx::query_as(
        "SELECT name, points, jobs, created_at, updated_at, cancelled_at,
                (SELECT MAX(created_at) FROM results WHERE sweep_id = s.id),
                (SELECT MAX(updated_at) FROM jobs WHERE sweep_id = s.id AND state = 'running')
         FROM sweeps s WHERE id = ?1",
    )
    .bind(id)
    .fetch_optional(pool)
    .await?;
    let Some((name, points, jobs, created, updated, cancelled, last_result, last_running)) = row
    else {
        return Ok(None);
    };
    let mut counts = StateCounts::default();
    let by_state: Vec<(String, i64)> =
        sqlx::query_as("SELECT state, COUNT(*) FROM jobs WHERE sweep_id = ?1 GROUP BY state")
            .bind(id)
            .fetch_all(pool)
            .await?;
    for (s, n) in by_state {
        let n = n as u64;
        match JobState::parse(&s) {
            Some(JobState::Queued) => counts.queued = n,
            Some(JobState::Running) => counts.running = n,
            Some(JobState::Succeeded) => counts.succeeded = n,
            Some(JobState::Failed) => counts.failed = n,
            Some(JobState::Cancelled) => counts.cancelled = n,
            None => {}
        }
    }
    let remaining = counts.queued + counts.running;
    let eta_s = if remaining == 0 {
        Some(0.0)
    } else {
        // Rate of this sweep's results over the last ten minutes.
        let (n, first): (i64, Option<i64>) = sqlx::query_as(
            "SELECT COUNT(*), MIN(created_at) FROM results WHERE sweep_id = ?1 AND created_at >= ?2",
        )
        .bind(id)
        .bind(now - 600_000)
        .fetch_one(pool)
        .await?;
        match first {
            Some(first) if n >= 2 && now > first => {
                let per_s = n as f64 / ((now - first) as f64 / 1000.0);
                Some(remaining as f64 / per_s)
            }
            _ => None,
        }
    };
    let updated = [Some(updated), last_result, last_running]
        .into_iter()
        .flatten()
        .max()
        .unwrap_or(updated);
    Ok(Some(SweepStatus {
        id,
        name,
        points: points as u64,
        jobs: jobs as u64,
        counts,
        created_at: rfc3339(created),
        updated_at: rfc3339(updated),
        cancelled: cancelled.is_some(),
        eta_s,
    }))
}

/// All sweeps, newest first.
#[utoipa::path(get, path = "/api/v1/sweeps", tag = "sweeps",
    security(("submitter" = [])),
    responses((status = 200, description = "every sweep, newest first", body = [SweepStatus]),
              (status = 401, description = "missing or wrong submitter token", body = ErrorBody)))]
pub async fn list(State(state): State<AppState>) -> AppResult<Json<Vec<SweepStatus>>> {
    let ids: Vec<(i64,)> = sqlx::query_as("SELECT id FROM sweeps ORDER BY id DESC")
        .fetch_all(&state.db.reader)
        .await?;
    let now = now_ms();
    let mut out = Vec::with_capacity(ids.len());
    for (id,) in ids {
        if let Some(s) = load_status(&state.db.reader, id, now).await? {
            out.push(s);
        }
    }
    Ok(Json(out))
}

/// One sweep's progress.
#[utoipa::path(get, path = "/api/v1/sweeps/{id}", tag = "sweeps",
    params(("id" = i64, Path, description = "sweep id")),
    security(("submitter" = [])),
    responses((status = 200, description = "the sweep's progress", body = SweepStatus),
              (status = 401, description = "missing or wrong submitter token", body = ErrorBody),
              (status = 404, description = "no such sweep", body = ErrorBody),
              (status = 422, description = "id is not an integer", body = ErrorBody)))]
#[tracing::instrument(name = "sweep_status", skip(state))]
pub async fn status(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<i64>,
) -> AppResult<Json<SweepStatus>> {
    load_status(&state.db.reader, id, now_ms())
        .await?
        .map(Json)
        .ok_or_else(|| AppError::NotFound(format!("sweep {id} does not exist")))
}

/// Cancel a sweep: queued jobs are cancelled now, running ones at their next heartbeat.
#[utoipa::path(post, path = "/api/v1/sweeps/{id}/cancel", tag = "sweeps",
    params(("id" = i64, Path, description = "sweep id")),
    security(("submitter" = [])),
    responses((status = 200, description = "the sweep after the cancel", body = SweepStatus),
              (status = 401, description = "missing or wrong submitter token", body = ErrorBody),
              (status = 404, description = "no such sweep", body = ErrorBody),
              (status = 422, description = "id is not an integer", body = ErrorBody)))]
#[tracing::instrument(name = "cancel_sweep", skip(state))]
pub async fn cancel(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<i64>,
) -> AppResult<Json<SweepStatus>> {
    let now = now_ms();
    let mut tx = state.db.begin_write().await?;
    let n = queue::cancel_sweep(&mut tx, id, now).await?;
    tx.commit().await?;
    let Some(n) = n else {
        return Err(AppError::NotFound(format!("sweep {id} does not exist")));
    };
    tracing::info!(cancelled_jobs = n, "sweep cancelled");
    // Read our own write through the writer, so the answer reflects the cancel.
    load_status(&state.db.writer, id, now)
        .await?
        .map(Json)
        .ok_or_else(|| AppError::NotFound(format!("sweep {id} does not exist")))
}
