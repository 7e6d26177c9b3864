//! The result of one realization (`summary.json`, docs/design.md §5.1), shared by the worker that
//! writes it and the server that stores and aggregates it.

use serde::{Deserialize, Serialize};

/// Layout version of `summary.json`.
pub const SUMMARY_VERSION: u32 = 1;

/// Broken-joint counts of one boundary kind, by failure mode (docs/physics.md §4).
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
    /// All kinds together, by mode.
    pub fn by_mode(&self) -> ModeCounts {
        let kinds = [&self.intraphase, &self.homophase, &self.interphase];
        ModeCounts {
            mode_i: kinds.iter().map(|m| m.mode_i).sum(),
            mode_ii: kinds.iter().map(|m| m.mode_ii).sum(),
            mixed: kinds.iter().map(|m| m.mixed).sum(),
        }
    }

    /// Recompute `total` from the nine counts.
    pub fn with_total(mut self) -> Self {
        self.total = self.intraphase.total() + self.homophase.total() + self.interphase.total();
        self
    }
}

/// Cracks of one Kranz type (docs/physics.md §4.7): how many, and their total initial length.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct KranzCount {
    /// Connected cracks of this type.
    pub cracks: u64,
    /// Sum of their joints' initial lengths, mm.
    pub length_mm: f64,
}

/// Connected cracks by Kranz type (docs/physics.md §4.7).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct KranzCounts {
    /// Along grain boundaries only.
    pub grain_boundary: KranzCount,
    /// Inside one grain, reaching at most one boundary point.
    pub intragranular: KranzCount,
    /// Inside one grain, from boundary to boundary.
    pub intergranular: KranzCount,
    /// Through the interiors of two or more grains.
    pub transgranular: KranzCount,
}

impl KranzCounts {
    /// The four types in order: grain-boundary, intragranular, intergranular, transgranular.
    pub fn all(&self) -> [&KranzCount; 4] {
        [
            &self.grain_boundary,
            &self.intragranular,
            &self.intergranular,
            &self.transgranular,
        ]
    }

    /// All cracks.
    pub fn total(&self) -> u64 {
        self.all().iter().map(|k| k.cracks).sum()
    }
}

/// The cracks present at one state of a test (docs/physics.md §8.7).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct CrackState {
    /// Simulated time of the curve sample, s.
    pub time_s: f64,
    /// Axial strain of the sample, –.
    pub axial_strain: f64,
    /// Stress of the sample (deviator for biaxial), MPa.
    pub stress_mpa: f64,
    /// Broken joints by kind and mode (by dissipated energy).
    pub joints: CrackCounts,
    /// Connected cracks by Kranz type.
    pub kranz: KranzCounts,
}

/// The cracks at crack initiation, crack damage, the peak and the stop (each null where the
/// state is not defined: no CI or CD measured, an empty curve).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct CrackStates {
    /// At the crack initiation sample (`crack_initiation_mpa`).
    pub crack_initiation: Option<CrackState>,
    /// At the crack damage sample (`crack_damage_mpa`).
    pub crack_damage: Option<CrackState>,
    /// At the peak sample.
    pub peak: Option<CrackState>,
    /// At the last sample (the stop).
    pub stop: Option<CrackState>,
}

impl CrackStates {
    /// The four states with their names, in order.
    pub fn named(&self) -> [(&'static str, Option<&CrackState>); 4] {
        [
            ("crack_initiation", self.crack_initiation.as_ref()),
            ("crack_damage", self.crack_damage.as_ref()),
            ("peak", self.peak.as_ref()),
            ("stop", self.stop.as_ref()),
        ]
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

/// `summary.json` (docs/design.md).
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
    /// Young's modulus (uniaxial-stress equivalent), GPa; null where the test does not measure
    /// it (Brazilian disc).
    pub youngs_modulus_gpa: Option<f64>,
    /// Poisson's ratio (uniaxial-stress equivalent); null where not measured.
    pub poisson_ratio: Option<f64>,
    /// Crack initiation stress from the crack volumetric strain, MPa (docs/physics.md §8.3;
    /// null where the test has no volumetric strain or it never departs).
    pub crack_initiation_mpa: Option<f64>,
    /// Crack initiation stress from the lateral-strain response, MPa (second estimate; null
    /// where not measured).
    #[serde(default)]
    pub crack_initiation_lsr_mpa: Option<f64>,
    /// Stress at which 1 % of the final broken joints had broken, MPa (the first-cracks
    /// count, every test; null when nothing broke).
    #[serde(default)]
    pub crack_initiation_count_mpa: Option<f64>,
    /// Crack damage stress: the reversal of the volumetric strain, MPa (null when it never
    /// reversed).
    pub crack_damage_mpa: Option<f64>,
    /// Broken joints at the stop by kind and mode (mode by dissipated energy).
    pub cracks: CrackCounts,
    /// The same joints labelled as Y-Geo does (which of opening and slip passed its peak).
    #[serde(default)]
    pub cracks_ygeo: CrackCounts,
    /// Deciles of the broken joints' mode mixity β (0 %, 10 %, …, 100 %), null when nothing
    /// broke.
    #[serde(default)]
    pub mode_mixity_deciles: Option<Vec<f64>>,
    /// Cracks at CI, CD, the peak and the stop.
    #[serde(default)]
    pub crack_states: CrackStates,
    /// Energy budget at the end of the run.
    pub energy: EnergyBudget,
    /// The largest energy balance error of the curve samples (those with at least 1 % of the
    /// final work put in), –: the end of a run can hide a larger error on the way.
    #[serde(default)]
    pub max_balance_error: f64,
    /// The largest kinetic energy over work put in of the samples up to the peak (the same
    /// samples), –: a quasi-static check of the loading.
    #[serde(default)]
    pub max_kinetic_ratio_before_peak: f64,
    /// Why the run ended: `post_peak_drop`, `max_axial_strain`, `cancelled`, ...
    #[cfg_attr(feature = "openapi", schema(value_type = String))]
    pub stopped_because: StopReason,
    /// The complete scene with every default filled in.
    pub scene: serde_json::Value,
    /// Version of grainfrac-core that computed this.
    pub core_version: String,
}

/// Why a run ended (`stopped_because` in `summary.json`), written as its snake_case name.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum StopReason {
    /// `post_peak_drop`: past the peak, the stress fell below `stop_after_peak_fraction` of it.
    PostPeakDrop,
    /// `max_axial_strain`: the axial strain reached `loading.max_axial_strain`.
    MaxAxialStrain,
    /// `max_steps`: the caller's step limit.
    MaxSteps,
    /// `cancelled`: the caller cancelled the run.
    Cancelled,
    /// `energy_growth_after_peak`: the solver's instability check fired after the peak.
    EnergyGrowthAfterPeak,
    /// Any other reason, in its own words: a caller's hook, or a summary from elsewhere.
    Other(String),
}

impl StopReason {
    /// The name written into `summary.json`.
    pub fn as_str(&self) -> &str {
        match self {
            StopReason::PostPeakDrop => "post_peak_drop",
            StopReason::MaxAxialStrain => "max_axial_strain",
            StopReason::MaxSteps => "max_steps",
            StopReason::Cancelled => "cancelled",
            StopReason::EnergyGrowthAfterPeak => "energy_growth_after_peak",
            StopReason::Other(s) => s,
        }
    }
}

impl From<&str> for StopReason {
    /// The reason named `s` ([`StopReason::Other`] for a name that is none of the others').
    fn from(s: &str) -> Self {
        match s {
            "post_peak_drop" => StopReason::PostPeakDrop,
            "max_axial_strain" => StopReason::MaxAxialStrain,
            "max_steps" => StopReason::MaxSteps,
            "cancelled" => StopReason::Cancelled,
            "energy_growth_after_peak" => StopReason::EnergyGrowthAfterPeak,
            other => StopReason::Other(other.to_string()),
        }
    }
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl PartialEq<str> for StopReason {
    fn eq(&self, other: &str) -> bool {
        self.as_str() == other
    }
}

impl PartialEq<&str> for StopReason {
    fn eq(&self, other: &&str) -> bool {
        self.as_str() == *other
    }
}

impl Serialize for StopReason {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.as_str())
    }
}

impl<'de> Deserialize<'de> for StopReason {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let name = std::borrow::Cow::<'de, str>::deserialize(deserializer)?;
        Ok(StopReason::from(name.as_ref()))
    }
}

/// Version of this crate, echoed into every output.
pub const CORE_VERSION: &str = env!("CARGO_PKG_VERSION");

#[cfg(test)]
mod tests {
    use super::StopReason;

    #[test]
    fn a_stop_reason_is_its_snake_case_name_in_json_and_back() {
        for (reason, name) in [
            (StopReason::PostPeakDrop, "post_peak_drop"),
            (StopReason::MaxAxialStrain, "max_axial_strain"),
            (StopReason::MaxSteps, "max_steps"),
            (StopReason::Cancelled, "cancelled"),
            (
                StopReason::EnergyGrowthAfterPeak,
                "energy_growth_after_peak",
            ),
            (
                StopReason::Other("interface broken".into()),
                "interface broken",
            ),
        ] {
            let json = serde_json::to_string(&reason).unwrap();
            assert_eq!(json, format!("\"{name}\""));
            assert_eq!(serde_json::from_str::<StopReason>(&json).unwrap(), reason);
            assert_eq!(reason.to_string(), name);
            assert_eq!(StopReason::from(name), reason);
        }
    }
}
