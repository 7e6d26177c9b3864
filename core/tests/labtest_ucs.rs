//! UCS, elastic and tension lab tests end to end on small specimens (docs/physics.md §8).

mod labtest_support;

use grainfrac_core::Scene;
use grainfrac_core::labtest::{RunOptions, run_scene};
use labtest_support::*;

#[test]
fn ucs_granite_small_runs_to_the_post_peak_drop_and_agrees_with_its_curve() {
    let r = run(&small_granite("ucs"));
    let s = &r.summary;
    eprintln!(
        "ucs: peak {:.1} MPa, E {:.1} GPa, ν {:.3}, CI {:?}, CD {:?}, cracks {}, steps {}, {:.2e} el-steps/s",
        s.peak_stress_mpa,
        s.youngs_modulus_gpa.unwrap(),
        s.poisson_ratio.unwrap(),
        s.crack_initiation_mpa,
        s.crack_damage_mpa,
        s.cracks.total,
        s.steps,
        s.element_steps_per_s
    );
    assert_eq!(s.test, "ucs");
    assert_eq!(s.stopped_because, "post_peak_drop");
    assert_summary_matches_curve(&r, 0.0);
    // The run stopped where the rule says: the last sample is below 70 % of the peak.
    let last = r.curve.points.last().unwrap();
    assert!(last.axial_stress_mpa < 0.7 * s.peak_stress_mpa);
    assert!(s.cracks.total > 0);
    // Mineral moduli 34–95 GPa, joint compliance at p/E = 20: the aggregate lies in between.
    assert!(
        (40.0..90.0).contains(&s.youngs_modulus_gpa.unwrap()),
        "E = {}",
        s.youngs_modulus_gpa.unwrap()
    );
    assert!(
        (0.1..0.35).contains(&s.poisson_ratio.unwrap()),
        "ν = {}",
        s.poisson_ratio.unwrap()
    );
    assert!(s.peak_stress_mpa > 10.0);
    let ci = s.crack_initiation_mpa.unwrap();
    assert!(ci > 0.0 && ci <= s.peak_stress_mpa);
    // The scene is echoed with its defaults.
    assert_eq!(s.scene["loading"]["stop_after_peak_fraction"], 0.7);
    assert_eq!(s.grains, r.specimen.report.grains as u64);

    // Cracks at defined states (docs/physics.md §8.7): the stop state is the summary's counts,
    // the earlier states hold subsets, and the Kranz lengths add up to the broken joints'.
    let st = &s.crack_states;
    let stop = st.stop.expect("a stop state");
    let peak = st.peak.expect("a peak state");
    assert_eq!(stop.joints, s.cracks);
    assert_eq!(peak.stress_mpa, s.peak_stress_mpa);
    for (name, state) in st.named() {
        let Some(state) = state else { continue };
        assert!(state.joints.total <= stop.joints.total, "{name}");
        assert!(state.time_s <= stop.time_s, "{name}");
        let broken_by_then = r.broken.iter().filter(|b| b.time_s <= state.time_s).count();
        assert_eq!(state.joints.total as usize, broken_by_then, "{name}");
    }
    let ci = st.crack_initiation.expect("a CI state");
    assert!(ci.time_s <= peak.time_s && ci.stress_mpa == s.crack_initiation_mpa.unwrap());
    let length_mm: f64 = r
        .broken
        .iter()
        .map(|b| 1e3 * r.specimen.mesh.cohesive_length(b.cohesive as usize))
        .sum();
    let kranz_mm: f64 = stop.kranz.all().iter().map(|k| k.length_mm).sum();
    assert!(
        (kranz_mm / length_mm - 1.0).abs() < 1e-9,
        "{kranz_mm} vs {length_mm}"
    );
    assert!(stop.kranz.total() >= 1 && stop.kranz.total() <= s.cracks.total);
    assert_eq!(s.cracks_ygeo.total, s.cracks.total);
    let deciles = s.mode_mixity_deciles.as_ref().expect("deciles");
    assert_eq!(deciles.len(), 11);
    assert!(deciles.windows(2).all(|w| w[0] <= w[1]) && deciles[0] >= 0.0 && deciles[10] <= 1.0);
    eprintln!(
        "states: CI {:?}\npeak {:?}\nstop {:?}\nY-Geo {:?}\nβ deciles {deciles:?}",
        ci, peak, stop, s.cracks_ygeo
    );
}

/// Issue 16: the tiny UCS scene fails inside its loading ramp (platens at 1 m/s, mass scaled by
/// 1000), and its post-peak drop must end the run there instead of `max_axial_strain` at 2 %.
#[test]
fn issue_16_tiny_ucs_stops_at_the_drop_inside_the_loading_ramp() {
    let v: serde_json::Value =
        serde_json::from_str(include_str!("../../scenes/tiny-ucs.json")).unwrap();
    let scene = Scene::from_value(&v).unwrap();
    let ramp_s = grainfrac_core::labtest::setup::RAMP_TRANSITS * 8e-3
        / grainfrac_core::labtest::setup::transit_p_wave_m_s(&scene);
    let r = run(&v);
    let s = &r.summary;
    eprintln!(
        "tiny-ucs: peak {} MPa, {} steps, {}, ramp {ramp_s:.3e} s",
        s.peak_stress_mpa, s.steps, s.stopped_because
    );
    assert_eq!(s.stopped_because, "post_peak_drop");
    let last = r.curve.points.last().unwrap();
    assert!(last.time_s < ramp_s, "the failure is inside the ramp");
    assert!(last.axial_stress_mpa < 0.7 * s.peak_stress_mpa);
    // Before the fix the run went on to ε = 0.02 (6 672 steps).
    assert!(last.axial_strain < 0.5 * 0.02, "{}", last.axial_strain);
    assert_summary_matches_curve(&r, 0.0);
}

#[test]
fn elastic_single_phase_stiff_penalty_returns_input_e_and_nu() {
    // docs/physics.md §8: a single-phase elastic column with penalty_factor ≥ 1000 returns the
    // input E and ν (within 2 % and 0.02) as uniaxial-stress equivalents of the plane-strain
    // measurements.
    let mut v = homogeneous("elastic", 5.0, 20.0, 10.0);
    v["numerics"]["penalty_factor"] = 1000.0.into();
    v["mesh"]["element_size_mm"] = 1.5.into();
    // Slow enough that the 50 % tangent lies well after the loading ramp (quasi-static).
    v["loading"]["platen_velocity_m_s"] = 0.05.into();
    v["loading"]["max_axial_strain"] = 6e-4.into();
    let r = run(&v);
    let s = &r.summary;
    eprintln!(
        "elastic: E {:.3} GPa, ν {:.4}",
        s.youngs_modulus_gpa.unwrap(),
        s.poisson_ratio.unwrap()
    );
    assert_eq!(s.stopped_because, "max_axial_strain");
    assert_eq!(s.cracks.total, 0);
    assert!(
        (s.youngs_modulus_gpa.unwrap() / 70.0 - 1.0).abs() < 0.02,
        "E = {}",
        s.youngs_modulus_gpa.unwrap()
    );
    assert!(
        (s.poisson_ratio.unwrap() - 0.25).abs() < 0.02,
        "ν = {}",
        s.poisson_ratio.unwrap()
    );
    assert_summary_matches_curve(&r, 0.0);
    assert_eq!(s.crack_damage_mpa, None, "no dilatancy without cracks");
}

#[test]
fn direct_tension_peaks_near_the_joint_tensile_strength() {
    let v = homogeneous("tension", 5.0, 20.0, 10.0);
    let r = run(&v);
    let s = &r.summary;
    eprintln!(
        "tension: peak {:.2} MPa, E {:.1} GPa, ν {:.3}, cracks {}",
        s.peak_stress_mpa,
        s.youngs_modulus_gpa.unwrap(),
        s.poisson_ratio.unwrap(),
        s.cracks.total
    );
    assert_eq!(s.stopped_because, "post_peak_drop");
    assert_summary_matches_curve(&r, 0.0);
    // A crack path through a random mesh zigzags: its joints are inclined to the load and
    // hold somewhat more than f_t in mixed mode; it cannot be far off f_t either way.
    assert!(
        s.peak_stress_mpa > 2.5 && s.peak_stress_mpa < 7.5,
        "{}",
        s.peak_stress_mpa
    );
    // The lateral sides draw in: ν measured with the tension sign convention.
    assert!(
        (0.1..0.35).contains(&s.poisson_ratio.unwrap()),
        "ν = {}",
        s.poisson_ratio.unwrap()
    );
    let last = r.curve.points.last().unwrap();
    assert!(last.lateral_strain < 0.0 || s.cracks.total > 0);
    // Mode by dissipated energy (docs/physics.md §4.6): a tensile crack is mode I.
    let c = &s.cracks;
    let mode_i = c.intraphase.mode_i + c.homophase.mode_i + c.interphase.mode_i;
    eprintln!(
        "tension modes: energy {:?}, Y-Geo {:?}, β deciles {:?}",
        c.intraphase, s.cracks_ygeo.intraphase, s.mode_mixity_deciles
    );
    assert!(
        mode_i as f64 >= 0.99 * c.total as f64,
        "{mode_i} of {} mode I",
        c.total
    );
    assert_eq!(s.cracks_ygeo.total, c.total);
}

#[test]
fn ucs_of_a_homogeneous_elastic_brittle_specimen_scales_with_strength() {
    // Doubling f_t and c and quadrupling G keeps the cohesive length E·G/f_t² and so the whole
    // quasi-static problem self-similar: every stress doubles, UCS included.
    let a = run(&homogeneous("ucs", 4.0, 12.0, 4.0))
        .summary
        .peak_stress_mpa;
    let b = run(&homogeneous("ucs", 8.0, 24.0, 16.0))
        .summary
        .peak_stress_mpa;
    eprintln!("UCS {a:.2} MPa → {b:.2} MPa (ratio {:.3})", b / a);
    assert!((b / a - 2.0).abs() < 0.2, "ratio {}", b / a);
}

#[test]
fn cancellation_and_step_limit_stop_the_run_with_their_reason() {
    let scene = Scene::from_value(&small_granite("ucs")).unwrap();
    let r = run_scene(
        &scene,
        RunOptions {
            max_steps: Some(2000),
            ..RunOptions::default()
        },
    )
    .unwrap();
    assert_eq!(r.summary.stopped_because, "max_steps");
    let flag = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(true));
    let mut calls = 0;
    let r = run_scene(
        &scene,
        RunOptions {
            cancel: Some(flag),
            progress: Some(Box::new(|_p: &grainfrac_core::labtest::Progress| {
                calls += 1
            })),
            ..RunOptions::default()
        },
    )
    .unwrap();
    assert_eq!(r.summary.stopped_because, "cancelled");
    assert_eq!(r.curve.points.len(), 1);
    assert_eq!(calls, 1);
}
