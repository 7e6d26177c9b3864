//! Coulomb friction with an elastic slip spring and a return mapping (docs/physics.md §5; the
//! penalty form of Munjiza 2004, ch. 3, and Mahabadi et al. 2012).
//!
//! A contact stores its elastic slip u_e (m, along the contact tangent). Each step the slip
//! increment Δu is added to a trial u_e; the tangential force −k_t u_e is capped at μ|f_n|
//! (return mapping). The part of the increment beyond the elastic part is the sliding slip,
//! and sliding slip × capped force is the energy dissipated.

/// The outcome of one return-mapping step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionUpdate {
    /// Tangential force on the sliding body along the tangent, N per m (opposes the slip).
    pub force: f64,
    /// Energy dissipated by sliding during this step, J per m (≥ 0).
    pub dissipated_j: f64,
    /// Energy stored in the slip spring after the step, ½ k_t u_e², J per m.
    pub stored_j: f64,
}

/// Update the elastic slip `slip_m` (m) by the increment `d_slip_m` (m) with slip stiffness
/// `k_t` (N/m per m), friction coefficient `mu` and normal force magnitude `f_n` (N per m).
pub fn return_map(slip_m: &mut f64, d_slip_m: f64, k_t: f64, mu: f64, f_n: f64) -> FrictionUpdate {
    let trial = *slip_m + d_slip_m;
    let cap = mu * f_n.abs();
    if k_t <= 0.0 || cap <= 0.0 {
        *slip_m = 0.0;
        // No spring or no normal force: free sliding, nothing stored, nothing dissipated.
        return FrictionUpdate {
            force: 0.0,
            dissipated_j: 0.0,
            stored_j: 0.0,
        };
    }
    let f_trial = -k_t * trial;
    if f_trial.abs() <= cap {
        *slip_m = trial;
        return FrictionUpdate {
            force: f_trial,
            dissipated_j: 0.0,
            stored_j: 0.5 * k_t * trial * trial,
        };
    }
    let force = -cap * trial.signum();
    let elastic = -force / k_t;
    let sliding = trial - elastic;
    *slip_m = elastic;
    FrictionUpdate {
        force,
        dissipated_j: cap * sliding.abs(),
        stored_j: 0.5 * k_t * elastic * elastic,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sticks_below_cap_and_slides_at_cap() {
        let mut u = 0.0;
        let r = return_map(&mut u, 1e-3, 1e6, 0.5, 1e4);
        assert_eq!(r.force, -1e3);
        assert_eq!(r.dissipated_j, 0.0);
        let r = return_map(&mut u, 1e-2, 1e6, 0.5, 1e4);
        assert_eq!(r.force, -5e3);
        assert!((u - 5e-3).abs() < 1e-15);
        // trial 11e-3, elastic 5e-3: sliding 6e-3 at 5e3 N.
        assert!((r.dissipated_j - 30.0).abs() < 1e-9);
    }
}
