//! Results of a sweep: the per-realization export (JSON or CSV, whole or incremental),
//! per-point statistics, and the stress–strain curve and specimen picture of one realization.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::sync::Arc;

use axum::extract::{Path, Query, State};
use axum::http::header::{CACHE_CONTROL, CONTENT_SECURITY_POLICY, CONTENT_TYPE};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::{Json, Router};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sqlx::{Row, SqlitePool};
use utoipa::ToSchema;

use crate::AppState;
use crate::error::{AppError, AppResult};
use crate::stats::{self, Describe, Sums};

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

/// Broken joints of one boundary kind by mode.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, ToSchema)]
pub struct ModeRow {
    /// Mode I (opening).
    pub mode_i: u64,
    /// Mode II (sliding).
    pub mode_ii: u64,
    /// Mixed mode.
    pub mixed: u64,
}

/// Broken joints by boundary kind and mode.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, ToSchema)]
pub struct CrackRow {
    /// Inside grains.
    pub intraphase: ModeRow,
    /// Between grains of one mineral.
    pub homophase: ModeRow,
    /// Between minerals.
    pub interphase: ModeRow,
    /// All nine together.
    pub total: u64,
}

/// One row of the export: one realization.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct ResultRow {
    /// Job id.
    pub job: i64,
    /// Storage sequence number: grows with every result the server stores (over all sweeps),
    /// so rows stored later have larger values; the cursor of `?since=`.
    pub seq: i64,
    /// Point id.
    pub point: i64,
    /// The point's parameter values, `{axis path: value}`.
    #[schema(value_type = Object)]
    pub params: serde_json::Value,
    /// Scene seed.
    pub seed: i64,
    /// Realization index.
    pub realization: i64,
    /// Attempt that produced it.
    pub attempt: i64,
    /// Peak stress, MPa.
    pub peak_stress_mpa: f64,
    /// Young's modulus, GPa.
    pub youngs_modulus_gpa: f64,
    /// Poisson's ratio.
    pub poisson_ratio: f64,
    /// Axial strain at the peak.
    pub strain_at_peak: f64,
    /// Crack initiation stress, MPa.
    pub crack_initiation_mpa: Option<f64>,
    /// Crack damage stress, MPa.
    pub crack_damage_mpa: Option<f64>,
    /// Broken joints.
    pub cracks: CrackRow,
    /// Wall time of the realization, s.
    pub wall_s: f64,
    /// Why the run stopped.
    pub stopped_because: String,
    /// Worker that ran it.
    pub worker: Option<String>,
}

async fn sweep_axes(pool: &SqlitePool, id: i64) -> AppResult<Vec<String>> {
    let axes: Option<String> = sqlx::query_scalar("SELECT axes FROM sweeps WHERE id = ?1")
        .bind(id)
        .fetch_optional(pool)
        .await?;
    let axes = axes.ok_or_else(|| AppError::NotFound(format!("sweep {id} does not exist")))?;
    let axes: Vec<grainfrac_api::Axis> = serde_json::from_str(&axes)
        .map_err(|e| AppError::Internal(format!("sweep {id} axes: {e}")))?;
    Ok(axes.into_iter().map(|a| a.path).collect())
}

fn crack_row(r: &sqlx::sqlite::SqliteRow, offset: usize) -> CrackRow {
    let g = |i: usize| r.get::<i64, _>(offset + i) as u64;
    let c = CrackRow {
        intraphase: ModeRow {
            mode_i: g(0),
            mode_ii: g(1),
            mixed: g(2),
        },
        homophase: ModeRow {
            mode_i: g(3),
            mode_ii: g(4),
            mixed: g(5),
        },
        interphase: ModeRow {
            mode_i: g(6),
            mode_ii: g(7),
            mixed: g(8),
        },
        total: 0,
    };
    CrackRow {
        total: (0..9).map(g).sum(),
        ..c
    }
}

/// Every stored result of a sweep, one row per realization, ordered by job.
pub async fn load_rows(pool: &SqlitePool, id: i64) -> AppResult<Vec<ResultRow>> {
    load_rows_since(pool, id, 0).await
}

/// The results of a sweep stored after sequence number `since` (`results.id`: one writer
/// assigns it in commit order and a reader sees a committed prefix, so polling with the
/// largest `seq` seen misses nothing, whichever jobs finish first), ordered by job.
pub async fn load_rows_since(pool: &SqlitePool, id: i64, since: i64) -> AppResult<Vec<ResultRow>> {
    let rows = sqlx::query(
        "SELECT r.job_id, r.point_id, p.params, r.seed, r.realization, r.attempt,
                r.peak_stress_mpa, r.youngs_modulus_gpa, r.poisson_ratio, r.strain_at_peak,
                r.crack_initiation_mpa, r.crack_damage_mpa, r.wall_s, r.stopped_because, r.worker,
                r.intraphase_mode_i, r.intraphase_mode_ii, r.intraphase_mixed,
                r.homophase_mode_i, r.homophase_mode_ii, r.homophase_mixed,
                r.interphase_mode_i, r.interphase_mode_ii, r.interphase_mixed, r.id
         FROM results r JOIN points p ON p.id = r.point_id
         WHERE r.sweep_id = ?1 AND r.id > ?2 ORDER BY r.job_id",
    )
    .bind(id)
    .bind(since)
    .fetch_all(pool)
    .await?;
    let mut params_cache: HashMap<i64, serde_json::Value> = HashMap::new();
    rows.iter()
        .map(|r| {
            let point: i64 = r.get(1);
            let params = match params_cache.get(&point) {
                Some(v) => v.clone(),
                None => {
                    let v: serde_json::Value = serde_json::from_str(r.get::<&str, _>(2))
                        .map_err(|e| AppError::Internal(format!("point {point} params: {e}")))?;
                    params_cache.insert(point, v.clone());
                    v
                }
            };
            Ok(ResultRow {
                job: r.get(0),
                seq: r.get(24),
                point,
                params,
                seed: r.get(3),
                realization: r.get(4),
                attempt: r.get(5),
                peak_stress_mpa: r.get(6),
                youngs_modulus_gpa: r.get(7),
                poisson_ratio: r.get(8),
                strain_at_peak: r.get(9),
                crack_initiation_mpa: r.get(10),
                crack_damage_mpa: r.get(11),
                wall_s: r.get(12),
                stopped_because: r.get(13),
                worker: r.get(14),
                cracks: crack_row(r, 15),
            })
        })
        .collect()
}

/// Quote a CSV field when it needs it (RFC 4180).
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn csv_value(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::String(s) => csv_field(s),
        serde_json::Value::Null => String::new(),
        other => csv_field(&other.to_string()),
    }
}

fn opt(v: Option<f64>) -> String {
    v.map(|x| x.to_string()).unwrap_or_default()
}

/// Render rows as CSV: one column per axis path after `job,point`.
pub fn to_csv(axes: &[String], rows: &[ResultRow]) -> String {
    let mut out = String::from("job,point");
    for a in axes {
        out.push(',');
        out.push_str(&csv_field(a));
    }
    out.push_str(
        ",seed,realization,attempt,peak_stress_mpa,youngs_modulus_gpa,poisson_ratio,strain_at_peak,\
         crack_initiation_mpa,crack_damage_mpa,\
         intraphase_mode_i,intraphase_mode_ii,intraphase_mixed,\
         homophase_mode_i,homophase_mode_ii,homophase_mixed,\
         interphase_mode_i,interphase_mode_ii,interphase_mixed,cracks_total,\
         wall_s,stopped_because,worker\n",
    );
    for r in rows {
        let _ = write!(out, "{},{}", r.job, r.point);
        for a in axes {
            out.push(',');
            out.push_str(&csv_value(
                r.params.get(a).unwrap_or(&serde_json::Value::Null),
            ));
        }
        let c = &r.cracks;
        let _ = writeln!(
            out,
            ",{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.seed,
            r.realization,
            r.attempt,
            r.peak_stress_mpa,
            r.youngs_modulus_gpa,
            r.poisson_ratio,
            r.strain_at_peak,
            opt(r.crack_initiation_mpa),
            opt(r.crack_damage_mpa),
            c.intraphase.mode_i,
            c.intraphase.mode_ii,
            c.intraphase.mixed,
            c.homophase.mode_i,
            c.homophase.mode_ii,
            c.homophase.mixed,
            c.interphase.mode_i,
            c.interphase.mode_ii,
            c.interphase.mixed,
            c.total,
            r.wall_s,
            csv_field(&r.stopped_because),
            csv_field(r.worker.as_deref().unwrap_or("")),
        );
    }
    out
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

/// Weibull fit of peak stress.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, ToSchema)]
pub struct WeibullOut {
    /// Weibull modulus (shape) m.
    pub modulus: f64,
    /// Scale, MPa.
    pub scale_mpa: f64,
}

/// Fractions of all broken joints at a point.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct CrackFractions {
    /// By boundary kind: intraphase, homophase, interphase.
    pub by_kind: HashMap<String, f64>,
    /// By mode: mode_i, mode_ii, mixed.
    pub by_mode: HashMap<String, f64>,
}

/// Statistics of one point.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct PointStats {
    /// Point id.
    pub point: i64,
    /// Index of the point within the sweep.
    pub index: i64,
    /// The point's parameter values.
    #[schema(value_type = Object)]
    pub params: serde_json::Value,
    /// Results stored for this point.
    pub n: u64,
    /// Peak stress, MPa.
    pub peak_stress_mpa: Describe,
    /// Young's modulus, GPa.
    pub youngs_modulus_gpa: Describe,
    /// Poisson's ratio.
    pub poisson_ratio: Describe,
    /// Maximum-likelihood Weibull fit of peak stress (null below two distinct values).
    pub weibull: Option<WeibullOut>,
    /// Broken joints summed over the point's realizations.
    pub cracks: CrackRow,
    /// Mean broken joints per realization.
    pub cracks_per_realization: Option<f64>,
    /// Crack composition (null when no joint broke).
    pub crack_fractions: Option<CrackFractions>,
}

/// `GET /sweeps/{id}/stats`.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct StatsResponse {
    /// Sweep id.
    pub sweep: i64,
    /// Axis paths, in submission order.
    pub axes: Vec<String>,
    /// One entry per point, in point order.
    pub points: Vec<PointStats>,
}

fn sums(r: &sqlx::sqlite::SqliteRow, at: usize) -> Sums {
    Sums {
        n: r.get::<i64, _>("n") as u64,
        sum: r.get(at),
        sum_sq: r.get(at + 1),
        min: r.get(at + 2),
        max: r.get(at + 3),
    }
}

/// Decode little-endian f64 bytes.
fn f64s(bytes: &[u8]) -> Vec<f64> {
    bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect()
}

/// Compute a sweep's statistics. Count, sums, sums of squares, extremes and crack sums are
/// SQL's (maintained per point in `point_stats` by each result's transaction); order
/// statistics and the Weibull fit are Rust's, over the point's values.
pub async fn compute_stats(pool: &SqlitePool, id: i64) -> AppResult<StatsResponse> {
    let axes = sweep_axes(pool, id).await?;
    let points: Vec<(i64, i64, String)> =
        sqlx::query_as("SELECT id, idx, params FROM points WHERE sweep_id = ?1 ORDER BY idx")
            .bind(id)
            .fetch_all(pool)
            .await?;
    let rows = sqlx::query(
        "SELECT point_id, n, peak_sum, peak_sum_sq, peak_min, peak_max,
                e_sum, e_sum_sq, e_min, e_max, nu_sum, nu_sum_sq, nu_min, nu_max,
                intraphase_mode_i, intraphase_mode_ii, intraphase_mixed,
                homophase_mode_i, homophase_mode_ii, homophase_mixed,
                interphase_mode_i, interphase_mode_ii, interphase_mixed
         FROM point_stats WHERE sweep_id = ?1",
    )
    .bind(id)
    .fetch_all(pool)
    .await?;
    // In table order (by point, then chunk: the primary key), which the sweep index does
    // not give; sorted below.
    let chunks =
        sqlx::query("SELECT point_id, peak, e, nu, chunk FROM point_values WHERE sweep_id = ?1")
            .bind(id)
            .fetch_all(pool)
            .await?;
    // The numerics are CPU work: off the async runtime.
    tokio::task::spawn_blocking(move || assemble(id, axes, points, &rows, &chunks))
        .await
        .map_err(|e| AppError::Internal(format!("stats task: {e}")))?
}

fn assemble(
    id: i64,
    axes: Vec<String>,
    points: Vec<(i64, i64, String)>,
    rows: &[sqlx::sqlite::SqliteRow],
    chunks: &[sqlx::sqlite::SqliteRow],
) -> AppResult<StatsResponse> {
    let by_point: HashMap<i64, &sqlx::sqlite::SqliteRow> =
        rows.iter().map(|r| (r.get::<i64, _>(0), r)).collect();
    // Each point's value chunks, in chunk order.
    let mut values: HashMap<i64, Vec<&sqlx::sqlite::SqliteRow>> = HashMap::new();
    for c in chunks {
        values.entry(c.get::<i64, _>(0)).or_default().push(c);
    }
    for list in values.values_mut() {
        list.sort_by_key(|c| c.get::<i64, _>(4));
    }
    let lists = |pid: i64| -> [Vec<f64>; 3] {
        let mut out: [Vec<f64>; 3] = Default::default();
        for c in values.get(&pid).into_iter().flatten() {
            for (k, list) in out.iter_mut().enumerate() {
                list.extend(f64s(c.get::<&[u8], _>(k + 1)));
            }
        }
        out
    };
    let empty = Sums {
        n: 0,
        sum: 0.0,
        sum_sq: 0.0,
        min: f64::NAN,
        max: f64::NAN,
    };
    // Points are independent: fit them in parallel (order is kept).
    let out = points
        .into_par_iter()
        .map(|(pid, idx, params)| {
            let (sp, se, sn, cracks) = match by_point.get(&pid) {
                Some(r) => (sums(r, 2), sums(r, 6), sums(r, 10), crack_row(r, 14)),
                None => (empty, empty, empty, CrackRow::default()),
            };
            let [mut peak, mut e, mut nu] = lists(pid);
            let fractions = (cracks.total > 0).then(|| {
                let t = cracks.total as f64;
                let kinds = [
                    ("intraphase", cracks.intraphase),
                    ("homophase", cracks.homophase),
                    ("interphase", cracks.interphase),
                ];
                CrackFractions {
                    by_kind: kinds
                        .iter()
                        .map(|(k, m)| (k.to_string(), (m.mode_i + m.mode_ii + m.mixed) as f64 / t))
                        .collect(),
                    by_mode: [
                        ("mode_i", kinds.iter().map(|(_, m)| m.mode_i).sum::<u64>()),
                        ("mode_ii", kinds.iter().map(|(_, m)| m.mode_ii).sum::<u64>()),
                        ("mixed", kinds.iter().map(|(_, m)| m.mixed).sum::<u64>()),
                    ]
                    .into_iter()
                    .map(|(k, v)| (k.to_string(), v as f64 / t))
                    .collect(),
                }
            });
            let weibull = stats::weibull_mle(&peak).map(|w| WeibullOut {
                modulus: w.modulus,
                scale_mpa: w.scale,
            });
            Ok(PointStats {
                point: pid,
                index: idx,
                params: serde_json::from_str(&params)
                    .map_err(|e| AppError::Internal(format!("point {pid} params: {e}")))?,
                n: sp.n,
                peak_stress_mpa: stats::describe(&sp, &mut peak),
                youngs_modulus_gpa: stats::describe(&se, &mut e),
                poisson_ratio: stats::describe(&sn, &mut nu),
                weibull,
                cracks,
                cracks_per_realization: (sp.n > 0).then(|| cracks.total as f64 / sp.n as f64),
                crack_fractions: fractions,
            })
        })
        .collect::<AppResult<Vec<_>>>()?;
    Ok(StatsResponse {
        sweep: id,
        axes,
        points: out,
    })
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
    Ok(Json(cached_stats(&state, id).await?))
}

/// The statistics of sweep `id`, from the cache when no result was stored since.
pub async fn cached_stats(state: &AppState, id: i64) -> AppResult<Arc<StatsResponse>> {
    let generation = state.generation(id);
    if let Some((g, s)) = state.stats_cache.lock().expect("stats cache lock").get(&id)
        && *g == generation
    {
        return Ok(s.clone());
    }
    let fresh = Arc::new(compute_stats(&state.db.reader, id).await?);
    state
        .stats_cache
        .lock()
        .expect("stats cache lock")
        .insert(id, (generation, fresh.clone()));
    Ok(fresh)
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
