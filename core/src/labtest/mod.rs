//! Lab tests on the solver: `ucs`, `brazilian`, `biaxial`, `tension`, `elastic`, with what a rock
//! mechanics lab reports, computed from the platen reactions (docs/physics.md §6, §8).
//!
//! [`run_scene`] runs one realization end to end: mesh the scene, build the solver, install the
//! loading frame ([`setup::Frame`]: grips or contact platens, confinement, ramps as solver hooks
//! and a contact model), run the solver with the [`Sampler`] hook (curve, snapshots, progress)
//! until one of its [`stop`] rules fires, and measure ([`measure()`]). The result carries
//! everything the writers in [`crate::output`] need.
//!
//! Stop rules ([`stop`]), checked after every sample (interval-averaged, so single-step noise
//! cannot fire them):
//! - `post_peak_drop`: fracture is on, at least one joint has broken, and the stress (deviator for
//!   biaxial) has fallen below `stop_after_peak_fraction` of the running peak; during the axial
//!   loading ramp only when the drop is a failure: joints were broken at the peak and more have
//!   broken since ([`stop::PostPeakDrop`]);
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
pub mod crack_types;
pub mod curve;
pub mod measure;
pub mod platens;
mod sampler;
pub mod setup;
pub mod stop;

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use crate::mesh::{MeshedSpecimen, mesh_scene};
use crate::scene::{Scene, SceneError, TestKind};
use crate::solver::{
    BrokenJoint, Hook, RunEnd, Solver, SolverError, StageTimers, TimeStepInfo, count_joints,
};
use crate::summary::{CORE_VERSION, SUMMARY_VERSION, StopReason, Summary};
use crate::topology::BoundaryKind;

use crack_types::CrackGeometry;
pub use curve::{CURVE_COLUMNS, Curve, CurvePoint};
pub use measure::{MeasureSpec, Measurements, measure};
pub use sampler::{Sampler, Snapshot};
pub use setup::Frame;
use stop::{Cancel, EnergyGrowthAfterPeak, MaxAxialStrain, MaxSteps, PostPeakDrop, StopRule};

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
    /// Solver hooks that watch the run, asked after the sampler every step (e.g. an energy
    /// trace). They must only observe: a hook that applies loads or stops changes the result.
    pub observers: Vec<&'a mut dyn Hook>,
}

impl std::fmt::Debug for RunOptions<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunOptions")
            .field("cancel", &self.cancel)
            .field("progress", &self.progress.is_some())
            .field("max_steps", &self.max_steps)
            .field("observers", &self.observers.len())
            .finish()
    }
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

/// The stop rules of `scene` and the caller's `options`, in the order they are asked.
fn stop_rules(
    scene: &Scene,
    frame: &Frame,
    fracture: bool,
    options: &RunOptions<'_>,
) -> Vec<Box<dyn StopRule>> {
    let mut rules: Vec<Box<dyn StopRule>> = vec![
        Box::new(EnergyGrowthAfterPeak),
        Box::new(PostPeakDrop {
            fracture,
            loaded_after_s: frame.axial_start_s + frame.ramp_s,
            fraction: scene.loading.stop_after_peak_fraction,
        }),
        Box::new(MaxAxialStrain(scene.loading.max_axial_strain)),
    ];
    if let Some(flag) = &options.cancel {
        rules.push(Box::new(Cancel(flag.clone())));
    }
    if let Some(m) = options.max_steps {
        rules.push(Box::new(MaxSteps(m)));
    }
    rules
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

    let strain_rate = 2.0 * frame.speed_m_s / frame.length_m;
    let d_strain = scene.loading.max_axial_strain / SAMPLES_PER_MAX_STRAIN;
    let steps_per_sample = ((d_strain / strain_rate / solver.dt_s()).round() as u64).max(1);
    tracing::info!(
        test = scene.test.kind.as_str(),
        triangles = mesh.n_triangles(),
        cohesive = mesh.n_cohesive(),
        dt_s = solver.dt_s(),
        steps_per_sample,
        ramp_s = frame.ramp_s,
        "lab test starts"
    );

    let rules = stop_rules(scene, &frame, solver.params().fracture, &options);
    let mut sampler = Sampler::new(
        &solver,
        frame,
        spec.stress_offset_mpa,
        steps_per_sample,
        &scene.loading,
        &scene.output,
        options.progress.take(),
        rules,
    );
    let mut hooks: Vec<&mut dyn Hook> = vec![&mut sampler];
    for o in options.observers.iter_mut() {
        hooks.push(&mut **o);
    }
    let stopped_because = match solver.run_with(u64::MAX, &mut hooks)? {
        RunEnd::Stopped(reason) => reason,
        // u64::MAX steps: a stop rule always fires first (max_axial_strain at the latest).
        RunEnd::Completed => StopReason::MaxSteps,
    };
    let (curve, snapshots) = sampler.finish(&solver);

    let m = measure(&curve, spec);
    let summary = summarize(
        scene,
        &specimen,
        &solver,
        (&curve, spec, &m),
        stopped_because,
        t_start,
    );
    log_run(&summary, solver.timers(), mesh_wall_s);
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
        timers: *solver.timers(),
        time_step: *solver.time_step(),
        penalty_pa: solver.penalty_pa(),
        mesh_wall_s,
        specimen,
    })
}

/// `summary.json` of a finished run (`t_start`: when the realization started).
fn summarize(
    scene: &Scene,
    specimen: &MeshedSpecimen,
    solver: &Solver,
    (curve, spec, m): (&Curve, MeasureSpec, &Measurements),
    stopped_because: StopReason,
    t_start: Instant,
) -> Summary {
    let mesh = &specimen.mesh;
    let broken = solver.broken_joints();
    let solver_wall = solver.timers().total().as_secs_f64();
    let steps = solver.steps();
    let report = &specimen.report;
    Summary {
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
        youngs_modulus_gpa: spec.elastic_constants.then_some(m.youngs_modulus_gpa),
        poisson_ratio: spec.elastic_constants.then_some(m.poisson_ratio),
        crack_initiation_mpa: m.crack_initiation_mpa,
        crack_initiation_lsr_mpa: m.crack_initiation_lsr_mpa,
        crack_initiation_count_mpa: m.crack_initiation_count_mpa,
        crack_damage_mpa: m.crack_damage_mpa,
        cracks: solver.crack_counts(),
        cracks_ygeo: count_joints(broken, |b| b.ygeo_mode),
        mode_mixity_deciles: crack_types::mixity_deciles(broken),
        crack_states: crack_types::crack_states(
            &CrackGeometry::of(mesh),
            curve,
            |i| curve.points[i].axial_stress_mpa - spec.stress_offset_mpa,
            m,
            broken,
        ),
        energy: solver.energy(),
        max_balance_error: curve.max_balance_error(),
        max_kinetic_ratio_before_peak: curve.max_kinetic_ratio(m.peak_index),
        stopped_because,
        scene: scene.to_value(),
        core_version: CORE_VERSION.to_string(),
    }
}

/// The end-of-run log lines: the lab numbers, and where the solver's time went.
fn log_run(summary: &Summary, timers: &StageTimers, mesh_wall_s: f64) {
    tracing::info!(
        peak_mpa = summary.peak_stress_mpa,
        e_gpa = summary.youngs_modulus_gpa,
        nu = summary.poisson_ratio,
        cracks = summary.cracks.total,
        steps = summary.steps,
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
        solver_wall_s = timers.total().as_secs_f64(),
        mesh_wall_s,
        stages = stages.join(", ").as_str(),
        "where the time went"
    );
}

/// Broken joints of one kind among `broken`.
pub fn count_kind(broken: &[BrokenJoint], kind: BoundaryKind) -> usize {
    broken.iter().filter(|b| b.kind == kind).count()
}
