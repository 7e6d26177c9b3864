//! Queue guarantees under real faults, with real worker and server processes and the real core:
//! a worker killed mid-job, a server killed and restarted on the same file, a sweep cancelled
//! mid-run, a worker stopped by SIGTERM, and a worker that loses the server with a result in hand.

use std::time::{Duration, Instant};

use grainfrac_tests::{Api, Server, one_at_a_time, scene, slow_tiny_scene, sweep_of, worker};
use serde_json::Value;

/// The tiny scene at a quarter of its platen speed: a few seconds per realization.
fn medium_scene() -> Value {
    let mut s = scene("tiny-ucs.json");
    s["loading"]["platen_velocity_m_s"] = 0.25.into();
    s
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_worker_killed_mid_job_loses_its_lease_and_the_job_completes_once_elsewhere() {
    let _serial = one_at_a_time().await;
    let dir = tempfile::tempdir().unwrap();
    let server = Server::start(
        dir.path(),
        &[
            "--lease-s",
            "2",
            "--reap-interval-s",
            "0.2",
            "--backoff-s",
            "0",
        ],
    )
    .await;
    let api = Api::new(&server.url);
    let id = api.submit(&sweep_of(medium_scene(), 1)).await;
    let mut a = worker(dir.path(), "a", &server.url, &["--concurrency", "1"]);
    a.wait_log("job leased", 1, Duration::from_secs(60));
    a.kill9();
    let killed = Instant::now();
    assert_eq!(
        api.counts(id).await["running"],
        1,
        "still leased to the dead worker"
    );
    // No --until-empty: the queue is empty until the dead worker's lease expires.
    let mut b = worker(
        dir.path(),
        "b",
        &server.url,
        &["--concurrency", "1", "--poll-s", "0.2"],
    );
    api.wait_count(id, "succeeded", 1, Duration::from_secs(120))
        .await;
    assert!(
        killed.elapsed() >= Duration::from_millis(1500),
        "re-leased only after expiry"
    );
    b.signal("TERM");
    assert_eq!(b.wait_exit(Duration::from_secs(60)), Some(0));
    let jobs = api.jobs(id).await;
    assert_eq!(jobs.len(), 1);
    assert_eq!(jobs[0]["attempt"], 2, "{}", jobs[0]);
    let rows = api.get(&format!("/sweeps/{id}/results")).await;
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 1, "stored once");
    assert!(
        rows[0]["worker"].as_str().unwrap().starts_with("b/"),
        "{}",
        rows[0]
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn workers_ride_out_a_server_killed_and_restarted_on_the_same_file() {
    let _serial = one_at_a_time().await;
    let dir = tempfile::tempdir().unwrap();
    let server = Server::start(dir.path(), &["--lease-s", "15", "--reap-interval-s", "0.2"]).await;
    let api = Api::new(&server.url);
    let id = api.submit(&sweep_of(medium_scene(), 6)).await;
    let mut workers: Vec<_> = (0..2)
        .map(|i| {
            worker(
                dir.path(),
                &format!("w{i}"),
                &server.url,
                &[
                    "--concurrency",
                    "1",
                    "--until-empty",
                    "--empty-wait-s",
                    "2",
                    "--backoff-max-s",
                    "1",
                ],
            )
        })
        .collect();
    api.wait_count(id, "running", 2, Duration::from_secs(60))
        .await;
    let url = server.url.clone();
    let port = server.port;
    // kill -9 the server mid-run; the workers keep solving and retry.
    let server = {
        let mut s = server;
        s.proc.kill9();
        tokio::time::sleep(Duration::from_secs(2)).await;
        s.restart().await
    };
    assert_eq!(server.port, port);
    let api = Api::new(&url);
    api.wait_count(id, "succeeded", 6, Duration::from_secs(300))
        .await;
    for w in &mut workers {
        assert_eq!(
            w.wait_exit(Duration::from_secs(60)),
            Some(0),
            "{}",
            w.log_text()
        );
    }
    let counts = api.counts(id).await;
    assert_eq!(counts["failed"], 0, "{counts}");
    let rows = api.get(&format!("/sweeps/{id}/results")).await;
    let rows = rows.as_array().unwrap();
    let mut jobs: Vec<i64> = rows.iter().map(|r| r["job"].as_i64().unwrap()).collect();
    jobs.sort();
    jobs.dedup();
    assert_eq!(
        (rows.len(), jobs.len()),
        (6, 6),
        "each job stored exactly once"
    );
    // The outage (2 s) was shorter than the lease (15 s): nothing had to be re-run.
    for j in api.jobs(id).await {
        assert_eq!(j["attempt"], 1, "{j}");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cancelling_a_sweep_stops_every_workers_solve_within_one_heartbeat() {
    let _serial = one_at_a_time().await;
    let dir = tempfile::tempdir().unwrap();
    // Lease 1.5 s: the workers heartbeat every 0.5 s.
    let server = Server::start(
        dir.path(),
        &["--lease-s", "1.5", "--reap-interval-s", "0.2"],
    )
    .await;
    let api = Api::new(&server.url);
    let id = api.submit(&sweep_of(slow_tiny_scene(), 3)).await;
    let mut workers: Vec<_> = (0..3)
        .map(|i| {
            worker(
                dir.path(),
                &format!("w{i}"),
                &server.url,
                &["--concurrency", "1"],
            )
        })
        .collect();
    api.wait_count(id, "running", 3, Duration::from_secs(60))
        .await;
    // Solving for a moment (past meshing and set-up).
    for w in &workers {
        w.wait_log("job leased", 1, Duration::from_secs(10));
    }
    tokio::time::sleep(Duration::from_millis(500)).await;
    let t0 = Instant::now();
    api.post(&format!("/sweeps/{id}/cancel")).await;
    let mut stopped_after = Vec::new();
    let mut pending: Vec<usize> = (0..3).collect();
    while !pending.is_empty() && t0.elapsed() < Duration::from_secs(10) {
        pending.retain(|&i| {
            if workers[i]
                .log_lines("solve stopped; work dropped")
                .is_empty()
            {
                true
            } else {
                stopped_after.push(t0.elapsed().as_secs_f64());
                false
            }
        });
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    assert!(
        pending.is_empty(),
        "workers {pending:?} still solving 10 s after the cancel"
    );
    eprintln!("solves stopped {stopped_after:?} s after the cancel (heartbeat 0.5 s)");
    for s in &stopped_after {
        // One heartbeat interval, plus scheduling slack on a loaded 2-core machine.
        assert!(*s < 0.5 + 1.0, "stopped {s} s after the cancel");
    }
    let counts = api.counts(id).await;
    assert_eq!(counts["succeeded"], 0, "{counts}");
    for w in &mut workers {
        assert!(w.running(), "cancel stops the job, not the worker");
        w.signal("TERM");
        assert_eq!(w.wait_exit(Duration::from_secs(20)), Some(0));
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_hands_a_running_job_back_for_immediate_re_lease() {
    let _serial = one_at_a_time().await;
    let dir = tempfile::tempdir().unwrap();
    // A 60 s lease: if the job were left leased it would stay `running` for a minute.
    let server = Server::start(dir.path(), &["--lease-s", "60", "--backoff-s", "0"]).await;
    let api = Api::new(&server.url);
    let id = api.submit(&sweep_of(slow_tiny_scene(), 1)).await;
    let mut w = worker(
        dir.path(),
        "w",
        &server.url,
        &["--concurrency", "1", "--grace-s", "1"],
    );
    w.wait_log("job leased", 1, Duration::from_secs(60));
    let t = Instant::now();
    w.signal("TERM");
    assert_eq!(
        w.wait_exit(Duration::from_secs(20)),
        Some(0),
        "{}",
        w.log_text()
    );
    assert!(
        t.elapsed() < Duration::from_secs(10),
        "exited {:?} after SIGTERM",
        t.elapsed()
    );
    let jobs = api.jobs(id).await;
    assert_eq!(jobs[0]["state"], "queued", "{}", jobs[0]);
    assert!(
        jobs[0]["last_error"]
            .as_str()
            .unwrap_or("")
            .contains("signal"),
        "{}",
        jobs[0]
    );
    // Re-leased at once by the next worker.
    let mut next = worker(dir.path(), "next", &server.url, &["--concurrency", "1"]);
    api.wait_count(id, "running", 1, Duration::from_secs(30))
        .await;
    next.kill9();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_result_finished_while_the_server_is_down_is_delivered_when_it_returns() {
    let _serial = one_at_a_time().await;
    let dir = tempfile::tempdir().unwrap();
    let server = Server::start(dir.path(), &["--lease-s", "60"]).await;
    let api = Api::new(&server.url);
    let id = api.submit(&sweep_of(medium_scene(), 1)).await;
    let mut w = worker(
        dir.path(),
        "w",
        &server.url,
        &[
            "--concurrency",
            "1",
            "--until-empty",
            "--empty-wait-s",
            "1",
            "--backoff-max-s",
            "1",
        ],
    );
    w.wait_log("job leased", 1, Duration::from_secs(60));
    let mut server = server;
    server.proc.kill9();
    // The solve ends with nobody to tell; the worker keeps the result.
    w.wait_log(
        "result: server unreachable; keeping it and retrying",
        1,
        Duration::from_secs(120),
    );
    assert!(w.log_lines("result delivered").is_empty());
    let server = server.restart().await;
    let api = Api::new(&server.url);
    api.wait_count(id, "succeeded", 1, Duration::from_secs(60))
        .await;
    assert_eq!(w.wait_exit(Duration::from_secs(60)), Some(0));
    w.wait_log("result delivered", 1, Duration::from_secs(1));
    let jobs = api.jobs(id).await;
    assert_eq!(
        jobs[0]["attempt"], 1,
        "delivered by the first lease, not re-run: {}",
        jobs[0]
    );
}
