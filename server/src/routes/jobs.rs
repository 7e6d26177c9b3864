//! Worker endpoints: claim, heartbeat, result, fail (`/api/v1/jobs`).

use axum::extract::{Path, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use axum::routing::post;
use axum::{Json, Router};
use grainfrac_core::wire::{
    ClaimRequest, ClaimResponse, ErrorBody, FailRequest, FailResponse, HeartbeatRequest,
    HeartbeatResponse, ResultRequest, ResultResponse,
};

use crate::AppState;
use crate::db::{now_ms, rfc3339};
use crate::error::{AppError, AppResult};
use crate::extract::ApiJson;
use crate::queue::{self, Completed, Refusal};
use sqlx::SqliteConnection;

/// The worker routes.
pub fn routes() -> Router<AppState> {
    Router::new()
        .route("/jobs/claim", post(claim))
        .route("/jobs/{job}/heartbeat", post(heartbeat))
        .route("/jobs/{job}/result", post(result))
        .route("/jobs/{job}/fail", post(fail))
}

fn refused(job: i64, r: Refusal) -> AppError {
    match r {
        Refusal::NotFound => AppError::NotFound(format!("job {job} does not exist")),
        Refusal::LeaseLost => AppError::Conflict {
            code: "lease_lost",
            message: format!(
                "job {job}: this lease is no longer valid (expired, or the job was leased again); \
                 drop the work"
            ),
        },
        Refusal::Cancelled => AppError::Conflict {
            code: "sweep_cancelled",
            message: format!("job {job}: its sweep was cancelled; stop the work"),
        },
    }
}

fn lease_s(state: &AppState) -> f64 {
    state.queue.lease_ms as f64 / 1000.0
}

/// Lease the next job, or 204 when there is nothing to do.
#[utoipa::path(post, path = "/api/v1/jobs/claim", tag = "workers",
    request_body = ClaimRequest,
    responses((status = 200, description = "a lease", body = ClaimResponse), (status = 204, description = "nothing to do"),
              (status = 401, description = "missing or wrong worker token", body = ErrorBody),
              (status = 422, description = "invalid worker name", body = ErrorBody)))]
#[tracing::instrument(name = "claim", skip_all, fields(worker = %req.worker, job, sweep))]
pub async fn claim(
    State(state): State<AppState>,
    ApiJson(req): ApiJson<ClaimRequest>,
) -> AppResult<Response> {
    if req.worker.trim().is_empty() || req.worker.len() > 200 {
        return Err(AppError::invalid(
            "invalid_field",
            "worker",
            "give a worker name of 1 to 200 characters",
        ));
    }
    let token = queue::new_token();
    let now = now_ms();
    let cfg = state.queue;
    let (lease, (worker, _)) = state
        .writer
        .run((req.worker, token), move |c, (worker, token)| {
            Box::pin(async move { queue::claim(c, &cfg, worker, token, now).await })
        })
        .await?;
    state.worker_seen(&worker, now, lease.is_some());
    let Some(lease) = lease else {
        return Ok(StatusCode::NO_CONTENT.into_response());
    };
    state
        .metrics
        .claims
        .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let span = tracing::Span::current();
    span.record("job", lease.job);
    span.record("sweep", lease.sweep);
    tracing::debug!(attempt = lease.attempt, "leased");
    let scene = lease
        .scene()
        .map_err(|e| AppError::Internal(format!("job {} scene: {e}", lease.job)))?;
    Ok(Json(ClaimResponse {
        job: lease.job,
        sweep: lease.sweep,
        attempt: lease.attempt,
        lease_token: lease.lease_token,
        lease_expires_at: rfc3339(lease.lease_expires_at),
        lease_s: lease_s(&state),
        scene,
    })
    .into_response())
}

/// Extend a lease; 409 when it is lost or the sweep was cancelled.
#[utoipa::path(post, path = "/api/v1/jobs/{job}/heartbeat", tag = "workers",
    params(("job" = i64, Path, description = "job id")),
    request_body = HeartbeatRequest,
    responses((status = 200, description = "the lease, extended", body = HeartbeatResponse),
              (status = 409, description = "lease lost or sweep cancelled", body = ErrorBody),
              (status = 404, description = "no such job", body = ErrorBody)))]
#[tracing::instrument(name = "heartbeat", skip_all, fields(job))]
pub async fn heartbeat(
    State(state): State<AppState>,
    Path(job): Path<i64>,
    ApiJson(req): ApiJson<HeartbeatRequest>,
) -> AppResult<Json<HeartbeatResponse>> {
    tracing::Span::current().record("job", job);
    if let Some(p) = req.progress
        && !p.is_finite()
    {
        return Err(AppError::invalid(
            "invalid_field",
            "progress",
            "must be a number in [0, 1]",
        ));
    }
    let (cfg, now) = (state.queue, now_ms());
    let (r, _) = state
        .writer
        .run(req, move |c, req| {
            Box::pin(async move {
                queue::heartbeat(c, &cfg, job, &req.lease_token, req.progress, now).await
            })
        })
        .await?;
    let expires = r.map_err(|e| refused(job, e))?;
    Ok(Json(HeartbeatResponse {
        lease_expires_at: rfc3339(expires),
        lease_s: lease_s(&state),
    }))
}

/// Store a result (and its specimen picture, when posted, in the same transaction). A repeat
/// by the same lease is 200 with `stored: false` and stores nothing new; a stale lease is 409
/// and changes nothing.
#[utoipa::path(post, path = "/api/v1/jobs/{job}/result", tag = "workers",
    params(("job" = i64, Path, description = "job id")),
    request_body = ResultRequest,
    responses((status = 200, description = "stored, or a repeat of this lease's stored result", body = ResultResponse),
              (status = 409, description = "lease lost or sweep cancelled", body = ErrorBody),
              (status = 413, description = "body larger than the server's limit", body = ErrorBody),
              (status = 422, description = "summary does not belong to this job, or a field is invalid", body = ErrorBody)))]
#[tracing::instrument(name = "result", skip_all, fields(job))]
pub async fn result(
    State(state): State<AppState>,
    Path(job): Path<i64>,
    ApiJson(req): ApiJson<ResultRequest>,
) -> AppResult<Json<ResultResponse>> {
    tracing::Span::current().record("job", job);
    let s = &req.summary;
    for (name, v) in [
        ("summary.peak_stress_mpa", s.peak_stress_mpa),
        ("summary.youngs_modulus_gpa", s.youngs_modulus_gpa),
        ("summary.poisson_ratio", s.poisson_ratio),
        ("summary.strain_at_peak", s.strain_at_peak),
        ("summary.wall_s", s.wall_s),
    ] {
        if !v.is_finite() {
            return Err(AppError::invalid(
                "invalid_field",
                name,
                "must be a finite number",
            ));
        }
    }
    if let Some(svg) = req.specimen_svg.as_deref() {
        check_specimen_svg(svg)?;
    }
    let summary_json = serde_json::to_string(&req.summary)
        .map_err(|e| AppError::Internal(format!("summary serialisation: {e}")))?;
    let now = now_ms();
    let (r, (req, _)) = state
        .writer
        .run((req, summary_json), move |c, (req, summary_json)| {
            Box::pin(store_result(c, job, req, summary_json, now))
        })
        .await?;
    let stored = match r.map_err(|e| refused(job, e))? {
        Completed::Stored(sweep) => {
            state.bump_generation(sweep);
            state.metrics.result_stored(now);
            true
        }
        Completed::Repeat => false,
        Completed::WrongJob(seed, realization) => {
            let s = &req.summary;
            return Err(AppError::invalid(
                "wrong_result",
                "summary.realization",
                format!(
                    "job {job} is seed {seed}, realization {realization}; the summary is seed \
                     {}, realization {}",
                    s.seed, s.realization
                ),
            ));
        }
    };
    Ok(Json(ResultResponse { stored }))
}

/// A posted `specimen_svg` must be an SVG document: `<svg …` or `<?xml …` (then with an
/// `<svg` element), leading whitespace allowed. It is served back as `image/svg+xml`.
fn check_specimen_svg(svg: &str) -> AppResult<()> {
    let head = svg.trim_start();
    let is_svg = head.starts_with("<svg") || (head.starts_with("<?xml") && head.contains("<svg"));
    if is_svg {
        Ok(())
    } else {
        Err(AppError::invalid(
            "invalid_field",
            "specimen_svg",
            "must be an SVG document (starting with <svg or <?xml); leave it out when there is no picture",
        ))
    }
}

/// Everything a validated result post writes, inside the writer's batch transaction:
/// the job's state, the result row, its specimen picture and the point's aggregates
/// ([`queue::complete_with_specimen`]), so they commit or vanish together.
async fn store_result(
    conn: &mut SqliteConnection,
    job: i64,
    req: &ResultRequest,
    summary_json: &str,
    now: i64,
) -> Result<Result<Completed, Refusal>, sqlx::Error> {
    queue::complete_with_specimen(
        conn,
        job,
        &req.lease_token,
        &req.summary,
        summary_json,
        req.curve.as_deref(),
        req.specimen_svg.as_deref(),
        now,
    )
    .await
}

/// Give up on a lease: retryable failures are requeued (attempt + 1) unless out of attempts.
#[utoipa::path(post, path = "/api/v1/jobs/{job}/fail", tag = "workers",
    params(("job" = i64, Path, description = "job id")),
    request_body = FailRequest,
    responses((status = 200, description = "the job's new state", body = FailResponse),
              (status = 409, description = "lease lost", body = ErrorBody)))]
#[tracing::instrument(name = "fail", skip_all, fields(job))]
pub async fn fail(
    State(state): State<AppState>,
    Path(job): Path<i64>,
    ApiJson(req): ApiJson<FailRequest>,
) -> AppResult<Json<FailResponse>> {
    tracing::Span::current().record("job", job);
    let message: String = req.message.chars().take(4000).collect();
    let now = now_ms();
    let (r, (_, message)) = state
        .writer
        .run((req, message), move |c, (req, message)| {
            Box::pin(queue::fail(
                c,
                job,
                &req.lease_token,
                message,
                req.retryable,
                now,
            ))
        })
        .await?;
    let (job_state, attempt) = r.map_err(|e| refused(job, e))?;
    tracing::info!(state = job_state.as_str(), attempt, %message, "worker reported failure");
    Ok(Json(FailResponse {
        state: job_state,
        attempt,
    }))
}
