//! The statistics endpoint's computation: [`math`] is the numerics of one sample (moments,
//! percentiles, Student-t intervals, the Weibull fit), [`points`] assembles them per point of
//! a sweep from the database.

pub mod math;
pub mod points;

pub use points::{CrackFractions, PointStats, StatsResponse, WeibullOut, compute_stats};
