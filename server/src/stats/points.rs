//! The statistics of a sweep, point by point: moments from the running aggregates that each
//! stored result updates (`point_stats`), order statistics and the Weibull fit over the
//! point's value lists (`point_values`), and the crack composition.

use std::collections::HashMap;

use rayon::prelude::*;
use serde::Serialize;
use sqlx::{Row, SqlitePool};
use utoipa::ToSchema;

use super::math::{self, Describe, Moments, Sums};
use crate::error::{AppError, AppResult};
use crate::queue::{CRACK_STATES, STATE_METRICS, StateCount};
use crate::results::{CrackRow, crack_row, sweep_axes};

/// Weibull fit of peak stress.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, ToSchema)]
pub struct WeibullOut {
    /// Weibull modulus (shape) m.
    pub modulus: f64,
    /// Scale, MPa.
    pub scale_mpa: f64,
    /// Number of peak stresses fitted.
    pub n: u64,
    /// Whether the modulus is meaningful: n ≥ 10 (`MIN_N_WEIBULL`). Below that the fit is
    /// still given but biased high and scattered by tens of percent; show it with its n,
    /// marked.
    pub meaningful: bool,
}

/// The small-sample thresholds behind `ci95_meaningful` and `weibull.meaningful`, so that
/// clients can say why a value is flagged without their own copy of the numbers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, ToSchema)]
pub struct MinN {
    /// Fewest values for a meaningful 95 % CI of the mean (5).
    pub ci95: u64,
    /// Fewest values for a meaningful Weibull modulus (10).
    pub weibull: u64,
}

impl MinN {
    /// The server's thresholds: [`super::MIN_N_CI95`] and [`super::MIN_N_WEIBULL`].
    pub const SERVER: MinN = MinN {
        ci95: super::MIN_N_CI95,
        weibull: super::MIN_N_WEIBULL,
    };
}

/// Fractions of all broken joints at a point.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct CrackFractions {
    /// By boundary kind: intraphase, homophase, interphase.
    pub by_kind: HashMap<String, f64>,
    /// By mode: mode_i, mode_ii, mixed.
    pub by_mode: HashMap<String, f64>,
}

/// Per-realization fractions of a state's broken joints by boundary kind.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct KindFractions {
    /// Inside grains.
    pub intraphase: Moments,
    /// Between grains of one mineral.
    pub homophase: Moments,
    /// Between minerals.
    pub interphase: Moments,
}

/// Per-realization fractions of a state's broken joints by mode (by dissipated energy).
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct ModeFractions {
    /// Mode I (opening).
    pub mode_i: Moments,
    /// Mode II (sliding).
    pub mode_ii: Moments,
    /// Mixed mode.
    pub mixed: Moments,
}

/// Per-realization fractions of a state's connected cracks by Kranz type
/// (docs/physics.md §4.7).
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct KranzFractions {
    /// Along grain boundaries only.
    pub grain_boundary: Moments,
    /// Inside one grain, reaching at most one boundary point.
    pub intragranular: Moments,
    /// Inside one grain, from boundary to boundary.
    pub intergranular: Moments,
    /// Through the interiors of two or more grains.
    pub transgranular: Moments,
}

/// Statistics of a point's realizations at one crack state. Every value is per realization,
/// then averaged over the realizations that count for it: `n` those where the state is
/// defined; `stress_ratio` those of them with a positive peak stress; the kind and mode
/// fractions those with at least one broken joint at the state; the Kranz fractions those with
/// at least one connected crack.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct StateStats {
    /// Realizations where the state is defined.
    pub n: u64,
    /// The state's stress over the realization's peak stress.
    pub stress_ratio: Moments,
    /// Broken joints at the state.
    pub joints: Moments,
    /// Connected cracks (all Kranz types) at the state.
    pub cracks: Moments,
    /// Fractions of the joints by boundary kind.
    pub kind_fractions: KindFractions,
    /// Fractions of the joints by mode.
    pub mode_fractions: ModeFractions,
    /// Fractions of the cracks by Kranz type.
    pub kranz_fractions: KranzFractions,
}

/// Statistics at crack initiation, crack damage, the peak and the stop.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct CrackStatesStats {
    /// At crack initiation (`crack_initiation_mpa`, from the crack volumetric strain).
    pub crack_initiation: StateStats,
    /// At crack damage (`crack_damage_mpa`).
    pub crack_damage: StateStats,
    /// At the peak.
    pub peak: StateStats,
    /// At the stop (the last curve sample).
    pub stop: StateStats,
}

/// The statistics of one state from its `point_state_stats` row (none: n = 0 everywhere).
fn state_stats(row: Option<&sqlx::sqlite::SqliteRow>) -> StateStats {
    // Columns: point_id, state, the four counts, then sum and sum_sq per metric.
    let count = |c: StateCount| -> u64 {
        let at = 2 + StateCount::ALL
            .iter()
            .position(|x| *x == c)
            .expect("a count");
        row.map_or(0, |r| r.get::<i64, _>(at) as u64)
    };
    let m: Vec<Moments> = STATE_METRICS
        .iter()
        .enumerate()
        .map(|(k, (_, c))| match row {
            Some(r) => math::moments(count(*c), r.get(6 + 2 * k), r.get(7 + 2 * k)),
            None => math::moments(0, 0.0, 0.0),
        })
        .collect();
    let mut m = m.into_iter();
    let mut next = || m.next().expect("13 metrics");
    StateStats {
        n: count(StateCount::All),
        stress_ratio: next(),
        joints: next(),
        cracks: next(),
        kind_fractions: KindFractions {
            intraphase: next(),
            homophase: next(),
            interphase: next(),
        },
        mode_fractions: ModeFractions {
            mode_i: next(),
            mode_ii: next(),
            mixed: next(),
        },
        kranz_fractions: KranzFractions {
            grain_boundary: next(),
            intragranular: next(),
            intergranular: next(),
            transgranular: next(),
        },
    }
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
    /// Per-realization statistics at crack initiation, crack damage, the peak and the stop.
    pub crack_states: CrackStatesStats,
    /// Realizations by why they stopped (`stopped_because`): `{reason: count}`.
    pub stop_reasons: std::collections::BTreeMap<String, u64>,
}

/// `GET /sweeps/{id}/stats`.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct StatsResponse {
    /// Sweep id.
    pub sweep: i64,
    /// Axis paths, in submission order.
    pub axes: Vec<String>,
    /// The sample sizes below which a CI or a Weibull modulus is flagged as not meaningful.
    pub min_n: MinN,
    /// One entry per point, in point order.
    pub points: Vec<PointStats>,
}

/// The sums of one scalar from column `at` on, over the count in column `n` (E and ν count
/// only where measured; their extremes are null until one is).
fn sums(r: &sqlx::sqlite::SqliteRow, n: &str, at: usize) -> Sums {
    Sums {
        n: r.get::<i64, _>(n) as u64,
        sum: r.get(at),
        sum_sq: r.get(at + 1),
        min: r.get::<Option<f64>, _>(at + 2).unwrap_or(f64::NAN),
        max: r.get::<Option<f64>, _>(at + 3).unwrap_or(f64::NAN),
    }
}

/// Decode little-endian f64 bytes.
fn f64s(bytes: &[u8]) -> Vec<f64> {
    bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect()
}

/// A sweep's `point_state_stats` rows: point, state, the four counts, then each metric's sum
/// and sum of squares in `STATE_METRICS` order (the column order `state_stats` reads).
static SELECT_STATE_STATS: std::sync::LazyLock<String> = std::sync::LazyLock::new(|| {
    let mut cols = String::from("point_id, state");
    for c in StateCount::ALL {
        cols.push_str(", ");
        cols.push_str(c.column());
    }
    for (m, _) in STATE_METRICS {
        cols.push_str(&format!(", {m}_sum, {m}_sum_sq"));
    }
    format!("SELECT {cols} FROM point_state_stats WHERE sweep_id = ?1")
});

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
    // The four reads are independent: run them side by side on the read pool (the crack-state
    // rows, about 30 values each, cost as much as the value chunks when read one after the
    // other). Like the sequential reads before, they are separate statements, so a result
    // stored meanwhile may show in one and not another until the cache's next refresh.
    let rows = sqlx::query(
        "SELECT point_id, n, peak_sum, peak_sum_sq, peak_min, peak_max,
                e_sum, e_sum_sq, e_min, e_max, nu_sum, nu_sum_sq, nu_min, nu_max,
                intraphase_mode_i, intraphase_mode_ii, intraphase_mixed,
                homophase_mode_i, homophase_mode_ii, homophase_mixed,
                interphase_mode_i, interphase_mode_ii, interphase_mixed, e_n, nu_n
         FROM point_stats WHERE sweep_id = ?1",
    )
    .bind(id)
    .fetch_all(pool);
    let state_rows = sqlx::query(SELECT_STATE_STATS.as_str())
        .bind(id)
        .fetch_all(pool);
    let stops = sqlx::query_as::<_, (i64, String, i64)>(
        "SELECT point_id, reason, n FROM point_stop_reasons WHERE sweep_id = ?1",
    )
    .bind(id)
    .fetch_all(pool);
    // In table order (by point, then chunk: the primary key), which the sweep index does
    // not give; sorted below.
    let chunks =
        sqlx::query("SELECT point_id, peak, e, nu, chunk FROM point_values WHERE sweep_id = ?1")
            .bind(id)
            .fetch_all(pool);
    let (rows, state_rows, stops, chunks) = tokio::try_join!(rows, state_rows, stops, chunks)?;
    // The numerics are CPU work: off the async runtime.
    tokio::task::spawn_blocking(move || {
        assemble(id, axes, points, &rows, &chunks, &state_rows, &stops)
    })
    .await
    .map_err(|e| AppError::Internal(format!("stats task: {e}")))?
}

/// Assemble the statistics of sweep `id` from its points, their `point_stats` rows and their
/// value chunks (CPU work: run it off the async runtime).
fn assemble(
    id: i64,
    axes: Vec<String>,
    points: Vec<(i64, i64, String)>,
    rows: &[sqlx::sqlite::SqliteRow],
    chunks: &[sqlx::sqlite::SqliteRow],
    state_rows: &[sqlx::sqlite::SqliteRow],
    stops: &[(i64, String, i64)],
) -> AppResult<StatsResponse> {
    let by_point: HashMap<i64, &sqlx::sqlite::SqliteRow> =
        rows.iter().map(|r| (r.get::<i64, _>(0), r)).collect();
    let states: HashMap<(i64, String), &sqlx::sqlite::SqliteRow> = state_rows
        .iter()
        .map(|r| ((r.get::<i64, _>(0), r.get::<String, _>(1)), r))
        .collect();
    let mut stop_reasons: HashMap<i64, std::collections::BTreeMap<String, u64>> = HashMap::new();
    for (p, reason, n) in stops {
        stop_reasons
            .entry(*p)
            .or_default()
            .insert(reason.clone(), *n as u64);
    }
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
                Some(r) => (
                    sums(r, "n", 2),
                    sums(r, "e_n", 6),
                    sums(r, "nu_n", 10),
                    crack_row(r, 14),
                ),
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
            let weibull = math::weibull_mle(&peak).map(|w| WeibullOut {
                modulus: w.modulus,
                scale_mpa: w.scale,
                n: peak.len() as u64,
                meaningful: peak.len() as u64 >= super::MIN_N_WEIBULL,
            });
            Ok(PointStats {
                point: pid,
                index: idx,
                params: serde_json::from_str(&params)
                    .map_err(|e| AppError::Internal(format!("point {pid} params: {e}")))?,
                n: sp.n,
                peak_stress_mpa: math::describe(&sp, &mut peak),
                youngs_modulus_gpa: math::describe(&se, &mut e),
                poisson_ratio: math::describe(&sn, &mut nu),
                weibull,
                cracks,
                cracks_per_realization: (sp.n > 0).then(|| cracks.total as f64 / sp.n as f64),
                crack_fractions: fractions,
                crack_states: {
                    let at =
                        |k: usize| state_stats(states.get(&(pid, CRACK_STATES[k].into())).copied());
                    CrackStatesStats {
                        crack_initiation: at(0),
                        crack_damage: at(1),
                        peak: at(2),
                        stop: at(3),
                    }
                },
                stop_reasons: stop_reasons.get(&pid).cloned().unwrap_or_default(),
            })
        })
        .collect::<AppResult<Vec<_>>>()?;
    Ok(StatsResponse {
        sweep: id,
        axes,
        min_n: MinN::SERVER,
        points: out,
    })
}
