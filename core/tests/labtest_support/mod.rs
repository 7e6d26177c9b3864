//! Small scenes for the lab-test tests: seconds each on one core.
#![allow(dead_code)]

use grainfrac_core::Scene;
use grainfrac_core::labtest::{RunOptions, RunResult, run_scene};
use serde_json::{Value, json};

/// The granite UCS scene of the repository, as JSON.
pub fn granite() -> Value {
    serde_json::from_str(include_str!("../../../scenes/ucs-granite.json")).unwrap()
}

/// The granite scene shrunk to a 6 × 12 mm specimen, h = 1 mm, platens at 0.25 m/s.
pub fn small_granite(kind: &str) -> Value {
    let mut s = granite();
    s["test"]["kind"] = kind.into();
    s["specimen"] = json!({"shape": "rectangle", "width_mm": 6.0, "height_mm": 12.0});
    s["mesh"]["element_size_mm"] = 1.0.into();
    s["loading"]["platen_velocity_m_s"] = 0.25.into();
    // With the full-size scenes' q = 0.1, this 23-grain UCS specimen ends with
    // `energy_growth_after_peak` before the drop to 70 % that these tests check; the previous
    // default q = 0.02 runs it to the drop.
    s["numerics"]["selective_mass_scaling"] = 0.02.into();
    s
}

/// One mineral, no grains (conventional FDEM): every joint takes the same law.
pub fn homogeneous(kind: &str, ft_mpa: f64, c_mpa: f64, g_i: f64) -> Value {
    let mut s = small_granite(kind);
    s["grains"]["model"] = "none".into();
    let law = json!({"tensile_strength_mpa": ft_mpa, "cohesion_mpa": c_mpa,
                     "friction_angle_deg": 30.0, "fracture_energy_i_j_m2": g_i,
                     "fracture_energy_ii_j_m2": 10.0 * g_i});
    s["phases"] = json!([{"name": "rock", "area_fraction": 1.0, "density_kg_m3": 2700.0,
        "youngs_modulus_gpa": 70.0, "poisson_ratio": 0.25,
        "tensile_strength_mpa": ft_mpa, "cohesion_mpa": c_mpa, "friction_angle_deg": 30.0,
        "fracture_energy_i_j_m2": g_i, "fracture_energy_ii_j_m2": 10.0 * g_i}]);
    s["boundaries"] = json!({"homophase": law, "interphase": law});
    s
}

/// The granite Brazilian disc shrunk to D = 10 mm, h = 1 mm, platens at 0.25 m/s.
pub fn small_disc() -> Value {
    let mut s = small_granite("brazilian");
    s["specimen"] = json!({"shape": "disc", "diameter_mm": 10.0});
    s
}

/// Parse and run.
pub fn run(v: &Value) -> RunResult {
    let scene = Scene::from_value(v).unwrap();
    run_scene(&scene, RunOptions::default()).unwrap()
}

/// The summary agrees with its curve: peak = max of the curve (less σ₃), strain at peak from
/// the same sample, crack totals = sums of the kind × mode counts = the last curve sample.
pub fn assert_summary_matches_curve(r: &RunResult, stress_offset_mpa: f64) {
    let s = &r.summary;
    let pts = &r.curve.points;
    assert!(!pts.is_empty());
    let max = pts
        .iter()
        .map(|p| p.axial_stress_mpa - stress_offset_mpa)
        .fold(f64::MIN, f64::max);
    assert_eq!(s.peak_stress_mpa, max, "peak = max of the curve");
    let at = pts
        .iter()
        .find(|p| p.axial_stress_mpa - stress_offset_mpa == max)
        .unwrap();
    assert_eq!(s.strain_at_peak, at.axial_strain);
    let c = &s.cracks;
    let sum = c.intraphase.total() + c.homophase.total() + c.interphase.total();
    assert_eq!(c.total, sum, "crack total = sum of kinds");
    let last = pts.last().unwrap();
    assert_eq!(
        last.broken_total, c.total,
        "curve ends at the summary's count"
    );
    assert_eq!(last.broken_intraphase, c.intraphase.total());
    assert_eq!(last.broken_homophase, c.homophase.total());
    assert_eq!(last.broken_interphase, c.interphase.total());
    let modes = c.intraphase.mode_i + c.homophase.mode_i + c.interphase.mode_i;
    assert_eq!(last.broken_mode_i, modes);
    assert_eq!(
        last.broken_mode_i + last.broken_mode_ii + last.broken_mixed,
        c.total
    );
    assert_eq!(r.broken.len() as u64, c.total);
    // The curve's counts never decrease.
    assert!(
        pts.windows(2)
            .all(|w| w[1].broken_total >= w[0].broken_total)
    );
    assert!(s.steps > 0);
    assert!(s.element_steps_per_s > 0.0);
    assert!(
        s.energy.balance_error < 0.05,
        "energy budget closes: {:?}",
        s.energy
    );
}
