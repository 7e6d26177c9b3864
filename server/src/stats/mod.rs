//! The statistics endpoint's computation: [`math`] is the numerics of one sample (moments,
//! percentiles, Student-t intervals, the Weibull fit), [`points`] assembles them per point of
//! a sweep from the database.

pub mod math;
pub mod points;

pub use points::{CrackFractions, MinN, PointStats, StatsResponse, WeibullOut, compute_stats};

/// Fewest values for which a 95 % confidence interval of the mean is called meaningful. The
/// interval is computed from n ≥ 2, but from 2–4 values it is mostly the Student-t quantile
/// (12.7 at n = 2, 2.78 at n = 5): `/stats` flags it (`ci95_meaningful`), the dashboard draws
/// it dashed with its n and the `--exit-when-done` table marks it with `*`.
pub const MIN_N_CI95: u64 = 5;

/// Fewest values for which a Weibull modulus is called meaningful. The fit is computed from
/// two distinct values on, but below about ten the maximum-likelihood modulus is biased high
/// and scattered by tens of percent: `/stats` flags it (`weibull.meaningful`), the dashboard
/// draws the fit dotted and the `--exit-when-done` table marks the modulus with `*`.
pub const MIN_N_WEIBULL: u64 = 10;
