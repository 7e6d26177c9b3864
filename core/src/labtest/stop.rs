//! The stop rules of a lab test, each a small hook that the [`super::Sampler`] asks after every
//! curve sample (interval-averaged, so single-step noise cannot fire them), in order, the first
//! [`Control::Stop`] winning:
//! - [`PostPeakDrop`] (`post_peak_drop`): fracture is on, at least one joint has broken, axial
//!   loading is past its ramp, and the stress (deviator for biaxial) has fallen below
//!   `stop_after_peak_fraction` of the running peak;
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

/// `post_peak_drop`: the stress fell below a fraction of the running peak after loading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PostPeakDrop {
    /// Whether joints can break at all (`numerics.fracture`).
    pub fracture: bool,
    /// The end of the axial loading ramp, s: no drop counts before it.
    pub loaded_after_s: f64,
    /// `loading.stop_after_peak_fraction`, –.
    pub fraction: f64,
}

impl StopRule for PostPeakDrop {
    fn after_sample(&mut self, s: &Sample, solver: &Solver) -> Control {
        let (stress, peak) = (s.stress_mpa, s.peak_stress_mpa);
        let loaded = solver.time_s() > self.loaded_after_s;
        let drop_limit = self.fraction * peak;
        if self.fracture && s.broken > 0 && loaded && peak > 0.0 && stress < drop_limit {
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
