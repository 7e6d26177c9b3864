//! What the pull loop runs: a [`Runner`] turns a leased scene into a summary, a curve and a
//! specimen picture.
//!
//! The loop only sees this trait, so its lease handling (heartbeats, cancellation, shutdown,
//! delivery) is tested with any runner, and the real one ([`CoreRunner`]) is the FDEM core.
//! A run is controlled through a [`RunControl`]: the loop raises its cancel flag (lost lease,
//! cancelled sweep, shutdown), the runner checks it at step granularity and reports progress.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use grainfrac_core::summary::{StopReason, Summary};

/// The products of one realization, as posted to `/jobs/{job}/result`.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutput {
    /// `summary.json`.
    pub summary: Summary,
    /// `curve.csv` text, header line first.
    pub curve: Option<String>,
    /// `specimen.svg` text (the picture `grainfrac-worker run` writes), if the runner draws one.
    pub specimen_svg: Option<String>,
}

/// Why a run produced no result.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RunFailure {
    /// The cancel flag was raised and the run stopped early.
    #[error("cancelled")]
    Cancelled,
    /// The scene cannot run (bad field, impossible geometry): no attempt will succeed.
    #[error("{0}")]
    BadScene(String),
    /// The run failed in a way another attempt might not (numerical blow-up, out of memory).
    #[error("{0}")]
    Failed(String),
}

impl RunFailure {
    /// Whether the server should give the job another attempt.
    pub fn retryable(&self) -> bool {
        !matches!(self, RunFailure::BadScene(_))
    }
}

/// Shared between the pull loop and a running realization: a cancel flag and a progress value.
#[derive(Debug, Clone, Default)]
pub struct RunControl {
    cancel: Arc<AtomicBool>,
    /// Progress in [0, 1] as `f64` bits.
    progress: Arc<AtomicU64>,
}

impl RunControl {
    /// A fresh control: not cancelled, progress 0.
    pub fn new() -> Self {
        Self::default()
    }

    /// Ask the run to stop at its next step.
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::SeqCst);
    }

    /// Whether a stop was asked for.
    pub fn is_cancelled(&self) -> bool {
        self.cancel.load(Ordering::SeqCst)
    }

    /// The cancel flag itself, for APIs that take an `Arc<AtomicBool>`.
    pub fn cancel_flag(&self) -> Arc<AtomicBool> {
        self.cancel.clone()
    }

    /// Record progress (clamped to [0, 1]; NaN is ignored).
    pub fn set_progress(&self, fraction: f64) {
        if fraction.is_finite() {
            self.progress
                .store(fraction.clamp(0.0, 1.0).to_bits(), Ordering::Relaxed);
        }
    }

    /// The last recorded progress.
    pub fn progress(&self) -> f64 {
        f64::from_bits(self.progress.load(Ordering::Relaxed))
    }
}

/// Runs one realization. Called on a blocking thread inside the slot's rayon pool.
pub trait Runner: Send + Sync + 'static {
    /// Run `scene` (complete, with `seed` and `realization` set) to its end, or until
    /// `control` is cancelled.
    fn run(&self, scene: &serde_json::Value, control: &RunControl)
    -> Result<RunOutput, RunFailure>;
}

/// The real runner: the grainfrac FDEM core ([`grainfrac_core::labtest::run_scene`]), with the
/// cancel flag checked at every curve sample and progress taken from the run's own estimate.
/// Its output carries the same `specimen.svg` as `grainfrac-worker run` writes.
#[derive(Debug, Clone, Copy, Default)]
pub struct CoreRunner;

impl Runner for CoreRunner {
    fn run(
        &self,
        scene: &serde_json::Value,
        control: &RunControl,
    ) -> Result<RunOutput, RunFailure> {
        use grainfrac_core::labtest::{Progress, RunError, RunOptions, run_scene};
        let scene = grainfrac_core::Scene::from_json_str(&scene.to_string()).map_err(|e| {
            RunFailure::BadScene(if e.field.is_empty() {
                e.message
            } else {
                format!("{}: {}", e.field, e.message)
            })
        })?;
        let progress_of = control.clone();
        let options = RunOptions {
            cancel: Some(control.cancel_flag()),
            progress: Some(Box::new(move |p: &Progress| {
                progress_of.set_progress(p.fraction)
            })),
            ..RunOptions::default()
        };
        match run_scene(&scene, options) {
            Ok(r)
                if r.summary.stopped_because == StopReason::Cancelled || control.is_cancelled() =>
            {
                Err(RunFailure::Cancelled)
            }
            Ok(r) => Ok(RunOutput {
                curve: Some(r.curve.to_csv()),
                specimen_svg: Some(grainfrac_core::output::specimen_svg(&r, &scene)),
                summary: r.summary,
            }),
            Err(RunError::Scene(e)) => Err(RunFailure::BadScene(if e.field.is_empty() {
                e.message
            } else {
                format!("{}: {}", e.field, e.message)
            })),
            Err(e) => Err(RunFailure::Failed(e.to_string())),
        }
    }
}
