//! Operations: `/healthz`, `/metrics` (Prometheus text) and `/api/v1/openapi.json` (the
//! dashboard at `/` is [`crate::dashboard`]).

use std::fmt::Write as _;
use std::sync::atomic::Ordering;

use axum::extract::State;
use axum::http::header::CONTENT_TYPE;
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::{Json, Router};
use grainfrac_api as api;
use utoipa::OpenApi;

use crate::db::now_ms;
use crate::error::{AppError, AppResult};
use crate::state::AppState;

/// Routes outside `/api/v1`.
pub fn routes() -> Router<AppState> {
    Router::new()
        .route("/healthz", get(healthz))
        .route("/metrics", get(metrics))
}

/// Open routes inside `/api/v1`.
pub fn api_routes() -> Router<AppState> {
    Router::new().route("/openapi.json", get(openapi))
}

/// The OpenAPI document of this server, generated from the handlers.
#[derive(OpenApi)]
#[openapi(
    info(title = "grainfrac sweep server", description = "Sweeps, job queue and statistics of grainfrac. \
        Request and response bodies are the serde types of grainfrac_api."),
    paths(
        crate::routes::sweeps::submit, crate::routes::sweeps::list, crate::routes::sweeps::status,
        crate::routes::sweeps::cancel, crate::routes::sweeps::jobs,
        crate::routes::results::results, crate::routes::results::stats_handler,
        crate::routes::results::curve, crate::routes::results::specimen,
        crate::routes::jobs::claim, crate::routes::jobs::heartbeat, crate::routes::jobs::result,
        crate::routes::jobs::fail,
        healthz, metrics,
    ),
    components(schemas(
        crate::stats::StatsResponse, crate::results::ResultRow, crate::routes::results::Format, crate::routes::results::StatsFormat,
        api::ClaimRequest, api::ClaimResponse, api::HeartbeatRequest, api::HeartbeatResponse,
        api::ResultRequest, api::ResultResponse, api::FailRequest, api::FailResponse,
        api::SweepRequest, api::SweepCreated, api::SweepStatus, api::StateCounts, api::Axis,
        api::Sampling, api::JobState, api::ErrorBody, api::ErrorDetail,
        grainfrac_core::summary::Summary, grainfrac_core::summary::CrackCounts,
        grainfrac_core::summary::ModeCounts, grainfrac_core::summary::EnergyBudget,
        grainfrac_core::summary::CrackStates, grainfrac_core::summary::CrackState,
        grainfrac_core::summary::KranzCounts, grainfrac_core::summary::KranzCount,
    )),
    modifiers(&BearerAuth),
)]
pub struct ApiDoc;

/// Adds the two bearer-token security schemes: `submitter` (sweeps, results, statistics) and
/// `worker` (the job queue). A server started without a token leaves its routes open.
struct BearerAuth;

impl utoipa::Modify for BearerAuth {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        use utoipa::openapi::security::{HttpAuthScheme, HttpBuilder, SecurityScheme};
        let components = openapi.components.get_or_insert_with(Default::default);
        for (name, what) in [
            (
                "submitter",
                "`Authorization: Bearer <submitter token>` (--submitter-token): every \
                 /api/v1/sweeps request",
            ),
            (
                "worker",
                "`Authorization: Bearer <worker token>` (--worker-token): every /api/v1/jobs \
                 request",
            ),
        ] {
            components.add_security_scheme(
                name,
                SecurityScheme::Http(
                    HttpBuilder::new()
                        .scheme(HttpAuthScheme::Bearer)
                        .description(Some(what))
                        .build(),
                ),
            );
        }
    }
}

async fn openapi() -> Json<utoipa::openapi::OpenApi> {
    Json(ApiDoc::openapi())
}

/// 200 when the database answers.
#[utoipa::path(get, path = "/healthz", tag = "operations",
    responses((status = 200, description = "ok"), (status = 500, description = "database unavailable")))]
pub async fn healthz(State(state): State<AppState>) -> AppResult<Json<serde_json::Value>> {
    let one: i64 = sqlx::query_scalar("SELECT 1")
        .fetch_one(&state.db.reader)
        .await?;
    Ok(Json(serde_json::json!({"status": "ok", "db": one == 1})))
}

/// Prometheus text exposition: jobs by state, active leases, results, lease expiries.
#[utoipa::path(get, path = "/metrics", tag = "operations",
    responses((status = 200, description = "Prometheus text format 0.0.4")))]
pub async fn metrics(State(state): State<AppState>) -> AppResult<Response> {
    let now = now_ms();
    let by_state: Vec<(String, i64)> =
        sqlx::query_as("SELECT state, COUNT(*) FROM jobs GROUP BY state")
            .fetch_all(&state.db.reader)
            .await?;
    let active: i64 = sqlx::query_scalar(
        "SELECT COUNT(*) FROM jobs WHERE state = 'running' AND lease_expires_at > ?1",
    )
    .bind(now)
    .fetch_one(&state.db.reader)
    .await?;
    let workers: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM workers WHERE last_seen > ?1")
        .bind(now - 5 * 60_000)
        .fetch_one(&state.db.reader)
        .await?;
    let m = &state.metrics;
    let mut out = String::new();
    out.push_str("# HELP grainfrac_jobs Jobs by state.\n# TYPE grainfrac_jobs gauge\n");
    for s in grainfrac_api::JobState::ALL {
        let n = by_state
            .iter()
            .find(|(k, _)| k == s.as_str())
            .map(|(_, n)| *n)
            .unwrap_or(0);
        let _ = writeln!(out, "grainfrac_jobs{{state=\"{}\"}} {n}", s.as_str());
    }
    let _ = writeln!(
        out,
        "# HELP grainfrac_active_leases Running jobs whose lease has not expired.\n\
         # TYPE grainfrac_active_leases gauge\ngrainfrac_active_leases {active}"
    );
    let _ = writeln!(
        out,
        "# HELP grainfrac_workers_seen Workers that claimed in the last 5 minutes.\n\
         # TYPE grainfrac_workers_seen gauge\ngrainfrac_workers_seen {workers}"
    );
    let _ = writeln!(
        out,
        "# HELP grainfrac_results_total Results stored since start-up.\n\
         # TYPE grainfrac_results_total counter\ngrainfrac_results_total {}",
        m.results.load(Ordering::Relaxed)
    );
    let _ = writeln!(
        out,
        "# HELP grainfrac_results_per_second Results stored per second, mean of the last minute.\n\
         # TYPE grainfrac_results_per_second gauge\ngrainfrac_results_per_second {}",
        m.results_per_second(now)
    );
    let _ = writeln!(
        out,
        "# HELP grainfrac_claims_total Leases granted since start-up.\n\
         # TYPE grainfrac_claims_total counter\ngrainfrac_claims_total {}",
        m.claims.load(Ordering::Relaxed)
    );
    let w = state.writer.counts();
    let _ = writeln!(
        out,
        "# HELP grainfrac_write_batches_total Write transactions of the group-commit writer.\n\
         # TYPE grainfrac_write_batches_total counter\ngrainfrac_write_batches_total {}",
        w.batches.load(Ordering::Relaxed)
    );
    let _ = writeln!(
        out,
        "# HELP grainfrac_write_ops_total Claims, heartbeats, results, fails and reaper passes \
         committed by the writer.\n\
         # TYPE grainfrac_write_ops_total counter\ngrainfrac_write_ops_total {}",
        w.ops.load(Ordering::Relaxed)
    );
    let _ = writeln!(
        out,
        "# HELP grainfrac_lease_expiries_total Leases that ran out since start-up.\n\
         # TYPE grainfrac_lease_expiries_total counter\ngrainfrac_lease_expiries_total {}",
        m.lease_expiries.load(Ordering::Relaxed)
    );
    Ok(([(CONTENT_TYPE, "text/plain; version=0.0.4")], out).into_response())
}

/// JSON 405 for a known path with a method it does not have (`Allow` lists those it has).
pub async fn method_not_allowed(method: axum::http::Method, uri: axum::http::Uri) -> AppError {
    AppError::MethodNotAllowed(format!("{} does not answer {method}", uri.path()))
}

/// JSON 404 for unknown routes.
pub async fn not_found(uri: axum::http::Uri) -> AppError {
    AppError::NotFound(format!("no route {}", uri.path()))
}
