//! Results of a sweep: the per-realization export (JSON or CSV, whole or incremental),
//! per-point statistics, and the stress–strain curve and specimen picture of one realization.

use std::sync::Arc;

use axum::extract::State;
use axum::http::header::{CACHE_CONTROL, CONTENT_SECURITY_POLICY, CONTENT_TYPE};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::{Json, Router};
use serde::Deserialize;

use crate::csv::to_csv;
use crate::error::{AppError, AppResult};
use crate::extract::{ApiPath, ApiQuery};
use crate::results::{ResultRow, load_rows_since, sweep_axes};
use crate::state::AppState;
use crate::stats::StatsResponse;
use grainfrac_api::ErrorBody;

/// The result routes.
pub fn routes() -> Router<AppState> {
    Router::new()
        .route("/sweeps/{id}/results", get(results))
        .route("/sweeps/{id}/stats", get(stats_handler))
        .route("/sweeps/{id}/jobs/{job}/curve", get(curve))
        .route("/sweeps/{id}/jobs/{job}/specimen.svg", get(specimen))
}

/// The two formats of the export and the curve (`?format=`), for the document; the handlers
/// read the parameter as text so that a wrong value is a 422 naming `format`.
#[derive(Debug, Clone, Copy, serde::Serialize, utoipa::ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// JSON.
    Json,
    /// CSV (`text/csv`).
    Csv,
}

/// `?format=csv|json` of the curve.
#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct FormatQuery {
    /// `csv` (default) or `json`; anything else is a 422 naming `format`.
    #[param(value_type = Format, required = false)]
    pub format: Option<String>,
}

/// The one format of the statistics (`?format=json`), for the document: there is no CSV.
#[derive(Debug, Clone, Copy, serde::Serialize, utoipa::ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum StatsFormat {
    /// JSON.
    Json,
}

/// `?format=json` of the statistics, which have no CSV form.
#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct StatsQuery {
    /// `json` (the default and the only form). `csv` and anything else are a 422 naming
    /// `format`: the per-realization CSV is `/results?format=csv`.
    #[param(value_type = StatsFormat, required = false)]
    pub format: Option<String>,
}

/// `?format=json|csv&since=S` of the export.
#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct ResultsQuery {
    /// `json` (default) or `csv`; anything else is a 422 naming `format`.
    #[param(value_type = Format, required = false)]
    pub format: Option<String>,
    /// Only rows stored after the row whose `seq` is S (a non-negative integer; 0 or absent:
    /// every row). Poll with the largest `seq` seen so far to get just the new rows.
    #[param(value_type = i64, required = false, minimum = 0)]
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

/// `?format=`: whether CSV was asked for (`default` when absent); a 422 naming `format` for
/// anything but `json` and `csv`.
fn want_csv(format: Option<&str>, default: Format) -> AppResult<bool> {
    match format.map(str::trim) {
        None => Ok(matches!(default, Format::Csv)),
        Some("json") => Ok(false),
        Some("csv") => Ok(true),
        Some(other) => Err(AppError::invalid(
            "invalid_value",
            "format",
            format!("unknown format {other:?}, expected json or csv"),
        )),
    }
}

/// One row per stored realization, ordered by job; with `since`, only the rows stored after
/// that sequence number.
#[utoipa::path(get, path = "/api/v1/sweeps/{id}/results", tag = "results",
    params(("id" = i64, Path, description = "sweep id"), ResultsQuery),
    security(("submitter" = [])),
    responses((status = 200, description = "rows as JSON, or as CSV with `format=csv` (a header line, then one line per row)",
                  content((Vec<ResultRow> = "application/json"), (String = "text/csv"))),
              (status = 401, description = "missing or wrong submitter token", body = ErrorBody),
              (status = 404, description = "no such sweep", body = ErrorBody),
              (status = 422, description = "id is not an integer, format is not json or csv, or since is not an integer >= 0 (naming the parameter)", body = ErrorBody)))]
#[tracing::instrument(name = "results", skip(state, q))]
pub async fn results(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    ApiQuery(q): ApiQuery<ResultsQuery>,
) -> AppResult<Response> {
    let csv = want_csv(q.format.as_deref(), Format::Json)?;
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
/// Cached per sweep until its next stored result. Every 95 % CI says whether it is meaningful
/// (`ci95_meaningful`: n ≥ `min_n.ci95` = 5) and so does the Weibull fit (`weibull.meaningful`:
/// n ≥ `min_n.weibull` = 10); below those the numbers are still given. JSON only.
#[utoipa::path(get, path = "/api/v1/sweeps/{id}/stats", tag = "results",
    params(("id" = i64, Path, description = "sweep id"), StatsQuery),
    security(("submitter" = [])),
    responses((status = 200, description = "per-point statistics", body = StatsResponse),
              (status = 401, description = "missing or wrong submitter token", body = ErrorBody),
              (status = 404, description = "no such sweep", body = ErrorBody),
              (status = 422, description = "id is not an integer, or format is not json (there is no CSV of the statistics; the per-realization CSV is /results?format=csv), naming the parameter", body = ErrorBody)))]
#[tracing::instrument(name = "stats", skip(state, q))]
pub async fn stats_handler(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    ApiQuery(q): ApiQuery<StatsQuery>,
) -> AppResult<Json<Arc<StatsResponse>>> {
    match q.format.as_deref().map(str::trim) {
        None | Some("json") => {}
        Some(other) => {
            return Err(AppError::invalid(
                "invalid_value",
                "format",
                format!(
                    "unknown format {other:?}: statistics are JSON only (format=json); \
                     the per-realization CSV is /api/v1/sweeps/{id}/results?format=csv"
                ),
            ));
        }
    }
    Ok(Json(state.cached_stats(id).await?))
}

/// The stored `curve.csv` of one realization (`?format=json`: `{column: [values]}`).
#[utoipa::path(get, path = "/api/v1/sweeps/{id}/jobs/{job}/curve", tag = "results",
    params(("id" = i64, Path, description = "sweep id"), ("job" = i64, Path, description = "job id"), FormatQuery),
    security(("submitter" = [])),
    responses((status = 200, description = "curve.csv text, or with `format=json` an object of columns (`{column: [number or null]}`)",
                  content((String = "text/csv"), (std::collections::HashMap<String, Vec<Option<f64>>> = "application/json"))),
              (status = 401, description = "missing or wrong submitter token", body = ErrorBody),
              (status = 404, description = "no such job in this sweep, or no curve stored", body = ErrorBody),
              (status = 422, description = "id or job is not an integer, or format is not csv or json (naming the parameter)", body = ErrorBody)))]
#[tracing::instrument(name = "curve", skip(state, q))]
pub async fn curve(
    State(state): State<AppState>,
    ApiPath((id, job)): ApiPath<(i64, i64)>,
    ApiQuery(q): ApiQuery<FormatQuery>,
) -> AppResult<Response> {
    let csv = want_csv(q.format.as_deref(), Format::Csv)?;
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
    security(("submitter" = [])),
    responses((status = 200, description = "the specimen picture", content_type = "image/svg+xml", body = String),
              (status = 401, description = "missing or wrong submitter token", body = ErrorBody),
              (status = 404, description = "no such job in this sweep, or no picture stored", body = ErrorBody),
              (status = 422, description = "id or job is not an integer (naming the parameter)", body = ErrorBody)))]
#[tracing::instrument(name = "specimen", skip(state))]
pub async fn specimen(
    State(state): State<AppState>,
    ApiPath((id, job)): ApiPath<(i64, i64)>,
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
