//! The sampler of a lab test: a solver [`Hook`] that averages the load over each sample interval,
//! records one curve point per interval, keeps the field snapshots, reports progress and then
//! asks the test's [`StopRule`]s whether to stop. It owns the curve and the snapshots and gives
//! them back after the run ([`Sampler::finish`]).

use crate::scene::{Loading, Output};
use crate::solver::{Control, Hook, Solver, SolverError};
use crate::summary::StopReason;

use super::curve::{Curve, CurvePoint};
use super::setup::Frame;
use super::stop::{Sample, StopRule};
use super::{Progress, ProgressFn};

/// Field state at one instant (for the HDF5 snapshots).
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Simulated time, s.
    pub time_s: f64,
    /// Node displacement x from the initial position, m.
    pub ux: Vec<f64>,
    /// Node displacement y, m.
    pub uy: Vec<f64>,
    /// Cauchy stress [σxx, σyy, σxy] of each triangle, Pa.
    pub stress: Vec<[f64; 3]>,
    /// Damage of each cohesive element (≥ 1 broken).
    pub damage: Vec<f64>,
    /// 0 intact, 1 mode I, 2 mode II, 3 mixed, per cohesive element.
    pub broken_mode: Vec<u8>,
}

impl Snapshot {
    /// The state of `solver` now.
    pub fn of(solver: &Solver) -> Snapshot {
        let mesh = solver.mesh();
        let ux = solver
            .x()
            .iter()
            .zip(&mesh.node_x)
            .map(|(x, x0)| x - x0)
            .collect();
        let uy = solver
            .y()
            .iter()
            .zip(&mesh.node_y)
            .map(|(y, y0)| y - y0)
            .collect();
        let stress = (0..mesh.n_triangles())
            .map(|t| solver.triangle_stress(t))
            .collect();
        let damage = (0..mesh.n_cohesive()).map(|c| solver.damage(c)).collect();
        let mut broken_mode = vec![0u8; mesh.n_cohesive()];
        for b in solver.broken_joints() {
            broken_mode[b.cohesive as usize] = b.mode as u8;
        }
        Snapshot {
            time_s: solver.time_s(),
            ux,
            uy,
            stress,
            damage,
            broken_mode,
        }
    }
}

/// The running peak of the stress samples and whether the run is past it.
///
/// Past the peak means: since the running peak was last raised, a sample has fallen below 98 %
/// of it with joints broken. It is latched until a new peak, because post-peak stick-slip can
/// bring one sample back near the peak just before broken faces close under load.
#[derive(Debug, Clone, Copy)]
struct PeakWatch {
    /// Largest stress sampled so far, MPa.
    peak: f64,
    /// Broken joints at the sample that set `peak`.
    broken_at_peak: u64,
    past_peak: bool,
}

impl PeakWatch {
    fn new() -> Self {
        PeakWatch {
            peak: f64::MIN,
            broken_at_peak: 0,
            past_peak: false,
        }
    }

    /// Take one sample: `stress` in MPa, `broken` joints so far.
    fn observe(&mut self, stress: f64, broken: u64) {
        if stress >= self.peak {
            self.peak = stress;
            self.broken_at_peak = broken;
            self.past_peak = false;
        } else if broken > 0 && stress < 0.98 * self.peak {
            self.past_peak = true;
        }
    }
}

/// Curve sampling, snapshots, progress and the stop rules of one lab test, as a solver hook.
pub struct Sampler<'a> {
    frame: Frame,
    /// Subtracted from the curve's stress for the stop rules and progress (σ₃ for biaxial), MPa.
    stress_offset_mpa: f64,
    /// `loading.max_axial_strain` and `loading.stop_after_peak_fraction`, for progress.
    max_axial_strain: f64,
    stop_after_peak_fraction: f64,
    steps_per_sample: u64,
    /// Axial force summed over the steps of the sample so far, N per m, and how many.
    force_sum: f64,
    taken: u64,
    samples: usize,
    watch: PeakWatch,
    curve: Curve,
    /// Snapshots kept (only with `output.hdf5`), at most `max_snapshots`, every `snap_stride`-th
    /// sample.
    hdf5: bool,
    snapshots: Vec<Snapshot>,
    max_snapshots: usize,
    snap_stride: usize,
    progress: Option<Box<ProgressFn<'a>>>,
    rules: Vec<Box<dyn StopRule>>,
}

impl std::fmt::Debug for Sampler<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sampler")
            .field("steps_per_sample", &self.steps_per_sample)
            .field("samples", &self.samples)
            .field("rules", &self.rules.len())
            .finish_non_exhaustive()
    }
}

impl<'a> Sampler<'a> {
    /// A sampler for the test `frame` on `solver` (taking the first snapshot when `output`
    /// asks for HDF5): one curve point every `steps_per_sample` steps, then `rules` in order.
    /// `stress_offset_mpa` is subtracted from the curve's stress for progress and the rules.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        solver: &Solver,
        frame: Frame,
        stress_offset_mpa: f64,
        steps_per_sample: u64,
        loading: &Loading,
        output: &Output,
        progress: Option<Box<ProgressFn<'a>>>,
        rules: Vec<Box<dyn StopRule>>,
    ) -> Self {
        let snapshots = if output.hdf5 {
            vec![Snapshot::of(solver)]
        } else {
            Vec::new()
        };
        Sampler {
            frame,
            stress_offset_mpa,
            max_axial_strain: loading.max_axial_strain,
            stop_after_peak_fraction: loading.stop_after_peak_fraction,
            steps_per_sample,
            force_sum: 0.0,
            taken: 0,
            samples: 0,
            watch: PeakWatch::new(),
            curve: Curve::default(),
            hdf5: output.hdf5,
            snapshots,
            max_snapshots: output.snapshots.max(1) as usize,
            snap_stride: 1,
            progress,
            rules,
        }
    }

    /// The curve and the snapshots, the last one of the final state.
    pub fn finish(mut self, solver: &Solver) -> (Curve, Vec<Snapshot>) {
        if self.hdf5 && self.snapshots.last().map(|s| s.time_s) != Some(solver.time_s()) {
            self.snapshots.push(Snapshot::of(solver));
        }
        (self.curve, self.snapshots)
    }

    /// Close the sample: the curve point with the force averaged over its steps, the snapshot,
    /// the running peak and the progress report.
    fn take_sample(&mut self, solver: &Solver) -> Sample {
        let frame = &self.frame;
        self.samples += 1;
        let force = self.force_sum / self.taken.max(1) as f64;
        (self.force_sum, self.taken) = (0.0, 0);
        let axial = frame.axial_strain(solver);
        let lateral = frame.lateral_strain(solver, solver.mesh());
        let counts = solver.crack_counts();
        let energy = solver.energy();
        let by_mode = counts.by_mode();
        let point = CurvePoint {
            time_s: solver.time_s(),
            axial_strain: axial,
            lateral_strain: lateral,
            axial_stress_mpa: frame.stress_mpa(force),
            broken_total: counts.total,
            volumetric_strain: frame.volumetric_strain(axial, lateral),
            broken_intraphase: counts.intraphase.total(),
            broken_homophase: counts.homophase.total(),
            broken_interphase: counts.interphase.total(),
            broken_mode_i: by_mode.mode_i,
            broken_mode_ii: by_mode.mode_ii,
            broken_mixed: by_mode.mixed,
            platen_force_n: force,
            kinetic_j: energy.kinetic_j,
            external_j: energy.external_j + solver.initial_energy_j(),
            balance_error: energy.balance_error,
        };
        self.curve.points.push(point);
        if self.hdf5 && self.samples.is_multiple_of(self.snap_stride) {
            self.snapshots.push(Snapshot::of(solver));
            if self.snapshots.len() > self.max_snapshots {
                // Keep every other snapshot and double the stride: uniform in time, ≤ N kept.
                let mut i = 0;
                self.snapshots.retain(|_| {
                    i += 1;
                    (i - 1) % 2 == 0
                });
                self.snap_stride *= 2;
            }
        }

        let stress = point.axial_stress_mpa - self.stress_offset_mpa;
        self.watch.observe(stress, counts.total);
        let peak = self.watch.peak;
        let sample = Sample {
            axial_strain: axial,
            stress_mpa: stress,
            peak_stress_mpa: peak,
            broken: counts.total,
            broken_at_peak: self.watch.broken_at_peak,
        };
        let drop_fraction = if peak > 0.0 && counts.total > 0 {
            ((peak - stress) / (peak * (1.0 - self.stop_after_peak_fraction)).max(1e-300))
                .clamp(0.0, 1.0)
        } else {
            0.0
        };
        if let Some(cb) = self.progress.as_mut() {
            cb(&Progress {
                step: solver.steps(),
                time_s: solver.time_s(),
                axial_strain: axial,
                stress_mpa: stress,
                peak_stress_mpa: peak,
                broken: counts.total,
                fraction: (axial / self.max_axial_strain)
                    .clamp(0.0, 1.0)
                    .max(drop_fraction),
            });
        }
        sample
    }
}

impl Hook for Sampler<'_> {
    /// Add the step's load to the sample; at its last step, close it and ask the stop rules.
    fn end_of_step(&mut self, solver: &Solver) -> Control {
        self.force_sum += self.frame.axial_force_n(solver);
        self.taken += 1;
        if self.taken < self.steps_per_sample {
            return Control::Continue;
        }
        let sample = self.take_sample(solver);
        for rule in &mut self.rules {
            if let Control::Stop(reason) = rule.after_sample(&sample, solver) {
                return Control::Stop(reason);
            }
        }
        Control::Continue
    }

    /// A stop rule may end the run at an energy growth: the sample so far is closed (unless
    /// the growth came on its first step: nothing to average) and the run stops.
    fn energy_growth(&mut self, solver: &Solver, error: &SolverError) -> Option<StopReason> {
        let past_peak = self.watch.past_peak;
        let reason =
            self.rules
                .iter_mut()
                .find_map(|rule| match rule.energy_growth(past_peak) {
                    Control::Stop(reason) => Some(reason),
                    Control::Continue => None,
                })?;
        tracing::warn!("{error}; the run ends after the peak");
        if self.taken > 0 {
            self.take_sample(solver);
        }
        Some(reason)
    }
}

#[cfg(test)]
mod peak_watch_tests {
    use super::PeakWatch;

    fn run(samples: &[(f64, bool)]) -> PeakWatch {
        let mut w = PeakWatch::new();
        for &(s, c) in samples {
            w.observe(s, u64::from(c));
        }
        w
    }

    #[test]
    fn a_drop_with_cracks_is_past_the_peak_and_stays_so_through_a_rebound_below_the_peak() {
        let w = run(&[(100.0, false), (200.0, true), (190.0, true), (199.0, true)]);
        assert_eq!(w.peak, 200.0);
        assert!(
            w.past_peak,
            "a stick-slip rebound to 99.5 % keeps the run past the peak"
        );
    }

    #[test]
    fn a_new_peak_or_an_uncracked_dip_is_not_past_the_peak() {
        assert!(!run(&[(200.0, true), (190.0, true), (201.0, true)]).past_peak);
        assert!(!run(&[(200.0, false), (150.0, false)]).past_peak);
        assert!(
            !run(&[(200.0, true), (197.0, true)]).past_peak,
            "within 2 % of the peak"
        );
    }
}
