//! The stop rules of a lab test, each a small hook that the [`super::Sampler`] asks after every
//! curve sample (interval-averaged, so single-step noise cannot fire them), in order, the first
//! [`Control::Stop`] winning:
//! - [`PostPeakDrop`] (`post_peak_drop`): fracture is on, at least one joint has broken, and the
//!   stress (deviator for biaxial) has fallen below `stop_after_peak_fraction` of the running
//!   peak; while the axial loading ramp is still running, only a drop that is a failure counts
//!   (see [`PostPeakDrop`]);
//! - [`MaxAxialStrain`] (`max_axial_strain`): the axial strain reached `loading.max_axial_strain`;
//! - [`Cancel`] (`cancelled`): the caller's flag was set; [`MaxSteps`] (`max_steps`): the
//!   caller's step limit;
//! - [`EnergyGrowthAfterPeak`] (`energy_growth_after_peak`): the solver's instability check fired
//!   after the peak; see [`StopRule::energy_growth`].

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::solver::{Control, Solver};
use crate::summary::StopReason;

/// Where a test stands at the end of a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Axial strain, –.
    pub axial_strain: f64,
    /// Stress averaged over the sample (deviator for biaxial), MPa.
    pub stress_mpa: f64,
    /// Running peak of the sampled stress, MPa.
    pub peak_stress_mpa: f64,
    /// Broken joints so far.
    pub broken: u64,
    /// Broken joints at the sample that set the running peak.
    pub broken_at_peak: u64,
}

/// A rule that ends a lab test; both methods default to going on.
pub trait StopRule: Send {
    /// After a sample is recorded and the progress reported: stop, or go on.
    fn after_sample(&mut self, _sample: &Sample, _solver: &Solver) -> Control {
        Control::Continue
    }

    /// The solver's instability check fired ([`crate::solver::Hook::energy_growth`]);
    /// `past_peak` as of the last sample (see the sampler's running peak). `Stop` ends the run
    /// there with the partial sample; `Continue` lets the error stand.
    fn energy_growth(&mut self, _past_peak: bool) -> Control {
        Control::Continue
    }
}

/// `post_peak_drop`: the stress fell below a fraction of the running peak, and the fall is a
/// failure of the specimen rather than a transient of its loading.
///
/// After the axial loading ramp (the loading is steady) any drop below
/// `fraction` · peak with a joint broken counts. During the ramp the specimen may still ring
/// from its start-up, and small, fast scenes fail inside the ramp (docs/physics.md §8.6); there a
/// drop counts only when it is a loss of strength by cracking:
/// - the peak it falls from was reached with joints already broken (a cracking specimen: crack
///   initiation precedes the peak of a rock specimen, §8.3), not by an intact specimen whose
///   start-up transient happens to overshoot; and
/// - more joints have broken since that peak (the specimen lost strength by cracking; elastic
///   ringing breaks nothing, and it cannot lower the interval-averaged stress by 30 % of a peak
///   without breaking joints).
///
/// The rule only decides where a run ends: up to the stop the run is the same step for step, so
/// the curve, the peak and the pre-peak measurements are the same bits as with a later stop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PostPeakDrop {
    /// Whether joints can break at all (`numerics.fracture`).
    pub fracture: bool,
    /// The end of the axial loading ramp, s: before it, only a failure drop counts.
    pub loaded_after_s: f64,
    /// `loading.stop_after_peak_fraction`, –.
    pub fraction: f64,
}

impl PostPeakDrop {
    /// Whether sample `s`, taken at time `time_s` (s), ends the run.
    pub fn fires(&self, s: &Sample, time_s: f64) -> bool {
        let (stress, peak) = (s.stress_mpa, s.peak_stress_mpa);
        let dropped = self.fracture && s.broken > 0 && peak > 0.0 && stress < self.fraction * peak;
        let loaded = time_s > self.loaded_after_s;
        let failing = s.broken_at_peak > 0 && s.broken > s.broken_at_peak;
        dropped && (loaded || failing)
    }
}

impl StopRule for PostPeakDrop {
    fn after_sample(&mut self, s: &Sample, solver: &Solver) -> Control {
        if self.fires(s, solver.time_s()) {
            Control::Stop(StopReason::PostPeakDrop)
        } else {
            Control::Continue
        }
    }
}

/// `max_axial_strain`: the axial strain reached its limit, –.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaxAxialStrain(pub f64);

impl StopRule for MaxAxialStrain {
    fn after_sample(&mut self, s: &Sample, _solver: &Solver) -> Control {
        if s.axial_strain >= self.0 {
            Control::Stop(StopReason::MaxAxialStrain)
        } else {
            Control::Continue
        }
    }
}

/// `cancelled`: the caller set the flag.
#[derive(Debug, Clone)]
pub struct Cancel(pub Arc<AtomicBool>);

impl StopRule for Cancel {
    fn after_sample(&mut self, _s: &Sample, _solver: &Solver) -> Control {
        if self.0.load(Ordering::Relaxed) {
            Control::Stop(StopReason::Cancelled)
        } else {
            Control::Continue
        }
    }
}

/// `max_steps`: the solver has taken this many steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MaxSteps(pub u64);

impl StopRule for MaxSteps {
    fn after_sample(&mut self, _s: &Sample, solver: &Solver) -> Control {
        if solver.steps() >= self.0 {
            Control::Stop(StopReason::MaxSteps)
        } else {
            Control::Continue
        }
    }
}

/// `energy_growth_after_peak`: an energy excess while the specimen is already failing (broken
/// faces closing under load, docs/physics.md §4) ends the run with the peak already measured; before
/// the peak it is an error.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EnergyGrowthAfterPeak;

impl StopRule for EnergyGrowthAfterPeak {
    fn energy_growth(&mut self, past_peak: bool) -> Control {
        if past_peak {
            Control::Stop(StopReason::EnergyGrowthAfterPeak)
        } else {
            Control::Continue
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const RULE: PostPeakDrop = PostPeakDrop {
        fracture: true,
        loaded_after_s: 1.0,
        fraction: 0.7,
    };

    fn sample(stress: f64, peak: f64, broken: u64, broken_at_peak: u64) -> Sample {
        Sample {
            axial_strain: 0.0,
            stress_mpa: stress,
            peak_stress_mpa: peak,
            broken,
            broken_at_peak,
        }
    }

    #[test]
    fn a_failure_inside_the_ramp_stops_the_run() {
        // Cracking before the peak (3 joints), more since (13): the specimen has failed.
        assert!(RULE.fires(&sample(134.0, 192.0, 13, 3), 0.5));
    }

    #[test]
    fn a_start_up_transient_inside_the_ramp_does_not() {
        // An intact specimen's overshoot, then a corner joint breaking on the way down.
        assert!(!RULE.fires(&sample(1.0, 2.0, 1, 0), 0.5));
        // A drop with no joint broken since the peak: ringing or sliding, not cracking.
        assert!(!RULE.fires(&sample(1.0, 2.0, 4, 4), 0.5));
        // Above the fraction: not a drop.
        assert!(!RULE.fires(&sample(150.0, 192.0, 13, 3), 0.5));
    }

    #[test]
    fn after_the_ramp_any_drop_with_joints_broken_counts() {
        assert!(RULE.fires(&sample(1.0, 2.0, 1, 0), 1.5));
        assert!(RULE.fires(&sample(1.0, 2.0, 4, 4), 1.5));
        assert!(!RULE.fires(&sample(1.0, 2.0, 0, 0), 1.5), "no joint broken");
        let off = PostPeakDrop {
            fracture: false,
            ..RULE
        };
        assert!(!off.fires(&sample(1.0, 2.0, 4, 1), 1.5), "fracture off");
    }
}
