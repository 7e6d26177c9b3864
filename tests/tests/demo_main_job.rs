//! The README's main job: `grainfrac-server --local-workers 2 --submit
//! scenes/demo-granite-sweep.json --exit-when-done` runs the server with two embedded workers,
//! runs the 12 real realizations, prints the statistics table and the dashboard URL, exits 0.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use grainfrac_tests::{bin, free_port, repo};

#[test]
fn the_main_job_runs_the_demo_sweep_with_local_workers_and_prints_its_stats() {
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let server = bin("grainfrac-server");
    let t = Instant::now();
    let mut child = Command::new(server)
        .current_dir(repo())
        .args(["--db"])
        .arg(dir.path().join("demo.sqlite"))
        .args(["--listen", &format!("127.0.0.1:{port}")])
        .args([
            "--local-workers",
            "2",
            "--submit",
            "scenes/demo-granite-sweep.json",
            "--exit-when-done",
        ])
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Bounded: kill it if it runs past 10 minutes.
    let limit = Duration::from_secs(600);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("the main job did not finish within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        status.success(),
        "exit {status:?}\nstdout:\n{stdout}\nstderr:\n{stderr}"
    );
    eprintln!("{stdout}\n(main job: {:.1} s)", t.elapsed().as_secs_f64());
    assert!(
        stdout.contains("submitted sweep 1 (3 points, 12 jobs)"),
        "{stdout}"
    );
    assert!(stdout.contains("12 succeeded, 0 failed"), "{stdout}");
    assert!(
        stdout.contains(&format!("dashboard: http://127.0.0.1:{port}/")),
        "{stdout}"
    );
    // One table row per interphase cohesion, each with n = 4; weaker boundaries, weaker rock
    // (same seeds at every point, so the comparison is paired).
    let mut means = Vec::new();
    for v in ["10.0", "22.0", "34.0"] {
        let row = stdout
            .lines()
            .find(|l| l.starts_with(&format!("interphase.cohesion_mpa={v}")))
            .unwrap_or_else(|| panic!("no row for {v}:\n{stdout}"));
        let n: Vec<&str> = row.split_whitespace().collect();
        assert_eq!(n[1], "4", "{row}");
        let ucs: f64 = n[2].parse().unwrap();
        assert!(ucs > 20.0 && ucs < 1000.0, "{row}");
        means.push(ucs);
    }
    assert!(
        means[0] < means[2],
        "UCS at c = 10 MPa below c = 34 MPa: {means:?}"
    );
}
