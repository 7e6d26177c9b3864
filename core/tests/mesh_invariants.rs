//! Invariants of the conforming mesh on the example scenes and their variants (PHYSICS.md §1–2).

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
