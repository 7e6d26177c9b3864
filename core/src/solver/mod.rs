//! The explicit FDEM solver: triangles, cohesive joints, time step, energy budget (PHYSICS.md §3,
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
//! 6. **monitors**: energy budget, instability detector, [`Hook::end_of_step`].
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
pub mod cohesive;
pub mod energy;
pub mod hooks;
mod lanes;
pub mod params;
pub mod setups;
pub mod time_step;
pub mod triangle;

use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::contact::ContactSystem;
use crate::scene::Scene;
use crate::summary::{CrackCounts, EnergyBudget, ModeCounts};
use crate::topology::{BoundaryKind, FdemMesh};

pub use crate::contact::{ContactParams, ContactStep, Platen};
pub use cohesive::{BrokenJoint, FailureMode};
pub use energy::EnergyAccumulator;
pub use hooks::{
    Axis, ConstantLoads, Control, FollowerPressure, Hook, Loads, NodalLoad, VelocityBc,
    VelocityRamp, cosine_ramp,
};
pub use params::{CohesiveLaw, Materials, PhaseMaterial, SolverParams};
pub use time_step::TimeStepInfo;
pub use triangle::TriangleConst;

use cohesive::{CohesiveConst, CohesiveSums, LawConst, SofteningPool, SofteningState};
use lanes::{F2, Real};
use triangle::TRI_BLOCK;

/// Triangles per parallel chunk (fixed: chunking defines the order of float sums).
const TRI_CHUNK: usize = 512;
/// Cohesive elements per parallel chunk.
const COH_CHUNK: usize = 1024;
/// Nodes per parallel chunk of the integrator.
const NODE_CHUNK: usize = 2048;
/// Power iterations for ω_max.
const POWER_ITERATIONS: usize = 200;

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
    Stopped(String),
}

/// Per-chunk sums of the integrator.
#[derive(Debug, Clone, Copy, Default)]
struct IntegrateSums {
    kinetic: f64,
    damping_a: f64,
    damping_b: f64,
    gravity_a: f64,
    gravity_b: f64,
}

/// One chunk's read-only nodal inputs to the integrator.
struct NodalInputs<'a> {
    fx: &'a [f64],
    fy: &'a [f64],
    fvx: &'a [f64],
    fvy: &'a [f64],
    mass: &'a [f64],
    inv_mass: &'a [f64],
}

/// One node's (or, in lanes, two nodes') central-difference update and energy terms.
struct NodeStep<R> {
    /// v^{n+½}, m/s.
    v1: [R; 2],
    /// x^{n+1}, m.
    x1: [R; 2],
    /// The terms of [`IntegrateSums`] in its field order: kinetic energy, J; damping power
    /// before and after the update and gravity power before and after, W (unsigned).
    terms: [R; 5],
}

/// The update of node(s) with mass `m` (inverse `im`), position `x0`, velocity `v0` (v^{n−½}),
/// force `f` and its viscous part `fv`: v^{n+½} = v^{n−½} + Δt (f/m + g), x += Δt v^{n+½}, and
/// the terms the energy budget sums. Written once over [`Real`], so that lanes do exactly the
/// scalar arithmetic.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn node_step<R: Real, const GRAVITY: bool>(
    dt: R,
    g: [R; 2],
    m: R,
    im: R,
    x0: [R; 2],
    v0: [R; 2],
    f: [R; 2],
    fv: [R; 2],
) -> NodeStep<R> {
    let zero = R::splat(0.0);
    let v1 = if GRAVITY {
        [
            v0[0] + dt * (f[0] * im + g[0]),
            v0[1] + dt * (f[1] * im + g[1]),
        ]
    } else {
        [v0[0] + dt * (f[0] * im), v0[1] + dt * (f[1] * im)]
    };
    let (gravity_a, gravity_b) = if GRAVITY {
        (
            m * (g[0] * v0[0] + g[1] * v0[1]),
            m * (g[0] * v1[0] + g[1] * v1[1]),
        )
    } else {
        (zero, zero)
    };
    NodeStep {
        v1,
        x1: [x0[0] + dt * v1[0], x0[1] + dt * v1[1]],
        terms: [
            R::splat(0.5) * m * (v0[0] * v1[0] + v0[1] * v1[1]),
            fv[0] * v0[0] + fv[1] * v0[1],
            fv[0] * v1[0] + fv[1] * v1[1],
            gravity_a,
            gravity_b,
        ],
    }
}

impl IntegrateSums {
    /// Add one node's [`NodeStep::terms`] (nodes in order keep the sums' bits).
    #[inline(always)]
    fn add<const GRAVITY: bool>(&mut self, [k, da, db, ga, gb]: [f64; 5]) {
        self.kinetic += k;
        self.damping_a -= da;
        self.damping_b -= db;
        if GRAVITY {
            self.gravity_a += ga;
            self.gravity_b += gb;
        }
    }
}

/// Central differences over one chunk of nodes, with its energy sums. `GRAVITY` false skips the
/// gravity work (zero then) when g = 0, the usual case. Two nodes per vector in lanes; the sums
/// still take one node after the other, so the bits are those of a node-by-node loop.
#[inline(always)]
fn integrate_chunk<const GRAVITY: bool>(
    dt: f64,
    [gx, gy]: [f64; 2],
    n: &NodalInputs<'_>,
    x: &mut [f64],
    y: &mut [f64],
    vx: &mut [f64],
    vy: &mut [f64],
) -> IntegrateSums {
    let mut s = IntegrateSums::default();
    let len = x.len();
    let (fx, fy, fvx, fvy) = (&n.fx[..len], &n.fy[..len], &n.fvx[..len], &n.fvy[..len]);
    let (mass, inv_mass) = (&n.mass[..len], &n.inv_mass[..len]);
    let (y, vx, vy) = (&mut y[..len], &mut vx[..len], &mut vy[..len]);
    let mut i = 0;
    while i + 2 <= len {
        let l = |a: &[f64]| F2([a[i], a[i + 1]]);
        let r = node_step::<F2, GRAVITY>(
            F2::splat(dt),
            [F2::splat(gx), F2::splat(gy)],
            l(mass),
            l(inv_mass),
            [l(x), l(y)],
            [l(vx), l(vy)],
            [l(fx), l(fy)],
            [l(fvx), l(fvy)],
        );
        for lane in 0..2 {
            s.add::<GRAVITY>(r.terms.map(|t| t.0[lane]));
        }
        [vx[i], vx[i + 1]] = r.v1[0].0;
        [vy[i], vy[i + 1]] = r.v1[1].0;
        [x[i], x[i + 1]] = r.x1[0].0;
        [y[i], y[i + 1]] = r.x1[1].0;
        i += 2;
    }
    if i < len {
        let r = node_step::<f64, GRAVITY>(
            dt,
            [gx, gy],
            mass[i],
            inv_mass[i],
            [x[i], y[i]],
            [vx[i], vy[i]],
            [fx[i], fy[i]],
            [fvx[i], fvy[i]],
        );
        s.add::<GRAVITY>(r.terms);
        [vx[i], vy[i]] = r.v1;
        [x[i], y[i]] = r.x1;
    }
    s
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
    stop: Option<String>,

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

/// A triangle's own stable step by the rule of thumb of PHYSICS.md §6, s: the smaller of the
/// joint-penalty limit 0.66·h·√(ρ/p) and the bulk limit h/c_p, with h its smallest altitude (m),
/// ρ its density (kg/m³, mass scaling included) and p the joint penalty (Pa).
fn own_step_estimate(phase: &PhaseMaterial, h_m: f64, penalty_pa: f64) -> f64 {
    let pen = 0.66 * h_m * (phase.density_kg_m3 / penalty_pa).sqrt();
    pen.min(h_m / phase.p_wave_speed_m_s())
}

impl Solver {
    /// A solver for a scene's materials and numerics on its mesh, with contact on (default
    /// parameters) when the scene asks for it.
    pub fn from_scene(mesh: &FdemMesh, scene: &Scene) -> Result<Solver, SolverError> {
        let params = SolverParams::from_scene(scene);
        let materials = Materials::from_scene(scene, params.mass_scaling);
        let contact = params.contact;
        let mut solver = Solver::new(mesh, &materials, params)?;
        if contact {
            solver.enable_contact(solver.default_contact_params());
        }
        Ok(solver)
    }

    /// A solver at rest in the mesh's initial configuration.
    pub fn new(
        mesh: &FdemMesh,
        materials: &Materials,
        params: SolverParams,
    ) -> Result<Solver, SolverError> {
        let bad = SolverError::InvalidParameter;
        if !(params.penalty_factor > 0.0 && params.penalty_factor.is_finite()) {
            return Err(bad("penalty_factor must be > 0".into()));
        }
        if !(params.time_step_safety > 0.0 && params.time_step_safety <= 1.0) {
            return Err(bad("time_step_safety must lie in (0, 1]".into()));
        }
        if !(params.thickness_m > 0.0 && params.thickness_m.is_finite()) {
            return Err(bad("thickness_m must be > 0".into()));
        }
        if params.damping_factor < 0.0 || params.energy_interval == 0 {
            return Err(bad(
                "damping_factor must be ≥ 0 and energy_interval ≥ 1".into()
            ));
        }
        if mesh.n_triangles() == 0 {
            return Err(SolverError::InvalidMesh("no triangles".into()));
        }
        let nph = materials.phases.len();
        if materials.phase_joints.len() != nph {
            return Err(bad("one intraphase joint law per phase is needed".into()));
        }
        let penalty_pa = params.penalty_factor * materials.max_youngs_modulus_pa();
        let tri = triangle::precompute(
            mesh,
            &materials.phases,
            params.damping_factor,
            params.thickness_m,
        )
        .map_err(SolverError::InvalidMesh)?;

        let n = mesh.n_nodes();
        let own_steps: Vec<f64> = (0..tri.len())
            .map(|t| {
                own_step_estimate(
                    &materials.phases[mesh.tri_phase[t] as usize],
                    triangle::min_altitude(mesh, t),
                    penalty_pa,
                )
            })
            .collect();
        let (mass_factor, _) =
            time_step::selective_mass_factors(&own_steps, params.selective_mass_quantile);
        let mut mass = vec![0.0; n];
        let (mut base_mass, mut added_mass) = (0.0, 0.0);
        for (t, k) in tri.iter().enumerate() {
            let rho = materials.phases[mesh.tri_phase[t] as usize].density_kg_m3;
            base_mass += rho * k.volume;
            added_mass += (mass_factor[t] - 1.0) * rho * k.volume;
            for node in FdemMesh::tri_nodes(t) {
                mass[node] = mass_factor[t] * rho * k.volume / 3.0;
            }
        }
        let inv_mass = mass.iter().map(|m| 1.0 / m).collect();

        let mut laws: Vec<LawConst> = materials.phase_joints.iter().map(LawConst::from).collect();
        laws.push(LawConst::from(&materials.homophase));
        laws.push(LawConst::from(&materials.interphase));
        let coh: Vec<CohesiveConst> = (0..mesh.n_cohesive())
            .map(|c| {
                let h = mesh.cohesive_length(c);
                let law = match mesh.coh_kind[c] {
                    BoundaryKind::Intraphase => mesh.tri_phase[mesh.coh_tris[c][0] as usize] as u32,
                    BoundaryKind::Homophase => nph as u32,
                    BoundaryKind::Interphase => nph as u32 + 1,
                };
                CohesiveConst {
                    nodes: mesh.coh_nodes[c],
                    k: penalty_pa / h,
                    ht: h * params.thickness_m,
                    law,
                }
            })
            .collect();
        if let Some(c) = coh.iter().position(|c| !(c.k.is_finite() && c.k > 0.0)) {
            return Err(SolverError::InvalidMesh(format!(
                "cohesive element {c} has zero length"
            )));
        }

        // Node → its two joint force slots, in element order (the gather order is fixed): a
        // node lies on two edges of its triangle, each with at most one joint. A missing joint
        // points at the zero row after the last joint's.
        let zero_row = (8 * coh.len()) as u32;
        let mut node_coh = vec![[zero_row; 2]; n];
        let mut filled = vec![0u8; n];
        for (ci, c) in coh.iter().enumerate() {
            for (j, &node) in c.nodes.iter().enumerate() {
                let f = &mut filled[node as usize];
                if *f == 2 {
                    return Err(SolverError::InvalidMesh(format!(
                        "node {node} is on more than two joints (cohesive element {ci})"
                    )));
                }
                node_coh[node as usize][*f as usize] = (8 * ci + 2 * j) as u32;
                *f += 1;
            }
        }

        let nc = coh.len();
        let mut solver = Solver {
            params,
            mesh: mesh.clone(),
            penalty_pa,
            time_step: TimeStepInfo {
                critical_s: 0.0,
                undamped_critical_s: 0.0,
                estimate_s: 0.0,
                omega_max: 0.0,
                dt_s: 0.0,
                added_mass_fraction: added_mass / base_mass,
            },
            x: mesh.node_x.clone(),
            y: mesh.node_y.clone(),
            vx: vec![0.0; n],
            vy: vec![0.0; n],
            fx: vec![0.0; n],
            fy: vec![0.0; n],
            fvx: vec![0.0; n],
            fvy: vec![0.0; n],
            mass,
            inv_mass,
            tri,
            coh,
            laws,
            coh_status: vec![cohesive::ELASTIC; nc],
            coh_soft: SofteningPool::default(),
            coh_arrivals: vec![Vec::new(); nc.div_ceil(COH_CHUNK)],
            coh_force: vec![[0.0; 8]; nc + 1],
            node_coh,
            step: 0,
            time_s: 0.0,
            loads: Loads::default(),
            hooks: Vec::new(),
            contact: None,
            contact_active: false,
            last_contact: ContactStep::default(),
            platen_prev_velocity: Vec::new(),
            acc: EnergyAccumulator::default(),
            budget: EnergyBudget::default(),
            budget_step: 0,
            broken: Vec::new(),
            timers: StageTimers::default(),
            stop: None,
            scratch_coh: Vec::new(),
            scratch_tri: Vec::new(),
            scratch_int: Vec::new(),
        };
        solver.time_step = solver.compute_time_step(materials);
        Ok(solver)
    }

    /// Critical step by power iteration on the linearised operator (see [`time_step`]).
    fn compute_time_step(&self, materials: &Materials) -> TimeStepInfo {
        let n = self.mesh.n_nodes();
        let h_min = (0..self.tri.len())
            .map(|t| triangle::min_altitude(&self.mesh, t))
            .fold(f64::INFINITY, f64::min);
        // The rule of thumb with each triangle's own (possibly scaled) density.
        let estimate = (0..self.tri.len())
            .map(|t| {
                let nd = FdemMesh::tri_nodes(t);
                let rho = &materials.phases[self.mesh.tri_phase[t] as usize];
                let scale = 3.0 * self.mass[nd[0]] / (rho.density_kg_m3 * self.tri[t].volume);
                own_step_estimate(rho, triangle::min_altitude(&self.mesh, t), self.penalty_pa)
                    * scale.sqrt()
            })
            .fold(f64::INFINITY, f64::min);
        let start = || time_step::start_vector(&self.mesh.node_x, &self.mesh.node_y);
        // Stiffness: K·u = −f(X + εu)/ε with linear joints (the law's tangent at rest).
        let eps = 1e-6 * h_min;
        let (mut ex, mut ey) = (vec![0.0; n], vec![0.0; n]);
        let stiffness = |ux: &[f64], uy: &[f64], ox: &mut [f64], oy: &mut [f64]| {
            let umax = ux.iter().chain(uy).fold(0.0f64, |a, v| a.max(v.abs()));
            let scale = if umax > 0.0 { eps / umax } else { 1.0 };
            for i in 0..n {
                ex[i] = self.mesh.node_x[i] + scale * ux[i];
                ey[i] = self.mesh.node_y[i] + scale * uy[i];
            }
            self.static_forces(&ex, &ey, ox, oy);
            for i in 0..n {
                ox[i] = -ox[i] / scale;
                oy[i] = -oy[i] / scale;
            }
        };
        let lambda_k =
            time_step::largest_eigenvalue(&self.mass, start(), POWER_ITERATIONS, stiffness);
        let omega = lambda_k.max(0.0).sqrt();
        // Damping: C·u = −f_visc(X, v = u), linear in u.
        let lambda_c = if self.params.damping_factor > 0.0 {
            let damping = |ux: &[f64], uy: &[f64], ox: &mut [f64], oy: &mut [f64]| {
                for t in 0..self.tri.len() {
                    let nd = FdemMesh::tri_nodes(t);
                    let r = triangle::triangle_forces(
                        &self.tri[t],
                        nd.map(|i| self.mesh.node_x[i]),
                        nd.map(|i| self.mesh.node_y[i]),
                        nd.map(|i| ux[i]),
                        nd.map(|i| uy[i]),
                    );
                    for k in 0..3 {
                        ox[nd[k]] = -r.fvx[k];
                        oy[nd[k]] = -r.fvy[k];
                    }
                }
            };
            time_step::largest_eigenvalue(&self.mass, start(), POWER_ITERATIONS, damping)
        } else {
            0.0
        };
        let (undamped, critical) = if omega > 0.0 && omega.is_finite() {
            let xi = lambda_c / (2.0 * omega);
            (2.0 / omega, time_step::damped_critical_step(omega, xi))
        } else {
            (estimate, estimate)
        };
        TimeStepInfo {
            added_mass_fraction: self.time_step.added_mass_fraction,
            critical_s: critical,
            undamped_critical_s: undamped,
            estimate_s: estimate,
            omega_max: omega,
            dt_s: self
                .params
                .time_step_override_s
                .unwrap_or(self.params.time_step_safety * critical),
        }
    }

    /// Elastic forces (N) at positions (x, y), zero velocity and linear joints: the operator whose
    /// tangent sets the time step.
    fn static_forces(&self, x: &[f64], y: &[f64], fx: &mut [f64], fy: &mut [f64]) {
        let zero = [0.0; 3];
        for t in 0..self.tri.len() {
            let nd = FdemMesh::tri_nodes(t);
            let r = triangle::triangle_forces(
                &self.tri[t],
                nd.map(|i| x[i]),
                nd.map(|i| y[i]),
                zero,
                zero,
            );
            for k in 0..3 {
                fx[nd[k]] = r.fx[k];
                fy[nd[k]] = r.fy[k];
            }
        }
        let mut status = vec![cohesive::ELASTIC; self.coh.len()];
        let mut force = vec![[0.0; 8]; self.coh.len()];
        // Fracture off: no joint passes a peak, so no history is read or made.
        let no_history = cohesive::PoolChunk {
            joint: &[],
            state: &mut [],
        };
        cohesive::cohesive_chunk(
            &self.coh,
            &self.laws,
            &mut status,
            0,
            no_history,
            &mut Vec::new(),
            &mut force,
            x,
            y,
            false,
            false,
        );
        for (c, k) in self.coh.iter().enumerate() {
            for j in 0..4 {
                fx[k.nodes[j] as usize] += force[c][2 * j];
                fy[k.nodes[j] as usize] += force[c][2 * j + 1];
            }
        }
    }

    // ----- set-up -------------------------------------------------------------------------

    /// Add a hook; hooks run in the order they were added.
    pub fn add_hook(&mut self, hook: impl Hook + 'static) {
        self.hooks.push(Box::new(hook));
    }

    /// Add a prescribed-velocity constraint; returns its index (for hooks and reactions).
    pub fn add_velocity_bc(&mut self, bc: VelocityBc) -> usize {
        self.loads.bcs.push(bc);
        self.loads.bcs.len() - 1
    }

    /// Contact parameters matching this solver: p_n = p/6, p_t/p_n = 0.1,
    /// μ = [`SolverParams::contact_friction`], Verlet skin 0.1 × the mean joint length.
    ///
    /// Why p/6: Munjiza's symmetric potential pushes two faces that overlap by δ apart with
    /// 6·p_n·δ·h/a (h the edge, a the altitude; φ = 3δ/a from each side), while the joint in
    /// compression pushed with p·δ. With p_n = p/6 a joint that breaks while closed hands over
    /// to contact without a jump in force or energy (PHYSICS.md §4, "known energy pump"); with
    /// p_n = p the handover injects five times the joint's compression energy. A platen then
    /// sinks by 6σℓ/p (≈ 4·10⁻⁷ m at 200 MPa, ℓ = 0.5 mm, p = 1.4 TPa).
    pub fn default_contact_params(&self) -> ContactParams {
        let n = self.coh.len().max(1) as f64;
        let mean_h = if self.coh.is_empty() {
            (2.0 * self.tri[0].volume / self.params.thickness_m).sqrt()
        } else {
            self.coh.iter().map(|c| c.ht).sum::<f64>() / self.params.thickness_m / n
        };
        ContactParams {
            penalty_pa: self.penalty_pa / 6.0,
            tangential_ratio: 0.1,
            friction: self.params.contact_friction,
            skin_m: 0.1 * mean_h,
        }
    }

    /// Switch contact on (PHYSICS.md §5) with these parameters. Joints broken so far become
    /// candidates; the search runs once a joint has broken, or at once if there are platens.
    /// Contact forces are per metre of thickness: use it with `thickness_m` = 1.
    pub fn enable_contact(&mut self, params: ContactParams) {
        let mut system = ContactSystem::new(&self.mesh, params);
        for b in &self.broken {
            system.activate_broken(&self.mesh, b.cohesive as usize);
        }
        self.contact_active = !self.broken.is_empty();
        self.contact = Some(system);
    }

    /// Run the contact stage from now on even while every joint is intact (a mesh of separate
    /// bodies). Switches contact on with the default parameters if needed.
    pub fn activate_contact_now(&mut self) {
        if self.contact.is_none() {
            self.enable_contact(self.default_contact_params());
        }
        self.contact_active = true;
    }

    /// Add a rigid platen (contact is switched on with [`Solver::default_contact_params`] if it
    /// is not yet); returns its index. Hooks set its velocity through [`Loads::platens`]; the
    /// solver moves it and accounts its work.
    pub fn add_platen(&mut self, platen: Platen) -> usize {
        if self.contact.is_none() {
            self.enable_contact(self.default_contact_params());
        }
        self.loads.platens.push(platen);
        self.platen_prev_velocity.push(platen.velocity);
        self.loads.platens.len() - 1
    }

    /// A platen, with the reaction on it from the last step's contact (N per m).
    pub fn platen(&self, index: usize) -> &Platen {
        &self.loads.platens[index]
    }

    /// Positions (m) for setting an initial state; call before the first step.
    pub fn positions_mut(&mut self) -> (&mut [f64], &mut [f64]) {
        (&mut self.x, &mut self.y)
    }

    /// Velocities (m/s) for setting an initial state (taken as v^{−½}).
    pub fn velocities_mut(&mut self) -> (&mut [f64], &mut [f64]) {
        (&mut self.vx, &mut self.vy)
    }

    // ----- the step -----------------------------------------------------------------------

    /// Take `steps` steps, or fewer if a hook asks to stop.
    pub fn run(&mut self, steps: u64) -> Result<RunEnd, SolverError> {
        for _ in 0..steps {
            self.step()?;
            if let Some(reason) = self.stop.take() {
                return Ok(RunEnd::Stopped(reason));
            }
        }
        Ok(RunEnd::Completed)
    }

    /// One explicit step: cohesive → triangles → contact → hooks → integrate → monitors.
    pub fn step(&mut self) -> Result<(), SolverError> {
        let energy_due = self.step.is_multiple_of(self.params.energy_interval);

        let t0 = Instant::now();
        let joints = self.cohesive_stage(energy_due);
        let t1 = Instant::now();
        let strain_tri = self.triangle_stage(energy_due);
        let t2 = Instant::now();
        let contact = self.contact_stage();
        let t3 = Instant::now();
        let (ext_a, ext_b) = self.hook_stage();
        let t4 = Instant::now();
        let sums = self.integrate_stage();
        let t5 = Instant::now();

        // ----- monitors -----
        let half_dt = 0.5 * self.time_step.dt_s;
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
            self.check_energy()?;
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
        self.hooks = hooks;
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

    /// Joint forces into the per-element buffers, in parallel chunks.
    fn cohesive_stage(&mut self, want_energy: bool) -> CohesiveSums {
        let (x, y, laws) = (&self.x, &self.y, &self.laws);
        let fracture = self.params.fracture;
        // Each chunk's share of the softening pool (the pool is in joint order).
        let mut pool = Vec::with_capacity(self.coh_arrivals.len());
        let (mut joints, mut states) = (&self.coh_soft.joint[..], &mut self.coh_soft.state[..]);
        for chunk in 0..self.coh_arrivals.len() {
            let end = joints.partition_point(|&j| (j as usize) < (chunk + 1) * COH_CHUNK);
            let (j_here, j_rest) = joints.split_at(end);
            let (s_here, s_rest) = std::mem::take(&mut states).split_at_mut(end);
            pool.push(cohesive::PoolChunk {
                joint: j_here,
                state: s_here,
            });
            (joints, states) = (j_rest, s_rest);
        }
        self.coh
            .par_chunks(COH_CHUNK)
            .zip(self.coh_status.par_chunks_mut(COH_CHUNK))
            .zip(pool)
            .zip(self.coh_arrivals.par_iter_mut())
            .zip(self.coh_force[..self.coh.len()].par_chunks_mut(COH_CHUNK))
            .enumerate()
            .map(|(chunk, ((((k, st), so), arr), f))| {
                arr.clear();
                let first = chunk * COH_CHUNK;
                cohesive::cohesive_chunk(
                    k,
                    laws,
                    st,
                    first,
                    so,
                    arr,
                    f,
                    x,
                    y,
                    fracture,
                    want_energy,
                )
            })
            .collect_into_vec(&mut self.scratch_coh);
        let mut total = CohesiveSums::default();
        for s in &self.scratch_coh {
            total.dissipated += s.dissipated;
            total.stored += s.stored;
            total.newly_broken += s.newly_broken;
            total.retired += s.retired;
        }
        if total.retired > 0 || self.coh_arrivals.iter().any(|a| !a.is_empty()) {
            self.coh_soft.update(&self.coh_status, &self.coh_arrivals);
        }
        total
    }

    /// Triangle forces into the nodes they own, plus the joint forces on those nodes.
    fn triangle_stage(&mut self, want_energy: bool) -> f64 {
        let (x, y, vx, vy) = (&self.x, &self.y, &self.vx, &self.vy);
        let (tri, cf, node_coh) = (&self.tri, self.coh_force.as_flattened(), &self.node_coh);
        self.fx
            .par_chunks_mut(3 * TRI_CHUNK)
            .zip(self.fy.par_chunks_mut(3 * TRI_CHUNK))
            .zip(self.fvx.par_chunks_mut(3 * TRI_CHUNK))
            .zip(self.fvy.par_chunks_mut(3 * TRI_CHUNK))
            .enumerate()
            .map(|(chunk, (((fx, fy), fvx), fvy))| {
                let first = chunk * TRI_CHUNK;
                let nt = fx.len() / 3;
                let mut energy = 0.0;
                let mut out = triangle::BlockForces::default();
                let mut lt0 = 0;
                while lt0 < nt {
                    let m = TRI_BLOCK.min(nt - lt0);
                    let n0 = 3 * (first + lt0);
                    let nodes = n0..n0 + 3 * m;
                    triangle::triangle_block(
                        &tri[first + lt0..first + lt0 + m],
                        &x[nodes.clone()],
                        &y[nodes.clone()],
                        &vx[nodes.clone()],
                        &vy[nodes],
                        &mut out,
                    );
                    for b in 0..m {
                        let lt = lt0 + b;
                        for c in 0..3 {
                            let node = n0 + 3 * b + c;
                            let [ia, ib] = node_coh[node].map(|i| i as usize);
                            let l = 3 * lt + c;
                            fx[l] = out.fx[c][b] + cf[ia] + cf[ib];
                            fy[l] = out.fy[c][b] + cf[ia + 1] + cf[ib + 1];
                            fvx[l] = out.fvx[c][b];
                            fvy[l] = out.fvy[c][b];
                        }
                        if want_energy {
                            energy += out.strain_energy[b];
                        }
                    }
                    lt0 += m;
                }
                energy
            })
            .collect_into_vec(&mut self.scratch_tri);
        self.scratch_tri.iter().sum()
    }

    /// The contact system: always with platens, otherwise once a joint has broken.
    fn contact_stage(&mut self) -> ContactStep {
        let run = self.params.contact && (self.contact_active || !self.loads.platens.is_empty());
        match (&mut self.contact, run) {
            (Some(system), true) => system.compute(
                &self.x,
                &self.y,
                &self.vx,
                &self.vy,
                self.time_step.dt_s,
                &mut self.fx,
                &mut self.fy,
                &mut self.loads.platens,
            ),
            _ => ContactStep::default(),
        }
    }

    /// Hooks push loads and set BC velocities; apply them and return their work halves
    /// (before, after x^n), J.
    fn hook_stage(&mut self) -> (f64, f64) {
        let mut loads = std::mem::take(&mut self.loads);
        loads.nodal.clear();
        let mut hooks = std::mem::take(&mut self.hooks);
        for h in &mut hooks {
            h.apply_loads(self, &mut loads);
        }
        self.hooks = hooks;

        let dt = self.time_step.dt_s;
        let [gx, gy] = self.params.gravity_m_s2;
        let (mut wa, mut wb) = (0.0, 0.0);
        for l in &loads.nodal {
            let n = l.node as usize;
            self.fx[n] += l.fx;
            self.fy[n] += l.fy;
        }
        for bc in &mut loads.bcs {
            bc.reaction_n = 0.0;
            let (f, v, g) = match bc.axis {
                Axis::X => (&mut self.fx, &self.vx, gx),
                Axis::Y => (&mut self.fy, &self.vy, gy),
            };
            for &node in &bc.nodes {
                let n = node as usize;
                let m = self.mass[n];
                // The force that takes v^{n−½} to the prescribed v^{n+½}; the BC supplies the rest.
                let needed = m * (bc.velocity_m_s - v[n]) / dt - m * g;
                let reaction = needed - f[n];
                f[n] = needed;
                bc.reaction_n += reaction;
                wa += reaction * v[n];
                wb += reaction * bc.velocity_m_s;
            }
        }
        for l in &loads.nodal {
            let n = l.node as usize;
            let im = self.inv_mass[n];
            let (v0x, v0y) = (self.vx[n], self.vy[n]);
            let (v1x, v1y) = (
                v0x + dt * (self.fx[n] * im + gx),
                v0y + dt * (self.fy[n] * im + gy),
            );
            wa += l.fx * v0x + l.fy * v0y;
            wb += l.fx * v1x + l.fy * v1y;
        }
        // Platens: the specimen feels −force; they move with the velocity the hooks set.
        for (pl, prev) in loads.platens.iter_mut().zip(&mut self.platen_prev_velocity) {
            let f = [-pl.force[0], -pl.force[1]];
            wa += f[0] * prev[0] + f[1] * prev[1];
            wb += f[0] * pl.velocity[0] + f[1] * pl.velocity[1];
            pl.point[0] += dt * pl.velocity[0];
            pl.point[1] += dt * pl.velocity[1];
            *prev = pl.velocity;
        }
        self.loads = loads;
        (0.5 * dt * wa, 0.5 * dt * wb)
    }

    /// Central differences over all nodes, with the kinetic energy and the power sums.
    fn integrate_stage(&mut self) -> IntegrateSums {
        let dt = self.time_step.dt_s;
        let [gx, gy] = self.params.gravity_m_s2;
        let (fx, fy, fvx, fvy) = (&self.fx, &self.fy, &self.fvx, &self.fvy);
        let (mass, inv_mass) = (&self.mass, &self.inv_mass);
        self.x
            .par_chunks_mut(NODE_CHUNK)
            .zip(self.y.par_chunks_mut(NODE_CHUNK))
            .zip(self.vx.par_chunks_mut(NODE_CHUNK))
            .zip(self.vy.par_chunks_mut(NODE_CHUNK))
            .enumerate()
            .map(|(chunk, (((x, y), vx), vy))| {
                let r = chunk * NODE_CHUNK..chunk * NODE_CHUNK + x.len();
                let nodal = NodalInputs {
                    fx: &fx[r.clone()],
                    fy: &fy[r.clone()],
                    fvx: &fvx[r.clone()],
                    fvy: &fvy[r.clone()],
                    mass: &mass[r.clone()],
                    inv_mass: &inv_mass[r],
                };
                if gx == 0.0 && gy == 0.0 {
                    integrate_chunk::<false>(dt, [gx, gy], &nodal, x, y, vx, vy)
                } else {
                    integrate_chunk::<true>(dt, [gx, gy], &nodal, x, y, vx, vy)
                }
            })
            .collect_into_vec(&mut self.scratch_int);
        let mut t = IntegrateSums::default();
        for s in &self.scratch_int {
            t.kinetic += s.kinetic;
            t.damping_a += s.damping_a;
            t.damping_b += s.damping_b;
            t.gravity_a += s.gravity_a;
            t.gravity_b += s.gravity_b;
        }
        t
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

    // ----- results ------------------------------------------------------------------------

    /// The parameters in use.
    pub fn params(&self) -> &SolverParams {
        &self.params
    }

    /// The mesh.
    pub fn mesh(&self) -> &FdemMesh {
        &self.mesh
    }

    /// Joint penalty p, Pa.
    pub fn penalty_pa(&self) -> f64 {
        self.penalty_pa
    }

    /// The time step and the critical step it came from.
    pub fn time_step(&self) -> &TimeStepInfo {
        &self.time_step
    }

    /// Step in use, s.
    pub fn dt_s(&self) -> f64 {
        self.time_step.dt_s
    }

    /// Simulated time, s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// Triangles + cohesive elements (for element-steps per second).
    pub fn n_elements(&self) -> usize {
        self.tri.len() + self.coh.len()
    }

    /// Node x, m.
    pub fn x(&self) -> &[f64] {
        &self.x
    }

    /// Node y, m.
    pub fn y(&self) -> &[f64] {
        &self.y
    }

    /// Node velocities v^{n+½} after the last step (x, y), m/s.
    pub fn velocities(&self) -> (&[f64], &[f64]) {
        (&self.vx, &self.vy)
    }

    /// Nodal forces of the last evaluation (internal + contact + loads + BC reactions), N.
    pub fn forces(&self) -> (&[f64], &[f64]) {
        (&self.fx, &self.fy)
    }

    /// Lumped nodal masses ρA₀t/3, kg.
    pub fn masses(&self) -> &[f64] {
        &self.mass
    }

    /// A velocity constraint and its last reaction.
    pub fn bc(&self, index: usize) -> &VelocityBc {
        &self.loads.bcs[index]
    }

    /// Energy budget at the last monitor step ([`Solver::energy_step`]).
    pub fn energy(&self) -> EnergyBudget {
        self.budget
    }

    /// The step the last energy budget refers to (its state is x at that step).
    pub fn energy_step(&self) -> u64 {
        self.budget_step
    }

    /// Energy stored at step 0 (initial velocities and strains), J: part of the input.
    pub fn initial_energy_j(&self) -> f64 {
        self.acc.initial_j
    }

    /// What the contact stage did in the last step.
    pub fn last_contact(&self) -> ContactStep {
        self.last_contact
    }

    /// Every joint broken so far, in the order they broke.
    pub fn broken_joints(&self) -> &[BrokenJoint] {
        &self.broken
    }

    /// Broken joints counted by boundary kind and failure mode.
    pub fn crack_counts(&self) -> CrackCounts {
        let mut counts = CrackCounts::default();
        for b in &self.broken {
            let k: &mut ModeCounts = match b.kind {
                BoundaryKind::Intraphase => &mut counts.intraphase,
                BoundaryKind::Homophase => &mut counts.homophase,
                BoundaryKind::Interphase => &mut counts.interphase,
            };
            match b.mode {
                FailureMode::ModeI => k.mode_i += 1,
                FailureMode::ModeII => k.mode_ii += 1,
                FailureMode::Mixed => k.mixed += 1,
            }
        }
        counts.with_total()
    }

    /// Largest damage D of each cohesive element's points (1 or more: broken), –.
    pub fn damage(&self, cohesive: usize) -> f64 {
        match self.coh_status[cohesive] {
            cohesive::ELASTIC => 0.0,
            cohesive::SOFTENING => self
                .coh_soft
                .get(cohesive)
                .expect("a softening joint has a history")
                .dmax
                .iter()
                .copied()
                .fold(0.0, f64::max),
            _ => 1.0,
        }
    }

    /// Whether a cohesive element is broken.
    pub fn is_broken(&self, cohesive: usize) -> bool {
        self.coh_status[cohesive] >= cohesive::JUST_BROKEN
    }

    /// Cauchy stress [σxx, σyy, σxy] of a triangle, Pa.
    pub fn triangle_stress(&self, t: usize) -> [f64; 3] {
        let nd = FdemMesh::tri_nodes(t);
        triangle::cauchy_stress(&self.tri[t], nd.map(|i| self.x[i]), nd.map(|i| self.y[i]))
    }

    /// Wall time by stage.
    pub fn timers(&self) -> &StageTimers {
        &self.timers
    }

    /// Reset the stage timers (e.g. after a warm-up).
    pub fn reset_timers(&mut self) {
        self.timers = StageTimers::default();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_two_lane_integrator_gives_the_bits_of_one_node_at_a_time() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let n = 37; // odd: the last node takes the one-lane path
        let mut v = |scale: f64| -> Vec<f64> {
            (0..n)
                .map(|_| scale * rng.random_range(-1.0..1.0))
                .collect()
        };
        let (fx, fy, fvx, fvy) = (v(1e3), v(1e3), v(10.0), v(10.0));
        let mass: Vec<f64> = v(1e-6).iter().map(|m| m.abs() + 1e-7).collect();
        let inv_mass: Vec<f64> = mass.iter().map(|m| 1.0 / m).collect();
        let (x0, y0, vx0, vy0) = (v(1e-2), v(1e-2), v(1.0), v(1.0));
        let dt = 3e-8;
        let inputs = NodalInputs {
            fx: &fx,
            fy: &fy,
            fvx: &fvx,
            fvy: &fvy,
            mass: &mass,
            inv_mass: &inv_mass,
        };
        for g in [[0.0, 0.0], [0.3, -9.81]] {
            let mut state = (x0.clone(), y0.clone(), vx0.clone(), vy0.clone());
            let (x, y, vx, vy) = (&mut state.0, &mut state.1, &mut state.2, &mut state.3);
            let sums = if g == [0.0, 0.0] {
                integrate_chunk::<false>(dt, g, &inputs, x, y, vx, vy)
            } else {
                integrate_chunk::<true>(dt, g, &inputs, x, y, vx, vy)
            };
            // The scalar central-difference update and sums, node after node.
            let mut want = IntegrateSums::default();
            for i in 0..n {
                let (ax, ay) = (fx[i] * inv_mass[i], fy[i] * inv_mass[i]);
                let (v1x, v1y) = if g == [0.0, 0.0] {
                    (vx0[i] + dt * ax, vy0[i] + dt * ay)
                } else {
                    (vx0[i] + dt * (ax + g[0]), vy0[i] + dt * (ay + g[1]))
                };
                want.kinetic += 0.5 * mass[i] * (vx0[i] * v1x + vy0[i] * v1y);
                want.damping_a -= fvx[i] * vx0[i] + fvy[i] * vy0[i];
                want.damping_b -= fvx[i] * v1x + fvy[i] * v1y;
                if g != [0.0, 0.0] {
                    want.gravity_a += mass[i] * (g[0] * vx0[i] + g[1] * vy0[i]);
                    want.gravity_b += mass[i] * (g[0] * v1x + g[1] * v1y);
                }
                assert_eq!(vx[i].to_bits(), v1x.to_bits(), "vx {i}, g {g:?}");
                assert_eq!(vy[i].to_bits(), v1y.to_bits(), "vy {i}, g {g:?}");
                assert_eq!(
                    x[i].to_bits(),
                    (x0[i] + dt * v1x).to_bits(),
                    "x {i}, g {g:?}"
                );
                assert_eq!(
                    y[i].to_bits(),
                    (y0[i] + dt * v1y).to_bits(),
                    "y {i}, g {g:?}"
                );
            }
            assert_eq!(sums.kinetic.to_bits(), want.kinetic.to_bits());
            assert_eq!(sums.damping_a.to_bits(), want.damping_a.to_bits());
            assert_eq!(sums.damping_b.to_bits(), want.damping_b.to_bits());
            assert_eq!(sums.gravity_a.to_bits(), want.gravity_a.to_bits());
            assert_eq!(sums.gravity_b.to_bits(), want.gravity_b.to_bits());
        }
    }

    #[test]
    fn a_solver_can_move_to_a_worker_thread() {
        fn assert_send<T: Send>() {}
        assert_send::<Solver>();
    }

    #[test]
    fn crack_counts_follow_kind_and_mode() {
        let mesh = FdemMesh::from_triangulation(&crate::topology::structured_rectangle(
            0.002, 0.002, 1, 1,
        ));
        let phase = PhaseMaterial {
            density_kg_m3: 2700.0,
            youngs_modulus_pa: 70e9,
            poisson_ratio: 0.25,
        };
        let joint = CohesiveLaw {
            tensile_strength_pa: 5e6,
            cohesion_pa: 20e6,
            tan_friction: 0.6,
            fracture_energy_i_j_m2: 1e-3,
            fracture_energy_ii_j_m2: 1e-2,
        };
        let mut s = Solver::new(
            &mesh,
            &Materials::single(phase, joint),
            SolverParams::default(),
        )
        .unwrap();
        // Pull the two triangles apart along the diagonal's normal: one mode I crack.
        let c = &s.coh[0];
        let [ap, aq, _, _] = c.nodes.map(|n| n as usize);
        let (ex, ey) = (s.x[aq] - s.x[ap], s.y[aq] - s.y[ap]);
        let len = ex.hypot(ey);
        let (nx, ny) = (ey / len, -ex / len);
        let b = mesh.coh_tris[0][1] as usize;
        for n in FdemMesh::tri_nodes(b) {
            s.vx[n] = 5.0 * nx;
            s.vy[n] = 5.0 * ny;
        }
        s.run(2000).unwrap();
        let counts = s.crack_counts();
        assert_eq!(counts.total, 1);
        assert_eq!(counts.intraphase.mode_i, 1);
        let b = s.broken_joints()[0];
        assert!(b.time_s > 0.0 && b.time_s < s.time_s() && b.mode == FailureMode::ModeI);
        assert!(s.is_broken(0) && s.damage(0) >= 1.0);
    }
}
