//! Restarting `grainfrac-server --submit FILE --exit-when-done` on the same database does not
//! queue the sweep again: `--submit` posts with an `Idempotency-Key` hashed from the request, so
//! the second run finds the first run's sweep (200, not 201), watches it and prints the same
//! table; the database holds one sweep with its jobs, and the CSV beside it is the export's
//! bytes.

use std::time::Duration;

use grainfrac_tests::{Api, ExitWhenDone, Proc, Server, bin, free_port, repo};

/// A sweep file `sweep.json` of 2 points × `realizations` of the tiny scene in `dir`.
fn tiny_sweep_file(dir: &std::path::Path, realizations: u32) -> std::path::PathBuf {
    std::fs::copy(repo().join("scenes/tiny-ucs.json"), dir.join("tiny.json")).unwrap();
    let sweep = dir.join("sweep.json");
    std::fs::write(
        &sweep,
        format!(
            r#"{{"name": "restart", "scene": "tiny.json",
                "axes": [{{"path": "boundaries.interphase.tensile_strength_mpa", "values": [4.0, 8.0]}}],
                "realizations": {realizations}, "seed": 3}}"#
        ),
    )
    .unwrap();
    sweep
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_run_killed_midway_is_finished_by_the_next_one_without_a_second_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = tiny_sweep_file(dir.path(), 4);
    let db = dir.path().join("killed.sqlite");
    let args = |port: u16| -> Vec<String> {
        [
            "--db",
            db.to_str().unwrap(),
            "--listen",
            &format!("127.0.0.1:{port}"),
            "--local-workers",
            "2",
            // Short leases: the jobs the killed run held come back within seconds.
            "--lease-s",
            "2",
            "--submit",
            sweep.to_str().unwrap(),
        ]
        .map(String::from)
        .to_vec()
    };
    let mut a = args(free_port());
    a.push("--exit-when-done".into());
    let mut first = Proc::spawn(
        "first run",
        &bin("grainfrac-server"),
        &a,
        &[],
        &dir.path().join("first.log"),
    );
    // The first progress line is "0/8 done"; the second comes with the first stored results.
    first.wait_log(" done (", 2, Duration::from_secs(120));
    first.kill9();
    let at_kill = first.log_lines(" done (");
    eprintln!("killed after: {:?}", at_kill.last());

    let second = tokio::task::block_in_place(|| {
        ExitWhenDone::run(&args(free_port()), Duration::from_secs(300))
    });
    assert!(
        second.status.success(),
        "{}\n{}",
        second.stdout,
        second.stderr
    );
    second.check_split();
    assert!(
        second
            .stderr
            .contains("sweep 1 (2 points, 8 jobs) was already submitted from this file"),
        "{}",
        second.stderr
    );
    assert!(
        second.stderr.contains("8 succeeded, 0 failed"),
        "{}",
        second.stderr
    );
    let csv = std::fs::read_to_string(dir.path().join("sweep-1-results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 8, "{csv}");
    let server = Server::start_on(db.clone(), free_port(), vec![]).await;
    let sweeps = Api::new(&server.url).get("/sweeps").await;
    assert_eq!(sweeps.as_array().unwrap().len(), 1, "{sweeps}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_second_run_with_the_same_file_and_database_queues_nothing_and_prints_the_same_table() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = tiny_sweep_file(dir.path(), 2);
    let db = dir.path().join("restart.sqlite");
    let args = |port: u16| -> Vec<String> {
        vec![
            "--db".into(),
            db.display().to_string(),
            "--listen".into(),
            format!("127.0.0.1:{port}"),
            "--local-workers".into(),
            "2".into(),
            "--submit".into(),
            sweep.display().to_string(),
        ]
    };
    let limit = Duration::from_secs(300);
    let first = tokio::task::block_in_place(|| ExitWhenDone::run(&args(free_port()), limit));
    assert!(first.status.success(), "{}\n{}", first.stdout, first.stderr);
    let table1 = first.check_split();
    assert!(
        first
            .stderr
            .contains("submitted sweep 1 (2 points, 4 jobs)"),
        "{}",
        first.stderr
    );
    let csv_path = dir.path().join("sweep-1-results.csv");
    let csv1 = std::fs::read(&csv_path).unwrap();
    assert_eq!(String::from_utf8_lossy(&csv1).lines().count(), 1 + 4);

    let second = tokio::task::block_in_place(|| ExitWhenDone::run(&args(free_port()), limit));
    assert!(
        second.status.success(),
        "{}\n{}",
        second.stdout,
        second.stderr
    );
    let table2 = second.check_split();
    eprintln!("{}", second.stdout);
    assert!(
        second
            .stderr
            .contains("sweep 1 (2 points, 4 jobs) was already submitted from this file"),
        "{}",
        second.stderr
    );
    assert!(
        !second.stderr.contains("submitted sweep"),
        "{}",
        second.stderr
    );
    assert_eq!(table2, table1, "the same sweep, the same table");
    assert_eq!(std::fs::read(&csv_path).unwrap(), csv1, "the same CSV");

    // Open the database again, as the results lines say: one sweep, its 4 jobs all done, and
    // the CSV file is the export's bytes.
    let server = Server::start_on(db.clone(), free_port(), vec![]).await;
    let api = Api::new(&server.url);
    let sweeps = api.get("/sweeps").await;
    let sweeps = sweeps.as_array().unwrap();
    assert_eq!(sweeps.len(), 1, "{sweeps:?}");
    assert_eq!(sweeps[0]["jobs"], 4);
    assert_eq!(sweeps[0]["counts"]["succeeded"], 4);
    assert_eq!(api.jobs(1).await.len(), 4);
    let (status, kind, body) = api.get_text("/sweeps/1/results?format=csv").await;
    assert_eq!((status, kind.starts_with("text/csv")), (200, true));
    assert_eq!(body.as_bytes(), csv1.as_slice());
}
