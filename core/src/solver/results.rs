//! What a solver reports: parameters, state, energy, broken joints, stresses and stage timers.

use crate::contact::ContactSystem;
use crate::summary::{CrackCounts, EnergyBudget, ModeCounts};
use crate::topology::{BoundaryKind, FdemMesh};

use super::cohesive;
use super::{
    BrokenJoint, ContactStep, FailureMode, Solver, SolverParams, StageTimers, TimeStepInfo,
    VelocityBc, triangle,
};

impl Solver {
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

    /// The contact system (candidates, pair list, search counts), if contact is on.
    pub fn contact_system(&self) -> Option<&ContactSystem> {
        self.contact.as_ref()
    }

    /// Every joint broken so far, in the order they broke.
    pub fn broken_joints(&self) -> &[BrokenJoint] {
        &self.broken
    }

    /// Broken joints counted by boundary kind and failure mode (by dissipated energy).
    pub fn crack_counts(&self) -> CrackCounts {
        count_joints(&self.broken, |b| b.mode)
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

/// `broken` counted by boundary kind and by the failure mode `mode` gives each.
pub fn count_joints<'a>(
    broken: impl IntoIterator<Item = &'a BrokenJoint>,
    mode: impl Fn(&BrokenJoint) -> FailureMode,
) -> CrackCounts {
    let mut counts = CrackCounts::default();
    for b in broken {
        let k: &mut ModeCounts = match b.kind {
            BoundaryKind::Intraphase => &mut counts.intraphase,
            BoundaryKind::Homophase => &mut counts.homophase,
            BoundaryKind::Interphase => &mut counts.interphase,
        };
        match mode(b) {
            FailureMode::ModeI => k.mode_i += 1,
            FailureMode::ModeII => k.mode_ii += 1,
            FailureMode::Mixed => k.mixed += 1,
        }
    }
    counts.with_total()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::{CohesiveLaw, Materials, PhaseMaterial};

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
