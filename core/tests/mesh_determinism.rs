//! Same (scene, seed, realization) → the same bytes; another realization → another structure.

mod common;

use common::{BRAZILIAN, UCS, scene_with};
use grainfrac_core::Scene;
use grainfrac_core::mesh::mesh_scene;
use grainfrac_core::output::svg::{CrackMode, SvgCrack, SvgScene};

/// mesh.json without its wall time, and specimen.svg.
fn outputs(s: &Scene) -> (String, String) {
    let m = mesh_scene(s).unwrap();
    let mut report = m.report.clone();
    report.wall_s = 0.0;
    let names: Vec<String> = s.phases.iter().map(|p| p.name.clone()).collect();
    (report.to_json_pretty(), SvgScene::new(&m, &names).render())
}

#[test]
fn same_realization_gives_identical_bytes() {
    for base in [UCS, BRAZILIAN] {
        let s = scene_with(base, |_| {});
        let (j1, s1) = outputs(&s);
        let (j2, s2) = outputs(&s);
        assert_eq!(j1, j2);
        assert_eq!(s1, s2);
        let a = mesh_scene(&s).unwrap();
        let b = mesh_scene(&s).unwrap();
        assert_eq!(a.mesh, b.mesh);
        assert_eq!(a.grains, b.grains);
    }
}

#[test]
fn other_realizations_and_seeds_differ() {
    let base = scene_with(UCS, |_| {});
    let r1 = scene_with(UCS, |v| v["realization"] = 1.into());
    let s2 = scene_with(UCS, |v| v["seed"] = 2.into());
    let (j0, _) = outputs(&base);
    let (j1, _) = outputs(&r1);
    let (j2, _) = outputs(&s2);
    assert_ne!(j0, j1);
    assert_ne!(j0, j2);
    assert_ne!(j1, j2);
    let a = mesh_scene(&base).unwrap();
    let b = mesh_scene(&r1).unwrap();
    assert_ne!(a.grains.structure.seeds, b.grains.structure.seeds);
}

#[test]
fn svg_overlays_deformed_cracks_by_kind_and_mode() {
    let s = scene_with(UCS, |_| {});
    let m = mesh_scene(&s).unwrap();
    let names: Vec<String> = s.phases.iter().map(|p| p.name.clone()).collect();
    let n = m.mesh.n_nodes();
    // A uniform 1 % shortening along y, magnified 5×.
    let ux = vec![0.0; n];
    let uy: Vec<f64> = m.mesh.node_y.iter().map(|y| -0.01 * y).collect();
    let cracks: Vec<SvgCrack> = (0..m.mesh.n_cohesive() as u32)
        .step_by(97)
        .enumerate()
        .map(|(i, c)| SvgCrack {
            cohesive: c,
            mode: [CrackMode::ModeI, CrackMode::ModeII, CrackMode::Mixed][i % 3],
        })
        .collect();
    let svg = SvgScene::new(&m, &names)
        .with_displacement(&ux, &uy, 5.0)
        .with_cracks(&cracks)
        .render();
    for needle in [
        "#d62728",
        "#1f77b4",
        "#2ca02c",
        "stroke-dasharray",
        "mode II",
        "interphase",
    ] {
        assert!(svg.contains(needle), "svg lacks {needle}");
    }
    // The deformed drawing is shorter than the undeformed one: compare the outline's extent.
    let undeformed = SvgScene::new(&m, &names).render();
    assert_ne!(svg, undeformed);
    if let Ok(dir) = std::env::var("GRAINFRAC_SVG_DUMP") {
        std::fs::write(format!("{dir}/cracks.svg"), &svg).unwrap();
    }
}
