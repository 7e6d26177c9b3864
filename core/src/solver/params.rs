//! Numerical parameters and material constants of the solver, in SI units.
//!
//! [`SolverParams`] holds every numerical knob (one struct, one `Default`, the scene's
//! `numerics` section converted once); [`Materials`] holds the elastic constants of each phase and
//! the joint laws, converted from the scene's GPa / MPa / degrees.

use crate::scene::{JointLaw, Phase, Scene};

/// All numerical parameters of one simulation (docs/physics.md §3, §4, §6). SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct SolverParams {
    /// Joint penalty p as a multiple of the largest Young's modulus, – (default 20).
    pub penalty_factor: f64,
    /// Δt = time_step_safety · Δt_crit, – (default 0.3).
    pub time_step_safety: f64,
    /// Viscous damping as a multiple of η = 2h√(Eρ), – (default 1).
    pub damping_factor: f64,
    /// Density multiplier k² for mass scaling, – (default 1: none).
    pub mass_scaling: f64,
    /// Selective mass scaling: triangles whose own stable step is below this quantile of the
    /// mesh's get the density that lifts their step to it, – (default 0: off).
    pub selective_mass_quantile: f64,
    /// Joints may soften and break (default true).
    pub fracture: bool,
    /// Contact between broken pieces and platens (default true; inert without a contact model).
    pub contact: bool,
    /// Coulomb friction μ between broken pieces in contact, – (default 0.5; from a scene: tan φ
    /// of the homophase grain-boundary law).
    pub contact_friction: f64,
    /// Out-of-plane thickness t, m (default 1).
    pub thickness_m: f64,
    /// Body-force acceleration (gravity), m/s² (default 0).
    pub gravity_m_s2: [f64; 2],
    /// Steps between energy budgets and instability checks, – (default 100).
    pub energy_interval: u64,
    /// Relative energy excess over the work done that counts as an instability, – (default 0.05).
    pub instability_tolerance: f64,
    /// Use this Δt (s) instead of safety · Δt_crit (default none). For stability studies.
    pub time_step_override_s: Option<f64>,
}

impl Default for SolverParams {
    fn default() -> Self {
        Self {
            penalty_factor: 20.0,
            time_step_safety: 0.3,
            damping_factor: 1.0,
            mass_scaling: 1.0,
            selective_mass_quantile: 0.0,
            fracture: true,
            contact: true,
            contact_friction: 0.5,
            thickness_m: 1.0,
            gravity_m_s2: [0.0, 0.0],
            energy_interval: 100,
            instability_tolerance: 0.05,
            time_step_override_s: None,
        }
    }
}

impl SolverParams {
    /// The parameters of a scene: its `numerics`, with fracture off for `elastic` tests.
    pub fn from_scene(scene: &Scene) -> Self {
        let n = &scene.numerics;
        Self {
            penalty_factor: n.penalty_factor,
            time_step_safety: n.time_step_safety,
            damping_factor: n.damping_factor,
            mass_scaling: n.mass_scaling,
            selective_mass_quantile: n.selective_mass_scaling,
            fracture: n.fracture && scene.test.kind != crate::scene::TestKind::Elastic,
            contact: n.contact,
            contact_friction: scene
                .boundaries
                .homophase
                .friction_angle_deg
                .to_radians()
                .tan(),
            ..Self::default()
        }
    }
}

/// Elastic constants of one phase, SI (plane strain).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseMaterial {
    /// Density as used for the mass, kg/m³ (already multiplied by the mass scaling).
    pub density_kg_m3: f64,
    /// Young's modulus E, Pa.
    pub youngs_modulus_pa: f64,
    /// Poisson's ratio ν, –.
    pub poisson_ratio: f64,
}

impl PhaseMaterial {
    /// Lamé's first parameter λ = Eν/((1+ν)(1−2ν)), Pa (plane strain uses the 3D constants).
    pub fn lambda_pa(&self) -> f64 {
        let (e, nu) = (self.youngs_modulus_pa, self.poisson_ratio);
        e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
    }

    /// Shear modulus μ = E/(2(1+ν)), Pa.
    pub fn mu_pa(&self) -> f64 {
        self.youngs_modulus_pa / (2.0 * (1.0 + self.poisson_ratio))
    }

    /// Plane-strain P-wave speed c_p = √((λ+2μ)/ρ), m/s.
    pub fn p_wave_speed_m_s(&self) -> f64 {
        ((self.lambda_pa() + 2.0 * self.mu_pa()) / self.density_kg_m3).sqrt()
    }
}

/// A joint law in SI units (docs/physics.md §4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CohesiveLaw {
    /// Tensile strength f_t, Pa.
    pub tensile_strength_pa: f64,
    /// Cohesion c, Pa.
    pub cohesion_pa: f64,
    /// tan φ of the friction angle, –.
    pub tan_friction: f64,
    /// Mode I fracture energy G_I, J/m².
    pub fracture_energy_i_j_m2: f64,
    /// Mode II fracture energy G_II, J/m².
    pub fracture_energy_ii_j_m2: f64,
}

impl From<&JointLaw> for CohesiveLaw {
    fn from(j: &JointLaw) -> Self {
        Self {
            tensile_strength_pa: j.tensile_strength_mpa * 1e6,
            cohesion_pa: j.cohesion_mpa * 1e6,
            tan_friction: j.friction_angle_deg.to_radians().tan(),
            fracture_energy_i_j_m2: j.fracture_energy_i_j_m2,
            fracture_energy_ii_j_m2: j.fracture_energy_ii_j_m2,
        }
    }
}

/// Elastic constants of every phase and the joint law of every boundary kind.
#[derive(Debug, Clone, PartialEq)]
pub struct Materials {
    /// One entry per scene phase (index = `tri_phase`).
    pub phases: Vec<PhaseMaterial>,
    /// Intraphase joint law of each phase (same index).
    pub phase_joints: Vec<CohesiveLaw>,
    /// Law of joints between grains of one mineral.
    pub homophase: CohesiveLaw,
    /// Law of joints between minerals.
    pub interphase: CohesiveLaw,
}

impl Materials {
    /// Convert the scene's phases and boundaries to SI; densities are multiplied by
    /// `mass_scaling` (docs/physics.md §6).
    pub fn from_scene(scene: &Scene, mass_scaling: f64) -> Self {
        let phase = |p: &Phase| PhaseMaterial {
            density_kg_m3: p.density_kg_m3 * mass_scaling,
            youngs_modulus_pa: p.youngs_modulus_gpa * 1e9,
            poisson_ratio: p.poisson_ratio,
        };
        Self {
            phases: scene.phases.iter().map(phase).collect(),
            phase_joints: scene
                .phases
                .iter()
                .map(|p| CohesiveLaw::from(&p.joint()))
                .collect(),
            homophase: CohesiveLaw::from(&scene.boundaries.homophase),
            interphase: CohesiveLaw::from(&scene.boundaries.interphase),
        }
    }

    /// One phase and all joints with the same law: the usual verification set-up.
    pub fn single(phase: PhaseMaterial, joint: CohesiveLaw) -> Self {
        Self {
            phases: vec![phase],
            phase_joints: vec![joint],
            homophase: joint,
            interphase: joint,
        }
    }

    /// Largest Young's modulus of all phases, Pa (the penalty's reference, docs/physics.md §4).
    pub fn max_youngs_modulus_pa(&self) -> f64 {
        self.phases
            .iter()
            .map(|p| p.youngs_modulus_pa)
            .fold(0.0, f64::max)
    }
}
