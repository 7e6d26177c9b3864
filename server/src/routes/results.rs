//! Results of a sweep: the per-realization export (JSON or CSV, whole or incremental),
//! per-point statistics, and the stress–strain curve and specimen picture of one realization.

use std::sync::Arc;

use axum::extract::{Path, Query, State};
use axum::http::header::{CACHE_CONTROL, CONTENT_SECURITY_POLICY, CONTENT_TYPE};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::{Json, Router};
use serde::Deserialize;

use crate::csv::to_csv;
use crate::error::{AppError, AppResult};
use crate::results::{ResultRow, load_rows_since, sweep_axes};
use crate::state::AppState;
use crate::stats::StatsResponse;

/// The result routes.
pub fn routes() -> Router<AppState> {
    Router::new()
        .route("/sweeps/{id}/results", get(results))
        .route("/sweeps/{id}/stats", get(stats_handler))
        .route("/sweeps/{id}/jobs/{job}/curve", get(curve))
        .route("/sweeps/{id}/jobs/{job}/specimen.svg", get(specimen))
}

/// `?format=json|csv`.
#[derive(Debug, Deserialize, utoipa::IntoParams)]
pub struct FormatQuery {
    /// `json` (default) or `csv`.
    pub format: Option<String>,
}

/// `?format=json|csv&since=S` of the export.
#[derive(Debug, Deserialize, utoipa::IntoParams)]
pub struct ResultsQuery {
    /// `json` (default) or `csv`.
    pub format: Option<String>,
    /// Only rows stored after the row whose `seq` is S (a non-negative integer; 0 or absent:
    /// every row). Poll with the largest `seq` seen so far to get just the new rows.
    #[param(value_type = Option<i64>, minimum = 0)]
    pub since: Option<String>,
}

impl ResultsQuery {
    /// The `since` cursor: 0 when absent; a 422 naming `since` unless a non-negative integer.
    pub fn since(&self) -> AppResult<i64> {
        match self.since.as_deref() {
            None => Ok(0),
            Some(v) => v
                .trim()
                .parse::<i64>()
                .ok()
                .filter(|n| *n >= 0)
                .ok_or_else(|| {
                    AppError::invalid(
                        "invalid_value",
                        "since",
                        format!("{v:?} is not a result sequence number (an integer >= 0)"),
                    )
                }),
        }
    }
}

fn want_csv(format: Option<&str>) -> AppResult<bool> {
    match format {
        None | Some("json") => Ok(false),
        Some("csv") => Ok(true),
        Some(other) => Err(AppError::BadRequest(format!(
            "format: unknown format {other:?}, expected json or csv"
        ))),
    }
}

/// One row per stored realization, ordered by job; with `since`, only the rows stored after
/// that sequence number.
#[utoipa::path(get, path = "/api/v1/sweeps/{id}/results", tag = "results",
    params(("id" = i64, Path, description = "sweep id"), ResultsQuery),
    responses((status = 200, description = "rows as JSON or CSV", body = [ResultRow]),
              (status = 404, description = "no such sweep"),
              (status = 422, description = "since is not an integer >= 0")))]
#[tracing::instrument(name = "results", skip(state, q))]
pub async fn results(
    State(state): State<AppState>,
    Path(id): Path<i64>,
    Query(q): Query<ResultsQuery>,
) -> AppResult<Response> {
    let csv = want_csv(q.format.as_deref())?;
    let since = q.since()?;
    let axes = sweep_axes(&state.db.reader, id).await?;
    let rows = load_rows_since(&state.db.reader, id, since).await?;
    if csv {
        Ok((
            [(CONTENT_TYPE, "text/csv; charset=utf-8")],
            to_csv(&axes, &rows),
        )
            .into_response())
    } else {
        Ok(Json(rows).into_response())
    }
}

/// Per-point statistics of peak stress, E and ν, the Weibull fit and crack composition.
/// Cached per sweep until its next stored result.
#[utoipa::path(get, path = "/api/v1/sweeps/{id}/stats", tag = "results",
    params(("id" = i64, Path, description = "sweep id")),
    responses((status = 200, body = StatsResponse), (status = 404, description = "no such sweep")))]
#[tracing::instrument(name = "stats", skip(state))]
pub async fn stats_handler(
    State(state): State<AppState>,
    Path(id): Path<i64>,
) -> AppResult<Json<Arc<StatsResponse>>> {
    Ok(Json(state.cached_stats(id).await?))
}

/// The stored `curve.csv` of one realization (`?format=json`: `{column: [values]}`).
#[utoipa::path(get, path = "/api/v1/sweeps/{id}/jobs/{job}/curve", tag = "results",
    params(("id" = i64, Path, description = "sweep id"), ("job" = i64, Path, description = "job id"), FormatQuery),
    responses((status = 200, description = "curve.csv text, or JSON columns"),
              (status = 404, description = "no such job in this sweep, or no curve stored")))]
#[tracing::instrument(name = "curve", skip(state, q))]
pub async fn curve(
    State(state): State<AppState>,
    Path((id, job)): Path<(i64, i64)>,
    Query(q): Query<FormatQuery>,
) -> AppResult<Response> {
    let csv = match q.format.as_deref() {
        None | Some("csv") => true,
        Some("json") => false,
        Some(other) => {
            return Err(AppError::BadRequest(format!(
                "format: unknown format {other:?}, expected csv or json"
            )));
        }
    };
    let curve: Option<Option<String>> =
        sqlx::query_scalar("SELECT curve FROM results WHERE sweep_id = ?1 AND job_id = ?2")
            .bind(id)
            .bind(job)
            .fetch_optional(&state.db.reader)
            .await?;
    let text = curve.flatten().ok_or_else(|| {
        AppError::NotFound(format!("no curve stored for job {job} of sweep {id}"))
    })?;
    if csv {
        return Ok(([(CONTENT_TYPE, "text/csv; charset=utf-8")], text).into_response());
    }
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .unwrap_or("")
        .split(',')
        .map(str::trim)
        .collect();
    let mut cols: Vec<Vec<Option<f64>>> = vec![Vec::new(); header.len()];
    for line in lines.filter(|l| !l.trim().is_empty()) {
        for (i, v) in line.split(',').enumerate().take(header.len()) {
            cols[i].push(v.trim().parse().ok());
        }
    }
    let obj: serde_json::Map<String, serde_json::Value> = header
        .iter()
        .zip(cols)
        .map(|(h, c)| (h.to_string(), serde_json::json!(c)))
        .collect();
    Ok(Json(serde_json::Value::Object(obj)).into_response())
}

/// The stored `specimen.svg` of one realization, byte for byte as its worker posted it, with a
/// Content-Security-Policy that lets no script or outside resource run or load.
#[utoipa::path(get, path = "/api/v1/sweeps/{id}/jobs/{job}/specimen.svg", tag = "results",
    params(("id" = i64, Path, description = "sweep id"), ("job" = i64, Path, description = "job id")),
    responses((status = 200, description = "the specimen picture", content_type = "image/svg+xml", body = String),
              (status = 404, description = "no such job in this sweep, or no picture stored")))]
#[tracing::instrument(name = "specimen", skip(state))]
pub async fn specimen(
    State(state): State<AppState>,
    Path((id, job)): Path<(i64, i64)>,
) -> AppResult<Response> {
    let svg: Option<String> = sqlx::query_scalar(
        "SELECT s.svg FROM specimens s JOIN jobs j ON j.id = s.job_id
         WHERE j.sweep_id = ?1 AND s.job_id = ?2",
    )
    .bind(id)
    .bind(job)
    .fetch_optional(&state.db.reader)
    .await?;
    let svg = svg.ok_or_else(|| {
        AppError::NotFound(format!(
            "no specimen picture stored for job {job} of sweep {id}"
        ))
    })?;
    Ok((
        [
            (CONTENT_TYPE, "image/svg+xml"),
            (
                CONTENT_SECURITY_POLICY,
                "default-src 'none'; style-src 'unsafe-inline'; sandbox",
            ),
            (axum::http::header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
            // A job's picture is stored once and never changes.
            (CACHE_CONTROL, "private, max-age=3600"),
        ],
        svg,
    )
        .into_response())
}
