//! `grainfrac-worker mesh` through the real binary: outputs, and bad input (exit code 2, one
//! line naming the field, nothing written).

use std::path::Path;
use std::process::Command;

const UCS: &str = include_str!("../../scenes/ucs-granite.json");
const BIN: &str = env!("CARGO_BIN_EXE_grainfrac-worker");

fn edited(edit: impl FnOnce(&mut serde_json::Value)) -> String {
    let mut v: serde_json::Value = serde_json::from_str(UCS).unwrap();
    edit(&mut v);
    v.to_string()
}

/// Run `mesh` on scene text; returns (exit code, stderr, out dir existed afterwards).
fn mesh(dir: &Path, scene_text: &str) -> (i32, String, bool) {
    let scene = dir.join("scene.json");
    std::fs::write(&scene, scene_text).unwrap();
    let out = dir.join("out");
    let o = Command::new(BIN)
        .arg("mesh")
        .arg(&scene)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    (
        o.status.code().unwrap(),
        String::from_utf8(o.stderr).unwrap(),
        out.exists(),
    )
}

#[test]
fn mesh_writes_report_and_picture() {
    let dir = tempfile::tempdir().unwrap();
    let (code, err, exists) = mesh(dir.path(), UCS);
    assert_eq!(code, 0, "{err}");
    assert!(exists);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("out/mesh.json")).unwrap())
            .unwrap();
    for field in [
        "grains",
        "triangles",
        "cohesive_elements",
        "min_angle_deg",
        "p05_angle_deg",
        "min_corner_deg",
        "sharp_corners",
        "min_edge_mm",
        "grain_area_error",
        "phase_fractions",
        "wall_s",
    ] {
        assert!(report.get(field).is_some(), "mesh.json lacks {field}");
    }
    assert_eq!(report["grains"], 203);
    assert!(report["phase_fractions"]["quartz"].as_f64().unwrap() > 0.25);
    let svg = std::fs::read_to_string(dir.path().join("out/specimen.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert!(svg.contains("biotite"));
}

#[test]
fn bad_scenes_exit_2_name_the_field_and_write_nothing() {
    let cases: Vec<(String, &str)> = vec![
        (
            edited(|v| v["phases"][0]["area_fraction"] = 0.2.into()),
            "phases: area fractions sum to 0.9",
        ),
        (
            edited(|v| v["specimen"]["width_mm"] = (-25.0).into()),
            "specimen.width_mm",
        ),
        (
            edited(|v| v["mesh"]["element_size_mm"] = 0.0.into()),
            "mesh.element_size_mm",
        ),
        (
            edited(|v| v["grains"]["mean_size_mm"] = 30.0.into()),
            "grains.mean_size_mm",
        ),
        (
            edited(|v| v["mesh"]["element_size_mm"] = 3.5.into()),
            "mesh.element_size_mm: element size 3.5 mm is larger than the grain size",
        ),
        (
            edited(|v| v["specimen"]["width_m"] = 0.025.into()),
            "unknown field `width_m`",
        ),
        (edited(|v| v["version"] = 2.into()), "version"),
        ("{ not json".to_string(), "error: "),
    ];
    for (text, needle) in cases {
        let dir = tempfile::tempdir().unwrap();
        let (code, err, exists) = mesh(dir.path(), &text);
        assert_eq!(code, 2, "{needle}: {err}");
        assert!(err.contains(needle), "stderr {err:?} lacks {needle:?}");
        assert!(err.starts_with("error: "), "{err:?}");
        assert_eq!(err.trim_end().lines().count(), 1, "one line: {err:?}");
        assert!(!exists, "{needle}: the output directory was created");
    }
}

#[test]
fn missing_scene_file_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = Command::new(BIN)
        .args(["mesh", "/nonexistent/scene.json", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(!out.exists());
}
