//! Worker endpoints: claim, heartbeat, result, fail (`/api/v1/jobs`).

use axum::extract::State;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use axum::routing::post;
use axum::{Json, Router};
use grainfrac_api::{
    ClaimRequest, ClaimResponse, ErrorBody, FailRequest, FailResponse, HeartbeatRequest,
    HeartbeatResponse, ResultRequest, ResultResponse,
};

use axum::http::HeaderValue;
use axum::http::header::CONTENT_TYPE;

use crate::db::{now_ms, rfc3339};
use crate::error::{AppError, AppResult};
use crate::extract::{ApiJson, ApiPath};
use crate::queue::{self, Completed, Refusal};
use crate::scene_template::SceneTemplate;
use crate::state::AppState;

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

/// Header of a claim's 204: how many jobs are queued (backing off included) or leased in sweeps
/// that are not cancelled ([`queue::pending`]).
pub const PENDING_HEADER: &str = "grainfrac-pending";

fn lease_s(state: &AppState) -> f64 {
    state.queue.lease_ms as f64 / 1000.0
}

/// Lease the next job, or 204 when there is nothing to do.
#[utoipa::path(post, path = "/api/v1/jobs/claim", tag = "workers",
    request_body = ClaimRequest,
    security(("worker" = [])),
    responses((status = 200, description = "a lease", body = ClaimResponse), (status = 204, description = "nothing to lease now",
               headers(("Grainfrac-Pending" = u64, description = "jobs not finished yet: queued (backing off included) or leased, in sweeps that are not cancelled; a worker that means to stop once the queue is drained waits while it is above 0"))),
              (status = 400, description = "malformed JSON", body = ErrorBody),
              (status = 401, description = "missing or wrong worker token", body = ErrorBody),
              (status = 413, description = "body larger than the server's limit", body = ErrorBody),
              (status = 422, description = "invalid worker name, or a wrong or unknown field", body = ErrorBody)))]
#[tracing::instrument(name = "claim", skip_all, fields(worker = %req.worker, job, sweep))]
pub async fn claim(
    State(state): State<AppState>,
    ApiJson(req): ApiJson<ClaimRequest>,
) -> AppResult<Response> {
    if req.worker.trim().is_empty() || req.worker.chars().count() > 200 {
        return Err(AppError::invalid(
            "invalid_field",
            "worker",
            "give a worker name of 1 to 200 characters",
        ));
    }
    let now = now_ms();
    let lease = state.writer.claim(&req.worker, now).await?;
    state.worker_seen(&req.worker, now, lease.is_some());
    let Some(lease) = lease else {
        let pending = queue::pending(&state.db.reader).await?;
        return Ok((
            StatusCode::NO_CONTENT,
            [(PENDING_HEADER, HeaderValue::from(pending))],
        )
            .into_response());
    };
    state
        .metrics
        .claims
        .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let span = tracing::Span::current();
    span.record("job", lease.job);
    span.record("sweep", lease.sweep);
    tracing::debug!(attempt = lease.attempt, "leased");
    let body = state
        .scene_templates
        .get(lease.point, &lease.point_scene)
        .and_then(|template| claim_body(&template, &lease, lease_s(&state)))
        .map_err(|e| AppError::Internal(format!("job {} scene: {e}", lease.job)))?;
    Ok((
        [(CONTENT_TYPE, HeaderValue::from_static("application/json"))],
        body,
    )
        .into_response())
}

/// The fields of [`ClaimResponse`] before its scene, in its order.
#[derive(serde::Serialize)]
struct ClaimHead<'a> {
    job: i64,
    sweep: i64,
    attempt: u32,
    lease_token: &'a str,
    lease_expires_at: String,
    lease_s: f64,
}

/// The JSON of the [`ClaimResponse`] of `lease`, byte for byte what serialising it would give,
/// built from the point's [`SceneTemplate`] instead of a parsed scene.
fn claim_body(
    template: &SceneTemplate,
    lease: &queue::Lease,
    lease_s: f64,
) -> Result<Vec<u8>, serde_json::Error> {
    let mut body = serde_json::to_vec(&ClaimHead {
        job: lease.job,
        sweep: lease.sweep,
        attempt: lease.attempt,
        lease_token: &lease.lease_token,
        lease_expires_at: rfc3339(lease.lease_expires_at),
        lease_s,
    })?;
    // `{…}` → `{…,"scene":SCENE}`
    body.pop();
    body.extend_from_slice(b",\"scene\":");
    template.write(&mut body, lease.seed, lease.realization);
    body.push(b'}');
    Ok(body)
}

/// Extend a lease; 409 when it is lost or the sweep was cancelled.
#[utoipa::path(post, path = "/api/v1/jobs/{job}/heartbeat", tag = "workers",
    params(("job" = i64, Path, description = "job id")),
    request_body = HeartbeatRequest,
    security(("worker" = [])),
    responses((status = 200, description = "the lease, extended", body = HeartbeatResponse),
              (status = 400, description = "malformed JSON", body = ErrorBody),
              (status = 401, description = "missing or wrong worker token", body = ErrorBody),
              (status = 404, description = "no such job", body = ErrorBody),
              (status = 409, description = "lease lost or sweep cancelled", body = ErrorBody),
              (status = 413, description = "body larger than the server's limit", body = ErrorBody),
              (status = 422, description = "job is not an integer, or a wrong, missing or unknown field", body = ErrorBody)))]
#[tracing::instrument(name = "heartbeat", skip_all, fields(job))]
pub async fn heartbeat(
    State(state): State<AppState>,
    ApiPath(job): ApiPath<i64>,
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
    let now = now_ms();
    let expires = state
        .writer
        .heartbeat(job, req.lease_token, req.progress, now)
        .await?
        .map_err(|e| refused(job, e))?;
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
    security(("worker" = [])),
    responses((status = 200, description = "stored, or a repeat of this lease's stored result", body = ResultResponse),
              (status = 400, description = "malformed JSON", body = ErrorBody),
              (status = 401, description = "missing or wrong worker token", body = ErrorBody),
              (status = 404, description = "no such job", body = ErrorBody),
              (status = 409, description = "lease lost or sweep cancelled", body = ErrorBody),
              (status = 413, description = "body larger than the server's limit", body = ErrorBody),
              (status = 422, description = "job is not an integer, the summary does not belong to this job, or a field is invalid", body = ErrorBody)))]
#[tracing::instrument(name = "result", skip_all, fields(job))]
pub async fn result(
    State(state): State<AppState>,
    ApiPath(job): ApiPath<i64>,
    ApiJson(req): ApiJson<ResultRequest>,
) -> AppResult<Json<ResultResponse>> {
    tracing::Span::current().record("job", job);
    let s = &req.summary;
    // E and ν are checked where measured (null for a Brazilian disc).
    for (name, v) in [
        ("summary.peak_stress_mpa", Some(s.peak_stress_mpa)),
        ("summary.youngs_modulus_gpa", s.youngs_modulus_gpa),
        ("summary.poisson_ratio", s.poisson_ratio),
        ("summary.strain_at_peak", Some(s.strain_at_peak)),
        ("summary.wall_s", Some(s.wall_s)),
    ] {
        if v.is_some_and(|v| !v.is_finite()) {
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
    let posted = (req.summary.seed, req.summary.realization);
    let stored = match state
        .writer
        .store_result(job, req, summary_json, now)
        .await?
        .map_err(|e| refused(job, e))?
    {
        Completed::Stored(sweep) => {
            state.bump_generation(sweep);
            state.metrics.result_stored(now);
            true
        }
        Completed::Repeat => false,
        Completed::WrongJob(seed, realization) => {
            return Err(AppError::invalid(
                "wrong_result",
                "summary.realization",
                format!(
                    "job {job} is seed {seed}, realization {realization}; the summary is seed \
                     {}, realization {}",
                    posted.0, posted.1
                ),
            ));
        }
    };
    Ok(Json(ResultResponse { stored }))
}

/// A posted `specimen_svg` must be an SVG document: `<svg …` or `<?xml …` (then with an
/// `<svg` element), leading ASCII whitespace allowed (exactly the pattern of the document's
/// `ResultRequest.specimen_svg`). It is served back as `image/svg+xml`.
fn check_specimen_svg(svg: &str) -> AppResult<()> {
    let head = svg.trim_start_matches(['\t', '\n', '\x0C', '\r', ' ']);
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

/// Give up on a lease: retryable failures are requeued (attempt + 1) unless out of attempts.
#[utoipa::path(post, path = "/api/v1/jobs/{job}/fail", tag = "workers",
    params(("job" = i64, Path, description = "job id")),
    request_body = FailRequest,
    security(("worker" = [])),
    responses((status = 200, description = "the job's new state", body = FailResponse),
              (status = 400, description = "malformed JSON", body = ErrorBody),
              (status = 401, description = "missing or wrong worker token", body = ErrorBody),
              (status = 404, description = "no such job", body = ErrorBody),
              (status = 409, description = "lease lost or sweep cancelled", body = ErrorBody),
              (status = 413, description = "body larger than the server's limit", body = ErrorBody),
              (status = 422, description = "job is not an integer, or a wrong, missing or unknown field", body = ErrorBody)))]
#[tracing::instrument(name = "fail", skip_all, fields(job))]
pub async fn fail(
    State(state): State<AppState>,
    ApiPath(job): ApiPath<i64>,
    ApiJson(req): ApiJson<FailRequest>,
) -> AppResult<Json<FailResponse>> {
    tracing::Span::current().record("job", job);
    let message: String = req.message.chars().take(4000).collect();
    let now = now_ms();
    let (job_state, attempt) = state
        .writer
        .fail(job, req.lease_token, message.clone(), req.retryable, now)
        .await?
        .map_err(|e| refused(job, e))?;
    tracing::info!(state = job_state.as_str(), attempt, %message, "worker reported failure");
    Ok(Json(FailResponse {
        state: job_state,
        attempt,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lease(point_scene: String) -> queue::Lease {
        queue::Lease {
            job: 12,
            sweep: 3,
            point: 7,
            attempt: 2,
            lease_token: "0123456789abcdef0123456789abcdef".into(),
            lease_expires_at: 1_797_039_348_123,
            seed: 42,
            realization: 1_000_003,
            point_scene,
        }
    }

    /// What the claim answered before templates: the ClaimResponse of the parsed scene.
    fn serialised(l: &queue::Lease) -> Vec<u8> {
        serde_json::to_vec(&ClaimResponse {
            job: l.job,
            sweep: l.sweep,
            attempt: l.attempt,
            lease_token: l.lease_token.clone(),
            lease_expires_at: rfc3339(l.lease_expires_at),
            lease_s: 60.0,
            scene: l.scene().unwrap(),
        })
        .unwrap()
    }

    fn templated(l: &queue::Lease) -> Vec<u8> {
        claim_body(&SceneTemplate::new(&l.point_scene).unwrap(), l, 60.0).unwrap()
    }

    #[test]
    fn the_templated_claim_body_is_the_serialised_claim_response() {
        let granite = include_str!("../../../scenes/ucs-granite.json");
        // As stored (compact, keys sorted), with and without seed and realization present.
        let mut v: serde_json::Value = serde_json::from_str(granite).unwrap();
        let with = serde_json::to_string(&v).unwrap();
        v.as_object_mut().unwrap().remove("seed");
        v.as_object_mut().unwrap().remove("realization");
        let without = serde_json::to_string(&v).unwrap();
        for stored in [granite.to_string(), with, without] {
            let l = lease(stored);
            assert!(matches!(
                SceneTemplate::new(&l.point_scene).unwrap(),
                SceneTemplate::Cut { .. }
            ));
            assert_eq!(
                String::from_utf8(templated(&l)).unwrap(),
                String::from_utf8(serialised(&l)).unwrap()
            );
        }
        // A scene that contains a sentinel's digits elsewhere falls back to the parsed scene.
        let l = lease(format!(r#"{{"name":"{}","seed":1}}"#, SceneTemplate::SEED));
        assert!(matches!(
            SceneTemplate::new(&l.point_scene).unwrap(),
            SceneTemplate::Parsed(_)
        ));
        assert_eq!(templated(&l), serialised(&l));
    }
}
