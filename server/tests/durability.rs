//! Durability: the real `grainfrac-server` binary is killed with SIGKILL in the middle of a
//! sweep and restarted on the same SQLite file; the sweep finishes with every acknowledged
//! result kept, and exactly one result per job.

mod common;

use std::collections::HashSet;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

fn spawn(db: &std::path::Path, port: u16) -> Child {
    Command::new(env!("CARGO_BIN_EXE_grainfrac-server"))
        .args([
            "--db",
            db.to_str().unwrap(),
            "--listen",
            &format!("127.0.0.1:{port}"),
        ])
        .args([
            "--lease-s",
            "1",
            "--backoff-s",
            "0.05",
            "--reap-interval-s",
            "0.1",
            "--max-attempts",
            "10",
        ])
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn grainfrac-server")
}

async fn wait_up(http: &reqwest::Client, base: &str) {
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(30) {
        if let Ok(r) = http.get(format!("{base}/healthz")).send().await
            && r.status().is_success()
        {
            return;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    panic!("server at {base} did not come up");
}

/// POST until the server answers (it may be down for a while); the status and JSON body.
async fn post_retrying(http: &reqwest::Client, url: &str, body: &Value) -> (u16, Value) {
    loop {
        match http
            .post(url)
            .json(body)
            .timeout(Duration::from_secs(5))
            .send()
            .await
        {
            Ok(r) => {
                let code = r.status().as_u16();
                return (code, r.json().await.unwrap_or(Value::Null));
            }
            Err(_) => tokio::time::sleep(Duration::from_millis(20)).await,
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn kill_9_mid_sweep_loses_and_duplicates_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("durable.sqlite");
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let base = format!("http://127.0.0.1:{port}");
    let http = reqwest::Client::new();

    let mut server = spawn(&db, port);
    wait_up(&http, &base).await;
    let (code, created) = post_retrying(
        &http,
        &format!("{base}/api/v1/sweeps"),
        &common::sweep_body(&[4.0, 5.0, 6.0, 7.0], 100),
    )
    .await;
    assert_eq!(code, 201, "{created}");
    let id = created["id"].as_i64().unwrap();
    let total = 400;

    // Jobs whose result the server acknowledged (200: stored now, or stored by this same lease
    // before a response was lost to the kill).
    let acked: Arc<Mutex<Vec<i64>>> = Arc::default();
    let done = Arc::new(AtomicBool::new(false));
    let progress = Arc::new(AtomicUsize::new(0));
    let mut workers = Vec::new();
    for w in 0..8 {
        let (http, base, acked, done, progress) = (
            http.clone(),
            base.clone(),
            acked.clone(),
            done.clone(),
            progress.clone(),
        );
        workers.push(tokio::spawn(async move {
            while !done.load(Ordering::Relaxed) {
                let (code, lease) = post_retrying(
                    &http,
                    &format!("{base}/api/v1/jobs/claim"),
                    &json!({"worker": format!("w{w}")}),
                )
                .await;
                if code == 204 {
                    tokio::time::sleep(Duration::from_millis(20)).await;
                    continue;
                }
                assert_eq!(code, 200, "{lease}");
                let job = lease["job"].as_i64().unwrap();
                let summary = common::summary_for(&lease, 100.0 + job as f64);
                // Simulated work, so the kill lands while leases are out.
                tokio::time::sleep(Duration::from_millis(5)).await;
                let (code, body) = post_retrying(
                    &http,
                    &format!("{base}/api/v1/jobs/{job}/result"),
                    &json!({"lease_token": lease["lease_token"], "summary": summary}),
                )
                .await;
                match code {
                    200 => {
                        acked.lock().unwrap().push(job);
                        progress.fetch_add(1, Ordering::Relaxed);
                    }
                    409 => {} // lease lost across the restart: the job runs again elsewhere
                    other => panic!("result: {other} {body}"),
                }
            }
        }));
    }

    // Kill -9 once a good part of the sweep is in.
    while progress.load(Ordering::Relaxed) < total / 3 {
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    server.kill().unwrap(); // SIGKILL
    server.wait().unwrap();
    let acked_before_kill = acked.lock().unwrap().len();
    assert!(acked_before_kill < total, "killed mid-sweep");
    // The file as the kill left it already holds every acknowledged result.
    let acked_at_kill: Vec<i64> = acked.lock().unwrap().clone();
    tokio::time::sleep(Duration::from_millis(200)).await;

    let mut server = spawn(&db, port);
    wait_up(&http, &base).await;
    let t0 = Instant::now();
    let status = loop {
        let (_, st) = {
            let r = http
                .get(format!("{base}/api/v1/sweeps/{id}"))
                .send()
                .await
                .unwrap();
            (r.status().as_u16(), r.json::<Value>().await.unwrap())
        };
        if st["counts"]["succeeded"] == total {
            break st;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "sweep did not finish: {st}"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    done.store(true, Ordering::Relaxed);
    for w in workers {
        w.await.unwrap();
    }
    assert_eq!(
        status["counts"],
        json!({"queued": 0, "running": 0, "succeeded": total, "failed": 0, "cancelled": 0})
    );

    let rows: Value = http
        .get(format!("{base}/api/v1/sweeps/{id}/results"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), total, "one result per job");
    let stored: HashSet<i64> = rows.iter().map(|r| r["job"].as_i64().unwrap()).collect();
    assert_eq!(stored.len(), total, "no duplicated result");
    let acked: HashSet<i64> = acked.lock().unwrap().iter().copied().collect();
    assert_eq!(
        acked, stored,
        "every stored result was acknowledged and every job finished"
    );
    assert!(
        acked_at_kill.iter().all(|j| stored.contains(j)),
        "no result acknowledged before the kill was lost"
    );
    server.kill().unwrap();
    server.wait().unwrap();
}
