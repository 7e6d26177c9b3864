//! Invariants of the conforming mesh on the example scenes and their variants (docs/physics.md §1–2).

mod common;

use common::{BRAZILIAN, UCS, check_invariants, scene_with};
use grainfrac_core::mesh::mesh_scene;

#[test]
fn ucs_granite_keeps_every_invariant() {
    let s = scene_with(UCS, |_| {});
    let m = mesh_scene(&s).unwrap();
    check_invariants(&s, &m);
    // The benchmark specimen of the README: about 200 grains, at least 10 k triangles.
    assert_eq!(m.report.grains, 203);
    assert!(m.triangulation.triangles.len() >= 10_000);
}

#[test]
fn brazilian_granite_keeps_every_invariant() {
    let s = scene_with(BRAZILIAN, |_| {});
    let m = mesh_scene(&s).unwrap();
    check_invariants(&s, &m);
}

#[test]
fn conventional_rectangle_and_disc_keep_every_invariant() {
    for base in [UCS, BRAZILIAN] {
        let s = scene_with(base, |v| v["grains"]["model"] = "none".into());
        let m = mesh_scene(&s).unwrap();
        check_invariants(&s, &m);
        assert_eq!(m.report.grains, 0);
        // Minerals are per triangle: several phases meet inside the one "grain".
        let mut phases: Vec<u16> = m.mesh.tri_phase.clone();
        phases.sort_unstable();
        phases.dedup();
        assert_eq!(phases.len(), s.phases.len());
    }
}

#[test]
fn gmsh_quality_is_matched_on_granite() {
    // gmsh on Neper tessellations: min angle 9–12°, 0.01–0.05 % of triangles under 20°.
    for base in [UCS, BRAZILIAN] {
        let m = mesh_scene(&scene_with(base, |_| {})).unwrap();
        let r = &m.report;
        assert!(r.min_angle_deg >= 9.0, "min angle {}", r.min_angle_deg);
        assert!(
            r.under_20_percent <= 0.05,
            "{} % under 20°",
            r.under_20_percent
        );
        assert!(r.p05_angle_deg >= 30.0);
    }
}

#[test]
fn unregularized_and_coarse_meshes_keep_every_invariant() {
    let s = scene_with(UCS, |v| {
        v["grains"]["regularization"]["enabled"] = false.into();
        v["grains"]["mean_size_mm"] = 4.0.into();
        v["mesh"]["element_size_mm"] = 1.5.into();
        v["mesh"]["min_angle_deg"] = 20.0.into();
    });
    let m = mesh_scene(&s).unwrap();
    check_invariants(&s, &m);
}

#[test]
fn extreme_specimens_keep_every_invariant() {
    // One grain filling a disc; three grains in a rectangle; a thin bar of many grains.
    let cases = [
        scene_with(BRAZILIAN, |v| {
            v["grains"]["mean_size_mm"] = 40.0.into();
            v["mesh"]["element_size_mm"] = 4.0.into();
        }),
        scene_with(UCS, |v| {
            v["grains"]["mean_size_mm"] = 25.0.into();
            v["mesh"]["element_size_mm"] = 3.0.into();
        }),
        scene_with(UCS, |v| {
            v["specimen"]["width_mm"] = 100.0.into();
            v["specimen"]["height_mm"] = 4.0.into();
            v["grains"]["mean_size_mm"] = 1.0.into();
            v["mesh"]["element_size_mm"] = 0.3.into();
        }),
    ];
    let expected_grains = [1, 3, 509];
    for (s, n) in cases.iter().zip(expected_grains) {
        let m = mesh_scene(s).unwrap();
        assert_eq!(m.report.grains, n);
        check_invariants(s, &m);
    }
}

/// Memory order follows space (the solver's gathers depend on it): consecutive triangles lie
/// close together along the Hilbert curve, and the joints come in the order of their first
/// triangle A (A < B), so a joint's nodes sit near the ones its neighbours in memory touch.
#[test]
fn triangles_and_joints_are_stored_in_space_filling_order() {
    let s = scene_with(UCS, |_| {});
    let mesh = mesh_scene(&s).unwrap().mesh;
    let centroid = |t: usize| {
        let n = 3 * t;
        (
            (mesh.node_x[n] + mesh.node_x[n + 1] + mesh.node_x[n + 2]) / 3.0,
            (mesh.node_y[n] + mesh.node_y[n + 1] + mesh.node_y[n + 2]) / 3.0,
        )
    };
    let h = s.mesh.element_size_mm * 1e-3;
    let nt = mesh.n_triangles();
    let steps: Vec<f64> = (1..nt)
        .map(|t| {
            let (a, b) = (centroid(t - 1), centroid(t));
            (b.0 - a.0).hypot(b.1 - a.1)
        })
        .collect();
    let mean = steps.iter().sum::<f64>() / steps.len() as f64;
    // A random order would step about a third of the specimen (≈ 15 mm) each time.
    assert!(mean < 1.5 * h, "mean step {mean:e} m for h = {h:e} m");
    let mut sorted = steps.clone();
    sorted.sort_by(f64::total_cmp);
    assert!(
        sorted[steps.len() * 99 / 100] < 5.0 * h,
        "p99 step {:e} m",
        sorted[steps.len() * 99 / 100]
    );
    assert!(mesh.coh_tris.iter().all(|&[a, b]| a < b));
    assert!(mesh.coh_tris.windows(2).all(|w| w[0][0] <= w[1][0]));
}
