//! Rigid flat platens (no mesh) against the specimen's free edges (docs/physics.md §5, §8).
//!
//! A platen is the half-plane behind the line through `point` with unit normal `normal`
//! (pointing into the specimen). A specimen edge a–b has the gap g(ξ) = (x(ξ) − point)·n,
//! linear in the edge parameter ξ ∈ [0, 1]; its penetration is δ = max(0, −g). The penalty
//! energy is E = (p_n/2) ∫₀¹ δ² dξ, so the contact pressure on the edge is (p_n/ℓ)·δ, the same
//! penalty-per-length convention as the cohesive joint (docs/physics.md §4: σ = (p/h)·o): a flat
//! pressed at σ sinks by d = σℓ/p_n (docs/physics.md §5, h = the edge length ℓ). The node forces
//! f_a = p_n n ∫ δ (1−ξ) dξ, f_b = p_n n ∫ δ ξ dξ are the exact gradient of E (Simpson's rule on
//! the penetrating part is exact).

use super::friction::SlipSpring;
use super::{ContactStep, ContactSystem, NodalState};

/// A rigid flat platen (no mesh): docs/physics.md §5 "platens are rigid bodies with prescribed
/// velocity"; their reaction force is the measured load (§8).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Platen {
    /// Unit normal pointing from the platen into the specimen.
    pub normal: [f64; 2],
    /// A point on the platen's face, m (moved by the caller each step).
    pub point: [f64; 2],
    /// Platen velocity, m/s (for the friction slip).
    pub velocity: [f64; 2],
    /// Coulomb friction coefficient μ between the platen and the specimen.
    pub friction: f64,
    /// Reaction force on the platen, N per m thickness; written by `ContactSystem::compute`.
    pub force: [f64; 2],
}

impl Platen {
    /// A platen with face through `point` (m), unit `normal` into the specimen, at rest.
    pub fn new(normal: [f64; 2], point: [f64; 2], friction: f64) -> Self {
        Platen {
            normal,
            point,
            velocity: [0.0, 0.0],
            friction,
            force: [0.0, 0.0],
        }
    }
}

/// Penetration integrals of one edge against a platen.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EdgePenetration {
    /// ∫ δ (1 − ξ) dξ, m (node a's share).
    pub ia: f64,
    /// ∫ δ ξ dξ, m (node b's share).
    pub ib: f64,
    /// ½ ∫ δ² dξ, m².
    pub half_sq: f64,
    /// Length in ξ of the penetrating part (0..1).
    pub fraction: f64,
}

/// Integrals of the penetration δ = max(0, −g) along an edge with end gaps `ga`, `gb` (m).
/// Returns `None` when the edge does not penetrate.
pub fn edge_penetration(ga: f64, gb: f64) -> Option<EdgePenetration> {
    if ga >= 0.0 && gb >= 0.0 {
        return None;
    }
    let (s0, s1) = if ga < 0.0 && gb < 0.0 {
        (0.0, 1.0)
    } else {
        let s = ga / (ga - gb);
        if ga < 0.0 { (0.0, s) } else { (s, 1.0) }
    };
    let h = s1 - s0;
    let mut r = EdgePenetration {
        fraction: h,
        ..Default::default()
    };
    for (s, w) in [
        (s0, h / 6.0),
        (0.5 * (s0 + s1), 4.0 * h / 6.0),
        (s1, h / 6.0),
    ] {
        let d = (-(ga + s * (gb - ga))).max(0.0);
        r.ia += w * d * (1.0 - s);
        r.ib += w * d * s;
        r.half_sq += 0.5 * w * d * d;
    }
    if r.ia + r.ib > 0.0 { Some(r) } else { None }
}

impl ContactSystem {
    /// Every candidate edge against every platen (see [`self`]).
    pub(super) fn platens(
        &mut self,
        nodes: &mut NodalState<'_>,
        dt: f64,
        platens: &mut [Platen],
        step: &mut ContactStep,
    ) {
        let (x, y, vx, vy) = (nodes.x, nodes.y, nodes.vx, nodes.vy);
        let np = platens.len();
        if np != self.n_platens {
            self.n_platens = np;
            self.platen_slip.clear();
            self.platen_slip
                .resize(self.edges.len() * np, SlipSpring::default());
        }
        let p = self.params;
        for (ip, pl) in platens.iter_mut().enumerate() {
            pl.force = [0.0, 0.0];
            let n = pl.normal;
            let t = [-n[1], n[0]];
            for (ie, &(tri, k)) in self.edges.iter().enumerate() {
                let a = 3 * tri as usize + k as usize;
                let b = 3 * tri as usize + (k as usize + 1) % 3;
                let gap = |i: usize| (x[i] - pl.point[0]) * n[0] + (y[i] - pl.point[1]) * n[1];
                let slip = &mut self.platen_slip[ie * np + ip];
                let Some(pen) = edge_penetration(gap(a), gap(b)) else {
                    step.friction_dissipated_j += slip.release();
                    continue;
                };
                let f_n = p.penalty_pa * (pen.ia + pen.ib);
                let (wa, wb) = (pen.ia / (pen.ia + pen.ib), pen.ib / (pen.ia + pen.ib));
                let ve = [wa * vx[a] + wb * vx[b], wa * vy[a] + wb * vy[b]];
                let dv = (ve[0] - pl.velocity[0]) * t[0] + (ve[1] - pl.velocity[1]) * t[1];
                let k_t = p.tangential_ratio * p.penalty_pa * pen.fraction;
                let r = slip.step(t, dv * dt, k_t, pl.friction, f_n);
                step.friction_dissipated_j += r.dissipated_j;
                step.contact_energy_j += p.penalty_pa * pen.half_sq + r.stored_j;
                step.platen_energy_j += p.penalty_pa * pen.half_sq + r.stored_j;
                let fa = [
                    p.penalty_pa * pen.ia * n[0] + r.force * wa * t[0],
                    p.penalty_pa * pen.ia * n[1] + r.force * wa * t[1],
                ];
                let fb = [
                    p.penalty_pa * pen.ib * n[0] + r.force * wb * t[0],
                    p.penalty_pa * pen.ib * n[1] + r.force * wb * t[1],
                ];
                nodes.fx[a] += fa[0];
                nodes.fy[a] += fa[1];
                nodes.fx[b] += fb[0];
                nodes.fy[b] += fb[1];
                pl.force[0] -= fa[0] + fb[0];
                pl.force[1] -= fa[1] + fb[1];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_and_partial_penetration_integrals() {
        let r = edge_penetration(-1e-3, -1e-3).unwrap();
        assert!((r.ia - 5e-4).abs() < 1e-18 && (r.ib - 5e-4).abs() < 1e-18);
        assert!((r.half_sq - 5e-7).abs() < 1e-20);
        // Half the edge penetrates, linearly to 1 mm at b: ∫δ = ¼ mm.
        let r = edge_penetration(1e-3, -1e-3).unwrap();
        assert!((r.ia + r.ib - 2.5e-4).abs() < 1e-18);
        assert!((r.fraction - 0.5).abs() < 1e-15);
        assert!(edge_penetration(0.0, 1e-3).is_none());
    }
}
