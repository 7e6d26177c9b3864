//! The energy budget (docs/physics.md §7.8), each term accumulated directly.
//!
//! Time alignment with central differences (v at half steps): the kinetic energy at step n is
//! K^n = ½ m v^{n−½}·v^{n+½} (the exact invariant of the leapfrog for linear systems); a force
//! F^n does the work F^n·v^{n−½}Δt/2 on the way to x^n and F^n·v^{n+½}Δt/2 after it. The budget at
//! step n therefore adds the first half of that step's work to the accumulated past, so that all
//! terms refer to the same instant and the balance closes to O(Δt²).

use crate::summary::EnergyBudget;

/// Work and dissipation integrals of one run.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EnergyAccumulator {
    /// External work up to the end of the last step (both halves), J.
    pub external_j: f64,
    /// Viscous dissipation up to the end of the last step, J.
    pub damping_j: f64,
    /// Fracture dissipation up to x^n, J.
    pub fracture_j: f64,
    /// Friction dissipation (from contact), J.
    pub friction_j: f64,
    /// Stored energy (strain + kinetic + contact) at step 0, J: part of the input.
    pub initial_j: f64,
}

/// Assemble the budget at step n.
pub fn budget(
    acc: &EnergyAccumulator,
    external_first_half_j: f64,
    damping_first_half_j: f64,
    strain_j: f64,
    kinetic_j: f64,
    contact_j: f64,
) -> EnergyBudget {
    let mut b = EnergyBudget {
        external_j: acc.external_j + external_first_half_j,
        strain_j,
        kinetic_j,
        damping_j: acc.damping_j + damping_first_half_j,
        fracture_j: acc.fracture_j,
        friction_j: acc.friction_j,
        contact_j,
        balance_error: 0.0,
    };
    let input = b.external_j + acc.initial_j;
    let output = stored_and_dissipated(&b);
    let scale = input.abs().max(output.abs());
    b.balance_error = if scale > 0.0 {
        (input - output).abs() / scale
    } else {
        0.0
    };
    b
}

/// Strain + kinetic + damping + fracture + friction + contact, J.
pub fn stored_and_dissipated(b: &EnergyBudget) -> f64 {
    b.strain_j + b.kinetic_j + b.damping_j + b.fracture_j + b.friction_j + b.contact_j
}
