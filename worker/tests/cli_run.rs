//! `grainfrac-worker run` through the real binary: the result files, an independent reader of
//! the HDF5 file (h5dump; skipped without it unless `GRAINFRAC_REQUIRE_ALL=1`), thread-count
//! invariance, and bad scenes (exit 2, the field named, nothing written).

mod support;

use std::path::{Path, PathBuf};
use std::process::Command;

use grainfrac_worker::study_cmd::Variation;

const UCS: &str = include_str!("../../scenes/ucs-granite.json");
const BIN: &str = env!("CARGO_BIN_EXE_grainfrac-worker");

/// A small, fast UCS scene (6 × 12 mm, h = 1 mm, platens at 0.25 m/s).
fn small(edit: impl FnOnce(&mut serde_json::Value)) -> String {
    let mut v: serde_json::Value = serde_json::from_str(UCS).unwrap();
    v["specimen"] = serde_json::json!({"shape": "rectangle", "width_mm": 6.0, "height_mm": 12.0});
    v["mesh"]["element_size_mm"] = 1.0.into();
    v["loading"]["platen_velocity_m_s"] = 0.25.into();
    // As in the core's lab-test suite: at the full-size q = 0.1 this specimen ends with
    // `energy_growth_after_peak` before the drop to 70 %; q = 0.02 runs it to the drop.
    v["numerics"]["selective_mass_scaling"] = 0.02.into();
    edit(&mut v);
    v.to_string()
}

/// Run `run` on scene text; returns (exit code, stderr, out dir).
fn run(dir: &Path, name: &str, scene_text: &str, threads: usize) -> (i32, String, PathBuf) {
    let scene = dir.join(format!("{name}.json"));
    std::fs::write(&scene, scene_text).unwrap();
    let out = dir.join(name);
    let o = Command::new(BIN)
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(&out)
        .arg("--threads")
        .arg(threads.to_string())
        .output()
        .unwrap();
    (
        o.status.code().unwrap(),
        String::from_utf8(o.stderr).unwrap(),
        out,
    )
}

#[cfg(feature = "hdf5")]
fn h5dump(args: &[&str], file: &Path) -> String {
    let o = Command::new("h5dump")
        .args(args)
        .arg(file)
        .output()
        .expect("h5dump ran a moment ago");
    assert!(
        o.status.success(),
        "h5dump {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

#[cfg(feature = "hdf5")]
#[test]
fn run_writes_summary_curve_svg_and_an_hdf5_file_h5dump_reads() {
    let dir = tempfile::tempdir().unwrap();
    let scene = small(|v| {
        v["output"] = serde_json::json!({"hdf5": true, "snapshots": 4});
        // Left out, so that the summary must echo its default.
        v["numerics"]
            .as_object_mut()
            .unwrap()
            .remove("time_step_safety");
    });
    let (code, err, out) = run(dir.path(), "ucs", &scene, 1);
    assert_eq!(code, 0, "{err}");

    let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
    let summary: grainfrac_core::Summary = serde_json::from_str(&text).unwrap();
    let raw: serde_json::Value = serde_json::from_str(&text).unwrap();
    for field in [
        "version",
        "test",
        "seed",
        "realization",
        "grains",
        "triangles",
        "cohesive_elements",
        "nodes",
        "steps",
        "time_step_s",
        "wall_s",
        "element_steps_per_s",
        "peak_stress_mpa",
        "strain_at_peak",
        "youngs_modulus_gpa",
        "poisson_ratio",
        "crack_initiation_mpa",
        "crack_damage_mpa",
        "cracks",
        "energy",
        "stopped_because",
        "scene",
        "core_version",
    ] {
        assert!(raw.get(field).is_some(), "summary.json lacks {field}");
    }
    assert_eq!(summary.stopped_because, "post_peak_drop");
    assert!(summary.cracks.total > 0);
    assert_eq!(
        raw["scene"]["numerics"]["time_step_safety"], 0.3,
        "defaults echoed"
    );

    let csv = std::fs::read_to_string(out.join("curve.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("time_s,axial_strain,lateral_strain,axial_stress_mpa,broken_total"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let peak = rows.iter().map(|r| r[3]).fold(f64::MIN, f64::max);
    assert_eq!(peak, summary.peak_stress_mpa, "peak = max of curve.csv");
    assert_eq!(rows.last().unwrap()[4] as u64, summary.cracks.total);

    let svg = std::fs::read_to_string(out.join("specimen.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert!(svg.contains("stroke-dasharray") || svg.contains("#d62728") || svg.contains("#2ca02c"));
    let kinds_svg = std::fs::read_to_string(out.join("cracks.svg")).unwrap();
    assert!(kinds_svg.starts_with("<svg") && kinds_svg.trim_end().ends_with("</svg>"));
    assert!(kinds_svg.contains(&format!(
        "broken joints at the end: {}",
        summary.cracks.total
    )));

    let xdmf = std::fs::read_to_string(out.join("result.xdmf")).unwrap();
    assert!(xdmf.contains("result.h5:/snapshots/0000/displacement"));
    assert!(xdmf.contains("CollectionType=\"Temporal\""));
    assert!(xdmf.contains("<Attribute Name=\"stress\" AttributeType=\"Tensor\" Center=\"Cell\">"));

    // Independent reader: h5dump.
    let h5dump_found = support::program(
        "h5dump",
        &["--version"],
        "hdf5-tools (Debian: apt-get install hdf5-tools)",
    );
    if support::needs("the h5dump checks of result.h5", h5dump_found).is_none() {
        return;
    }
    let h5 = out.join("result.h5");
    let layout = h5dump(&["-a", "/grainfrac_layout"], &h5);
    assert!(layout.contains("(0): 1"), "{layout}");
    let head = h5dump(&["-H"], &h5);
    for path in [
        "GROUP \"mesh\"",
        "DATASET \"nodes\"",
        "DATASET \"triangles\"",
        "DATASET \"triangle_grain\"",
        "DATASET \"triangle_phase\"",
        "GROUP \"cohesive\"",
        "DATASET \"kind\"",
        "GROUP \"curve\"",
        "DATASET \"axial_stress_mpa\"",
        "GROUP \"snapshots\"",
        "GROUP \"0000\"",
        "DATASET \"displacement\"",
        "DATASET \"stress\"",
        "DATASET \"damage\"",
        "DATASET \"broken_mode\"",
        "GROUP \"cracks\"",
        "DATASET \"time_s\"",
        "ATTRIBUTE \"scene\"",
        "ATTRIBUTE \"core_version\"",
    ] {
        assert!(head.contains(path), "result.h5 lacks {path}");
    }
    let n = summary.nodes;
    assert!(head.contains(&format!("( {n}, 2 )")), "nodes are n×2");
    let c = summary.cracks.total;
    let cracks = h5dump(&["-H", "-d", "/cracks/cohesive"], &h5);
    assert!(cracks.contains(&format!("( {c} )")), "{cracks}");
    let stress = h5dump(&["-d", "/curve/axial_stress_mpa", "-m", "%.17g"], &h5);
    assert!(
        stress.contains(&format!("( {} )", rows.len())),
        "one value per curve row"
    );
    let tensor = h5dump(&["-H", "-d", "/snapshots/0000/stress_tensor"], &h5);
    let e = summary.triangles;
    assert!(tensor.contains(&format!("( {e}, 9 )")), "{tensor}");
    assert!(tensor.contains("ATTRIBUTE \"units\""), "{tensor}");
}

#[test]
fn results_are_identical_for_any_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let scene = small(|v| v["loading"]["max_axial_strain"] = 0.0006.into());
    let (a, ea, out_a) = run(dir.path(), "one", &scene, 1);
    let (b, eb, out_b) = run(dir.path(), "two", &scene, 2);
    assert_eq!((a, b), (0, 0), "{ea} {eb}");
    let ca = std::fs::read(out_a.join("curve.csv")).unwrap();
    let cb = std::fs::read(out_b.join("curve.csv")).unwrap();
    assert!(ca == cb, "curve.csv differs between 1 and 2 threads");
    let sa = std::fs::read(out_a.join("specimen.svg")).unwrap();
    let sb = std::fs::read(out_b.join("specimen.svg")).unwrap();
    assert!(sa == sb, "specimen.svg differs between 1 and 2 threads");
    let ka = std::fs::read(out_a.join("cracks.svg")).unwrap();
    let kb = std::fs::read(out_b.join("cracks.svg")).unwrap();
    assert!(ka == kb, "cracks.svg differs between 1 and 2 threads");
}

fn assert_rejected(edit: impl FnOnce(&mut serde_json::Value), field: &str) {
    let dir = tempfile::tempdir().unwrap();
    let (code, err, out) = run(dir.path(), "bad", &small(edit), 1);
    assert_eq!(code, 2, "exit code 2 for a bad scene; stderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.contains(field), "the message names {field}: {err}");
    assert!(!out.exists(), "nothing written for a rejected scene");
}

/// Without the `hdf5` feature a scene asking for HDF5 output is bad input naming the field,
/// refused before the run.
#[cfg(not(feature = "hdf5"))]
#[test]
fn hdf5_output_without_the_feature_is_rejected_naming_the_field() {
    assert_rejected(
        |v| v["output"] = serde_json::json!({"hdf5": true}),
        "output.hdf5",
    );
}

#[test]
fn brazilian_on_a_rectangle_is_rejected_naming_the_shape() {
    assert_rejected(|v| v["test"]["kind"] = "brazilian".into(), "specimen.shape");
}

#[test]
fn negative_confinement_is_rejected_naming_the_field() {
    assert_rejected(
        |v| {
            v["test"]["kind"] = "biaxial".into();
            v["loading"]["confinement_mpa"] = (-5.0).into();
        },
        "loading.confinement_mpa",
    );
}

#[test]
fn zero_platen_speed_is_rejected_naming_the_field() {
    assert_rejected(
        |v| v["loading"]["platen_velocity_m_s"] = 0.0.into(),
        "loading.platen_velocity_m_s",
    );
}

#[test]
fn zero_threads_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let (code, err, out) = run(dir.path(), "t0", &small(|_| {}), 0);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--threads"));
    assert!(!out.exists());
}

#[test]
fn study_sweeps_the_knobs_against_the_reference_run() {
    let dir = tempfile::tempdir().unwrap();
    let scene = small(|v| {
        v["test"]["kind"] = "elastic".into();
        v["loading"]["max_axial_strain"] = 1e-4.into();
    });
    let path = dir.path().join("scene.json");
    std::fs::write(&path, scene).unwrap();
    let out = dir.path().join("study");
    let o = Command::new(BIN)
        .arg("study")
        .arg(&path)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("study.csv")).unwrap();
    // Header, reference, then every variant of every knob (none coincides with this scene's
    // own values).
    let variants: usize = grainfrac_worker::study_cmd::AXES
        .iter()
        .map(|(_, v)| match v {
            Variation::Factors(f) | Variation::Values(f) => f.len(),
        })
        .sum();
    assert_eq!(csv.lines().count(), 2 + variants, "{csv}");
    let reference = csv.lines().nth(1).unwrap();
    assert!(reference.starts_with("reference,1,"), "{reference}");
    let f: Vec<&str> = reference.split(',').collect();
    assert_eq!(f[8], "0", "the reference has no error against itself");
    assert!(out.join("study.svg").exists() && out.join("study.md").exists());
    assert!(out.join("reference/summary.json").exists());
    assert!(out.join("mass_scaling_4/curve.csv").exists());

    // --resume reuses every finished run: same table (wall times included), files untouched.
    let stamp = |p: &str| std::fs::metadata(out.join(p)).unwrap().modified().unwrap();
    let resume = || {
        let o = Command::new(BIN)
            .arg("study")
            .arg(&path)
            .arg("--out")
            .arg(&out)
            .arg("--resume")
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let before = stamp("reference/summary.json");
    resume();
    assert_eq!(std::fs::read_to_string(out.join("study.csv")).unwrap(), csv);
    assert_eq!(stamp("reference/summary.json"), before);

    // A run that another build made is run again, and the rest still reused.
    let build = out.join("mass_scaling_4/build.txt");
    assert!(
        std::fs::read_to_string(&build)
            .unwrap()
            .contains("executable")
    );
    std::fs::write(&build, "grainfrac-core 0 executable 0 (0 bytes)\n").unwrap();
    let rerun_before = stamp("mass_scaling_4/summary.json");
    resume();
    assert_ne!(stamp("mass_scaling_4/summary.json"), rerun_before);
    assert_ne!(
        std::fs::read_to_string(&build).unwrap(),
        "grainfrac-core 0 executable 0 (0 bytes)\n"
    );
    assert_eq!(stamp("reference/summary.json"), before);
}

#[test]
fn a_study_over_realizations_compares_on_the_references_grain_structures() {
    let dir = tempfile::tempdir().unwrap();
    let elastic = |v: &mut serde_json::Value| {
        v["test"]["kind"] = "elastic".into();
        v["loading"]["max_axial_strain"] = 1e-4.into();
    };
    let reference = dir.path().join("reference.json");
    std::fs::write(
        &reference,
        small(|v| {
            elastic(v);
            v["seed"] = 5.into();
            v["realization"] = 2.into();
        }),
    )
    .unwrap();
    // A coarser set-up whose file names another seed: it must run on the reference's.
    let coarse = dir.path().join("coarse.json");
    std::fs::write(
        &coarse,
        small(|v| {
            elastic(v);
            v["seed"] = 99.into();
            v["loading"]["platen_velocity_m_s"] = 0.5.into();
        }),
    )
    .unwrap();
    let out = dir.path().join("front");
    let study = |extra: &[&str]| {
        Command::new(BIN)
            .arg("study")
            .arg(&reference)
            .arg("--out")
            .arg(&out)
            .args(["--only-compare", "--jobs", "2", "--compare"])
            .arg(&coarse)
            .args(extra)
            .output()
            .unwrap()
    };
    let o = study(&["--realizations", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("study.csv")).unwrap();
    // Header, then the reference and the compare scene on realizations 2 and 3: no knob variants.
    assert_eq!(csv.lines().count(), 5, "{csv}");
    for (name, realization) in [
        ("reference_r2", 2),
        ("reference_r3", 3),
        ("compare_0_r2", 2),
        ("compare_0_r3", 3),
    ] {
        let s: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join(name).join("summary.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(s["seed"], 5, "{name}");
        assert_eq!(s["realization"], realization, "{name}");
    }
    let md = std::fs::read_to_string(out.join("study.md")).unwrap();
    assert!(md.contains("over 2 realization(s)"), "{md}");
    assert!(
        md.contains("| compare: ") && md.contains("coarse.json | 1 | 0.0000 | 2/2 |"),
        "{md}"
    );
    // The realizations differ, so the references differ, and each compare run is measured
    // against the reference of its own realization.
    let peak = |name: &str| -> f64 {
        let s: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join(name).join("summary.json")).unwrap(),
        )
        .unwrap();
        s["peak_stress_mpa"].as_f64().unwrap()
    };
    let line = csv
        .lines()
        .find(|l| l.starts_with("compare,") && l.split(',').nth(15) == Some("3"))
        .unwrap();
    let err: f64 = line.split(',').nth(9).unwrap().parse().unwrap();
    let expected = (peak("compare_0_r3") - peak("reference_r3")) / peak("reference_r3");
    assert!(
        (err - expected).abs() < 1e-12,
        "{err} vs {expected}: {line}"
    );
    assert!(
        line.ends_with("coarse.json\""),
        "a compare run names its scene: {line}"
    );
    assert_ne!(peak("reference_r2"), peak("reference_r3"));

    // --tables-only re-tabulates the runs there, whichever build made them, running nothing.
    std::fs::write(out.join("compare_0_r3/build.txt"), "another build\n").unwrap();
    let summary_stamp = std::fs::metadata(out.join("compare_0_r3/summary.json"))
        .unwrap()
        .modified()
        .unwrap();
    std::fs::remove_file(out.join("study.csv")).unwrap();
    let o = study(&["--realizations", "2", "--tables-only"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(out.join("study.csv")).unwrap(), csv);
    assert_eq!(
        std::fs::metadata(out.join("compare_0_r3/summary.json"))
            .unwrap()
            .modified()
            .unwrap(),
        summary_stamp
    );
    // A realization never run is listed as such; its missing reference is an error.
    let o = study(&["--realizations", "3", "--tables-only"]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("realization 4"));

    // No realizations at all is refused before anything runs.
    let out_before = std::fs::read_to_string(out.join("study.csv")).unwrap();
    let o = study(&["--realizations", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--realizations"));
    assert_eq!(
        std::fs::read_to_string(out.join("study.csv")).unwrap(),
        out_before
    );
}
