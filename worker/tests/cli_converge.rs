//! `grainfrac-worker converge` through the real binary: a small convergence study of
//! `scenes/tiny-ucs.json` (three element sizes × two realizations), its files and tables, a
//! resumed study that reuses every run, and a level the scene rules reject.

mod support;

use std::ffi::OsString;
use std::path::Path;

fn scene() -> &'static Path {
    Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/tiny-ucs.json"
    ))
}

fn converge(out: &Path, extra: &[&str]) -> (i32, String, String) {
    let mut args: Vec<OsString> = vec![
        "converge".into(),
        scene().into(),
        "--out".into(),
        out.into(),
    ];
    args.extend(["--levels", "3", "--realizations", "2", "--jobs", "2"].map(OsString::from));
    args.extend(extra.iter().map(OsString::from));
    support::worker(&args)
}

#[test]
fn a_small_study_runs_every_level_and_realization_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("conv");
    let (code, stdout, stderr) = converge(&out, &[]);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    let csv = std::fs::read_to_string(out.join("converge.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 7, "{csv}");
    let header: Vec<&str> = lines[0].split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    // Levels 1, 0.8, 0.64 mm, realizations 0 and 1 of each; finer meshes take more
    // element-steps.
    let mut per_level = [0u64; 3];
    for (i, l) in lines[1..].iter().enumerate() {
        let f: Vec<&str> = l.split(',').collect();
        let level: usize = f[col("level")].parse().unwrap();
        assert_eq!(level, i / 2, "{l}");
        let h: f64 = f[col("h_mm")].parse().unwrap();
        assert!((h - 1.0 / 1.25f64.powi(level as i32)).abs() < 1e-9, "{l}");
        assert_eq!(f[col("realization")], (i % 2).to_string(), "{l}");
        let peak: f64 = f[col("peak_stress")].parse().unwrap();
        assert!(peak > 50.0 && peak < 500.0, "{l}");
        per_level[level] += f[col("element_steps")].parse::<u64>().unwrap();
        let run = out.join(format!("h{h:.4}_r{}", i % 2));
        assert!(run.join("summary.json").is_file(), "{}", run.display());
    }
    assert!(per_level[0] < per_level[2], "{per_level:?}");
    let md = std::fs::read_to_string(out.join("converge.md")).unwrap();
    assert_eq!(md, stdout);
    for section in [
        "## peak stress",
        "## E",
        "## CI",
        "## CD",
        "mean vs finest",
        "realizations vs finest",
    ] {
        assert!(md.contains(section), "{section} missing:\n{md}");
    }
    let svg = std::fs::read_to_string(out.join("converge.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.matches("<polyline").count() == 3);
    // Resumed: the same tables, every run reused.
    let (code, again, stderr) = converge(&out, &["--resume"]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(again, stdout);
    assert_eq!(stderr.matches("reused").count(), 6, "{stderr}");
    // --tables-only: the same tables from runs another build made, nothing run.
    for entry in std::fs::read_dir(&out).unwrap().flatten() {
        let build = entry.path().join("build.txt");
        if build.exists() {
            std::fs::write(&build, "another build\n").unwrap();
        }
    }
    let (code, again, stderr) = converge(&out, &["--tables-only"]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(again, stdout);
    assert!(!stderr.contains("convergence run"), "{stderr}");
}

#[test]
fn a_level_the_scene_rules_reject_is_an_error_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("conv");
    let (code, _, stderr) = converge(&out, &["--coarsest-mm", "50"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("level 0") && stderr.contains("mesh.element_size_mm"),
        "{stderr}"
    );
    assert!(!out.exists(), "nothing may be written");
    let (code, _, stderr) = converge(&out, &["--ratio", "1"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("--ratio"), "{stderr}");
}
