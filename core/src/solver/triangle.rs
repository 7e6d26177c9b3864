//! Constant-strain triangles at finite strain (PHYSICS.md §3; Munjiza 2004, ch. 4).
//!
//! Kinematics: F = [x1−x0, x2−x0]·[X1−X0, X2−X0]⁻¹, the inverse initial edge matrix is
//! precomputed per triangle. Green–Lagrange strain E = ½(FᵀF − I), Saint-Venant–Kirchhoff
//! stress S = λ tr(E) I + 2μE with the plane-strain Lamé constants, viscous stress S_v = η Ė
//! (Ė = ½(ḞᵀF + FᵀḞ), the material form of η·D, dissipative by construction), first
//! Piola–Kirchhoff P = F(S + S_v). Nodal forces f_i = −A₀ t · P · ∇N_i with ∇N the reference
//! shape-function gradients; this equals Munjiza's ½σ·n_i on the current edges.

use crate::topology::FdemMesh;

use super::params::PhaseMaterial;

/// Precomputed constants of one triangle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangleConst {
    /// Inverse initial edge matrix, row-major [m⁻¹]: rows are ∇N₁ and ∇N₂ in the reference.
    pub xinv: [f64; 4],
    /// Initial area times thickness, m³.
    pub volume: f64,
    /// Lamé λ, Pa.
    pub lambda: f64,
    /// Shear modulus μ, Pa.
    pub mu: f64,
    /// Viscosity η = damping_factor · 2h√(Eρ), Pa·s, with h = √(2A₀).
    pub eta: f64,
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

/// Forces of one triangle on its three nodes.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TriangleForces {
    /// Total (elastic + viscous) force on each corner, N: x components.
    pub fx: [f64; 3],
    /// y components, N.
    pub fy: [f64; 3],
    /// Viscous part only, x, N (for the damping dissipation).
    pub fvx: [f64; 3],
    /// Viscous part only, y, N.
    pub fvy: [f64; 3],
    /// Stored elastic energy, J.
    pub strain_energy: f64,
}

/// Deformation gradient F (row-major) of a triangle from its corner positions.
#[inline(always)]
pub fn deformation_gradient(k: &TriangleConst, x: [f64; 3], y: [f64; 3]) -> [f64; 4] {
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
pub fn triangle_forces(
    k: &TriangleConst,
    x: [f64; 3],
    y: [f64; 3],
    vx: [f64; 3],
    vy: [f64; 3],
) -> TriangleForces {
    let [f00, f01, f10, f11] = deformation_gradient(k, x, y);
    // Green–Lagrange strain.
    let e00 = 0.5 * (f00 * f00 + f10 * f10 - 1.0);
    let e11 = 0.5 * (f01 * f01 + f11 * f11 - 1.0);
    let e01 = 0.5 * (f00 * f01 + f10 * f11);
    let tr = e00 + e11;
    let s00 = k.lambda * tr + 2.0 * k.mu * e00;
    let s11 = k.lambda * tr + 2.0 * k.mu * e11;
    let s01 = 2.0 * k.mu * e01;
    let strain_energy =
        k.volume * (0.5 * k.lambda * tr * tr + k.mu * (e00 * e00 + e11 * e11 + 2.0 * e01 * e01));
    // Viscous stress from the strain rate.
    let (mut v00, mut v01, mut v11) = (0.0, 0.0, 0.0);
    if k.eta > 0.0 {
        let [d00, d01, d10, d11] = deformation_gradient(k, vx, vy);
        // Ė = ½(ḞᵀF + FᵀḞ)
        let r00 = f00 * d00 + f10 * d10;
        let r11 = f01 * d01 + f11 * d11;
        let r01 = 0.5 * (d00 * f01 + d10 * f11 + f00 * d01 + f10 * d11);
        v00 = k.eta * r00;
        v11 = k.eta * r11;
        v01 = k.eta * r01;
    }
    let [a, b, c, d] = k.xinv;
    // Reference gradients: ∇N1 = (a, b), ∇N2 = (c, d), ∇N0 = −∇N1 − ∇N2.
    let g = [(-a - c, -b - d), (a, b), (c, d)];
    let mut out = TriangleForces {
        strain_energy,
        ..TriangleForces::default()
    };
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
