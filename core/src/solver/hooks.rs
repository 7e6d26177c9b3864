//! Loading, boundary conditions and monitors plug into the step through [`Hook`] (LAMMPS-style
//! `post_force` / `end_of_step`), so a lab test never touches the loop.
//!
//! Prescribed velocities are [`VelocityBc`]s owned by the solver (a hook only changes their
//! velocity); nodal forces are pushed into the [`Loads`] buffer every step. The solver accounts
//! the work of both (PHYSICS.md §7.8) and reports each BC's reaction.

use super::{Platen, Solver};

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
    /// Stop, for this reason (e.g. `post_peak_drop`).
    Stop(String),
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
}

/// Ramp a BC's velocity from 0 to `target_m_s` with a cosine start over `ramp_s` (PHYSICS.md §6),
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
        if t >= self.ramp_s {
            self.target_m_s
        } else {
            0.5 * self.target_m_s * (1.0 - (std::f64::consts::PI * t / self.ramp_s).cos())
        }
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
        let t = solver.time_s();
        let f = if t >= self.ramp_s {
            1.0
        } else {
            0.5 * (1.0 - (std::f64::consts::PI * t / self.ramp_s).cos())
        };
        loads.nodal.extend(self.loads.iter().map(|l| NodalLoad {
            node: l.node,
            fx: f * l.fx,
            fy: f * l.fy,
        }));
    }
}

/// A pressure on free edges that follows their current orientation (confinement, PHYSICS.md §8).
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
        let t = solver.time_s();
        let ramp = if t >= self.ramp_s {
            1.0
        } else {
            0.5 * (1.0 - (std::f64::consts::PI * t / self.ramp_s).cos())
        };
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
