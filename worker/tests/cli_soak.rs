//! `grainfrac-worker soak` through the real binary: a small soak that passes (and so fails on
//! any energy growth or a balance error above 0.5 %), one whose limit no run can meet (every
//! run's files kept, with its first anomaly), and bad input.
//!
//! The passing soak runs `scenes/small-ucs-granite.json` (the granite UCS scene at 10 × 20 mm,
//! contact and friction on) on seeds 6 and 7: before the fixes of issue 15, realizations 1 of
//! both ended with balance errors of 1.8 and 3.3 %.

mod support;

use std::ffi::OsString;
use std::path::Path;

fn scene() -> &'static Path {
    Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/tiny-ucs.json"
    ))
}

fn small_granite() -> &'static Path {
    Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/small-ucs-granite.json"
    ))
}

fn soak(scene: &Path, seeds: &str, out: &Path, extra: &[&str]) -> (i32, String, String) {
    let mut args: Vec<OsString> = vec!["soak".into(), scene.into(), "--out".into(), out.into()];
    args.extend(["--seeds", seeds, "--realizations", "2", "--jobs", "2"].map(OsString::from));
    args.extend(extra.iter().map(OsString::from));
    support::worker(&args)
}

#[test]
fn a_small_soak_on_two_seeds_closes_its_energy_books() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("soak");
    let (code, stdout, stderr) = soak(small_granite(), "6..7", &out, &[]);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    let csv = std::fs::read_to_string(out.join("soak.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 5, "{csv}");
    let header: Vec<&str> = lines[0].split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for l in &lines[1..] {
        let f: Vec<&str> = l.split(',').collect();
        assert_eq!(f[col("passed")], "yes", "{l}");
        let max: f64 = f[col("balance_error_max")].parse().unwrap();
        let end: f64 = f[col("balance_error_end")].parse().unwrap();
        assert!(max >= end && max <= 0.005, "{l}");
        assert!(f[col("first_anomaly_step")].is_empty());
    }
    // Seeds 2 and 3, realizations 0 and 1, in that order.
    let ids: Vec<(&str, &str)> = lines[1..]
        .iter()
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[0], f[1])
        })
        .collect();
    assert_eq!(ids, [("6", "0"), ("6", "1"), ("7", "0"), ("7", "1")]);
    assert!(stdout.contains("4 of 4 runs passed"), "{stdout}");
    assert!(!out.join("seed6_r0").exists(), "passing runs keep no files");
}

#[test]
fn failing_runs_keep_their_files_and_first_anomaly() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("soak");
    let (code, _, stderr) = soak(scene(), "2..3", &out, &["--max-balance-error", "1e-9"]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("4 of 4 runs failed"), "{stderr}");
    for run in ["seed2_r0", "seed2_r1", "seed3_r0", "seed3_r1"] {
        let d = out.join(run);
        assert!(d.join("summary.json").exists(), "{run}");
        let a = std::fs::read_to_string(d.join("anomaly.txt")).unwrap();
        let step: u64 = a
            .lines()
            .find_map(|l| l.strip_prefix("first anomaly at step "))
            .unwrap()
            .parse()
            .unwrap();
        assert!(step > 0, "{a}");
        assert!(a.contains("largest fracture jump"), "{a}");
        let e = std::fs::read_to_string(d.join("energy.csv")).unwrap();
        assert!(e.starts_with("step,input_j,external_j,"), "{e}");
        assert!(e.lines().count() > 10);
    }
    assert!(out.join("soak.md").exists());
}

#[test]
fn bad_seeds_are_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("soak");
    let (code, _, stderr) = support::worker(&[
        "soak".as_ref(),
        scene().as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--seeds".as_ref(),
        "4..2".as_ref(),
    ]);
    assert_eq!(code, 2);
    assert!(stderr.contains("--seeds"), "{stderr}");
    assert!(!out.exists());
}
