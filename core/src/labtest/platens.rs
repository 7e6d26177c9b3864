//! Platen and grip motion: the speed programme every lab test loads with (docs/physics.md §6), and
//! the hook that drives the solver's rigid platens ([`crate::solver::Solver::add_platen`]) along
//! their normals with it.

use crate::solver::{Hook, Loads, Solver};

/// Speed of a platen or grip against time: 0 before `start_s`, a cosine ramp from 0 to
/// `speed_m_s` over `ramp_s` (docs/physics.md §6: smooth start over ≳ 10 wave transits), then constant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedProgramme {
    /// Final speed, m/s.
    pub speed_m_s: f64,
    /// When the ramp starts, s.
    pub start_s: f64,
    /// Ramp duration, s.
    pub ramp_s: f64,
}

impl SpeedProgramme {
    /// Speed at time `t`, m/s.
    pub fn at(&self, t: f64) -> f64 {
        let tau = t - self.start_s;
        if tau <= 0.0 {
            0.0
        } else if tau >= self.ramp_s {
            self.speed_m_s
        } else {
            0.5 * self.speed_m_s * (1.0 - (std::f64::consts::PI * tau / self.ramp_s).cos())
        }
    }
}

/// Drives platens (solver indices) along their own normals with one [`SpeedProgramme`].
#[derive(Debug, Clone)]
pub struct PlatenDrive {
    /// Indices from [`Solver::add_platen`].
    pub platens: Vec<usize>,
    /// Speed against time.
    pub programme: SpeedProgramme,
}

impl Hook for PlatenDrive {
    fn apply_loads(&mut self, solver: &Solver, loads: &mut Loads) {
        // The velocity of the coming interval [t, t + Δt].
        let v = self.programme.at(solver.time_s() + 0.5 * solver.dt_s());
        for &i in &self.platens {
            let p = &mut loads.platens[i];
            p.velocity = [v * p.normal[0], v * p.normal[1]];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speed_programme_is_a_smooth_delayed_ramp() {
        let p = SpeedProgramme {
            speed_m_s: 2.0,
            start_s: 1.0,
            ramp_s: 2.0,
        };
        assert_eq!(p.at(0.5), 0.0);
        assert_eq!(p.at(1.0), 0.0);
        assert!((p.at(2.0) - 1.0).abs() < 1e-12);
        assert_eq!(p.at(3.0), 2.0);
        assert_eq!(p.at(10.0), 2.0);
        // Zero slope at both ends of the ramp.
        let d = 1e-6;
        assert!((p.at(1.0 + d) - p.at(1.0)) / d < 1e-5);
        assert!((p.at(3.0) - p.at(3.0 - d)) / d < 1e-5);
    }
}
