//! Lease expiry, retries, fencing and cancellation over HTTP, with short leases.

mod common;

use std::time::Duration;

use common::{TestServer, sweep_body};
use serde_json::{Value, json};

async fn short_lease(max_attempts: u32, backoff_s: f64) -> TestServer {
    lease_of(0.3, max_attempts, backoff_s).await
}

async fn lease_of(lease_s: f64, max_attempts: u32, backoff_s: f64) -> TestServer {
    TestServer::start(|c| {
        c.lease_s = lease_s;
        c.max_attempts = max_attempts;
        c.backoff_s = backoff_s;
        c.reap_interval_s = 0.05;
    })
    .await
}

async fn jobs(s: &TestServer, sweep: i64) -> Vec<Value> {
    s.get_json(&format!("/sweeps/{sweep}/jobs"))
        .await
        .as_array()
        .unwrap()
        .clone()
}

async fn status_code(r: reqwest::Response) -> (u16, String) {
    let code = r.status().as_u16();
    let v: Value = r.json().await.unwrap_or(Value::Null);
    (code, v["error"]["code"].as_str().unwrap_or("").to_string())
}

#[tokio::test]
async fn expired_lease_is_requeued_at_attempt_plus_one_and_the_stale_holder_is_fenced() {
    // A 1 s lease: long enough for the fresh holder to finish its steps on a busy machine.
    let s = lease_of(1.0, 3, 0.0).await;
    let id = s.submit(&sweep_body(&[4.0], 1)).await["id"]
        .as_i64()
        .unwrap();
    let stale = s.claim("slow").await.unwrap();
    assert_eq!(stale["attempt"], 1);
    assert_eq!(s.claim("other").await, None, "one holder at a time");
    let job = stale["job"].as_i64().unwrap();

    tokio::time::sleep(Duration::from_millis(1500)).await;
    let info = &jobs(&s, id).await[0];
    assert_eq!(info["state"], "queued");
    assert_eq!(info["attempt"], 2);
    assert!(
        info["last_error"]
            .as_str()
            .unwrap()
            .contains("lease expired"),
        "{info}"
    );

    let fresh = s.claim("fast").await.unwrap();
    assert_eq!(fresh["job"], job);
    assert_eq!(fresh["attempt"], 2);
    assert_ne!(fresh["lease_token"], stale["lease_token"]);

    // The stale holder is refused and changes nothing.
    let hb = s
        .post(
            &format!("/jobs/{job}/heartbeat"),
            &json!({"lease_token": stale["lease_token"], "progress": 0.9}),
        )
        .await;
    assert_eq!(status_code(hb).await, (409, "lease_lost".into()));
    let (code, body) = s.result(&stale, 999.0).await;
    assert_eq!(code, 409, "{body}");
    assert_eq!(body["error"]["code"], "lease_lost");
    let fail = s
        .post(
            &format!("/jobs/{job}/fail"),
            &json!({"lease_token": stale["lease_token"], "message": "x", "retryable": false}),
        )
        .await;
    assert_eq!(status_code(fail).await.0, 409);
    let info = &jobs(&s, id).await[0];
    assert_eq!(info["state"], "running");
    assert_eq!(info["worker"], "fast");
    assert_eq!(info["progress"], 0.0);

    // The live holder stores its result once; a repeat stores nothing new.
    let (code, body) = s.result(&fresh, 123.0).await;
    assert_eq!((code, body["stored"].clone()), (200, json!(true)));
    let (code, body) = s.result(&fresh, 123.0).await;
    assert_eq!((code, body["stored"].clone()), (200, json!(false)));
    // The stale token stays refused after success too.
    assert_eq!(s.result(&stale, 999.0).await.0, 409);
    let rows = s.get_json(&format!("/sweeps/{id}/results")).await;
    assert_eq!(rows.as_array().unwrap().len(), 1);
    assert_eq!(rows[0]["peak_stress_mpa"], 123.0);
    assert_eq!(rows[0]["attempt"], 2);
    assert_eq!(rows[0]["worker"], "fast");

    let m = s
        .http
        .get(s.url("/metrics"))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert!(m.contains("grainfrac_lease_expiries_total 1"), "{m}");
    s.stop().await;
}

#[tokio::test]
async fn heartbeats_keep_a_lease_alive_past_its_first_expiry() {
    // A 1 s lease kept alive for 2 s by heartbeats every 250 ms.
    let s = TestServer::start(|c| c.lease_s = 1.0).await;
    s.submit(&sweep_body(&[4.0], 1)).await;
    let lease = s.claim("w").await.unwrap();
    let job = lease["job"].as_i64().unwrap();
    for _ in 0..8 {
        tokio::time::sleep(Duration::from_millis(250)).await;
        let hb = s
            .post(
                &format!("/jobs/{job}/heartbeat"),
                &json!({"lease_token": lease["lease_token"]}),
            )
            .await;
        assert_eq!(hb.status(), 200);
    }
    assert_eq!(s.result(&lease, 100.0).await.0, 200);
    s.stop().await;
}

#[tokio::test]
async fn retryable_failures_stop_at_max_attempts_with_the_last_message() {
    let s = short_lease(2, 0.0).await;
    let id = s.submit(&sweep_body(&[4.0], 1)).await["id"]
        .as_i64()
        .unwrap();
    let first = s.claim("w").await.unwrap();
    let (_, r) = s.fail(&first, "out of memory (1)", true).await;
    assert_eq!(r, json!({"state": "queued", "attempt": 2}));
    let second = s.claim("w").await.unwrap();
    assert_eq!(second["attempt"], 2);
    let (_, r) = s.fail(&second, "out of memory (2)", true).await;
    assert_eq!(r, json!({"state": "failed", "attempt": 2}));
    let info = &jobs(&s, id).await[0];
    assert_eq!(info["state"], "failed");
    assert_eq!(info["last_error"], "out of memory (2)");
    assert_eq!(s.claim("w").await, None);
    assert_eq!(s.counts(id).await["failed"], 1);
    s.stop().await;
}

#[tokio::test]
async fn expiry_on_the_last_attempt_fails_the_job_and_non_retryable_fails_at_once() {
    let s = short_lease(2, 0.0).await;
    let id = s.submit(&sweep_body(&[4.0, 5.0], 1)).await["id"]
        .as_i64()
        .unwrap();
    // Job A: two expired leases → failed.
    let a1 = s.claim("w").await.unwrap();
    let b = s.claim("w").await.unwrap();
    let job_b = b["job"].as_i64().unwrap();
    let r: Value = s
        .post(
            &format!("/jobs/{job_b}/fail"),
            &json!({"lease_token": b["lease_token"], "message": "mesh failed", "retryable": false}),
        )
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(r, json!({"state": "failed", "attempt": 1}));
    tokio::time::sleep(Duration::from_millis(900)).await;
    let a2 = s.claim("w").await.unwrap();
    assert_eq!(
        (a2["job"].clone(), a2["attempt"].clone()),
        (a1["job"].clone(), json!(2))
    );
    tokio::time::sleep(Duration::from_millis(900)).await;
    let all = jobs(&s, id).await;
    assert!(all.iter().all(|j| j["state"] == "failed"), "{all:?}");
    let a = all.iter().find(|j| j["job"] == a1["job"]).unwrap();
    assert!(
        a["last_error"]
            .as_str()
            .unwrap()
            .contains("lease expired on attempt 2"),
        "{a}"
    );
    let bj = all.iter().find(|j| j["job"] == job_b).unwrap();
    assert_eq!(bj["last_error"], "mesh failed");
    assert_eq!(s.claim("w").await, None);
    s.stop().await;
}

#[tokio::test]
async fn backoff_holds_an_expired_job_back() {
    let s = short_lease(3, 30.0).await;
    let id = s.submit(&sweep_body(&[4.0], 1)).await["id"]
        .as_i64()
        .unwrap();
    s.claim("w").await.unwrap();
    tokio::time::sleep(Duration::from_millis(900)).await;
    assert_eq!(s.counts(id).await["queued"], 1);
    assert_eq!(s.claim("w").await, None, "still in its backoff");
    s.stop().await;
}

#[tokio::test]
async fn cancel_stops_queued_jobs_and_tells_running_ones_at_their_heartbeat() {
    let s = TestServer::start(|_| {}).await;
    let id = s.submit(&sweep_body(&[4.0, 5.0], 2)).await["id"]
        .as_i64()
        .unwrap();
    let lease = s.claim("w").await.unwrap();
    let job = lease["job"].as_i64().unwrap();
    let r = s.post(&format!("/sweeps/{id}/cancel"), &json!({})).await;
    assert_eq!(r.status(), 200);
    let st: Value = r.json().await.unwrap();
    assert_eq!(st["counts"]["cancelled"], 4);
    assert_eq!(st["cancelled"], true);
    let hb = s
        .post(
            &format!("/jobs/{job}/heartbeat"),
            &json!({"lease_token": lease["lease_token"]}),
        )
        .await;
    assert_eq!(status_code(hb).await, (409, "sweep_cancelled".into()));
    let (code, body) = s.result(&lease, 100.0).await;
    assert_eq!(
        (code, body["error"]["code"].clone()),
        (409, json!("sweep_cancelled"))
    );
    assert_eq!(s.claim("w").await, None);
    assert_eq!(
        s.get_json(&format!("/sweeps/{id}/results")).await,
        json!([])
    );
    assert_eq!(s.post("/sweeps/77/cancel", &json!({})).await.status(), 404);
    s.stop().await;
}

#[tokio::test]
async fn a_result_for_the_wrong_realization_is_rejected() {
    let s = TestServer::start(|_| {}).await;
    s.submit(&sweep_body(&[4.0], 1)).await;
    let mut lease = s.claim("w").await.unwrap();
    lease["scene"]["realization"] = json!(5);
    let (code, body) = s.result(&lease, 100.0).await;
    assert_eq!(code, 422);
    assert_eq!(body["error"]["field"], "summary.realization");
    s.stop().await;
}

/// The `Grainfrac-Pending` header of a 204 claim; panics on any other answer.
async fn pending_of_empty_claim(s: &TestServer) -> u64 {
    let r = s.post("/jobs/claim", &json!({"worker": "probe"})).await;
    assert_eq!(r.status(), 204);
    r.headers()
        .get("grainfrac-pending")
        .expect("a 204 claim carries Grainfrac-Pending")
        .to_str()
        .unwrap()
        .parse()
        .unwrap()
}

#[tokio::test]
async fn an_empty_claim_counts_the_jobs_still_queued_backing_off_or_leased() {
    // A 1 s lease; expired leases wait 30 s in their backoff.
    let s = lease_of(1.0, 3, 30.0).await;
    assert_eq!(pending_of_empty_claim(&s).await, 0, "no sweeps at all");
    let doc = s.get_json("/openapi.json").await;
    let header = &doc["paths"]["/api/v1/jobs/claim"]["post"]["responses"]["204"]["headers"]["Grainfrac-Pending"];
    assert_eq!(header["schema"]["type"], "integer", "documented: {header}");
    let id = s.submit(&sweep_body(&[4.0], 3)).await["id"]
        .as_i64()
        .unwrap();
    let done = s.claim("w").await.unwrap();
    assert_eq!(s.result(&done, 100.0).await.0, 200);
    s.claim("w").await.unwrap();
    s.claim("w").await.unwrap();
    assert_eq!(
        pending_of_empty_claim(&s).await,
        2,
        "two leased; the succeeded one is done"
    );
    // The holders die: their leases expire and the jobs wait in their backoff, still pending.
    let t = std::time::Instant::now();
    while s.counts(id).await["queued"] != 2 {
        assert!(t.elapsed() < Duration::from_secs(10), "never reaped");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert_eq!(pending_of_empty_claim(&s).await, 2, "backing off counts");
    let r = s.post(&format!("/sweeps/{id}/cancel"), &json!({})).await;
    assert_eq!(r.status(), 200);
    assert_eq!(
        pending_of_empty_claim(&s).await,
        0,
        "a cancelled sweep has nothing pending"
    );
    s.stop().await;
}
