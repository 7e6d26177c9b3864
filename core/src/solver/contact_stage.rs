//! The contact stage of the step (PHYSICS.md §5), behind a small trait so that the solver runs
//! with or without a contact model. The model itself lives in [`crate::contact`].

use crate::topology::FdemMesh;

/// What one contact evaluation reports.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactSums {
    /// Energy dissipated by friction during this step, J.
    pub friction_dissipated_j: f64,
    /// Energy stored in the contact penalties now, J.
    pub contact_energy_j: f64,
    /// Work done on the specimen by moving rigid bodies (platens) this step, J.
    pub boundary_work_j: f64,
    /// Active contact pairs.
    pub pairs: usize,
}

/// A contact model as the solver calls it.
pub trait ContactModel: Send {
    /// Both faces of a broken joint become contact candidates.
    fn activate_broken(&mut self, mesh: &FdemMesh, cohesive: usize);

    /// Add contact forces (N) to `fx`, `fy` for positions x^n and velocities v^{n−½}.
    #[allow(clippy::too_many_arguments)]
    fn compute(
        &mut self,
        x: &[f64],
        y: &[f64],
        vx: &[f64],
        vy: &[f64],
        dt: f64,
        fx: &mut [f64],
        fy: &mut [f64],
    ) -> ContactSums;

    /// Whether the model must run before any joint has broken (it holds rigid platens).
    fn always_active(&self) -> bool {
        false
    }
}
