//! The README's main job: `grainfrac-server --local-workers 2 --submit
//! scenes/demo-granite-sweep.json --exit-when-done` runs the server with two embedded workers,
//! runs the 12 real realizations, prints the statistics table (and only the table and where the
//! results are) on stdout, writes the results CSV next to the database, exits 0.

use std::time::Duration;

use grainfrac_tests::{ExitWhenDone, free_port};

#[test]
fn the_main_job_runs_the_demo_sweep_with_local_workers_and_prints_its_stats() {
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let db = dir.path().join("demo.sqlite");
    let args: Vec<String> = [
        "--db",
        db.to_str().unwrap(),
        "--listen",
        &format!("127.0.0.1:{port}"),
        "--local-workers",
        "2",
        "--submit",
        "scenes/demo-granite-sweep.json",
    ]
    .map(String::from)
    .to_vec();
    // Bounded: killed if it runs past 10 minutes.
    let run = ExitWhenDone::run(&args, Duration::from_secs(600));
    let (stdout, stderr) = (&run.stdout, &run.stderr);
    assert!(
        run.status.success(),
        "exit {:?}\nstdout:\n{stdout}\nstderr:\n{stderr}",
        run.status
    );
    eprintln!("{stdout}\n(main job: {:.1} s)", run.wall_s);
    let table = run.check_split();
    assert!(
        stderr.contains("submitted sweep 1 (3 points, 12 jobs)"),
        "{stderr}"
    );
    assert!(stderr.contains("12 succeeded, 0 failed"), "{stderr}");
    // One table row per interphase cohesion, each with n = 4; weaker boundaries, weaker rock
    // (same seeds at every point, so the comparison is paired).
    let mut means = Vec::new();
    for v in ["10.0", "22.0", "34.0"] {
        let row = table
            .lines()
            .find(|l| l.starts_with(&format!("interphase.cohesion_mpa={v}")))
            .unwrap_or_else(|| panic!("no row for {v}:\n{stdout}"));
        let n: Vec<&str> = row.split_whitespace().collect();
        assert_eq!(n[1], "4", "{row}");
        let ucs: f64 = n[2].parse().unwrap();
        assert!(ucs > 20.0 && ucs < 1000.0, "{row}");
        // n = 4: the CI and the Weibull modulus are shown, starred as not meaningful.
        assert!(n[5].ends_with("]*") && n[8].ends_with('*'), "{row}");
        means.push(ucs);
    }
    assert!(
        table.contains("* not meaningful: 95% CI from n < 5, Weibull m from n < 10"),
        "{table}"
    );
    assert!(
        means[0] < means[2],
        "UCS at c = 10 MPa below c = 34 MPa: {means:?}"
    );
    // Where the results are: the database, the CSV beside it with one row per realization, and
    // how to open them again; no dashboard URL of the server that has just stopped.
    let db_abs = std::path::absolute(&db).unwrap();
    assert_eq!(run.place("database"), db_abs.display().to_string());
    let csv_path = dir.path().join("sweep-1-results.csv");
    assert!(
        run.place("csv")
            .starts_with(&format!("{} (12 rows", csv_path.display())),
        "{stdout}"
    );
    let csv = std::fs::read_to_string(&csv_path).unwrap();
    let mut lines = csv.lines();
    assert!(
        lines
            .next()
            .unwrap()
            .starts_with("job,point,boundaries.interphase.cohesion_mpa,seed,"),
        "{csv}"
    );
    assert_eq!(lines.count(), 12, "one row per realization:\n{csv}");
    assert_eq!(
        run.place("re-open"),
        format!(
            "grainfrac-server --db {} --listen 127.0.0.1:{port}",
            db_abs.display()
        )
    );
    assert!(
        stdout.contains(&format!(
            "http://127.0.0.1:{port}/api/v1/sweeps/1/results?format=csv"
        )),
        "{stdout}"
    );
}
