//! Coulomb friction with an elastic slip spring and a return mapping (docs/physics.md §5.5; the
//! penalty form of Munjiza 2004, ch. 3, and Mahabadi et al. 2012), kept passive when the spring's
//! stiffness or direction changes.
//!
//! A contact's spring is remembered by the tangential force it applied last step (a vector, N
//! per m) and the stiffness it had then. Each step:
//! 1. the old force is projected on the new tangent (the spring turns with the contact; the
//!    normal part is released);
//! 2. it is carried to the new stiffness k without creating energy: kept when k grew (the
//!    stored energy f²/2k can only fall), scaled by k/k_old when k fell (the elastic slip is kept,
//!    so the stored energy falls again);
//! 3. the slip increment Δu loads it, and the force is capped at μ|f_n| (return mapping).
//!
//! The dissipation is what the bodies did on the spring minus what it stores more than before,
//! D = −½(f_old·t + f_new)Δu − (E_new − E_old) with E = |f|²/2k: the trapezoid of the force over
//! the step, the same rule the solver's budget uses for every other force (docs/physics.md §7.8),
//! so the friction books close exactly. Steps 1 and 2 make D ≥ 0 whenever the slip does not
//! reverse past zero within one step.
//!
//! The contact penalty's tangent stiffness grows with the contact length (docs/physics.md §5.3),
//! from zero when two pieces first touch. A spring that kept its elastic slip while it stiffened
//! (f = −k u_e with a stored u_e) gained ½Δk u_e² from nothing at every growing contact: that was
//! the energy the post-peak UCS and Brazilian runs of the energy soak put in (issue 15).

/// The outcome of one friction step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionUpdate {
    /// Tangential force on the sliding body along the tangent, N per m (opposes the slip).
    pub force: f64,
    /// Energy dissipated during this step, J per m (≥ 0 unless the slip reversed past zero in
    /// one step).
    pub dissipated_j: f64,
    /// Energy stored in the slip spring after the step, f²/2k, J per m.
    pub stored_j: f64,
}

/// One contact's slip spring between steps.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SlipSpring {
    /// Tangential force the spring applied on the sliding body last step, N per m (x, y).
    pub force: [f64; 2],
    /// The spring's stiffness then, N/m per m (0: unloaded).
    pub stiffness: f64,
}

impl SlipSpring {
    /// Energy the spring stores, |f|²/2k, J per m.
    pub fn stored_j(&self) -> f64 {
        if self.stiffness > 0.0 {
            (self.force[0] * self.force[0] + self.force[1] * self.force[1]) / (2.0 * self.stiffness)
        } else {
            0.0
        }
    }

    /// The contact opened: the spring lets go, and what it stored is dissipated (returned, J
    /// per m).
    pub fn release(&mut self) -> f64 {
        let e = self.stored_j();
        *self = SlipSpring::default();
        e
    }

    /// Load the spring by the slip increment `d_slip_m` (m, of the sliding body along the unit
    /// tangent `t`) with stiffness `k_t` (N/m per m), friction coefficient `mu` and normal force
    /// magnitude `f_n` (N per m).
    pub fn step(
        &mut self,
        t: [f64; 2],
        d_slip_m: f64,
        k_t: f64,
        mu: f64,
        f_n: f64,
    ) -> FrictionUpdate {
        let stored_old = self.stored_j();
        let along = self.force[0] * t[0] + self.force[1] * t[1];
        let cap = mu * f_n.abs();
        if !(k_t > 0.0 && cap > 0.0) {
            // No spring or no normal force: free sliding, nothing stored.
            self.release();
            return FrictionUpdate {
                force: 0.0,
                dissipated_j: stored_old - 0.5 * along * d_slip_m,
                stored_j: 0.0,
            };
        }
        // (An unloaded spring has stiffness 0 < k_t: nothing to scale.)
        let carried = if k_t >= self.stiffness {
            along
        } else {
            along * (k_t / self.stiffness)
        };
        let trial = carried - k_t * d_slip_m;
        let force = if trial.abs() <= cap {
            trial
        } else {
            cap * trial.signum()
        };
        let stored_j = force * force / (2.0 * k_t);
        self.force = [force * t[0], force * t[1]];
        self.stiffness = k_t;
        FrictionUpdate {
            force,
            dissipated_j: -0.5 * (along + force) * d_slip_m - (stored_j - stored_old),
            stored_j,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: [f64; 2] = [1.0, 0.0];

    #[test]
    fn sticks_below_cap_and_slides_at_cap() {
        let mut s = SlipSpring::default();
        let r = s.step(T, 1e-3, 1e6, 0.5, 1e4);
        assert_eq!(r.force, -1e3);
        assert!(r.dissipated_j.abs() < 1e-12);
        assert!((r.stored_j - 0.5).abs() < 1e-12);
        let r = s.step(T, 1e-2, 1e6, 0.5, 1e4);
        assert_eq!(r.force, -5e3);
        // Work −½(f_old + f_new)Δu = ½(1e3 + 5e3)·1e-2 = 30 J in; the store grew 0.5 → 12.5 J.
        assert!((r.dissipated_j - 18.0).abs() < 1e-9, "{}", r.dissipated_j);
        // Sliding on at the cap: everything the bodies do is dissipated.
        let r = s.step(T, 1e-2, 1e6, 0.5, 1e4);
        assert!((r.dissipated_j - 50.0).abs() < 1e-9);
    }

    #[test]
    fn a_stiffening_spring_creates_no_energy() {
        // Pre-slip at k, then the contact stiffens 4× with no slip: the force is kept, the
        // store falls from f²/2k to f²/8k, and the difference is dissipated, not created.
        let mut s = SlipSpring::default();
        s.step(T, 1e-3, 1e6, 0.5, 1e4);
        let r = s.step(T, 0.0, 4e6, 0.5, 1e4);
        assert_eq!(r.force, -1e3);
        assert!((r.stored_j - 0.125).abs() < 1e-12);
        assert!((r.dissipated_j - 0.375).abs() < 1e-12);
        // Softening back: the elastic slip (now 0.25 mm) is kept, the force drops with k.
        let r = s.step(T, 0.0, 1e6, 0.5, 1e4);
        assert!((r.force + 250.0).abs() < 1e-9);
        assert!(r.dissipated_j > 0.0);
        // Unloading returns what is stored: releasing the last 0.25 mm gives the work back.
        let r = s.step(T, -2.5e-4, 1e6, 0.5, 1e4);
        assert!(r.force.abs() < 1e-9 && r.dissipated_j.abs() < 1e-12);
    }

    #[test]
    fn a_turning_contact_releases_the_normal_part() {
        let mut s = SlipSpring::default();
        s.step(T, 1e-3, 1e6, 0.5, 1e4);
        // The tangent turns by 60°: only cos 60° of the force is carried.
        let t = [0.5, 3f64.sqrt() / 2.0];
        let r = s.step(t, 0.0, 1e6, 0.5, 1e4);
        assert!((r.force + 500.0).abs() < 1e-9);
        assert!((r.dissipated_j - 0.5 * 0.75).abs() < 1e-12);
        assert!((s.release() - 0.125).abs() < 1e-12);
        assert_eq!(s, SlipSpring::default());
    }
}
