//! The scene: the complete, versioned input of one realization (docs/design.md §4).
//!
//! Field names carry their units at this edge (`_mm`, `_mpa`, `_gpa`, ...); the solver converts
//! to SI once, through the `*_si` helpers. Every optional section has a documented default that is
//! echoed back into the summary, so no hidden default changes a result silently.
//!
//! Parsing and validation report the first problem as a [`SceneError`] naming the dotted field
//! path (`phases[1].area_fraction`), which the CLI prints as one line with exit code 2 and the
//! server returns as a 422.

use serde::{Deserialize, Serialize};

/// The only scene layout version this core reads.
pub const SCENE_VERSION: u32 = 1;

/// A bad scene: which field, and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct SceneError {
    /// Dotted path of the offending field (`""` for the document itself).
    pub field: String,
    /// What is wrong, in words a user can act on.
    pub message: String,
}

impl SceneError {
    /// A new error for `field`.
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }
}

/// One realization's input (docs/design.md). `version` must be 1.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Layout version; must equal [`SCENE_VERSION`].
    pub version: u32,
    /// Which lab test to run.
    pub test: Test,
    /// Specimen geometry.
    pub specimen: Specimen,
    /// Grain structure model.
    pub grains: Grains,
    /// Mineral phases; area fractions sum to 1.
    pub phases: Vec<Phase>,
    /// Joint laws of grain boundaries (intraphase joints take their phase's own law).
    pub boundaries: Boundaries,
    /// Mesh density and quality target.
    pub mesh: MeshSpec,
    /// Platen loading and stopping rules.
    #[serde(default)]
    pub loading: Loading,
    /// Numerical knobs.
    #[serde(default)]
    pub numerics: Numerics,
    /// What to write besides the summary.
    #[serde(default)]
    pub output: Output,
    /// Sweep-level seed of the grain structure.
    pub seed: u64,
    /// Monte Carlo realization index; (seed, realization) fixes the grain structure.
    #[serde(default)]
    pub realization: u64,
}

/// The lab test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Test {
    /// `ucs` | `brazilian` | `biaxial` | `tension` | `elastic`.
    pub kind: TestKind,
}

/// Lab test kinds (docs/physics.md §8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TestKind {
    /// Uniaxial compression between rigid platens.
    Ucs,
    /// Diametral compression of a disc.
    Brazilian,
    /// Confining pressure on the sides, then axial compression.
    Biaxial,
    /// Direct pull.
    Tension,
    /// Uniaxial compression with fracture off.
    Elastic,
}

impl TestKind {
    /// The lowercase name used in JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            TestKind::Ucs => "ucs",
            TestKind::Brazilian => "brazilian",
            TestKind::Biaxial => "biaxial",
            TestKind::Tension => "tension",
            TestKind::Elastic => "elastic",
        }
    }
}

/// Specimen geometry, in millimetres. Plane strain, thickness 1 m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "lowercase", deny_unknown_fields)]
pub enum Specimen {
    /// Axis-aligned rectangle with its lower-left corner at the origin.
    Rectangle {
        /// Width along x, mm.
        width_mm: f64,
        /// Height along y (the loading axis), mm.
        height_mm: f64,
    },
    /// Disc centred at the origin.
    Disc {
        /// Diameter, mm.
        diameter_mm: f64,
    },
}

impl Specimen {
    /// Area in mm² (the disc's exact circle area).
    pub fn area_mm2(&self) -> f64 {
        match *self {
            Specimen::Rectangle {
                width_mm,
                height_mm,
            } => width_mm * height_mm,
            Specimen::Disc { diameter_mm } => {
                std::f64::consts::PI * diameter_mm * diameter_mm / 4.0
            }
        }
    }

    /// Smallest extent (width, height or diameter), mm.
    pub fn min_extent_mm(&self) -> f64 {
        match *self {
            Specimen::Rectangle {
                width_mm,
                height_mm,
            } => width_mm.min(height_mm),
            Specimen::Disc { diameter_mm } => diameter_mm,
        }
    }
}

/// Grain structure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grains {
    /// `voronoi` (grain-based model) or `none` (conventional FDEM, per-triangle minerals).
    pub model: GrainModel,
    /// Mean grain size d, mm; the mean grain area is π d²/4 (docs/physics.md §1). Ignored by `none`
    /// except as a sanity bound.
    pub mean_size_mm: f64,
    /// Neper's 2D short-edge regularization.
    #[serde(default)]
    pub regularization: Regularization,
}

/// Grain model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GrainModel {
    /// Poisson–Voronoi grains, each meshed conformingly.
    Voronoi,
    /// No grains: every triangle gets a mineral at random by area fraction.
    None,
}

/// Neper's 2D regularization parameters. Default: enabled, rsel = 1, max_loops = 2.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Regularization {
    /// Run it at all.
    #[serde(default = "yes")]
    pub enabled: bool,
    /// Relative small-edge length: sel = 0.125 · rsel · √(A/N).
    #[serde(default = "one")]
    pub rsel: f64,
    /// Maximum number of deletion loops.
    #[serde(default = "two")]
    pub max_loops: u32,
}

impl Default for Regularization {
    fn default() -> Self {
        Self {
            enabled: true,
            rsel: 1.0,
            max_loops: 2,
        }
    }
}

/// One mineral phase: elastic constants and the joint law of its grain interiors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Phase {
    /// Mineral name, unique in the scene.
    pub name: String,
    /// Target area fraction in [0, 1]; all phases sum to 1.
    pub area_fraction: f64,
    /// Density, kg/m³.
    pub density_kg_m3: f64,
    /// Young's modulus, GPa.
    pub youngs_modulus_gpa: f64,
    /// Poisson's ratio, in (−1, 0.5).
    pub poisson_ratio: f64,
    /// Intraphase joint tensile strength f_t, MPa.
    pub tensile_strength_mpa: f64,
    /// Intraphase joint cohesion c, MPa.
    pub cohesion_mpa: f64,
    /// Intraphase joint friction angle φ, degrees.
    pub friction_angle_deg: f64,
    /// Mode I fracture energy G_I, J/m².
    pub fracture_energy_i_j_m2: f64,
    /// Mode II fracture energy G_II, J/m².
    pub fracture_energy_ii_j_m2: f64,
}

impl Phase {
    /// The intraphase joint law of this phase.
    pub fn joint(&self) -> JointLaw {
        JointLaw {
            tensile_strength_mpa: self.tensile_strength_mpa,
            cohesion_mpa: self.cohesion_mpa,
            friction_angle_deg: self.friction_angle_deg,
            fracture_energy_i_j_m2: self.fracture_energy_i_j_m2,
            fracture_energy_ii_j_m2: self.fracture_energy_ii_j_m2,
        }
    }
}

/// Strength and toughness of one kind of joint (docs/physics.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointLaw {
    /// Tensile strength f_t, MPa.
    pub tensile_strength_mpa: f64,
    /// Cohesion c, MPa.
    pub cohesion_mpa: f64,
    /// Friction angle φ, degrees.
    pub friction_angle_deg: f64,
    /// Mode I fracture energy G_I, J/m².
    pub fracture_energy_i_j_m2: f64,
    /// Mode II fracture energy G_II, J/m².
    pub fracture_energy_ii_j_m2: f64,
}

/// Grain-boundary joint laws.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Boundaries {
    /// Between two grains of the same mineral.
    pub homophase: JointLaw,
    /// Between two grains of different minerals.
    pub interphase: JointLaw,
}

/// Mesh density and quality.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSpec {
    /// Target element edge length h, mm.
    pub element_size_mm: f64,
    /// Minimum triangle angle the refinement aims for, degrees (default 25; at most 33).
    #[serde(default = "default_min_angle")]
    pub min_angle_deg: f64,
}

/// Platen loading and the stopping rules (docs/physics.md §6, §8).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Loading {
    /// Speed of each platen towards the specimen centre, m/s (default 0.05). Must be > 0.
    #[serde(default = "default_platen_velocity")]
    pub platen_velocity_m_s: f64,
    /// Confining pressure on the free sides (biaxial), MPa (default 0). Must be ≥ 0.
    #[serde(default)]
    pub confinement_mpa: f64,
    /// Stop once the axial stress falls below this fraction of the peak after the peak
    /// (default 0.7).
    #[serde(default = "default_stop_fraction")]
    pub stop_after_peak_fraction: f64,
    /// Stop at this axial strain whatever happens (default 0.02).
    #[serde(default = "default_max_strain")]
    pub max_axial_strain: f64,
    /// How the axial platen speed follows the specimen (default `{"kind": "constant"}`:
    /// `platen_velocity_m_s` throughout). The default is not echoed, so the summaries of scenes
    /// without the field keep their bytes.
    #[serde(default, skip_serializing_if = "LoadingControl::is_constant")]
    pub control: LoadingControl,
}

impl Default for Loading {
    fn default() -> Self {
        Self {
            platen_velocity_m_s: default_platen_velocity(),
            confinement_mpa: 0.0,
            stop_after_peak_fraction: default_stop_fraction(),
            max_axial_strain: default_max_strain(),
            control: LoadingControl::Constant {},
        }
    }
}

/// Axial loading control (docs/physics.md §6.6): what sets the platen speed after the start-up
/// ramp.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum LoadingControl {
    /// `loading.platen_velocity_m_s` throughout (after the cosine start). A struct variant, so
    /// that serde rejects stray fields beside `"kind": "constant"` (it ignores them on a unit
    /// variant).
    Constant {},
    /// A servo on the specimen's damage: `max_speedup` × the nominal speed while no joint
    /// dissipates, slowing smoothly (within `settle_transits`) to the nominal speed as the
    /// fraction of the input power that cracking dissipates grows to
    /// `dissipation_power_fraction`; it never speeds up again.
    Adaptive {
        /// Speed while the specimen is elastic, as a multiple of `platen_velocity_m_s`, in
        /// [1, 100] (default 4).
        #[serde(default = "default_max_speedup")]
        max_speedup: f64,
        /// Fraction of the external power dissipated by fracture at which the speed is back at
        /// nominal, in (0, 1] (default 0.0002).
        #[serde(default = "default_dissipation_power_fraction")]
        dissipation_power_fraction: f64,
        /// Time in which a change of speed is 90 % done, in P-wave transits across the loading
        /// length, in [1, 100] (default 3).
        #[serde(default = "default_settle_transits")]
        settle_transits: f64,
    },
}

impl Default for LoadingControl {
    fn default() -> Self {
        LoadingControl::Constant {}
    }
}

impl LoadingControl {
    /// Whether this is the default, constant speed.
    pub fn is_constant(&self) -> bool {
        *self == LoadingControl::Constant {}
    }
}

/// Numerical knobs (docs/physics.md §4–6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Numerics {
    /// Joint penalty p as a multiple of the largest Young's modulus (default 20).
    #[serde(default = "default_penalty")]
    pub penalty_factor: f64,
    /// Δt = safety · Δt_crit, in (0, 1] (default 0.3).
    #[serde(default = "default_safety")]
    pub time_step_safety: f64,
    /// Viscous damping as a multiple of η = 2h√(Eρ) (default 1).
    #[serde(default = "one")]
    pub damping_factor: f64,
    /// Density scaling k² is applied as ρ·mass_scaling (default 1: none).
    #[serde(default = "one")]
    pub mass_scaling: f64,
    /// Selective mass scaling, a quantile q in [0, 0.5) (default 0: off): every triangle whose
    /// own stable step (docs/physics.md §6 rule of thumb) is below the q-quantile of the mesh's gets
    /// the density that lifts its step to that quantile. A few slivers where grain boundaries
    /// nearly touch otherwise set the step of the whole mesh; the summary reports the mass added.
    #[serde(default)]
    pub selective_mass_scaling: f64,
    /// Joints may break (default true; `elastic` forces false).
    #[serde(default = "yes")]
    pub fracture: bool,
    /// Contact between broken pieces (default true).
    #[serde(default = "yes")]
    pub contact: bool,
}

impl Default for Numerics {
    fn default() -> Self {
        Self {
            penalty_factor: default_penalty(),
            time_step_safety: default_safety(),
            damping_factor: 1.0,
            mass_scaling: 1.0,
            selective_mass_scaling: 0.0,
            fracture: true,
            contact: true,
        }
    }
}

/// Output options.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// Write `result.h5` + `result.xdmf` (default false).
    #[serde(default)]
    pub hdf5: bool,
    /// Number of field snapshots in the HDF5 file (default 20).
    #[serde(default = "default_snapshots")]
    pub snapshots: u32,
}

impl Default for Output {
    fn default() -> Self {
        Self {
            hdf5: false,
            snapshots: default_snapshots(),
        }
    }
}

fn yes() -> bool {
    true
}
fn one() -> f64 {
    1.0
}
fn two() -> u32 {
    2
}
fn default_min_angle() -> f64 {
    25.0
}
fn default_platen_velocity() -> f64 {
    0.05
}
fn default_stop_fraction() -> f64 {
    0.7
}
fn default_max_strain() -> f64 {
    0.02
}
fn default_max_speedup() -> f64 {
    4.0
}
fn default_dissipation_power_fraction() -> f64 {
    2e-4
}
fn default_settle_transits() -> f64 {
    3.0
}
fn default_penalty() -> f64 {
    20.0
}
fn default_safety() -> f64 {
    0.3
}
fn default_snapshots() -> u32 {
    20
}

impl Scene {
    /// Parse and validate a scene from JSON text.
    pub fn from_json_str(text: &str) -> Result<Scene, SceneError> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let scene: Scene = serde_path_to_error::deserialize(de).map_err(|e| {
            let field = e.path().to_string();
            let field = if field == "." { String::new() } else { field };
            SceneError::new(field, strip_position(&e.inner().to_string()))
        })?;
        scene.validate()?;
        Ok(scene)
    }

    /// Parse and validate a scene from a JSON value (the server's sweep points).
    pub fn from_value(value: &serde_json::Value) -> Result<Scene, SceneError> {
        // Going through text keeps one code path and the same error paths as the CLI.
        Scene::from_json_str(&value.to_string())
    }

    /// The scene as a JSON value with every default filled in (echoed into summaries).
    pub fn to_value(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("a scene always serialises")
    }

    /// Check every rule that serde's types cannot express. The first failure wins.
    pub fn validate(&self) -> Result<(), SceneError> {
        if self.version != SCENE_VERSION {
            return Err(SceneError::new(
                "version",
                format!(
                    "unsupported scene version {}, expected {SCENE_VERSION}",
                    self.version
                ),
            ));
        }
        match self.specimen {
            Specimen::Rectangle {
                width_mm,
                height_mm,
            } => {
                positive("specimen.width_mm", width_mm)?;
                positive("specimen.height_mm", height_mm)?;
            }
            Specimen::Disc { diameter_mm } => positive("specimen.diameter_mm", diameter_mm)?,
        }
        match (self.test.kind, &self.specimen) {
            (TestKind::Brazilian, Specimen::Rectangle { .. }) => {
                return Err(SceneError::new(
                    "specimen.shape",
                    "a brazilian test needs a disc specimen",
                ));
            }
            (TestKind::Ucs | TestKind::Biaxial | TestKind::Tension, Specimen::Disc { .. }) => {
                return Err(SceneError::new(
                    "specimen.shape",
                    format!(
                        "a {} test needs a rectangle specimen",
                        self.test.kind.as_str()
                    ),
                ));
            }
            _ => {}
        }
        positive("grains.mean_size_mm", self.grains.mean_size_mm)?;
        if self.grains.mean_size_mm > self.specimen.min_extent_mm() {
            return Err(SceneError::new(
                "grains.mean_size_mm",
                format!(
                    "grain size {} mm is larger than the specimen ({} mm)",
                    self.grains.mean_size_mm,
                    self.specimen.min_extent_mm()
                ),
            ));
        }
        let reg = &self.grains.regularization;
        positive("grains.regularization.rsel", reg.rsel)?;

        positive("mesh.element_size_mm", self.mesh.element_size_mm)?;
        if self.grains.model == GrainModel::Voronoi
            && self.mesh.element_size_mm > self.grains.mean_size_mm
        {
            return Err(SceneError::new(
                "mesh.element_size_mm",
                format!(
                    "element size {} mm is larger than the grain size {} mm",
                    self.mesh.element_size_mm, self.grains.mean_size_mm
                ),
            ));
        }
        if self.mesh.element_size_mm > self.specimen.min_extent_mm() / 4.0 {
            return Err(SceneError::new(
                "mesh.element_size_mm",
                "element size must be at most a quarter of the specimen's smallest extent",
            ));
        }
        in_range("mesh.min_angle_deg", self.mesh.min_angle_deg, 0.0, 33.0)?;

        self.validate_phases()?;
        validate_joint("boundaries.homophase", &self.boundaries.homophase)?;
        validate_joint("boundaries.interphase", &self.boundaries.interphase)?;

        let l = &self.loading;
        positive("loading.platen_velocity_m_s", l.platen_velocity_m_s)?;
        if !(l.confinement_mpa >= 0.0 && l.confinement_mpa.is_finite()) {
            return Err(SceneError::new(
                "loading.confinement_mpa",
                format!(
                    "confinement must be ≥ 0 MPa (compression positive), got {}",
                    l.confinement_mpa
                ),
            ));
        }
        in_range(
            "loading.stop_after_peak_fraction",
            l.stop_after_peak_fraction,
            0.0,
            1.0,
        )?;
        positive("loading.max_axial_strain", l.max_axial_strain)?;
        in_range("loading.max_axial_strain", l.max_axial_strain, 0.0, 0.5)?;
        if let LoadingControl::Adaptive {
            max_speedup,
            dissipation_power_fraction,
            settle_transits,
        } = l.control
        {
            in_range(
                "loading.control.settle_transits",
                settle_transits,
                1.0,
                100.0,
            )?;
            in_range("loading.control.max_speedup", max_speedup, 1.0, 100.0)?;
            positive(
                "loading.control.dissipation_power_fraction",
                dissipation_power_fraction,
            )?;
            in_range(
                "loading.control.dissipation_power_fraction",
                dissipation_power_fraction,
                0.0,
                1.0,
            )?;
        }

        let n = &self.numerics;
        positive("numerics.penalty_factor", n.penalty_factor)?;
        positive("numerics.time_step_safety", n.time_step_safety)?;
        in_range("numerics.time_step_safety", n.time_step_safety, 0.0, 1.0)?;
        if !(n.damping_factor >= 0.0 && n.damping_factor.is_finite()) {
            return Err(SceneError::new("numerics.damping_factor", "must be ≥ 0"));
        }
        if !(n.mass_scaling >= 1.0 && n.mass_scaling.is_finite()) {
            return Err(SceneError::new(
                "numerics.mass_scaling",
                "must be ≥ 1 (1 means none)",
            ));
        }
        if !(0.0..0.5).contains(&n.selective_mass_scaling) {
            return Err(SceneError::new(
                "numerics.selective_mass_scaling",
                "must lie in [0, 0.5) (a quantile of the triangles' stable steps; 0 means none)",
            ));
        }
        Ok(())
    }

    fn validate_phases(&self) -> Result<(), SceneError> {
        if self.phases.is_empty() {
            return Err(SceneError::new("phases", "at least one phase is needed"));
        }
        if self.phases.len() > u16::MAX as usize {
            return Err(SceneError::new("phases", "too many phases"));
        }
        let mut sum = 0.0;
        for (i, p) in self.phases.iter().enumerate() {
            let f = |name: &str| format!("phases[{i}].{name}");
            if p.name.trim().is_empty() {
                return Err(SceneError::new(f("name"), "must not be empty"));
            }
            if self.phases[..i].iter().any(|q| q.name == p.name) {
                return Err(SceneError::new(
                    f("name"),
                    format!("duplicate phase name {:?}", p.name),
                ));
            }
            in_range(&f("area_fraction"), p.area_fraction, 0.0, 1.0)?;
            positive(&f("density_kg_m3"), p.density_kg_m3)?;
            positive(&f("youngs_modulus_gpa"), p.youngs_modulus_gpa)?;
            if !(p.poisson_ratio > -1.0 && p.poisson_ratio < 0.5) {
                return Err(SceneError::new(
                    f("poisson_ratio"),
                    format!("must lie in (-1, 0.5), got {}", p.poisson_ratio),
                ));
            }
            validate_joint(&format!("phases[{i}]"), &p.joint())?;
            sum += p.area_fraction;
        }
        if (sum - 1.0).abs() > 1e-6 {
            return Err(SceneError::new(
                "phases",
                format!("area fractions sum to {sum}, they must sum to 1"),
            ));
        }
        Ok(())
    }
}

fn validate_joint(prefix: &str, j: &JointLaw) -> Result<(), SceneError> {
    positive(
        &format!("{prefix}.tensile_strength_mpa"),
        j.tensile_strength_mpa,
    )?;
    positive(&format!("{prefix}.cohesion_mpa"), j.cohesion_mpa)?;
    let phi = format!("{prefix}.friction_angle_deg");
    if !(j.friction_angle_deg >= 0.0 && j.friction_angle_deg < 90.0) {
        return Err(SceneError::new(
            phi,
            format!("must lie in [0, 90), got {}", j.friction_angle_deg),
        ));
    }
    positive(
        &format!("{prefix}.fracture_energy_i_j_m2"),
        j.fracture_energy_i_j_m2,
    )?;
    positive(
        &format!("{prefix}.fracture_energy_ii_j_m2"),
        j.fracture_energy_ii_j_m2,
    )?;
    Ok(())
}

fn positive(field: &str, v: f64) -> Result<(), SceneError> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(SceneError::new(
            field,
            format!("must be a positive number, got {v}"),
        ))
    }
}

/// `lo < v ≤ hi` for positive quantities, `lo ≤ v ≤ hi` when `lo` is 0 and v may be 0.
fn in_range(field: &str, v: f64, lo: f64, hi: f64) -> Result<(), SceneError> {
    if v >= lo && v <= hi && v.is_finite() {
        Ok(())
    } else {
        Err(SceneError::new(
            field,
            format!("must lie in [{lo}, {hi}], got {v}"),
        ))
    }
}

/// serde_json appends " at line L column C"; the field path already locates the problem.
fn strip_position(msg: &str) -> String {
    match msg.rfind(" at line ") {
        Some(i) => msg[..i].to_string(),
        None => msg.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) const GRANITE: &str = include_str!("../../scenes/ucs-granite.json");

    #[test]
    fn granite_scene_parses_and_round_trips() {
        let s = Scene::from_json_str(GRANITE).unwrap();
        let again = Scene::from_value(&s.to_value()).unwrap();
        assert_eq!(s, again);
    }

    fn with(edit: impl FnOnce(&mut serde_json::Value)) -> SceneError {
        let mut v: serde_json::Value = serde_json::from_str(GRANITE).unwrap();
        edit(&mut v);
        Scene::from_value(&v).unwrap_err()
    }

    #[test]
    fn unknown_field_is_named_with_its_path() {
        let e = with(|v| v["specimen"]["width_m"] = 0.025.into());
        assert_eq!(e.field, "specimen");
        assert!(e.message.contains("width_m"), "{e}");
        let e = with(|v| v["grains"]["regularization"]["foo"] = 1.into());
        assert_eq!(e.field, "grains.regularization.foo");
    }

    #[test]
    fn bad_values_name_their_field() {
        let e = with(|v| v["phases"][0]["area_fraction"] = 0.9.into());
        assert_eq!(e.field, "phases");
        assert!(e.message.contains("sum"), "{e}");
        let e = with(|v| v["version"] = 2.into());
        assert_eq!(e.field, "version");
        let e = with(|v| v["grains"]["mean_size_mm"] = (-1.0).into());
        assert_eq!(e.field, "grains.mean_size_mm");
        let e = with(|v| v["grains"]["mean_size_mm"] = 80.0.into());
        assert_eq!(e.field, "grains.mean_size_mm");
        let e = with(|v| v["mesh"]["element_size_mm"] = 3.0.into());
        assert_eq!(e.field, "mesh.element_size_mm");
        let e = with(|v| v["loading"]["confinement_mpa"] = (-5.0).into());
        assert_eq!(e.field, "loading.confinement_mpa");
        let e = with(|v| v["loading"]["platen_velocity_m_s"] = 0.0.into());
        assert_eq!(e.field, "loading.platen_velocity_m_s");
        let e = with(|v| v["test"]["kind"] = "brazilian".into());
        assert_eq!(e.field, "specimen.shape");
        let e = with(|v| v["phases"][2]["poisson_ratio"] = 0.5.into());
        assert_eq!(e.field, "phases[2].poisson_ratio");
        let e = with(|v| v["test"]["kind"] = "shear".into());
        assert_eq!(e.field, "test.kind");
    }

    #[test]
    fn loading_control_defaults_to_constant_and_is_not_echoed() {
        let s = Scene::from_json_str(GRANITE).unwrap();
        assert_eq!(s.loading.control, LoadingControl::Constant {});
        assert!(s.to_value()["loading"].get("control").is_none());
        let mut v: serde_json::Value = serde_json::from_str(GRANITE).unwrap();
        v["loading"]["control"] = serde_json::json!({"kind": "adaptive"});
        let s = Scene::from_value(&v).unwrap();
        assert_eq!(
            s.loading.control,
            LoadingControl::Adaptive {
                max_speedup: 4.0,
                dissipation_power_fraction: 2e-4,
                settle_transits: 3.0,
            }
        );
        // An adaptive control is echoed with its defaults filled in.
        assert_eq!(s.to_value()["loading"]["control"]["max_speedup"], 4.0);
        assert_eq!(Scene::from_value(&s.to_value()).unwrap(), s);
    }

    #[test]
    fn bad_loading_control_names_its_field() {
        let e = with(|v| v["loading"]["control"] = serde_json::json!({"kind": "servo"}));
        assert_eq!(e.field, "loading.control.kind");
        assert!(e.message.contains("adaptive"), "{e}");
        let e = with(|v| {
            v["loading"]["control"] = serde_json::json!({"kind": "adaptive", "max_speedup": 0.5})
        });
        assert_eq!(e.field, "loading.control.max_speedup");
        let e = with(|v| {
            v["loading"]["control"] =
                serde_json::json!({"kind": "adaptive", "dissipation_power_fraction": 0.0})
        });
        assert_eq!(e.field, "loading.control.dissipation_power_fraction");
        let e = with(|v| {
            v["loading"]["control"] =
                serde_json::json!({"kind": "adaptive", "settle_transits": 0.1})
        });
        assert_eq!(e.field, "loading.control.settle_transits");
        let e = with(|v| {
            v["loading"]["control"] = serde_json::json!({"kind": "constant", "max_speedup": 2})
        });
        assert!(e.field.starts_with("loading.control"), "{e}");
        assert!(e.message.contains("max_speedup"), "{e}");
        // Spelled out, the default is accepted.
        let mut v: serde_json::Value = serde_json::from_str(GRANITE).unwrap();
        v["loading"]["control"] = serde_json::json!({"kind": "constant"});
        assert!(Scene::from_value(&v).unwrap().loading.control.is_constant());
    }
}
