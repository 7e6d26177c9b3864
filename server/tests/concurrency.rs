//! 64 concurrent claimers over 10,000 jobs through the real HTTP API: every job is leased to
//! one holder at a time, every result is stored exactly once, and the counts add up.

mod common;

use std::collections::{HashMap, HashSet};
use std::sync::{Arc, Mutex};

use common::{TestServer, granite};
use serde_json::json;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sixty_four_claimers_over_ten_thousand_jobs() {
    let s = Arc::new(
        TestServer::start(|c| {
            c.max_attempts = 5;
            c.read_connections = 2;
        })
        .await,
    );
    let values: Vec<f64> = (0..100).map(|i| 2.0 + i as f64 * 0.05).collect();
    let created = s
        .submit(&json!({
            "name": "load", "scene": granite(), "realizations": 100, "seed": 3,
            "axes": [{"path": "boundaries.interphase.tensile_strength_mpa", "values": values}]
        }))
        .await;
    assert_eq!(created["jobs"], 10_000);
    let id = created["id"].as_i64().unwrap();

    // job -> token of its current holder.
    let held: Arc<Mutex<HashMap<i64, String>>> = Arc::default();
    let stored: Arc<Mutex<Vec<i64>>> = Arc::default();
    let failed_once: Arc<Mutex<HashSet<i64>>> = Arc::default();
    let mut tasks = Vec::new();
    for w in 0..64 {
        let (s, held, stored, failed_once) =
            (s.clone(), held.clone(), stored.clone(), failed_once.clone());
        tasks.push(tokio::spawn(async move {
            let name = format!("w{w}");
            while let Some(lease) = s.claim(&name).await {
                let job = lease["job"].as_i64().unwrap();
                let token = lease["lease_token"].as_str().unwrap().to_string();
                if let Some(other) = held.lock().unwrap().insert(job, token.clone()) {
                    panic!("job {job} leased to {token} while {other} still held it");
                }
                // Every 50th job fails once (retryable) and comes back at attempt 2.
                if job % 50 == 0 && failed_once.lock().unwrap().insert(job) {
                    held.lock().unwrap().remove(&job);
                    let (code, body) = s.fail(&lease, "transient", true).await;
                    assert_eq!((code, body["state"].as_str()), (200, Some("queued")));
                    continue;
                }
                held.lock().unwrap().remove(&job);
                let (code, body) = s.result(&lease, 100.0 + (job % 17) as f64).await;
                assert_eq!(code, 200, "{body}");
                assert_eq!(body["stored"], true);
                stored.lock().unwrap().push(job);
                // Every 7th job's result is posted twice, as a retry after a lost response would.
                if job % 7 == 0 {
                    let (code, body) = s.result(&lease, 100.0).await;
                    assert_eq!((code, body["stored"].clone()), (200, json!(false)));
                }
            }
        }));
    }
    for t in tasks {
        t.await.unwrap();
    }
    let stored = stored.lock().unwrap().clone();
    let unique: HashSet<i64> = stored.iter().copied().collect();
    assert_eq!(stored.len(), 10_000, "one stored result per job");
    assert_eq!(unique.len(), 10_000);
    assert_eq!(failed_once.lock().unwrap().len(), 200);

    let counts = s.counts(id).await;
    assert_eq!(
        counts,
        json!({"queued": 0, "running": 0, "succeeded": 10_000, "failed": 0, "cancelled": 0})
    );
    let stats = s.get_json(&format!("/sweeps/{id}/stats")).await;
    let n: u64 = stats["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["n"].as_u64().unwrap())
        .sum();
    assert_eq!(n, 10_000);
    let rows = s.get_json(&format!("/sweeps/{id}/results")).await;
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 10_000);
    let retried = rows.iter().filter(|r| r["attempt"] == 2).count();
    assert_eq!(retried, 200, "the failed-once jobs succeeded on attempt 2");
    // The peak stored is the first post's, not the repeat's.
    assert!(rows.iter().all(|r| r["peak_stress_mpa"].as_f64().unwrap()
        == 100.0 + (r["job"].as_i64().unwrap() % 17) as f64));
    Arc::try_unwrap(s).ok().unwrap().stop().await;
}
