//! `POST /sweeps` with an `Idempotency-Key`, against a real server over a real SQLite file
//! (migrated by sqlx at start-up): the same key and body answer the first sweep with 200 and
//! queue nothing; the same key with another body is a 409 naming the header; a malformed key is
//! a 422 naming it; the key is stored in the `sweeps` row of migration 0004.

mod common;

use common::{TestServer, sweep_body};
use serde_json::{Value, json};

async fn post_keyed(s: &TestServer, key: &str, body: &Value) -> reqwest::Response {
    s.http
        .post(s.url("/api/v1/sweeps"))
        .header("Idempotency-Key", key)
        .json(body)
        .send()
        .await
        .unwrap()
}

/// Total jobs over every sweep, as the queue lists them.
async fn all_jobs(s: &TestServer) -> usize {
    let sweeps = s.get_json("/sweeps").await;
    let mut n = 0;
    for sw in sweeps.as_array().unwrap() {
        let id = sw["id"].as_i64().unwrap();
        n += s
            .get_json(&format!("/sweeps/{id}/jobs"))
            .await
            .as_array()
            .unwrap()
            .len();
    }
    n
}

#[tokio::test]
async fn the_same_key_and_body_answer_the_first_sweep_and_queue_nothing() {
    let s = TestServer::start(|_| {}).await;
    let body = sweep_body(&[4.0, 6.0], 3);
    let r = post_keyed(&s, "run-2026-01", &body).await;
    assert_eq!(r.status(), 201);
    let first: Value = r.json().await.unwrap();
    assert_eq!(first["jobs"], 6);
    assert_eq!(all_jobs(&s).await, 6);

    // Same body with its keys in another order and laid out differently: the same request.
    let mut reordered = serde_json::Map::new();
    for k in ["seed", "realizations", "axes", "scene", "name"] {
        reordered.insert(k.into(), body[k].clone());
    }
    let text = serde_json::to_string_pretty(&Value::Object(reordered)).unwrap();
    let r = s
        .http
        .post(s.url("/api/v1/sweeps"))
        .header("Idempotency-Key", "run-2026-01")
        .header("content-type", "application/json")
        .body(text)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200, "a repeat is not a creation");
    let again: Value = r.json().await.unwrap();
    assert_eq!(
        again, first,
        "the repeat answers the first sweep's SweepCreated"
    );
    assert_eq!(s.get_json("/sweeps").await.as_array().unwrap().len(), 1);
    assert_eq!(all_jobs(&s).await, 6, "job count unchanged");

    // A repeat after some work is done still answers the same sweep and requeues nothing.
    let lease = s.claim("w").await.unwrap();
    let (code, _) = s.result(&lease, 180.0).await;
    assert_eq!(code, 200);
    let r = post_keyed(&s, "run-2026-01", &body).await;
    assert_eq!(r.status(), 200);
    let c = s.counts(first["id"].as_i64().unwrap()).await;
    assert_eq!(
        (c["succeeded"].as_u64(), c["queued"].as_u64()),
        (Some(1), Some(5))
    );

    // Without a key, or with another key, the same body is a new sweep.
    s.submit(&body).await;
    let r = post_keyed(&s, "run-2026-02", &body).await;
    assert_eq!(r.status(), 201);
    assert_eq!(s.get_json("/sweeps").await.as_array().unwrap().len(), 3);
    assert_eq!(all_jobs(&s).await, 18);

    // The key and the request's hash are in the sweeps row (migration 0004).
    let db = grainfrac_server::Db::open(&s.dir.path().join("test.sqlite"), 1)
        .await
        .unwrap();
    let pool = db.writer.clone();
    let rows: Vec<(i64, Option<String>, Option<String>)> =
        sqlx::query_as("SELECT id, idempotency_key, request_sha256 FROM sweeps ORDER BY id")
            .fetch_all(&pool)
            .await
            .unwrap();
    assert_eq!(rows.len(), 3);
    assert_eq!(rows[0].1.as_deref(), Some("run-2026-01"));
    assert_eq!(rows[0].2.as_ref().map(String::len), Some(64));
    assert_eq!((rows[1].1.as_deref(), rows[1].2.as_deref()), (None, None));
    assert_eq!(rows[2].1.as_deref(), Some("run-2026-02"));
    assert_eq!(rows[0].2, rows[2].2, "same body, same hash");
    // The index refuses a second row with the same key.
    let dup = sqlx::query("UPDATE sweeps SET idempotency_key = 'run-2026-01' WHERE id = 3")
        .execute(&pool)
        .await;
    assert!(dup.is_err(), "idempotency_key is unique");
    db.close().await;
    s.stop().await;
}

#[tokio::test]
async fn the_same_key_with_another_body_is_a_409_naming_the_header() {
    let s = TestServer::start(|_| {}).await;
    let r = post_keyed(&s, "k1", &sweep_body(&[4.0], 2)).await;
    assert_eq!(r.status(), 201);
    let r = post_keyed(&s, "k1", &sweep_body(&[4.0], 3)).await;
    assert_eq!(r.status(), 409);
    let v: Value = r.json().await.unwrap();
    assert_eq!(v["error"]["code"], "idempotency_key_reused", "{v}");
    assert_eq!(v["error"]["field"], "Idempotency-Key", "{v}");
    assert!(
        v["error"]["message"].as_str().unwrap().contains("sweep 1"),
        "{v}"
    );
    assert_eq!(s.get_json("/sweeps").await.as_array().unwrap().len(), 1);
    assert_eq!(all_jobs(&s).await, 2);
}

#[tokio::test]
async fn a_malformed_key_is_a_422_naming_the_header_and_writes_nothing() {
    let s = TestServer::start(|_| {}).await;
    let body = sweep_body(&[4.0], 2);
    for key in ["", "has space", &"x".repeat(201)] {
        let r = post_keyed(&s, key, &body).await;
        assert_eq!(r.status(), 422, "key {key:?}");
        let v: Value = r.json().await.unwrap();
        assert_eq!(v["error"]["field"], "Idempotency-Key", "{v}");
    }
    // 200 characters is the longest accepted.
    let r = post_keyed(&s, &"x".repeat(200), &body).await;
    assert_eq!(r.status(), 201);
    assert_eq!(s.get_json("/sweeps").await.as_array().unwrap().len(), 1);
    // A keyed request that is invalid is still refused for what is wrong with it.
    let mut bad = body.clone();
    bad["realizations"] = json!(0);
    let r = post_keyed(&s, "k-bad", &bad).await;
    assert_eq!(r.status(), 422);
    let v: Value = r.json().await.unwrap();
    assert_eq!(v["error"]["field"], "realizations", "{v}");
}

#[tokio::test]
async fn the_openapi_document_declares_the_header_and_its_answers() {
    let s = TestServer::start(|_| {}).await;
    let doc = s.get_json("/openapi.json").await;
    let op = &doc["paths"]["/api/v1/sweeps"]["post"];
    let params = op["parameters"].as_array().expect("parameters");
    let p = params
        .iter()
        .find(|p| p["name"] == "Idempotency-Key")
        .expect("Idempotency-Key parameter");
    assert_eq!(p["in"], "header");
    assert_eq!(p["required"], false);
    assert_eq!(p["schema"]["maxLength"], 200, "{p}");
    for code in ["200", "201", "409", "422"] {
        assert!(
            op["responses"][code].is_object(),
            "no {code}: {}",
            op["responses"]
        );
    }
}
