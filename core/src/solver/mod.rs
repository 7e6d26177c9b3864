//! The explicit FDEM solver: triangles, cohesive joints, time step, energy budget (docs/physics.md §3,
//! §4, §6, §7).
//!
//! One [`Solver::step`] runs a fixed sequence of stages, each bracketed by a timer
//! ([`StageTimers`]):
//!
//! 1. **cohesive**: joint tractions, damage and breakage ([`cohesive`]), into per-element buffers;
//! 2. **triangles**: constant-strain triangle forces ([`triangle`]), written straight into the
//!    nodes each triangle owns, plus a gather of the joint forces in a fixed order;
//! 3. **contact**: [`crate::contact::ContactSystem`] (pairs and rigid [`Platen`]s), run from
//!    the start when there are platens, otherwise off until the first joint breaks;
//! 4. **hooks**: [`Hook::apply_loads`] (loads, prescribed velocities), then the solver applies
//!    them and accounts their work;
//! 5. **integrate**: central differences v += (f/m)Δt, x += vΔt, with the kinetic energy and
//!    viscous dissipation of the step;
//! 6. **monitors**: energy budget, instability detector ([`Hook::energy_growth`] may turn an
//!    energy growth into a stop), [`Hook::end_of_step`].
//!
//! This file holds the solver, [`Solver::step`] and the stages it calls; building one
//! (`build.rs`), the force stages (`forces.rs`), the integrator (`integrate.rs`), the critical
//! step ([`time_step`]), loads and constraints ([`hooks`]) and what it reports (`results.rs`)
//! live beside it.
//!
//! Parallel loops run over fixed-size chunks and every float reduction adds the chunk partial
//! sums in chunk order, so results are bit-identical for any rayon thread count.
//!
//! Building one from a scene:
//! ```no_run
//! # use grainfrac_core::{solver::*, topology::*};
//! # fn demo(scene: &grainfrac_core::Scene, mesh: &FdemMesh) -> Result<(), SolverError> {
//! let mut sim = Solver::from_scene(mesh, scene)?;
//! let bottom: Vec<u32> = vec![/* nodes on y = 0 */];
//! sim.add_velocity_bc(VelocityBc::new(bottom, Axis::Y, 0.0));
//! sim.run(1000)?;
//! println!("{:?} {:?}", sim.energy(), sim.broken_joints().len());
//! # Ok(()) }
//! ```

pub mod analytical;
mod build;
pub mod cohesive;
pub mod energy;
mod forces;
pub mod hooks;
mod integrate;
mod lanes;
pub mod params;
mod results;
pub use results::count_joints;
pub mod setups;
pub mod time_step;
pub mod triangle;

use std::time::{Duration, Instant};

use crate::contact::{ContactSystem, NodalState};
use crate::summary::{EnergyBudget, StopReason};
use crate::topology::FdemMesh;

pub use crate::contact::{ContactParams, ContactStep, Platen};
pub use cohesive::{BrokenJoint, FailureMode, MODE_I_MAX_MIXITY, MODE_II_MIN_MIXITY, mode_mixity};
pub use energy::EnergyAccumulator;
use hooks::LoadedNodes;
pub use hooks::{
    Axis, ConstantLoads, Control, FollowerPressure, Hook, Loads, NodalLoad, VelocityBc,
    VelocityRamp, cosine_ramp,
};
pub use params::{CohesiveLaw, Materials, PhaseMaterial, SolverParams};
pub use time_step::TimeStepInfo;
pub use triangle::TriangleConst;

use cohesive::{CohesiveConst, CohesiveSums, LawConst, SofteningPool, SofteningState};
use integrate::IntegrateSums;

/// Cohesive elements per parallel chunk.
const COH_CHUNK: usize = 1024;

/// Why the solver refused to go on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolverError {
    /// The mesh cannot be simulated.
    #[error("invalid mesh: {0}")]
    InvalidMesh(String),
    /// A parameter is out of range.
    #[error("invalid parameter: {0}")]
    InvalidParameter(String),
    /// A position, velocity or energy became NaN or infinite.
    #[error(
        "numerical instability: non-finite {quantity} at step {step} (t = {time_s:e} s, Δt = {dt_s:e} s, critical Δt = {critical_s:e} s)"
    )]
    NonFinite {
        /// What went non-finite.
        quantity: &'static str,
        /// Step number.
        step: u64,
        /// Simulated time, s.
        time_s: f64,
        /// Step in use, s.
        dt_s: f64,
        /// Critical step of the mesh, s.
        critical_s: f64,
    },
    /// Stored + dissipated energy exceeds the energy put in: the integration is unstable.
    #[error(
        "numerical instability: energy grew {excess_j:e} J beyond the {input_j:e} J put in at step {step} (t = {time_s:e} s, Δt = {dt_s:e} s, critical Δt = {critical_s:e} s)"
    )]
    EnergyGrowth {
        /// Excess energy, J.
        excess_j: f64,
        /// Work done plus initial energy, J.
        input_j: f64,
        /// Step number.
        step: u64,
        /// Simulated time, s.
        time_s: f64,
        /// Step in use, s.
        dt_s: f64,
        /// Critical step of the mesh, s.
        critical_s: f64,
    },
}

/// Wall time spent in each stage since the solver was built.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimers {
    /// Cohesive kernel.
    pub cohesive: Duration,
    /// Triangle kernel and force gather.
    pub triangles: Duration,
    /// Contact model.
    pub contact: Duration,
    /// Hooks, loads and boundary conditions.
    pub hooks: Duration,
    /// Time integration.
    pub integrate: Duration,
    /// Energy budget, instability check, end-of-step hooks, breakage records.
    pub monitors: Duration,
}

impl StageTimers {
    /// Sum of all stages.
    pub fn total(&self) -> Duration {
        self.cohesive + self.triangles + self.contact + self.hooks + self.integrate + self.monitors
    }

    /// `(name, time)` of every stage, in step order.
    pub fn stages(&self) -> [(&'static str, Duration); 6] {
        [
            ("cohesive", self.cohesive),
            ("triangles", self.triangles),
            ("contact", self.contact),
            ("hooks", self.hooks),
            ("integrate", self.integrate),
            ("monitors", self.monitors),
        ]
    }
}

/// How a [`Solver::run`] ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RunEnd {
    /// All requested steps were taken.
    Completed,
    /// A hook asked to stop, for this reason.
    Stopped(StopReason),
}

/// What the force and integration stages of one step hand to the monitors.
struct StageSums {
    joints: CohesiveSums,
    strain_tri: f64,
    contact: ContactStep,
    /// Work of loads and constraints, halves before and after x^n, J.
    external: (f64, f64),
    integrate: IntegrateSums,
}

/// An FDEM simulation: mesh constants, nodal state, joint state, hooks and the energy budget.
pub struct Solver {
    params: SolverParams,
    mesh: FdemMesh,
    penalty_pa: f64,
    time_step: TimeStepInfo,

    x: Vec<f64>,
    y: Vec<f64>,
    vx: Vec<f64>,
    vy: Vec<f64>,
    fx: Vec<f64>,
    fy: Vec<f64>,
    fvx: Vec<f64>,
    fvy: Vec<f64>,
    mass: Vec<f64>,
    inv_mass: Vec<f64>,

    tri: Vec<TriangleConst>,

    coh: Vec<CohesiveConst>,
    laws: Vec<LawConst>,
    coh_status: Vec<u8>,
    coh_soft: SofteningPool,
    /// Per cohesive chunk: the joints that passed their peak this step (reused).
    coh_arrivals: Vec<Vec<(u32, SofteningState)>>,
    /// Per chunk: the joints whose damage reached [`cohesive::LOOSE_DAMAGE`] this step.
    coh_loosened: Vec<Vec<u32>>,
    /// Joint nodal forces, one row per joint and a zero row after them.
    coh_force: Vec<[f64; 8]>,
    /// The two joint forces on each node: their x components' indices in the flattened
    /// `coh_force` (y follows), in element order, the zero row where a node has fewer joints.
    node_coh: Vec<[u32; 2]>,

    step: u64,
    time_s: f64,
    loads: Loads,
    hooks: Vec<Box<dyn Hook>>,
    contact: Option<ContactSystem>,
    contact_active: bool,
    last_contact: ContactStep,
    /// Each platen's velocity during the previous step (for the half-step work split), m/s.
    platen_prev_velocity: Vec<[f64; 2]>,

    acc: EnergyAccumulator,
    budget: EnergyBudget,
    budget_step: u64,
    broken: Vec<BrokenJoint>,
    timers: StageTimers,
    stop: Option<StopReason>,

    scratch_coh: Vec<CohesiveSums>,
    scratch_tri: Vec<f64>,
    scratch_int: Vec<IntegrateSums>,
}

impl std::fmt::Debug for Solver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Solver")
            .field("triangles", &self.tri.len())
            .field("cohesive", &self.coh.len())
            .field("step", &self.step)
            .field("dt_s", &self.time_step.dt_s)
            .finish_non_exhaustive()
    }
}

impl Solver {
    // ----- the step -----------------------------------------------------------------------

    /// Take `steps` steps, or fewer if a hook asks to stop.
    pub fn run(&mut self, steps: u64) -> Result<RunEnd, SolverError> {
        self.run_with(steps, &mut [])
    }

    /// As [`Solver::run`], with `hooks` for this run only: they run after the solver's own (in
    /// the order given) and may borrow the caller's state, which they leave with it after the run.
    pub fn run_with(
        &mut self,
        steps: u64,
        hooks: &mut [&mut dyn Hook],
    ) -> Result<RunEnd, SolverError> {
        for _ in 0..steps {
            self.step_with(hooks)?;
            if let Some(reason) = self.stop.take() {
                return Ok(RunEnd::Stopped(reason));
            }
        }
        Ok(RunEnd::Completed)
    }

    /// One explicit step: cohesive → triangles → contact → hooks → integrate → monitors.
    pub fn step(&mut self) -> Result<(), SolverError> {
        self.step_with(&mut [])
    }

    /// [`Solver::step`] with the hooks of a [`Solver::run_with`].
    fn step_with(&mut self, run_hooks: &mut [&mut dyn Hook]) -> Result<(), SolverError> {
        let energy_due = self.step.is_multiple_of(self.params.energy_interval);

        let t0 = Instant::now();
        let joints = self.cohesive_stage(energy_due);
        let t1 = Instant::now();
        let strain_tri = self.triangle_stage(energy_due);
        let t2 = Instant::now();
        let contact = self.contact_stage();
        let t3 = Instant::now();
        let external = self.hook_stage(run_hooks);
        let t4 = Instant::now();
        let integrate = self.integrate_stage();
        let t5 = Instant::now();
        let sums = StageSums {
            joints,
            strain_tri,
            contact,
            external,
            integrate,
        };
        self.monitor_stage(energy_due, sums, run_hooks)?;
        let t6 = Instant::now();

        let tm = &mut self.timers;
        tm.cohesive += t1 - t0;
        tm.triangles += t2 - t1;
        tm.contact += t3 - t2;
        tm.hooks += t4 - t3;
        tm.integrate += t5 - t4;
        tm.monitors += t6 - t5;
        Ok(())
    }

    /// Breakage records, the energy budget and the instability detector, then the step is
    /// counted and the [`Hook::end_of_step`] hooks run. An energy growth goes to
    /// [`Hook::energy_growth`] first: a hook may end the run there (the step not counted).
    fn monitor_stage(
        &mut self,
        energy_due: bool,
        sums: StageSums,
        run_hooks: &mut [&mut dyn Hook],
    ) -> Result<(), SolverError> {
        let StageSums {
            joints,
            strain_tri,
            contact,
            external: (ext_a, ext_b),
            integrate: sums,
        } = sums;
        let half_dt = 0.5 * self.time_step.dt_s;
        self.record_softening();
        if joints.newly_broken > 0 {
            self.record_breaks();
        }
        if !(sums.kinetic.is_finite() && strain_tri.is_finite()) {
            return Err(self.non_finite("kinetic or strain energy"));
        }
        let ext_a = ext_a + half_dt * sums.gravity_a;
        let ext_b = ext_b + half_dt * sums.gravity_b;
        let (damp_a, damp_b) = (half_dt * sums.damping_a, half_dt * sums.damping_b);
        self.acc.fracture_j += joints.dissipated;
        self.acc.friction_j += contact.friction_dissipated_j;
        self.last_contact = contact;
        let first = self.step == 0;
        if energy_due {
            let strain = strain_tri + joints.stored;
            if first {
                self.acc.initial_j = strain + sums.kinetic + contact.contact_energy_j;
            }
            let (ea, da) = if first { (0.0, 0.0) } else { (ext_a, damp_a) };
            self.budget = energy::budget(
                &self.acc,
                ea,
                da,
                strain,
                sums.kinetic,
                contact.contact_energy_j,
            );
            self.budget_step = self.step;
            if let Err(e) = self.check_energy() {
                return self.energy_growth(e, run_hooks);
            }
        }
        if first {
            self.acc.external_j += ext_b;
            self.acc.damping_j += damp_b;
        } else {
            self.acc.external_j += ext_a + ext_b;
            self.acc.damping_j += damp_a + damp_b;
        }
        self.step += 1;
        self.time_s = self.step as f64 * self.time_step.dt_s;
        let mut hooks = std::mem::take(&mut self.hooks);
        for h in &mut hooks {
            if let Control::Stop(reason) = h.end_of_step(self) {
                self.stop.get_or_insert(reason);
            }
        }
        for h in run_hooks.iter_mut() {
            if let Control::Stop(reason) = h.end_of_step(self) {
                self.stop.get_or_insert(reason);
            }
        }
        self.hooks = hooks;
        Ok(())
    }

    /// The instability detector fired with `error`: an [`SolverError::EnergyGrowth`] goes to
    /// every hook's [`Hook::energy_growth`], and the first reason to stop ends the run here;
    /// without one (or for a non-finite energy) the error stands.
    fn energy_growth(
        &mut self,
        error: SolverError,
        run_hooks: &mut [&mut dyn Hook],
    ) -> Result<(), SolverError> {
        if !matches!(error, SolverError::EnergyGrowth { .. }) {
            return Err(error);
        }
        let mut hooks = std::mem::take(&mut self.hooks);
        let mut stop = None;
        for h in &mut hooks {
            if let Some(reason) = h.energy_growth(self, &error) {
                stop.get_or_insert(reason);
            }
        }
        for h in run_hooks.iter_mut() {
            if let Some(reason) = h.energy_growth(self, &error) {
                stop.get_or_insert(reason);
            }
        }
        self.hooks = hooks;
        match stop {
            Some(reason) => {
                self.stop = Some(reason);
                Ok(())
            }
            None => Err(error),
        }
    }

    /// The contact system: always with platens, otherwise once a joint has broken.
    fn contact_stage(&mut self) -> ContactStep {
        let run = self.params.contact && (self.contact_active || !self.loads.platens.is_empty());
        match (&mut self.contact, run) {
            (Some(system), true) => {
                let nodes = NodalState {
                    x: &self.x,
                    y: &self.y,
                    vx: &self.vx,
                    vy: &self.vy,
                    fx: &mut self.fx,
                    fy: &mut self.fy,
                };
                system.compute(nodes, self.time_step.dt_s, &mut self.loads.platens)
            }
            _ => ContactStep::default(),
        }
    }

    /// Hooks push loads and set BC velocities; apply them and return their work halves
    /// (before, after x^n), J.
    fn hook_stage(&mut self, run_hooks: &mut [&mut dyn Hook]) -> (f64, f64) {
        let mut loads = std::mem::take(&mut self.loads);
        loads.nodal.clear();
        let mut hooks = std::mem::take(&mut self.hooks);
        for h in &mut hooks {
            h.apply_loads(self, &mut loads);
        }
        for h in run_hooks.iter_mut() {
            h.apply_loads(self, &mut loads);
        }
        self.hooks = hooks;

        let nodes = LoadedNodes {
            fx: &mut self.fx,
            fy: &mut self.fy,
            vx: &self.vx,
            vy: &self.vy,
            mass: &self.mass,
            inv_mass: &self.inv_mass,
        };
        let dt = self.time_step.dt_s;
        let work = loads.apply(
            nodes,
            dt,
            self.params.gravity_m_s2,
            &mut self.platen_prev_velocity,
        );
        self.loads = loads;
        work
    }

    /// Joints whose damage reached [`cohesive::LOOSE_DAMAGE`] this step no longer hold their
    /// vertices: contact takes over between the fan triangles only they connected
    /// (docs/physics.md §5.1).
    fn record_softening(&mut self) {
        let Some(system) = &mut self.contact else {
            return;
        };
        let mut any = false;
        for &c in self.coh_loosened.iter().flatten() {
            any |= system.activate_softened(&self.mesh, c as usize);
        }
        self.contact_active |= any;
    }

    /// Record the joints that broke this step (in element order) and hand them to contact.
    fn record_breaks(&mut self) {
        for c in 0..self.coh.len() {
            if self.coh_status[c] != cohesive::JUST_BROKEN {
                continue;
            }
            let st = self
                .coh_soft
                .get(c)
                .expect("a joint that broke has a history");
            self.broken.push(BrokenJoint {
                cohesive: c as u32,
                kind: self.mesh.coh_kind[c],
                mode: st.mode(),
                ygeo_mode: st.ygeo_mode(),
                mixity: st.mixity(),
                dissipated_j: st.work.map(|w| w * self.coh[c].ht),
                mode_ii_ratio: st.mode_ii_ratio,
                time_s: self.time_s,
                step: self.step,
            });
            if let Some(system) = &mut self.contact {
                system.activate_broken(&self.mesh, c);
            }
        }
        if self.contact.is_some() {
            self.contact_active = true;
        }
    }

    /// The instability detector: more energy stored and dissipated than was put in.
    fn check_energy(&self) -> Result<(), SolverError> {
        let b = &self.budget;
        let input = b.external_j + self.acc.initial_j;
        let output = energy::stored_and_dissipated(b);
        if !output.is_finite() {
            return Err(self.non_finite("energy"));
        }
        let excess = output - input;
        if excess > self.params.instability_tolerance * input.abs().max(output.abs())
            && excess > 0.0
        {
            return Err(SolverError::EnergyGrowth {
                excess_j: excess,
                input_j: input,
                step: self.step,
                time_s: self.time_s,
                dt_s: self.time_step.dt_s,
                critical_s: self.time_step.critical_s,
            });
        }
        Ok(())
    }

    fn non_finite(&self, quantity: &'static str) -> SolverError {
        SolverError::NonFinite {
            quantity,
            step: self.step,
            time_s: self.time_s,
            dt_s: self.time_step.dt_s,
            critical_s: self.time_step.critical_s,
        }
    }

    /// Evaluate the joint and triangle forces at the current state without advancing time
    /// (verification: the patch test reads [`Solver::forces`] afterwards). Joint damage may grow.
    pub fn evaluate_forces(&mut self) {
        let joints = self.cohesive_stage(false);
        if joints.newly_broken > 0 {
            self.record_breaks();
        }
        self.triangle_stage(false);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_solver_can_move_to_a_worker_thread() {
        fn assert_send<T: Send>() {}
        assert_send::<Solver>();
    }
}
