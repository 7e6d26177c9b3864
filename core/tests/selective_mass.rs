//! Selective mass scaling (`numerics.selective_mass_scaling`, docs/physics.md §6): a few slivers set
//! the step of the whole mesh; giving only them more mass lifts the step while the specimen's
//! mass, and with it the quasi-static answer, barely changes.

use grainfrac_core::Scene;
use grainfrac_core::mesh::mesh_scene;
use grainfrac_core::solver::time_step::selective_mass_factors;
use grainfrac_core::solver::{Materials, Solver, SolverParams};

/// The UCS granite scene, elastic, quantile `q`: full size (203 grains, 11 k triangles) or its
/// minerals and grains on a 10 × 20 mm specimen (about 30 grains, a few thousand triangles).
fn granite_sized(q: f64, full: bool) -> Scene {
    let mut v: serde_json::Value =
        serde_json::from_str(include_str!("../../scenes/ucs-granite.json")).unwrap();
    if !full {
        v["specimen"]["width_mm"] = 10.0.into();
        v["specimen"]["height_mm"] = 20.0.into();
    }
    v["test"]["kind"] = "elastic".into();
    v["numerics"]["selective_mass_scaling"] = q.into();
    Scene::from_value(&v).unwrap()
}

fn granite(q: f64) -> Scene {
    granite_sized(q, false)
}

#[test]
fn factors_lift_the_steps_below_the_quantile_to_it_and_leave_the_rest() {
    let steps = [4.0, 1.0, 8.0, 2.0, 16.0];
    let (f, floor) = selective_mass_factors(&steps, 0.5);
    // Sorted 1, 2, 4, 8, 16: rank ⌊0.5·4⌋ = 2 → 4.
    assert_eq!(floor, 4.0);
    assert_eq!(f, vec![1.0, 16.0, 1.0, 4.0, 1.0]);
    // The lifted steps dt·√factor all reach the floor.
    for (dt, k) in steps.iter().zip(&f) {
        assert!(dt * k.sqrt() >= floor - 1e-12);
    }
    let (off, _) = selective_mass_factors(&steps, 0.0);
    assert!(off.iter().all(|&k| k == 1.0));
}

#[test]
fn a_few_slivers_lift_the_step_for_a_tiny_added_mass() {
    // Full size: the specimen whose slivers (where grain boundaries nearly touch) set the step.
    let plain = granite_sized(0.0, true);
    let mesh = mesh_scene(&plain).unwrap().mesh;
    let s0 = Solver::from_scene(&mesh, &plain).unwrap();
    let s1 = Solver::from_scene(&mesh, &granite_sized(0.02, true)).unwrap();
    let (t0, t1) = (s0.time_step(), s1.time_step());
    assert_eq!(t0.added_mass_fraction, 0.0);
    assert!(
        t1.added_mass_fraction > 0.0 && t1.added_mass_fraction < 0.01,
        "added mass {:.4} %",
        100.0 * t1.added_mass_fraction
    );
    assert!(
        t1.critical_s > 1.2 * t0.critical_s,
        "critical step {:.3e} s → {:.3e} s",
        t0.critical_s,
        t1.critical_s
    );
    // Mass grows only on the triangles that were scaled; nothing gets lighter.
    let (m0, m1) = (s0.masses(), s1.masses());
    assert!(m0.iter().zip(m1).all(|(a, b)| b >= a));
    let total = |m: &[f64]| m.iter().sum::<f64>();
    let rel = total(m1) / total(m0) - 1.0;
    assert!(
        (rel - t1.added_mass_fraction).abs() < 1e-9,
        "{rel} vs added"
    );
}

#[test]
fn the_scaled_mesh_keeps_the_stability_contract() {
    // Undamped, fracture off, at 0.9 × the (new) critical step: bounded; at 1.1 ×: detected.
    let scene = granite(0.02);
    let mesh = mesh_scene(&scene).unwrap().mesh;
    let materials = Materials::from_scene(&scene, scene.numerics.mass_scaling);
    let base = SolverParams {
        damping_factor: 0.0,
        fracture: false,
        contact: false,
        energy_interval: 10,
        ..SolverParams::from_scene(&scene)
    };
    let probe = Solver::new(&mesh, &materials, base.clone()).unwrap();
    assert!(probe.time_step().added_mass_fraction > 0.0);
    let run = |factor: f64| {
        let params = SolverParams {
            time_step_override_s: Some(factor * probe.time_step().critical_s),
            ..base.clone()
        };
        let mut s = Solver::new(&mesh, &materials, params).unwrap();
        let (vx, vy) = s.velocities_mut();
        for i in 0..vx.len() {
            vx[i] = 0.01 * ((i * 7919 % 101) as f64 / 50.0 - 1.0);
            vy[i] = 0.01 * ((i * 104_729 % 97) as f64 / 48.0 - 1.0);
        }
        s.run(3000)
    };
    assert!(run(0.9).is_ok(), "0.9 × Δt_crit must stay bounded");
    assert!(run(1.1).is_err(), "1.1 × Δt_crit must be detected");
}

#[test]
fn the_quantile_is_validated_with_its_field_named() {
    for bad in [-0.1, 0.5, 1.0, f64::NAN] {
        let mut v = granite(0.0).to_value();
        v["numerics"]["selective_mass_scaling"] =
            serde_json::Number::from_f64(bad).map_or(serde_json::Value::Null, Into::into);
        let err = Scene::from_value(&v).unwrap_err().to_string();
        assert!(
            err.contains("numerics.selective_mass_scaling"),
            "{bad}: {err}"
        );
    }
}
