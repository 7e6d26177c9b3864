//! Closed-form answers the verification tests check against (docs/physics.md §4, §7, §8).

use std::f64::consts::PI;

/// Plane-strain Lamé constants (λ, μ) of (E, ν), Pa.
pub fn lame(e: f64, nu: f64) -> (f64, f64) {
    (
        e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)),
        e / (2.0 * (1.0 + nu)),
    )
}

/// Saint-Venant–Kirchhoff Cauchy stress [σxx, σyy, σxy] (Pa) for a uniform deformation gradient
/// F (row-major) in plane strain.
pub fn svk_cauchy_stress(f: [f64; 4], e: f64, nu: f64) -> [f64; 3] {
    let (lam, mu) = lame(e, nu);
    let f = nalgebra::Matrix2::new(f[0], f[1], f[2], f[3]);
    let strain = 0.5 * (f.transpose() * f - nalgebra::Matrix2::identity());
    let s = nalgebra::Matrix2::identity() * (lam * strain.trace()) + strain * (2.0 * mu);
    let sigma = f * s * f.transpose() / f.determinant();
    [sigma[(0, 0)], sigma[(1, 1)], sigma[(0, 1)]]
}

/// Plane-strain uniaxial-stress slope M = E/(1−ν²), Pa (docs/physics.md §8).
pub fn plane_strain_modulus(e: f64, nu: f64) -> f64 {
    e / (1.0 - nu * nu)
}

/// Plane-strain lateral ratio ν' = ν/(1−ν) (docs/physics.md §8).
pub fn plane_strain_lateral_ratio(nu: f64) -> f64 {
    nu / (1.0 - nu)
}

/// Uniaxial-stress equivalents (E, ν) of a measured plane-strain slope M and lateral ratio ν':
/// ν = ν'/(1+ν'), E = M(1−ν²) (docs/physics.md §8).
pub fn uniaxial_equivalents(m: f64, nu_prime: f64) -> (f64, f64) {
    let nu = nu_prime / (1.0 + nu_prime);
    (m * (1.0 - nu * nu), nu)
}

/// Joint compliance of a structured mesh of Δa × Δb cells (one diagonal each) loaded in uniaxial
/// stress along the Δb side, with joints on every edge of equal normal and shear penalty p:
/// the joints across the load (length Δa) and the diagonals each add σ²Δa²/(2p) of energy per
/// cell, so 1/M_app = 1/M + 2Δa/(pΔb) (docs/physics.md §4.8 for this mesh).
pub fn joint_compliant_modulus(m: f64, penalty_pa: f64, da_over_db: f64) -> f64 {
    1.0 / (1.0 / m + 2.0 * da_over_db / penalty_pa)
}

/// The inverse of [`joint_compliant_modulus`]: the joint-free slope of a measured one.
pub fn remove_joint_compliance(m_app: f64, penalty_pa: f64, da_over_db: f64) -> f64 {
    1.0 / (1.0 / m_app - 2.0 * da_over_db / penalty_pa)
}

/// Stress behind a plane wave started by a velocity step v₀ at a free end: σ = ρ c v₀, Pa.
pub fn wave_stress(density: f64, wave_speed: f64, v0: f64) -> f64 {
    density * wave_speed * v0
}

/// Brazilian disc (diameter D, thickness t, load P): centre stresses (σxx, σyy), Pa, tension
/// positive: 2P/(πDt) and −6P/(πDt) (docs/physics.md §7.4).
pub fn brazilian_centre(p: f64, d: f64, t: f64) -> (f64, f64) {
    let s = 2.0 * p / (PI * d * t);
    (s, -3.0 * s)
}

/// σxx along the loaded disc's horizontal diameter at distance x from the centre, Pa.
pub fn brazilian_horizontal_sxx(p: f64, d: f64, t: f64, x: f64) -> f64 {
    let r = (d * d - 4.0 * x * x) / (d * d + 4.0 * x * x);
    2.0 * p / (PI * d * t) * r * r
}

/// σxx (Pa) anywhere in the disc under two opposite point loads at (0, ±D/2), by superposing
/// the two Flamant solutions and the uniform tension that frees the rim (Frocht):
/// σxx = −(2P/πt)·[x²(R−y)/r₁⁴ + x²(R+y)/r₂⁴ − 1/D], r₁,₂² = x² + (R ∓ y)².
pub fn brazilian_sxx(p: f64, d: f64, t: f64, x: f64, y: f64) -> f64 {
    let r = d / 2.0;
    let r1 = x * x + (r - y) * (r - y);
    let r2 = x * x + (r + y) * (r + y);
    -2.0 * p / (PI * t) * (x * x * (r - y) / (r1 * r1) + x * x * (r + y) / (r2 * r2) - 1.0 / d)
}

/// Peak shear strength of a joint under normal compression σ_n < 0: c − σ_n tan φ, Pa.
pub fn joint_shear_strength(cohesion: f64, sigma_n: f64, tan_phi: f64) -> f64 {
    cohesion - sigma_n.min(0.0) * tan_phi
}

/// Fracture energy a mode I crack of `length` dissipates: G_I · length · t, J, plus what the
/// joint stored at its peak, (2/3) f_t o_p per unit area with o_p = 2h f_t/p (docs/physics.md §4).
pub fn mode_i_dissipation(g_i: f64, ft: f64, h: f64, penalty: f64, length: f64, t: f64) -> f64 {
    let op = 2.0 * h * ft / penalty;
    (g_i + 2.0 / 3.0 * ft * op) * length * t
}

/// Distance a block sliding on a flat with friction μ stops in from speed v₀: v₀²/(2μg), m.
pub fn friction_stopping_distance(v0: f64, mu: f64, g: f64) -> f64 {
    v0 * v0 / (2.0 * mu * g)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniaxial_equivalents_invert_the_plane_strain_conversion() {
        let (e, nu) = (69e9, 0.26);
        let (e2, nu2) =
            uniaxial_equivalents(plane_strain_modulus(e, nu), plane_strain_lateral_ratio(nu));
        assert!((e2 / e - 1.0).abs() < 1e-12 && (nu2 - nu).abs() < 1e-12);
    }

    #[test]
    fn compliance_correction_inverts() {
        let m = joint_compliant_modulus(70e9, 1.4e12, 1.0);
        assert!((m / 70e9 - 1.0 / 1.1).abs() < 1e-12);
        assert!((remove_joint_compliance(m, 1.4e12, 1.0) / 70e9 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn brazilian_profile_matches_centre() {
        let (sxx, syy) = brazilian_centre(1e6, 0.05, 1.0);
        assert!((brazilian_horizontal_sxx(1e6, 0.05, 1.0, 0.0) - sxx).abs() < 1e-6);
        assert!((syy + 3.0 * sxx).abs() < 1e-6);
        assert!(brazilian_horizontal_sxx(1e6, 0.05, 1.0, 0.025).abs() < 1e-9);
        for x in [0.0, 0.004, 0.011, 0.02] {
            let a = brazilian_horizontal_sxx(1e6, 0.05, 1.0, x);
            assert!((brazilian_sxx(1e6, 0.05, 1.0, x, 0.0) - a).abs() < 1e-9 * sxx);
        }
    }
}
