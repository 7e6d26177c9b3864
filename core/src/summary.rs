//! The result of one realization (`summary.json`, SPEC.md "Summary"), shared by the worker that
//! writes it and the server that stores and aggregates it.

use serde::{Deserialize, Serialize};

/// Layout version of `summary.json`.
pub const SUMMARY_VERSION: u32 = 1;

/// Broken-joint counts of one boundary kind, by failure mode (PHYSICS.md §4).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct ModeCounts {
    /// Opening only: slip never passed its peak.
    pub mode_i: u64,
    /// Sliding only: opening never passed its peak.
    pub mode_ii: u64,
    /// Both.
    pub mixed: u64,
}

impl ModeCounts {
    /// All modes together.
    pub fn total(&self) -> u64 {
        self.mode_i + self.mode_ii + self.mixed
    }
}

/// Broken-joint counts by boundary kind and mode.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct CrackCounts {
    /// Inside grains.
    pub intraphase: ModeCounts,
    /// Between grains of one mineral.
    pub homophase: ModeCounts,
    /// Between minerals.
    pub interphase: ModeCounts,
    /// Sum of all nine counts.
    pub total: u64,
}

impl CrackCounts {
    /// Recompute `total` from the nine counts.
    pub fn with_total(mut self) -> Self {
        self.total = self.intraphase.total() + self.homophase.total() + self.interphase.total();
        self
    }
}

/// The energy budget, J (per metre of thickness), each term accumulated directly.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct EnergyBudget {
    /// Work done by platens, confinement and body forces.
    pub external_j: f64,
    /// Elastic energy stored in triangles and joints.
    pub strain_j: f64,
    /// Kinetic energy.
    pub kinetic_j: f64,
    /// Dissipated by viscous damping.
    pub damping_j: f64,
    /// Dissipated by joint softening.
    pub fracture_j: f64,
    /// Dissipated by contact friction.
    pub friction_j: f64,
    /// Stored in contact penalties.
    pub contact_j: f64,
    /// |external − Σ others| / max(external, Σ others).
    pub balance_error: f64,
}

/// `summary.json` (SPEC.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Summary {
    /// Always [`SUMMARY_VERSION`].
    pub version: u32,
    /// Test kind (`ucs`, ...).
    pub test: String,
    /// Scene seed.
    pub seed: u64,
    /// Realization index.
    pub realization: u64,
    /// Number of grains.
    pub grains: u64,
    /// Number of triangles.
    pub triangles: u64,
    /// Number of cohesive elements.
    pub cohesive_elements: u64,
    /// Number of nodes.
    pub nodes: u64,
    /// Explicit steps taken.
    pub steps: u64,
    /// Time step, s.
    pub time_step_s: f64,
    /// Mass added by `numerics.selective_mass_scaling`, as a fraction of the specimen's mass
    /// (0 when off; absent in summaries from before it existed).
    #[serde(default)]
    pub added_mass_fraction: f64,
    /// Wall time of the whole realization, s.
    pub wall_s: f64,
    /// (triangles + cohesive elements) × steps / solver wall time.
    pub element_steps_per_s: f64,
    /// UCS, Brazilian tensile strength, peak deviatoric or tensile stress, MPa.
    pub peak_stress_mpa: f64,
    /// Axial strain at the peak.
    pub strain_at_peak: f64,
    /// Young's modulus (uniaxial-stress equivalent), GPa.
    pub youngs_modulus_gpa: f64,
    /// Poisson's ratio (uniaxial-stress equivalent).
    pub poisson_ratio: f64,
    /// Crack initiation stress, MPa (null when no crack formed).
    pub crack_initiation_mpa: Option<f64>,
    /// Crack damage stress, MPa (null when the volumetric strain never reversed).
    pub crack_damage_mpa: Option<f64>,
    /// Broken joints by kind and mode.
    pub cracks: CrackCounts,
    /// Energy budget at the end of the run.
    pub energy: EnergyBudget,
    /// Why the run ended: `post_peak_drop`, `max_axial_strain`, `cancelled`, ...
    pub stopped_because: String,
    /// The complete scene with every default filled in.
    pub scene: serde_json::Value,
    /// Version of grainfrac-core that computed this.
    pub core_version: String,
}

/// Version of this crate, echoed into every output.
pub const CORE_VERSION: &str = env!("CARGO_PKG_VERSION");
