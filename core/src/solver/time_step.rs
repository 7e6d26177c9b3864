//! The stable time step from the actual mesh (docs/physics.md §6).
//!
//! Central differences are stable for Δt ≤ 2/ω_max (undamped) and Δt ≤ (2/ω)(√(1+ξ²) − ξ) for a
//! mode with damping ratio ξ. ω_max² is the largest eigenvalue of M⁻¹K: it is found by power
//! iteration on the assembled (linearised, initial-state) operator, through the element kernels
//! themselves, so the result is the mesh's own critical step, not a rule of thumb. The rule of
//! thumb of docs/physics.md §6 (Δt ≈ 0.66 h_min √(ρ/p), bulk h/c_p) is reported beside it.

use crate::topology::FdemMesh;

use super::cohesive;
use super::{Materials, PhaseMaterial, Solver, triangle};

/// Power iterations for ω_max.
const POWER_ITERATIONS: usize = 200;

/// The time step and how it was found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeStepInfo {
    /// Critical step 2/ω_max·(√(1+ξ²) − ξ) of the mesh, s.
    pub critical_s: f64,
    /// Undamped critical step 2/ω_max, s.
    pub undamped_critical_s: f64,
    /// Rule of thumb min(0.66 h_min √(ρ/p), h_min/c_p) over all triangles, s.
    pub estimate_s: f64,
    /// Largest angular frequency ω_max, rad/s.
    pub omega_max: f64,
    /// Step in use, s.
    pub dt_s: f64,
    /// Mass added by selective mass scaling, as a fraction of the specimen's mass, –.
    pub added_mass_fraction: f64,
}

/// Largest eigenvalue of M⁻¹A for a symmetric positive semi-definite A given by `apply`
/// (`apply(u_x, u_y, out_x, out_y)` writes A·u), by power iteration on M^{-1/2} A M^{-1/2}
/// from the start vector (`qx`, `qy`).
pub fn largest_eigenvalue(
    mass: &[f64],
    (mut qx, mut qy): (Vec<f64>, Vec<f64>),
    iterations: usize,
    mut apply: impl FnMut(&[f64], &[f64], &mut [f64], &mut [f64]),
) -> f64 {
    let n = mass.len();
    let inv_sqrt_m: Vec<f64> = mass.iter().map(|m| 1.0 / m.sqrt()).collect();
    let (mut ux, mut uy) = (vec![0.0; n], vec![0.0; n]);
    let (mut ax, mut ay) = (vec![0.0; n], vec![0.0; n]);
    let mut lambda = 0.0;
    for _ in 0..iterations {
        let norm = qx.iter().chain(&qy).map(|v| v * v).sum::<f64>().sqrt();
        if norm == 0.0 || !norm.is_finite() {
            break;
        }
        for i in 0..n {
            ux[i] = qx[i] / norm * inv_sqrt_m[i];
            uy[i] = qy[i] / norm * inv_sqrt_m[i];
        }
        apply(&ux, &uy, &mut ax, &mut ay);
        lambda = (0..n).map(|i| ux[i] * ax[i] + uy[i] * ay[i]).sum::<f64>();
        for i in 0..n {
            qx[i] = ax[i] * inv_sqrt_m[i];
            qy[i] = ay[i] * inv_sqrt_m[i];
        }
    }
    lambda
}

/// A deterministic start vector that turns with the mesh: q_i = h₁(i)·r_i + h₂(i)·r_i^⊥, with
/// r_i the node's offset from the centroid and h a fixed hash of the node index, so that a rigidly
/// rotated problem iterates on the rotated vectors and finds the same ω_max.
pub fn start_vector(x: &[f64], y: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let n = x.len();
    let (xc, yc) = (
        x.iter().sum::<f64>() / n as f64,
        y.iter().sum::<f64>() / n as f64,
    );
    let hash = |i: usize| {
        let h = (i as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11;
        (h as f64 / (1u64 << 53) as f64) - 0.5
    };
    (0..n)
        .map(|i| {
            let (rx, ry) = (x[i] - xc, y[i] - yc);
            let (a, b) = (hash(2 * i), hash(2 * i + 1));
            (a * rx - b * ry, a * ry + b * rx)
        })
        .unzip()
}

/// Critical step of central differences for ω_max with damping ratio ξ: (2/ω)(√(1+ξ²) − ξ).
pub fn damped_critical_step(omega_max: f64, xi: f64) -> f64 {
    2.0 / omega_max * ((1.0 + xi * xi).sqrt() - xi)
}

/// Selective mass scaling (docs/physics.md §6: the smallest elements set the step).
///
/// `steps[t]` is each triangle's own rule-of-thumb stable step (s). Every triangle below the
/// `quantile` of them gets its density multiplied by (Δt_q/Δt_t)², which raises its own step to
/// Δt_q; the others keep factor 1. Returns the factors (–) and Δt_q (s). `quantile` 0 (or an
/// empty mesh) gives all ones. The rank is ⌊q·(n−1)⌋ of the sorted steps, so the result depends on
/// the mesh only (deterministic, thread-independent).
pub fn selective_mass_factors(steps: &[f64], quantile: f64) -> (Vec<f64>, f64) {
    if quantile <= 0.0 || steps.is_empty() {
        return (vec![1.0; steps.len()], 0.0);
    }
    let mut sorted = steps.to_vec();
    sorted.sort_by(f64::total_cmp);
    let floor = sorted[((quantile * (sorted.len() - 1) as f64) as usize).min(sorted.len() - 1)];
    let factors = steps
        .iter()
        .map(|&dt| {
            if dt < floor {
                (floor / dt).powi(2)
            } else {
                1.0
            }
        })
        .collect();
    (factors, floor)
}

/// A triangle's own stable step by the rule of thumb of docs/physics.md §6, s: the smaller of the
/// joint-penalty limit 0.66·h·√(ρ/p) and the bulk limit h/c_p, with h its smallest altitude (m),
/// ρ its density (kg/m³, mass scaling included) and p the joint penalty (Pa).
pub(super) fn own_step_estimate(phase: &PhaseMaterial, h_m: f64, penalty_pa: f64) -> f64 {
    let pen = 0.66 * h_m * (phase.density_kg_m3 / penalty_pa).sqrt();
    pen.min(h_m / phase.p_wave_speed_m_s())
}

impl Solver {
    /// Critical step by power iteration on the linearised operator (see [`self`]).
    pub(super) fn compute_time_step(&self, materials: &Materials) -> TimeStepInfo {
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
        let start = || start_vector(&self.mesh.node_x, &self.mesh.node_y);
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
        let lambda_k = largest_eigenvalue(&self.mass, start(), POWER_ITERATIONS, stiffness);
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
            largest_eigenvalue(&self.mass, start(), POWER_ITERATIONS, damping)
        } else {
            0.0
        };
        let (undamped, critical) = if omega > 0.0 && omega.is_finite() {
            let xi = lambda_c / (2.0 * omega);
            (2.0 / omega, damped_critical_step(omega, xi))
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
            &mut Vec::new(),
            &mut force,
            x,
            y,
            false,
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
}
