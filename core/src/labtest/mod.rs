//! Lab tests on the solver: `ucs`, `brazilian`, `biaxial`, `tension`, `elastic`, with what a rock
//! mechanics lab reports, computed from the platen reactions (PHYSICS.md §6, §8).
//!
//! [`run_scene`] runs one realization end to end: mesh the scene, build the solver, install the
//! loading frame ([`setup::Frame`]: grips or contact platens, confinement, ramps as solver hooks
//! and a contact model), step until a stop rule fires, sample the curve, and measure
//! ([`measure()`]). The result carries everything the writers in [`crate::output`] need.
//!
//! Stop rules, checked after every sample (interval-averaged, so single-step noise cannot fire
//! them):
//! - `post_peak_drop`: fracture is on, at least one joint has broken, axial loading is past its
//!   ramp, and the stress (deviator for biaxial) has fallen below `stop_after_peak_fraction` of the
//!   running peak;
//! - `max_axial_strain`: the axial strain reached `loading.max_axial_strain`;
//! - `cancelled`: the caller's flag was set; `max_steps`: the caller's step limit;
//! - `energy_growth_after_peak`: the solver's instability check fired after the peak (the
//!   stress has fallen below 98 % of the running peak with joints broken, and has not set a new
//!   peak since), typically when broken faces close under load;
//!   the peak and the pre-peak measurements stand, the post-peak tail is cut. The same check
//!   before the peak is an error ([`RunError::Solver`]).
//!
//! Contact between pieces is off until the first joint breaks (the solver activates the contact
//! model then); only rigid platens, when present, are in contact from the start.
//!
//! Sampling: one curve point per axial-strain increment of `max_axial_strain / 10 000`
//! (converted to steps from the nominal strain rate 2v/L), each point averaging the load over its
//! interval.

pub mod calibration;
pub mod curve;
pub mod measure;
pub mod platens;
pub mod setup;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use crate::mesh::{MeshedSpecimen, mesh_scene};
use crate::scene::{Scene, SceneError, TestKind};
use crate::solver::{BrokenJoint, FailureMode, Solver, SolverError, StageTimers, TimeStepInfo};
use crate::summary::{CORE_VERSION, SUMMARY_VERSION, Summary};
use crate::topology::BoundaryKind;

pub use curve::{CURVE_COLUMNS, Curve, CurvePoint};
pub use measure::{MeasureSpec, Measurements, measure};
pub use setup::Frame;

/// Curve samples per `max_axial_strain`.
pub const SAMPLES_PER_MAX_STRAIN: f64 = 10_000.0;

/// Why a run could not produce a result.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RunError {
    /// The scene is invalid or cannot be meshed (names the field).
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The solver refused to start or became unstable.
    #[error("solver: {0}")]
    Solver(#[from] SolverError),
}

/// Where a running test stands (handed to the progress callback after every sample).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Progress {
    /// Steps taken.
    pub step: u64,
    /// Simulated time, s.
    pub time_s: f64,
    /// Axial strain, –.
    pub axial_strain: f64,
    /// Current stress (deviator for biaxial), MPa.
    pub stress_mpa: f64,
    /// Peak so far, MPa.
    pub peak_stress_mpa: f64,
    /// Broken joints so far.
    pub broken: u64,
    /// Estimated fraction done, 0..1: the larger of strain / max strain and the post-peak drop
    /// relative to the drop that stops the run.
    pub fraction: f64,
}

/// A progress callback.
pub type ProgressFn<'a> = dyn FnMut(&Progress) + Send + 'a;

/// Options of [`run_scene`] that are not part of the scene (they never change a result).
#[derive(Default)]
pub struct RunOptions<'a> {
    /// Set to true to stop at the next sample (`stopped_because = "cancelled"`).
    pub cancel: Option<Arc<AtomicBool>>,
    /// Called after every curve sample.
    pub progress: Option<Box<ProgressFn<'a>>>,
    /// Stop after this many steps (`stopped_because = "max_steps"`).
    pub max_steps: Option<u64>,
}

impl std::fmt::Debug for RunOptions<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunOptions")
            .field("cancel", &self.cancel)
            .field("progress", &self.progress.is_some())
            .field("max_steps", &self.max_steps)
            .finish()
    }
}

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

/// Everything one realization produced.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// `summary.json`.
    pub summary: Summary,
    /// The recorded curve.
    pub curve: Curve,
    /// The lab numbers (more than the summary holds: slope M, ν', peak index).
    pub measurements: Measurements,
    /// Grains and mesh.
    pub specimen: MeshedSpecimen,
    /// Final node displacement x, m.
    pub final_ux: Vec<f64>,
    /// Final node displacement y, m.
    pub final_uy: Vec<f64>,
    /// Broken joints in the order they broke.
    pub broken: Vec<BrokenJoint>,
    /// Field snapshots (only with `output.hdf5`), in time order; the last is the final state.
    pub snapshots: Vec<Snapshot>,
    /// Solver wall time by stage.
    pub timers: StageTimers,
    /// The time step and its critical value.
    pub time_step: TimeStepInfo,
    /// Joint penalty p, Pa.
    pub penalty_pa: f64,
    /// Wall time of meshing, s.
    pub mesh_wall_s: f64,
}

/// The measurement conventions of a test kind.
pub fn measure_spec(scene: &Scene) -> MeasureSpec {
    let kind = scene.test.kind;
    MeasureSpec {
        stress_offset_mpa: if kind == TestKind::Biaxial {
            scene.loading.confinement_mpa
        } else {
            0.0
        },
        elastic_constants: kind != TestKind::Brazilian,
        crack_damage: matches!(kind, TestKind::Ucs | TestKind::Biaxial | TestKind::Elastic),
        plane_strain: true,
        compression: kind != TestKind::Tension,
    }
}

fn snapshot(solver: &Solver) -> Snapshot {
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

/// Run one realization of `scene` to its stop rule.
pub fn run_scene(scene: &Scene, mut options: RunOptions<'_>) -> Result<RunResult, RunError> {
    let t_start = Instant::now();
    scene.validate()?;
    let specimen = mesh_scene(scene)?;
    let mesh_wall_s = t_start.elapsed().as_secs_f64();
    let mesh = &specimen.mesh;
    let mut solver = Solver::from_scene(mesh, scene)?;
    let frame = Frame::install(scene, mesh, &mut solver);
    let spec = measure_spec(scene);
    let fracture = solver.params().fracture;
    let loading = &scene.loading;

    let strain_rate = 2.0 * frame.speed_m_s / frame.length_m;
    let d_strain = loading.max_axial_strain / SAMPLES_PER_MAX_STRAIN;
    let steps_per_sample = ((d_strain / strain_rate / solver.dt_s()).round() as u64).max(1);
    let loaded_after_s = frame.axial_start_s + frame.ramp_s;
    tracing::info!(
        test = scene.test.kind.as_str(),
        triangles = mesh.n_triangles(),
        cohesive = mesh.n_cohesive(),
        dt_s = solver.dt_s(),
        steps_per_sample,
        ramp_s = frame.ramp_s,
        "lab test starts"
    );

    let mut curve = Curve::default();
    let mut snapshots: Vec<Snapshot> = Vec::new();
    let n_snap = scene.output.snapshots.max(1) as usize;
    let mut snap_stride = 1usize;
    if scene.output.hdf5 {
        snapshots.push(snapshot(&solver));
    }
    let mut stopped_because: String;
    let mut sample = 0usize;
    let mut watch = PeakWatch::new();
    loop {
        let mut force_sum = 0.0;
        let mut taken = 0u64;
        let mut failure = None;
        for _ in 0..steps_per_sample {
            if let Err(e) = solver.step() {
                failure = Some(e);
                break;
            }
            force_sum += frame.axial_force_n(&solver);
            taken += 1;
        }
        stopped_because = String::new();
        if let Some(e) = failure {
            // An energy excess while the specimen is already failing (broken faces closing under
            // load, PHYSICS.md §4) ends the run with the peak already measured; before the peak
            // it is an error.
            match e {
                SolverError::EnergyGrowth { .. } if watch.past_peak => {
                    tracing::warn!("{e}; the run ends after the peak");
                    stopped_because = "energy_growth_after_peak".into();
                    if taken == 0 {
                        // The check fired on the sample's first step: nothing to average.
                        break;
                    }
                }
                e => return Err(e.into()),
            }
        }
        sample += 1;
        let force = force_sum / taken.max(1) as f64;
        let axial = frame.axial_strain(&solver);
        let lateral = frame.lateral_strain(&solver, mesh);
        let counts = solver.crack_counts();
        let mut by_mode = [0u64; 3];
        for b in solver.broken_joints() {
            by_mode[b.mode as usize - 1] += 1;
        }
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
            broken_mode_i: by_mode[0],
            broken_mode_ii: by_mode[1],
            broken_mixed: by_mode[2],
            platen_force_n: force,
            kinetic_j: solver.energy().kinetic_j,
        };
        curve.points.push(point);
        if scene.output.hdf5 && sample.is_multiple_of(snap_stride) {
            snapshots.push(snapshot(&solver));
            if snapshots.len() > n_snap {
                // Keep every other snapshot and double the stride: uniform in time, ≤ N kept.
                let mut i = 0;
                snapshots.retain(|_| {
                    i += 1;
                    (i - 1) % 2 == 0
                });
                snap_stride *= 2;
            }
        }

        let stress = point.axial_stress_mpa - spec.stress_offset_mpa;
        watch.observe(stress, counts.total > 0);
        let peak = watch.peak;
        let loaded = solver.time_s() > loaded_after_s;
        let drop_limit = loading.stop_after_peak_fraction * peak;
        let post_peak = fracture && counts.total > 0 && loaded && peak > 0.0 && stress < drop_limit;
        let drop_fraction = if peak > 0.0 && counts.total > 0 {
            ((peak - stress) / (peak * (1.0 - loading.stop_after_peak_fraction)).max(1e-300))
                .clamp(0.0, 1.0)
        } else {
            0.0
        };
        if let Some(cb) = options.progress.as_mut() {
            cb(&Progress {
                step: solver.steps(),
                time_s: solver.time_s(),
                axial_strain: axial,
                stress_mpa: stress,
                peak_stress_mpa: peak,
                broken: counts.total,
                fraction: (axial / loading.max_axial_strain)
                    .clamp(0.0, 1.0)
                    .max(drop_fraction),
            });
        }
        if !stopped_because.is_empty() {
            break;
        }
        if post_peak {
            stopped_because = "post_peak_drop".into();
            break;
        }
        if axial >= loading.max_axial_strain {
            stopped_because = "max_axial_strain".into();
            break;
        }
        if options
            .cancel
            .as_ref()
            .is_some_and(|c| c.load(Ordering::Relaxed))
        {
            stopped_because = "cancelled".into();
            break;
        }
        if options.max_steps.is_some_and(|m| solver.steps() >= m) {
            stopped_because = "max_steps".into();
            break;
        }
    }
    if scene.output.hdf5 && snapshots.last().map(|s| s.time_s) != Some(solver.time_s()) {
        snapshots.push(snapshot(&solver));
    }

    let m = measure(&curve, spec);
    let timers = *solver.timers();
    let solver_wall = timers.total().as_secs_f64();
    let steps = solver.steps();
    let report = &specimen.report;
    let summary = Summary {
        version: SUMMARY_VERSION,
        test: scene.test.kind.as_str().to_string(),
        seed: scene.seed,
        realization: scene.realization,
        grains: report.grains as u64,
        triangles: mesh.n_triangles() as u64,
        cohesive_elements: mesh.n_cohesive() as u64,
        nodes: mesh.n_nodes() as u64,
        steps,
        time_step_s: solver.dt_s(),
        added_mass_fraction: solver.time_step().added_mass_fraction,
        wall_s: t_start.elapsed().as_secs_f64(),
        element_steps_per_s: if solver_wall > 0.0 {
            solver.n_elements() as f64 * steps as f64 / solver_wall
        } else {
            0.0
        },
        peak_stress_mpa: m.peak_stress_mpa,
        strain_at_peak: m.strain_at_peak,
        youngs_modulus_gpa: m.youngs_modulus_gpa,
        poisson_ratio: m.poisson_ratio,
        crack_initiation_mpa: m.crack_initiation_mpa,
        crack_damage_mpa: m.crack_damage_mpa,
        cracks: solver.crack_counts(),
        energy: solver.energy(),
        stopped_because,
        scene: scene.to_value(),
        core_version: CORE_VERSION.to_string(),
    };
    tracing::info!(
        peak_mpa = summary.peak_stress_mpa,
        e_gpa = summary.youngs_modulus_gpa,
        nu = summary.poisson_ratio,
        cracks = summary.cracks.total,
        steps,
        stopped_because = summary.stopped_because.as_str(),
        "lab test done"
    );
    let total = timers.total().as_secs_f64().max(1e-12);
    let stages: Vec<String> = timers
        .stages()
        .iter()
        .map(|(name, d)| format!("{name} {:.0} %", 100.0 * d.as_secs_f64() / total))
        .collect();
    tracing::info!(
        solver_wall_s = solver_wall,
        mesh_wall_s,
        stages = stages.join(", ").as_str(),
        "where the time went"
    );
    let mesh = solver.mesh();
    let final_ux = solver
        .x()
        .iter()
        .zip(&mesh.node_x)
        .map(|(x, x0)| x - x0)
        .collect();
    let final_uy = solver
        .y()
        .iter()
        .zip(&mesh.node_y)
        .map(|(y, y0)| y - y0)
        .collect();
    Ok(RunResult {
        summary,
        curve,
        measurements: m,
        final_ux,
        final_uy,
        broken: solver.broken_joints().to_vec(),
        snapshots,
        timers,
        time_step: *solver.time_step(),
        penalty_pa: solver.penalty_pa(),
        mesh_wall_s,
        specimen,
    })
}

/// The crack overlay of a result for [`crate::svg::SvgScene::with_cracks`].
pub fn svg_cracks(broken: &[BrokenJoint]) -> Vec<crate::svg::SvgCrack> {
    broken
        .iter()
        .map(|b| crate::svg::SvgCrack {
            cohesive: b.cohesive,
            mode: match b.mode {
                FailureMode::ModeI => crate::svg::CrackMode::ModeI,
                FailureMode::ModeII => crate::svg::CrackMode::ModeII,
                FailureMode::Mixed => crate::svg::CrackMode::Mixed,
            },
        })
        .collect()
}

/// Broken joints of one kind among `broken`.
pub fn count_kind(broken: &[BrokenJoint], kind: BoundaryKind) -> usize {
    broken.iter().filter(|b| b.kind == kind).count()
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
    past_peak: bool,
}

impl PeakWatch {
    fn new() -> Self {
        PeakWatch {
            peak: f64::MIN,
            past_peak: false,
        }
    }

    /// Take one sample: `stress` in MPa, `cracked` when at least one joint has broken.
    fn observe(&mut self, stress: f64, cracked: bool) {
        if stress >= self.peak {
            self.peak = stress;
            self.past_peak = false;
        } else if cracked && stress < 0.98 * self.peak {
            self.past_peak = true;
        }
    }
}

#[cfg(test)]
mod peak_watch_tests {
    use super::PeakWatch;

    fn run(samples: &[(f64, bool)]) -> PeakWatch {
        let mut w = PeakWatch::new();
        for &(s, c) in samples {
            w.observe(s, c);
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
