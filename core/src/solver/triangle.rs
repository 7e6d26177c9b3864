//! Constant-strain triangles at finite strain (docs/physics.md §3; Munjiza 2004, ch. 4).
//!
//! Kinematics: F = [x1−x0, x2−x0]·[X1−X0, X2−X0]⁻¹, the inverse initial edge matrix is
//! precomputed per triangle. Green–Lagrange strain E = ½(FᵀF − I), Saint-Venant–Kirchhoff
//! stress S = λ tr(E) I + 2μE with the plane-strain Lamé constants, viscous stress S_v = η Ė
//! (Ė = ½(ḞᵀF + FᵀḞ), the material form of η·D, dissipative by construction), first
//! Piola–Kirchhoff P = F(S + S_v). Nodal forces f_i = −A₀ t · P · ∇N_i with ∇N the reference
//! shape-function gradients; this equals Munjiza's ½σ·n_i on the current edges.

use crate::topology::FdemMesh;

use super::lanes::{F2, Real};
use super::params::PhaseMaterial;

/// Precomputed constants of one triangle (`T = f64`), or of two in lanes (`T = F2`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangleConst<T = f64> {
    /// Inverse initial edge matrix, row-major [m⁻¹]: rows are ∇N₁ and ∇N₂ in the reference.
    pub xinv: [T; 4],
    /// Initial area times thickness, m³.
    pub volume: T,
    /// Lamé λ, Pa.
    pub lambda: T,
    /// Shear modulus μ, Pa.
    pub mu: T,
    /// Viscosity η = damping_factor · 2h√(Eρ), Pa·s, with h = √(2A₀).
    pub eta: T,
}

impl TriangleConst<F2> {
    /// Triangles `a` and `b` in the two lanes.
    #[inline(always)]
    pub fn pair(a: &TriangleConst, b: &TriangleConst) -> Self {
        let lanes = |f: fn(&TriangleConst) -> f64| F2([f(a), f(b)]);
        TriangleConst {
            xinv: [0, 1, 2, 3].map(|i| F2([a.xinv[i], b.xinv[i]])),
            volume: lanes(|k| k.volume),
            lambda: lanes(|k| k.lambda),
            mu: lanes(|k| k.mu),
            eta: lanes(|k| k.eta),
        }
    }
}

/// Triangle constants for every triangle of the mesh. Fails on a degenerate or clockwise one.
pub fn precompute(
    mesh: &FdemMesh,
    phases: &[PhaseMaterial],
    damping_factor: f64,
    thickness_m: f64,
) -> Result<Vec<TriangleConst>, String> {
    (0..mesh.n_triangles())
        .map(|t| {
            let [a, b, c] = FdemMesh::tri_nodes(t);
            let (x, y) = (&mesh.node_x, &mesh.node_y);
            let (e1x, e1y) = (x[b] - x[a], y[b] - y[a]);
            let (e2x, e2y) = (x[c] - x[a], y[c] - y[a]);
            let det = e1x * e2y - e2x * e1y;
            if !(det > 0.0 && det.is_finite()) {
                return Err(format!(
                    "triangle {t} is degenerate or clockwise (2A = {det:e} m²)"
                ));
            }
            let m = phases
                .get(mesh.tri_phase[t] as usize)
                .ok_or_else(|| format!("triangle {t} has unknown phase {}", mesh.tri_phase[t]))?;
            let area = 0.5 * det;
            let h = (2.0 * area).sqrt();
            Ok(TriangleConst {
                xinv: [e2y / det, -e2x / det, -e1y / det, e1x / det],
                volume: area * thickness_m,
                lambda: m.lambda_pa(),
                mu: m.mu_pa(),
                eta: damping_factor * 2.0 * h * (m.youngs_modulus_pa * m.density_kg_m3).sqrt(),
            })
        })
        .collect()
}

/// Forces of one triangle on its three nodes (or of two, in lanes).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TriangleForces<T = f64> {
    /// Total (elastic + viscous) force on each corner, N: x components.
    pub fx: [T; 3],
    /// y components, N.
    pub fy: [T; 3],
    /// Viscous part only, x, N (for the damping dissipation).
    pub fvx: [T; 3],
    /// Viscous part only, y, N.
    pub fvy: [T; 3],
    /// Stored elastic energy, J.
    pub strain_energy: T,
}

/// Deformation gradient F (row-major) of a triangle from its corner positions.
#[inline(always)]
pub fn deformation_gradient<T: Real>(k: &TriangleConst<T>, x: [T; 3], y: [T; 3]) -> [T; 4] {
    let (e1x, e1y) = (x[1] - x[0], y[1] - y[0]);
    let (e2x, e2y) = (x[2] - x[0], y[2] - y[0]);
    let [a, b, c, d] = k.xinv;
    [
        e1x * a + e2x * c,
        e1x * b + e2x * d,
        e1y * a + e2y * c,
        e1y * b + e2y * d,
    ]
}

/// The triangle kernel: nodal forces (and the strain energy) from corner positions and velocities.
#[inline(always)]
pub fn triangle_forces<T: Real>(
    k: &TriangleConst<T>,
    x: [T; 3],
    y: [T; 3],
    vx: [T; 3],
    vy: [T; 3],
) -> TriangleForces<T> {
    let c = T::splat;
    let [f00, f01, f10, f11] = deformation_gradient(k, x, y);
    // Green–Lagrange strain.
    let e00 = c(0.5) * (f00 * f00 + f10 * f10 - c(1.0));
    let e11 = c(0.5) * (f01 * f01 + f11 * f11 - c(1.0));
    let e01 = c(0.5) * (f00 * f01 + f10 * f11);
    let tr = e00 + e11;
    let s00 = k.lambda * tr + c(2.0) * k.mu * e00;
    let s11 = k.lambda * tr + c(2.0) * k.mu * e11;
    let s01 = c(2.0) * k.mu * e01;
    let strain_energy = k.volume
        * (c(0.5) * k.lambda * tr * tr + k.mu * (e00 * e00 + e11 * e11 + c(2.0) * e01 * e01));
    // Viscous stress from the strain rate (selected rather than branched on, so that lanes and
    // blocks stay straight-line code).
    let [d00, d01, d10, d11] = deformation_gradient(k, vx, vy);
    // Ė = ½(ḞᵀF + FᵀḞ)
    let r00 = f00 * d00 + f10 * d10;
    let r11 = f01 * d01 + f11 * d11;
    let r01 = c(0.5) * (d00 * f01 + d10 * f11 + f00 * d01 + f10 * d11);
    let v00 = k.eta.if_positive(k.eta * r00, c(0.0));
    let v11 = k.eta.if_positive(k.eta * r11, c(0.0));
    let v01 = k.eta.if_positive(k.eta * r01, c(0.0));
    let [a, b, cc, d] = k.xinv;
    // Reference gradients: ∇N1 = (a, b), ∇N2 = (c, d), ∇N0 = −∇N1 − ∇N2.
    let g = [(-a - cc, -b - d), (a, b), (cc, d)];
    // P = F·S; f_i = −V·P·∇N_i. Elastic and viscous parts separately for the damping budget.
    let pe = [
        f00 * s00 + f01 * s01,
        f00 * s01 + f01 * s11,
        f10 * s00 + f11 * s01,
        f10 * s01 + f11 * s11,
    ];
    let pv = [
        f00 * v00 + f01 * v01,
        f00 * v01 + f01 * v11,
        f10 * v00 + f11 * v01,
        f10 * v01 + f11 * v11,
    ];
    let mut out = TriangleForces {
        fx: [c(0.0); 3],
        fy: [c(0.0); 3],
        fvx: [c(0.0); 3],
        fvy: [c(0.0); 3],
        strain_energy,
    };
    for i in 0..3 {
        let (gx, gy) = g[i];
        let fvx = -k.volume * (pv[0] * gx + pv[1] * gy);
        let fvy = -k.volume * (pv[2] * gx + pv[3] * gy);
        out.fvx[i] = fvx;
        out.fvy[i] = fvy;
        out.fx[i] = -k.volume * (pe[0] * gx + pe[1] * gy) + fvx;
        out.fy[i] = -k.volume * (pe[2] * gx + pe[3] * gy) + fvy;
    }
    out
}

/// Triangles per block of [`triangle_block`].
pub const TRI_BLOCK: usize = 8;

/// Forces of a block of [`TRI_BLOCK`] triangles, in lanes: `fx[c][b]` is corner `c` of
/// triangle `b`, N; the strain energy per triangle, J.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BlockForces {
    /// Total force, x.
    pub fx: [[f64; TRI_BLOCK]; 3],
    /// Total force, y.
    pub fy: [[f64; TRI_BLOCK]; 3],
    /// Viscous part, x.
    pub fvx: [[f64; TRI_BLOCK]; 3],
    /// Viscous part, y.
    pub fvy: [[f64; TRI_BLOCK]; 3],
    /// Stored elastic energy.
    pub strain_energy: [f64; TRI_BLOCK],
}

/// [`triangle_forces`] of the consecutive triangles `k` (at most [`TRI_BLOCK`]), whose corners
/// are consecutive nodes (`x[3b..3b + 3]` for triangle `b`), into lanes `0..k.len()` of `out`.
/// Lane by lane the same arithmetic, so the same bits; a full block is written over lanes so
/// that the compiler runs two triangles per vector instruction, a shorter one (the mesh's last)
/// one triangle at a time.
#[inline(always)]
pub fn triangle_block(
    k: &[TriangleConst],
    x: &[f64],
    y: &[f64],
    vx: &[f64],
    vy: &[f64],
    out: &mut BlockForces,
) {
    if k.len() < TRI_BLOCK {
        for (b, kb) in k.iter().enumerate() {
            let corners = |v: &[f64]| [v[3 * b], v[3 * b + 1], v[3 * b + 2]];
            let r = triangle_forces(kb, corners(x), corners(y), corners(vx), corners(vy));
            out.set(b, &r);
        }
        return;
    }
    let n = 3 * TRI_BLOCK;
    let (k, x, y, vx, vy) = (&k[..TRI_BLOCK], &x[..n], &y[..n], &vx[..n], &vy[..n]);
    for p in 0..TRI_BLOCK / 2 {
        let (b0, b1) = (2 * p, 2 * p + 1);
        let corners = |v: &[f64]| [0, 1, 2].map(|c| F2([v[3 * b0 + c], v[3 * b1 + c]]));
        let r = triangle_forces(
            &TriangleConst::pair(&k[b0], &k[b1]),
            corners(x),
            corners(y),
            corners(vx),
            corners(vy),
        );
        for c in 0..3 {
            [out.fx[c][b0], out.fx[c][b1]] = r.fx[c].0;
            [out.fy[c][b0], out.fy[c][b1]] = r.fy[c].0;
            [out.fvx[c][b0], out.fvx[c][b1]] = r.fvx[c].0;
            [out.fvy[c][b0], out.fvy[c][b1]] = r.fvy[c].0;
        }
        [out.strain_energy[b0], out.strain_energy[b1]] = r.strain_energy.0;
    }
}

impl BlockForces {
    /// Lane `b` from one triangle's forces.
    #[inline(always)]
    pub fn set(&mut self, b: usize, r: &TriangleForces) {
        for c in 0..3 {
            self.fx[c][b] = r.fx[c];
            self.fy[c][b] = r.fy[c];
            self.fvx[c][b] = r.fvx[c];
            self.fvy[c][b] = r.fvy[c];
        }
        self.strain_energy[b] = r.strain_energy;
    }
}

/// Cauchy stress [σxx, σyy, σxy] (Pa) of the elastic part: σ = J⁻¹ F S Fᵀ.
pub fn cauchy_stress(k: &TriangleConst, x: [f64; 3], y: [f64; 3]) -> [f64; 3] {
    let [f00, f01, f10, f11] = deformation_gradient(k, x, y);
    let e00 = 0.5 * (f00 * f00 + f10 * f10 - 1.0);
    let e11 = 0.5 * (f01 * f01 + f11 * f11 - 1.0);
    let e01 = 0.5 * (f00 * f01 + f10 * f11);
    let tr = e00 + e11;
    let s = nalgebra::Matrix2::new(
        k.lambda * tr + 2.0 * k.mu * e00,
        2.0 * k.mu * e01,
        2.0 * k.mu * e01,
        k.lambda * tr + 2.0 * k.mu * e11,
    );
    let f = nalgebra::Matrix2::new(f00, f01, f10, f11);
    let sigma = f * s * f.transpose() / f.determinant();
    [sigma[(0, 0)], sigma[(1, 1)], sigma[(0, 1)]]
}

/// Smallest altitude of triangle `t` in the initial mesh, m (the time-step length scale).
pub fn min_altitude(mesh: &FdemMesh, t: usize) -> f64 {
    let [a, b, c] = FdemMesh::tri_nodes(t);
    let p = |i: usize| (mesh.node_x[i], mesh.node_y[i]);
    let (pa, pb, pc) = (p(a), p(b), p(c));
    let len = |u: (f64, f64), v: (f64, f64)| (v.0 - u.0).hypot(v.1 - u.1);
    let longest = len(pa, pb).max(len(pb, pc)).max(len(pc, pa));
    2.0 * mesh.triangle_area(t) / longest
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_block_gives_the_bits_of_one_triangle_at_a_time() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        let n = 3 * TRI_BLOCK;
        let mut r = |scale: f64| -> f64 { scale * rng.random_range(-1.0..1.0) };
        // Distorted, moving triangles; one of them undamped (η = 0 takes the other select).
        let k: Vec<TriangleConst> = (0..TRI_BLOCK)
            .map(|b| TriangleConst {
                xinv: [1e3 + r(100.0), r(100.0), r(100.0), 1e3 + r(100.0)],
                volume: 1e-7 * (1.0 + r(0.5)),
                lambda: 30e9 * (1.0 + r(0.5)),
                mu: 25e9 * (1.0 + r(0.5)),
                eta: if b == 3 { 0.0 } else { 1e3 * (1.0 + r(0.5)) },
            })
            .collect();
        let mut coords = |scale: f64| -> Vec<f64> {
            (0..n)
                .map(|i| [0.0, 1e-3, 0.0][i % 3] * (scale / 1e-3) + r(1e-5 * scale))
                .collect()
        };
        let (x, y, vx, vy) = (coords(1e-3), coords(1e-3), coords(1.0), coords(1.0));
        let mut out = BlockForces::default();
        triangle_block(&k, &x, &y, &vx, &vy, &mut out);
        for b in 0..TRI_BLOCK {
            let c = |v: &[f64]| [v[3 * b], v[3 * b + 1], v[3 * b + 2]];
            let one = triangle_forces(&k[b], c(&x), c(&y), c(&vx), c(&vy));
            let mut lane = BlockForces::default();
            lane.set(b, &one);
            for corner in 0..3 {
                for (got, want) in [
                    (out.fx[corner][b], lane.fx[corner][b]),
                    (out.fy[corner][b], lane.fy[corner][b]),
                    (out.fvx[corner][b], lane.fvx[corner][b]),
                    (out.fvy[corner][b], lane.fvy[corner][b]),
                ] {
                    assert_eq!(
                        got.to_bits(),
                        want.to_bits(),
                        "triangle {b} corner {corner}"
                    );
                }
            }
            assert_eq!(out.strain_energy[b].to_bits(), one.strain_energy.to_bits());
            assert!(one.fx.iter().all(|f| f.is_finite() && *f != 0.0));
        }
        // The undamped triangle has no viscous force.
        assert!(out.fvx.iter().all(|c| c[3] == 0.0));
    }
}
