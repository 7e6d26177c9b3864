//! Platen and grip motion: the speed programme every lab test loads with (docs/physics.md §6), the
//! adaptive loading control that scales it from the specimen's state ([`DamageServo`], §6.6), and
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

/// The adaptive loading control of docs/physics.md §6.6: a factor g (–) on the
/// [`SpeedProgramme`]'s speed, `max_speedup` while no joint dissipates, going down to 1 as
/// cracking takes a growing share of the work put in, like the servo of a lab press that slows
/// its stroke when the specimen starts to yield.
///
/// At every energy monitor of the solver (every `energy_interval` steps) the control reads the
/// fraction of the external power that fracture dissipated since the previous monitor,
/// ψ = ΔW_fracture / ΔW_external (–), and lowers its command
/// u = 1 + (k − 1)·max(0, 1 − ψ/ψ*) (k = `max_speedup`, ψ* = `dissipation_power_fraction`); the
/// command only ever goes down (a lull in cracking before the peak must not speed the platens
/// back up into it). The factor follows the command through a critically damped second-order
/// filter, g̈ = ω²(u − g) − 2ω ġ, so the platen velocity and its acceleration stay continuous
/// (no jump that rings the specimen) and g never overshoots below 1 or above k: its impulse
/// response ω²τe^{−ωτ} is positive and integrates to 1, so g is a weighted mean of past
/// commands. ω = 4/T (rad/s) settles a step of the command to 90 % in T (s), a few P-wave
/// transits (`settle_transits`).
#[derive(Debug, Clone, PartialEq)]
pub struct DamageServo {
    /// k: the factor while the specimen is elastic, ≥ 1.
    max_speedup: f64,
    /// ψ*: dissipated power fraction at which the command is 1, –.
    power_fraction: f64,
    /// Filter frequency ω, rad/s.
    omega: f64,
    /// The command u, –.
    command: f64,
    /// The factor g, –, and its rate ġ, 1/s.
    factor: f64,
    rate: f64,
    /// The monitor last read: its step, W_external and W_fracture (J per m of thickness).
    last: Option<(u64, f64, f64)>,
}

impl DamageServo {
    /// A control starting at `max_speedup` (–) that settles each change of its command within
    /// `settle_s` (s); `power_fraction` is ψ* (–).
    pub fn new(max_speedup: f64, power_fraction: f64, settle_s: f64) -> Self {
        DamageServo {
            max_speedup,
            power_fraction,
            omega: 4.0 / settle_s,
            command: max_speedup,
            factor: max_speedup,
            rate: 0.0,
            last: None,
        }
    }

    /// The factor g, –.
    pub fn factor(&self) -> f64 {
        self.factor
    }

    /// The command u the factor is heading for, –.
    pub fn command(&self) -> f64 {
        self.command
    }

    /// Read a new energy monitor (at `step`: W_external, W_fracture in J) into the command.
    pub fn observe(&mut self, step: u64, external_j: f64, fracture_j: f64) {
        if let Some((last_step, ext0, frac0)) = self.last {
            if last_step == step {
                return;
            }
            let (d_ext, d_frac) = (external_j - ext0, fracture_j - frac0);
            let psi = if d_frac <= 0.0 {
                0.0
            } else if d_ext > 0.0 {
                d_frac / d_ext
            } else {
                // Cracking while no work goes in: slow down at once.
                f64::INFINITY
            };
            let u = 1.0 + (self.max_speedup - 1.0) * (1.0 - psi / self.power_fraction).max(0.0);
            tracing::debug!(
                step,
                psi,
                command = u,
                factor = self.factor,
                "loading control"
            );
            if u < self.command {
                if self.command == self.max_speedup {
                    tracing::info!(step, psi, command = u, "loading control slows down");
                }
                self.command = u;
            }
        }
        self.last = Some((step, external_j, fracture_j));
    }

    /// Advance the filter by `dt_s` (s) and return the new factor g, –.
    pub fn advance(&mut self, dt_s: f64) -> f64 {
        let w = self.omega;
        // Semi-implicit Euler: stable and accurate for ω Δt ≪ 1 (a ramp is ≳ 10⁴ steps).
        self.rate += dt_s * (w * w * (self.command - self.factor) - 2.0 * w * self.rate);
        self.factor += dt_s * self.rate;
        self.factor
    }

    /// Read the solver's last energy monitor and advance one step: the factor for the coming
    /// interval, –.
    pub fn step(&mut self, solver: &Solver) -> f64 {
        let e = solver.energy();
        self.observe(solver.energy_step(), e.external_j, e.fracture_j);
        self.advance(solver.dt_s())
    }
}

/// Drives platens (solver indices) along their own normals with one [`SpeedProgramme`],
/// scaled by the adaptive loading control when there is one.
#[derive(Debug, Clone)]
pub struct PlatenDrive {
    /// Indices from [`Solver::add_platen`].
    pub platens: Vec<usize>,
    /// Speed against time.
    pub programme: SpeedProgramme,
    /// `loading.control` = `adaptive`: the factor on the programme's speed.
    pub servo: Option<DamageServo>,
}

/// The speed of the coming interval [t, t + Δt] (m/s): the programme's, scaled by the adaptive
/// control's factor when there is one (which then advances one step).
pub(super) fn drive_speed(
    programme: &SpeedProgramme,
    servo: Option<&mut DamageServo>,
    solver: &Solver,
) -> f64 {
    let v = programme.at(solver.time_s() + 0.5 * solver.dt_s());
    match servo {
        Some(servo) => v * servo.step(solver),
        None => v,
    }
}

impl Hook for PlatenDrive {
    fn apply_loads(&mut self, solver: &Solver, loads: &mut Loads) {
        let v = drive_speed(&self.programme, self.servo.as_mut(), solver);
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

    /// Run the servo `steps` steps of 1 ms, feeding it, every 10 steps, a monitor with one more
    /// joule of work and `psi(step)` joules of fracture.
    fn drive(servo: &mut DamageServo, psi: impl Fn(u64) -> f64, steps: u64) -> Vec<f64> {
        let (mut ext, mut frac) = (0.0, 0.0);
        (0..steps)
            .map(|n| {
                if n % 10 == 0 {
                    ext += 1.0;
                    frac += psi(n);
                    servo.observe(n, ext, frac);
                }
                servo.advance(1e-3)
            })
            .collect()
    }

    #[test]
    fn the_servo_is_fast_while_nothing_cracks_and_settles_smoothly_at_nominal() {
        // Settles in 1 s = 1000 steps of 1 ms; cracking takes 5 % of the power from step 2000.
        let mut servo = DamageServo::new(4.0, 0.02, 1.0);
        let g = drive(&mut servo, |n| if n >= 2000 { 0.05 } else { 0.0 }, 6000);
        assert!(g[..2000].iter().all(|&x| x == 4.0), "elastic: k");
        assert_eq!(servo.command(), 1.0);
        assert!((g[5999] - 1.0).abs() < 1e-3, "settled: {}", g[5999]);
        assert!(
            g[2000 + 1100] < 1.0 + 0.1 * 3.0,
            "90 % within T (+ one monitor)"
        );
        // Monotone, never below nominal, and smooth: the rate ġ changes by little per step.
        assert!(g.windows(2).all(|w| w[1] <= w[0] && w[1] >= 1.0));
        let rate: Vec<f64> = g.windows(2).map(|w| (w[1] - w[0]) / 1e-3).collect();
        let jump = rate
            .windows(2)
            .map(|w| (w[1] - w[0]).abs())
            .fold(0.0, f64::max);
        assert!(jump < 0.1, "ġ continuous: largest step change {jump} 1/s");
    }

    #[test]
    fn the_servo_slows_in_proportion_and_never_speeds_up_again() {
        // ψ = ψ*/2 gives the command halfway; a lull afterwards keeps it.
        let mut servo = DamageServo::new(3.0, 0.02, 1.0);
        let g = drive(
            &mut servo,
            |n| if (1000..1500).contains(&n) { 0.01 } else { 0.0 },
            5000,
        );
        assert!((servo.command() - 2.0).abs() < 1e-12, "{}", servo.command());
        assert!((g[4999] - 2.0).abs() < 1e-3, "{}", g[4999]);
    }
}
