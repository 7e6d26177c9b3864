//! Loading, boundary conditions and monitors plug into the step through [`Hook`] (LAMMPS-style
//! `post_force` / `end_of_step`), so a lab test never touches the loop.
//!
//! Prescribed velocities are [`VelocityBc`]s owned by the solver (a hook only changes their
//! velocity); nodal forces are pushed into the [`Loads`] buffer every step. The solver accounts
//! the work of both (docs/physics.md §7.8) and reports each BC's reaction.

use super::{Platen, Solver, SolverError};
use crate::summary::StopReason;

/// A coordinate axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Axis {
    /// x.
    X,
    /// y.
    Y,
}

/// One velocity component prescribed on a set of nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct VelocityBc {
    /// The nodes.
    pub nodes: Vec<u32>,
    /// Which component.
    pub axis: Axis,
    /// The prescribed velocity, m/s (hooks may change it every step).
    pub velocity_m_s: f64,
    /// Force the constraint exerted on the nodes during the last step (summed), N.
    pub reaction_n: f64,
}

impl VelocityBc {
    /// A new constraint (velocity 0 fixes the nodes).
    pub fn new(nodes: Vec<u32>, axis: Axis, velocity_m_s: f64) -> Self {
        Self {
            nodes,
            axis,
            velocity_m_s,
            reaction_n: 0.0,
        }
    }
}

/// An external force on one node for one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodalLoad {
    /// Node index.
    pub node: u32,
    /// Force, N: x.
    pub fx: f64,
    /// Force, N: y.
    pub fy: f64,
}

/// What hooks write during [`Hook::apply_loads`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Loads {
    /// Nodal forces of this step (cleared before the hooks run).
    pub nodal: Vec<NodalLoad>,
    /// The velocity constraints, in the order of [`Solver::add_velocity_bc`].
    pub bcs: Vec<VelocityBc>,
    /// The rigid platens, in the order of [`Solver::add_platen`]: hooks set `velocity`; `force`
    /// holds this step's reaction.
    pub platens: Vec<Platen>,
}

/// What a hook asks of the driver after a step.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Control {
    /// Go on.
    Continue,
    /// Stop, for this reason (e.g. [`StopReason::PostPeakDrop`]).
    Stop(StopReason),
}

/// A pluggable stage: default methods do nothing.
pub trait Hook: Send {
    /// After internal and contact forces are known, before integration: set BC and platen
    /// velocities and push nodal loads. `solver` shows the state at the start of the step
    /// (positions x^n); the BCs and platens themselves (with this step's reactions) are in
    /// `loads` during this call.
    fn apply_loads(&mut self, _solver: &Solver, _loads: &mut Loads) {}

    /// After integration and the monitors: read results, ask to stop.
    fn end_of_step(&mut self, _solver: &Solver) -> Control {
        Control::Continue
    }

    /// The instability check found more energy stored and dissipated than was put in:
    /// `error` is the [`SolverError::EnergyGrowth`] the step fails with. The step is integrated
    /// and its budget is in [`Solver::energy`], but it is not counted ([`Solver::steps`] and
    /// [`Solver::time_s`] stay) and no `end_of_step` runs for it. Return
    /// `Some(reason)` to end the run there cleanly instead ([`Solver::run`] then reports
    /// [`super::RunEnd::Stopped`]); with `None` from every hook the error stands.
    fn energy_growth(&mut self, _solver: &Solver, _error: &SolverError) -> Option<StopReason> {
        None
    }
}

/// The nodal fields loads and constraints act on (a view of the solver's).
pub(super) struct LoadedNodes<'a> {
    pub(super) fx: &'a mut [f64],
    pub(super) fy: &'a mut [f64],
    pub(super) vx: &'a [f64],
    pub(super) vy: &'a [f64],
    pub(super) mass: &'a [f64],
    pub(super) inv_mass: &'a [f64],
}

/// Running sums of the power of loads and constraints at the velocities before and after the
/// step's update, W: ½Δt times each is a half of the step's work (docs/physics.md §7.8).
#[derive(Debug, Clone, Copy, Default)]
struct PowerSums {
    before: f64,
    after: f64,
}

impl Loads {
    /// Apply this step's loads to the forces `nodes.fx`, `fy` (N) and return their work halves
    /// (before, after x^n), J: nodal loads are added, each velocity constraint then replaces the
    /// force on its nodes by the one that reaches its velocity, and the platens move with the
    /// velocity the hooks set (`platen_prev`: each platen's velocity in the previous step, m/s,
    /// updated). `dt` in s, `gravity` in m/s².
    pub(super) fn apply(
        &mut self,
        mut nodes: LoadedNodes<'_>,
        dt: f64,
        gravity: [f64; 2],
        platen_prev: &mut [[f64; 2]],
    ) -> (f64, f64) {
        let mut power = PowerSums::default();
        for l in &self.nodal {
            let n = l.node as usize;
            nodes.fx[n] += l.fx;
            nodes.fy[n] += l.fy;
        }
        for bc in &mut self.bcs {
            bc.enforce(&mut nodes, dt, gravity, &mut power);
        }
        let [gx, gy] = gravity;
        for l in &self.nodal {
            let n = l.node as usize;
            let im = nodes.inv_mass[n];
            let (v0x, v0y) = (nodes.vx[n], nodes.vy[n]);
            let (v1x, v1y) = (
                v0x + dt * (nodes.fx[n] * im + gx),
                v0y + dt * (nodes.fy[n] * im + gy),
            );
            power.before += l.fx * v0x + l.fy * v0y;
            power.after += l.fx * v1x + l.fy * v1y;
        }
        for (pl, prev) in self.platens.iter_mut().zip(platen_prev) {
            advance_platen(pl, prev, dt, &mut power);
        }
        (0.5 * dt * power.before, 0.5 * dt * power.after)
    }
}

impl VelocityBc {
    /// Replace the force on the constrained nodes by the one that takes v^{n−½} to the prescribed
    /// v^{n+½}; the difference is the reaction, summed into `reaction_n`, and its power is added
    /// to `power`.
    fn enforce(
        &mut self,
        nodes: &mut LoadedNodes<'_>,
        dt: f64,
        [gx, gy]: [f64; 2],
        power: &mut PowerSums,
    ) {
        self.reaction_n = 0.0;
        let (f, v, g) = match self.axis {
            Axis::X => (&mut *nodes.fx, nodes.vx, gx),
            Axis::Y => (&mut *nodes.fy, nodes.vy, gy),
        };
        for &node in &self.nodes {
            let n = node as usize;
            let m = nodes.mass[n];
            // The force that takes v^{n−½} to the prescribed v^{n+½}; the BC supplies the rest.
            let needed = m * (self.velocity_m_s - v[n]) / dt - m * g;
            let reaction = needed - f[n];
            f[n] = needed;
            self.reaction_n += reaction;
            power.before += reaction * v[n];
            power.after += reaction * self.velocity_m_s;
        }
    }
}

/// Platens: the specimen feels −force; they move with the velocity the hooks set.
fn advance_platen(pl: &mut Platen, prev: &mut [f64; 2], dt: f64, power: &mut PowerSums) {
    let f = [-pl.force[0], -pl.force[1]];
    power.before += f[0] * prev[0] + f[1] * prev[1];
    power.after += f[0] * pl.velocity[0] + f[1] * pl.velocity[1];
    pl.point[0] += dt * pl.velocity[0];
    pl.point[1] += dt * pl.velocity[1];
    *prev = pl.velocity;
}

/// The smooth start of docs/physics.md §6: ½(1 − cos(πt/T)) rising from 0 to 1 over `ramp_s`, then 1
/// (a ramp of 0 s is 1 at once).
pub fn cosine_ramp(t: f64, ramp_s: f64) -> f64 {
    if t >= ramp_s {
        1.0
    } else {
        0.5 * (1.0 - (std::f64::consts::PI * t / ramp_s).cos())
    }
}

/// Ramp a BC's velocity from 0 to `target_m_s` with a cosine start over `ramp_s` (docs/physics.md §6),
/// then hold it.
#[derive(Debug, Clone, PartialEq)]
pub struct VelocityRamp {
    /// Index of the BC (from [`Solver::add_velocity_bc`]).
    pub bc: usize,
    /// Final velocity, m/s.
    pub target_m_s: f64,
    /// Ramp duration, s.
    pub ramp_s: f64,
}

impl VelocityRamp {
    /// Velocity at time `t`, m/s.
    pub fn velocity_at(&self, t: f64) -> f64 {
        self.target_m_s * cosine_ramp(t, self.ramp_s)
    }
}

impl Hook for VelocityRamp {
    fn apply_loads(&mut self, solver: &Solver, loads: &mut Loads) {
        loads.bcs[self.bc].velocity_m_s = self.velocity_at(solver.time_s());
    }
}

/// Constant nodal forces, optionally ramped in with a cosine over `ramp_s`.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstantLoads {
    /// The loads at full value.
    pub loads: Vec<NodalLoad>,
    /// Ramp duration, s (0: applied at once).
    pub ramp_s: f64,
}

impl Hook for ConstantLoads {
    fn apply_loads(&mut self, solver: &Solver, loads: &mut Loads) {
        let f = cosine_ramp(solver.time_s(), self.ramp_s);
        loads.nodal.extend(self.loads.iter().map(|l| NodalLoad {
            node: l.node,
            fx: f * l.fx,
            fy: f * l.fy,
        }));
    }
}

/// A pressure on free edges that follows their current orientation (confinement, docs/physics.md §8).
/// Each edge is a node pair (P, Q) counter-clockwise around its triangle, so its outward normal
/// is (Δy, −Δx)/|Δ|; the pressure pushes inwards with half the edge force on each end.
#[derive(Debug, Clone, PartialEq)]
pub struct FollowerPressure {
    /// Edges (P, Q), counter-clockwise in their triangle.
    pub edges: Vec<(u32, u32)>,
    /// Pressure, Pa (positive pushes inwards).
    pub pressure_pa: f64,
    /// Ramp duration, s (0: applied at once).
    pub ramp_s: f64,
}

impl Hook for FollowerPressure {
    fn apply_loads(&mut self, solver: &Solver, loads: &mut Loads) {
        let ramp = cosine_ramp(solver.time_s(), self.ramp_s);
        let (x, y) = (solver.x(), solver.y());
        let half = 0.5 * ramp * self.pressure_pa * solver.params().thickness_m;
        for &(p, q) in &self.edges {
            let (dx, dy) = (x[q as usize] - x[p as usize], y[q as usize] - y[p as usize]);
            // −p·(Δy, −Δx)·t/2 on each end.
            let (fx, fy) = (-half * dy, half * dx);
            loads.nodal.push(NodalLoad { node: p, fx, fy });
            loads.nodal.push(NodalLoad { node: q, fx, fy });
        }
    }
}
