//! Stored results, read back: the per-realization rows of the export (JSON or CSV), their crack
//! counts by boundary kind and mode, and the axis paths of a sweep.

use std::collections::HashMap;

use serde::Serialize;
use sqlx::{Row, SqlitePool};
use utoipa::ToSchema;

use crate::error::{AppError, AppResult};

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
    /// Young's modulus, GPa; null where the test does not measure it (Brazilian disc).
    pub youngs_modulus_gpa: Option<f64>,
    /// Poisson's ratio; null where the test does not measure it (Brazilian disc).
    pub poisson_ratio: Option<f64>,
    /// Axial strain at the peak.
    pub strain_at_peak: f64,
    /// Crack initiation stress from the crack volumetric strain, MPa (docs/physics.md §8.3;
    /// null for Brazilian and tension tests, or where it never departs).
    pub crack_initiation_mpa: Option<f64>,
    /// Crack initiation stress from the lateral-strain response, MPa (second estimate; null
    /// where not measured or in summaries from before it existed).
    pub crack_initiation_lsr_mpa: Option<f64>,
    /// Stress at which 1 % of the final broken joints had broken, MPa (the older CI; null when
    /// nothing broke or in summaries from before it existed).
    pub crack_initiation_count_mpa: Option<f64>,
    /// Crack damage stress, MPa.
    pub crack_damage_mpa: Option<f64>,
    /// Broken joints at the stop by kind and mode (mode by dissipated energy).
    pub cracks: CrackRow,
    /// The same joints labelled as Y-Geo does (all zero in summaries from before it existed).
    pub cracks_ygeo: grainfrac_core::summary::CrackCounts,
    /// Deciles (0 %, 10 %, …, 100 %) of the broken joints' mode mixity β; null when nothing
    /// broke or in summaries from before it existed.
    pub mode_mixity_deciles: Option<Vec<f64>>,
    /// Joints and Kranz cracks at crack initiation, crack damage, the peak and the stop (each
    /// null where the state is not defined, and all null in summaries from before them).
    pub crack_states: grainfrac_core::summary::CrackStates,
    /// The largest energy balance error of the run's curve samples (0 in summaries from before
    /// it existed).
    pub max_balance_error: f64,
    /// The largest kinetic energy over work put in up to the peak (0 in older summaries).
    pub max_kinetic_ratio_before_peak: f64,
    /// Wall time of the realization, s.
    pub wall_s: f64,
    /// Explicit steps taken.
    pub steps: i64,
    /// The time step, s.
    pub time_step_s: f64,
    /// Mass added by selective mass scaling, as a fraction of the specimen's mass.
    pub added_mass_fraction: f64,
    /// The run's energy budget at its end, J (`balance_error` is a fraction of the work put in).
    pub energy: grainfrac_core::summary::EnergyBudget,
    /// The energy balance error at the end of the run (a fraction; the same as
    /// `energy.balance_error`, kept flat for tables and CSV readers).
    pub energy_balance_error: f64,
    /// Why the run stopped.
    pub stopped_because: String,
    /// Worker that ran it.
    pub worker: Option<String>,
}

/// The axis paths of sweep `id`, in submission order; 404 when there is no such sweep.
pub async fn sweep_axes(pool: &SqlitePool, id: i64) -> AppResult<Vec<String>> {
    let axes: Option<String> = sqlx::query_scalar("SELECT axes FROM sweeps WHERE id = ?1")
        .bind(id)
        .fetch_optional(pool)
        .await?;
    let axes = axes.ok_or_else(|| AppError::NotFound(format!("sweep {id} does not exist")))?;
    let axes: Vec<grainfrac_api::Axis> = serde_json::from_str(&axes)
        .map_err(|e| AppError::Internal(format!("sweep {id} axes: {e}")))?;
    Ok(axes.into_iter().map(|a| a.path).collect())
}

/// The nine crack counts of a row from column `offset` on (kind-major, mode-minor: the column
/// order of both `results` and `point_stats`), with their total.
pub fn crack_row(r: &sqlx::sqlite::SqliteRow, offset: usize) -> CrackRow {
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
                r.interphase_mode_i, r.interphase_mode_ii, r.interphase_mixed, r.id,
                r.steps, r.energy_balance_error,
                json_extract(r.summary, '$.time_step_s'),
                json_extract(r.summary, '$.added_mass_fraction'),
                json_extract(r.summary, '$.energy'),
                json_extract(r.summary, '$.crack_initiation_lsr_mpa'),
                json_extract(r.summary, '$.crack_initiation_count_mpa'),
                json_extract(r.summary, '$.cracks_ygeo'),
                json_extract(r.summary, '$.mode_mixity_deciles'),
                json_extract(r.summary, '$.crack_states'),
                json_extract(r.summary, '$.max_balance_error'),
                json_extract(r.summary, '$.max_kinetic_ratio_before_peak')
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
                steps: r.get(25),
                energy_balance_error: r.get(26),
                time_step_s: r.get::<Option<f64>, _>(27).unwrap_or(0.0),
                added_mass_fraction: r.get::<Option<f64>, _>(28).unwrap_or(0.0),
                energy: r
                    .get::<Option<&str>, _>(29)
                    .map(serde_json::from_str)
                    .transpose()
                    .map_err(|e| {
                        AppError::Internal(format!("result {} energy: {e}", r.get::<i64, _>(0)))
                    })?
                    .unwrap_or_default(),
                crack_initiation_lsr_mpa: r.get(30),
                crack_initiation_count_mpa: r.get(31),
                cracks_ygeo: json_column(r, 32, "cracks_ygeo")?.unwrap_or_default(),
                mode_mixity_deciles: json_column(r, 33, "mode_mixity_deciles")?,
                crack_states: json_column(r, 34, "crack_states")?.unwrap_or_default(),
                max_balance_error: r.get::<Option<f64>, _>(35).unwrap_or(0.0),
                max_kinetic_ratio_before_peak: r.get::<Option<f64>, _>(36).unwrap_or(0.0),
            })
        })
        .collect()
}

/// A JSON value that `json_extract` took out of a stored summary (none when absent or null).
fn json_column<T: serde::de::DeserializeOwned>(
    r: &sqlx::sqlite::SqliteRow,
    at: usize,
    name: &str,
) -> AppResult<Option<T>> {
    r.get::<Option<&str>, _>(at)
        .map(serde_json::from_str)
        .transpose()
        .map_err(|e| AppError::Internal(format!("result {} {name}: {e}", r.get::<i64, _>(0))))
}
