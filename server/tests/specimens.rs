//! Specimen pictures and the incremental result export, against a real server and its real
//! SQLite file: a posted `specimen_svg` comes back byte for byte as `image/svg+xml`, a repeat
//! stores nothing new, anything but an SVG is a 422 naming `specimen_svg` that writes nothing,
//! and `?since=` returns exactly the rows stored after a cursor, whichever jobs finish first.

mod common;

use common::{TestServer, summary_for, sweep_body};
use serde_json::{Value, json};
use sqlx::sqlite::{SqliteConnectOptions, SqlitePool};

/// A small, complete SVG document (with characters that must survive byte for byte).
fn picture(tag: &str) -> String {
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"60\" height=\"30\" viewBox=\"0 0 60 30\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"#eeeeea\"/>\n\
         <polygon points=\"2,2 30,4 26,28 3,24\" fill=\"#e8b7a8\" stroke=\"#222\" stroke-width=\"0.5\"/>\n\
         <text x=\"32\" y=\"18\" font-size=\"8\">{tag} – σ &amp; ε</text>\n</svg>\n"
    )
}

/// Post a result for `lease` with the given extra fields.
async fn post_result(s: &TestServer, lease: &Value, extra: Value) -> (u16, Value) {
    let mut body = json!({"lease_token": lease["lease_token"], "summary": summary_for(lease, 150.0),
                          "curve": "time_s,axial_strain\n0,0\n"});
    for (k, v) in extra.as_object().unwrap() {
        body[k] = v.clone();
    }
    let job = lease["job"].as_i64().unwrap();
    let r = s.post(&format!("/jobs/{job}/result"), &body).await;
    let code = r.status().as_u16();
    (code, r.json().await.unwrap_or(Value::Null))
}

/// A read-only view of the server's database file.
async fn db(s: &TestServer) -> SqlitePool {
    SqlitePool::connect_with(
        SqliteConnectOptions::new()
            .filename(s.dir.path().join("test.sqlite"))
            .read_only(true),
    )
    .await
    .unwrap()
}

async fn count(pool: &SqlitePool, sql: &'static str) -> i64 {
    sqlx::query_scalar(sql).fetch_one(pool).await.unwrap()
}

#[tokio::test]
async fn a_posted_picture_is_served_back_byte_for_byte_and_stored_once() {
    let s = TestServer::start(|_| {}).await;
    let id = s.submit(&sweep_body(&[4.0], 3)).await["id"]
        .as_i64()
        .unwrap();
    let lease = s.claim("w").await.unwrap();
    let job = lease["job"].as_i64().unwrap();
    let svg = picture("first");
    let (code, body) = post_result(&s, &lease, json!({"specimen_svg": svg})).await;
    assert_eq!((code, &body["stored"]), (200, &json!(true)), "{body}");

    let r = s
        .get(&format!("/sweeps/{id}/jobs/{job}/specimen.svg"))
        .await;
    assert_eq!(r.status(), 200);
    let h = r.headers().clone();
    assert_eq!(h["content-type"], "image/svg+xml");
    let csp = h["content-security-policy"].to_str().unwrap();
    assert!(csp.starts_with("default-src 'none'"), "{csp}");
    assert!(!csp.contains("script-src"), "{csp}");
    assert_eq!(h["x-content-type-options"], "nosniff");
    assert_eq!(r.bytes().await.unwrap().as_ref(), svg.as_bytes());

    // A retried post (same lease, same body) stores nothing new; nor does one with another
    // picture: the first stays.
    let (code, body) = post_result(&s, &lease, json!({"specimen_svg": svg})).await;
    assert_eq!((code, &body["stored"]), (200, &json!(false)), "{body}");
    let (code, body) = post_result(&s, &lease, json!({"specimen_svg": picture("other")})).await;
    assert_eq!((code, &body["stored"]), (200, &json!(false)), "{body}");
    let pool = db(&s).await;
    assert_eq!(count(&pool, "SELECT COUNT(*) FROM specimens").await, 1);
    assert_eq!(count(&pool, "SELECT COUNT(*) FROM results").await, 1);
    let stored: String = sqlx::query_scalar("SELECT svg FROM specimens WHERE job_id = ?1")
        .bind(job)
        .fetch_one(&pool)
        .await
        .unwrap();
    assert_eq!(stored, svg);

    // An XML prolog before the <svg> element is an SVG too.
    let lease = s.claim("w").await.unwrap();
    let job2 = lease["job"].as_i64().unwrap();
    let with_prolog = format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n{}",
        picture("x")
    );
    let (code, body) = post_result(&s, &lease, json!({"specimen_svg": with_prolog})).await;
    assert_eq!(code, 200, "{body}");
    let r = s
        .get(&format!("/sweeps/{id}/jobs/{job2}/specimen.svg"))
        .await;
    assert_eq!(r.text().await.unwrap(), with_prolog);
    pool.close().await;
    s.stop().await;
}

#[tokio::test]
async fn anything_but_an_svg_is_a_422_naming_specimen_svg_and_writes_nothing() {
    let s = TestServer::start(|c| c.max_body_bytes = 256 * 1024).await;
    let id = s.submit(&sweep_body(&[4.0], 2)).await["id"]
        .as_i64()
        .unwrap();
    let lease = s.claim("w").await.unwrap();
    let job = lease["job"].as_i64().unwrap();
    let pool = db(&s).await;
    for bad in [
        json!("<html><script>alert(1)</script></html>"),
        json!("not a picture"),
        json!(""),
        json!("<?xml version=\"1.0\"?><html/>"),
    ] {
        let (code, body) = post_result(&s, &lease, json!({"specimen_svg": bad})).await;
        assert_eq!(code, 422, "{bad}: {body}");
        assert_eq!(body["error"]["field"], "specimen_svg", "{body}");
        assert_eq!(body["error"]["code"], "invalid_field", "{body}");
    }
    // The wrong type is a 422 naming the field as well.
    let (code, body) = post_result(&s, &lease, json!({"specimen_svg": 42})).await;
    assert_eq!(code, 422, "{body}");
    assert_eq!(body["error"]["field"], "specimen_svg", "{body}");
    // A picture past the body limit is refused whole.
    let huge = format!("<svg>{}</svg>", "x".repeat(300 * 1024));
    let (code, body) = post_result(&s, &lease, json!({"specimen_svg": huge})).await;
    assert_eq!(code, 413, "{body}");
    assert_eq!(body["error"]["code"], "body_too_large", "{body}");

    // Nothing was written: no result row, no picture, the job still running on its lease.
    assert_eq!(count(&pool, "SELECT COUNT(*) FROM results").await, 0);
    assert_eq!(count(&pool, "SELECT COUNT(*) FROM specimens").await, 0);
    assert_eq!(s.counts(id).await["running"], 1);
    assert_eq!(
        s.get_json(&format!("/sweeps/{id}/results")).await,
        json!([])
    );
    // The lease is intact: the same lease can still post a good result.
    let (code, body) = post_result(&s, &lease, json!({"specimen_svg": picture("ok")})).await;
    assert_eq!((code, &body["stored"]), (200, &json!(true)), "{body}");
    assert_eq!(count(&pool, "SELECT COUNT(*) FROM specimens").await, 1);
    let r = s
        .get(&format!("/sweeps/{id}/jobs/{job}/specimen.svg"))
        .await;
    assert_eq!(r.status(), 200);
    pool.close().await;
    s.stop().await;
}

#[tokio::test]
async fn a_job_without_a_picture_or_outside_the_sweep_is_a_json_404() {
    let s = TestServer::start(|_| {}).await;
    let a = s.submit(&sweep_body(&[4.0], 2)).await["id"]
        .as_i64()
        .unwrap();
    let b = s.submit(&sweep_body(&[6.0], 1)).await["id"]
        .as_i64()
        .unwrap();
    let with = s.claim("w").await.unwrap();
    let without = s.claim("w").await.unwrap();
    post_result(&s, &with, json!({"specimen_svg": picture("a")})).await;
    let (code, _) = post_result(&s, &without, json!({})).await;
    assert_eq!(code, 200);
    let (jw, jn) = (
        with["job"].as_i64().unwrap(),
        without["job"].as_i64().unwrap(),
    );
    assert_eq!(with["sweep"], a);
    assert_eq!(
        s.get(&format!("/sweeps/{a}/jobs/{jw}/specimen.svg"))
            .await
            .status(),
        200
    );
    for path in [
        format!("/sweeps/{a}/jobs/{jn}/specimen.svg"), // a result, no picture
        format!("/sweeps/{b}/jobs/{jw}/specimen.svg"), // the job is in sweep a
        format!("/sweeps/{a}/jobs/9999/specimen.svg"), // no such job
        format!("/sweeps/9999/jobs/{jw}/specimen.svg"), // no such sweep
    ] {
        let r = s.get(&path).await;
        assert_eq!(r.status(), 404, "{path}");
        assert!(
            r.headers()["content-type"]
                .to_str()
                .unwrap()
                .starts_with("application/json"),
            "{path}"
        );
        let v: Value = r.json().await.unwrap();
        assert_eq!(v["error"]["code"], "not_found", "{path}: {v}");
    }
    // The endpoint is in the OpenAPI document.
    let doc = s.get_json("/openapi.json").await;
    let op = &doc["paths"]["/api/v1/sweeps/{id}/jobs/{job}/specimen.svg"]["get"];
    assert!(
        op["responses"]["200"]["content"]["image/svg+xml"].is_object(),
        "{op}"
    );
    let params = doc["paths"]["/api/v1/sweeps/{id}/results"]["get"]["parameters"].to_string();
    assert!(params.contains("\"since\""), "{params}");
    s.stop().await;
}

#[tokio::test]
async fn since_returns_exactly_the_rows_stored_after_the_cursor() {
    let s = TestServer::start(|_| {}).await;
    let id = s.submit(&sweep_body(&[4.0, 6.0], 3)).await["id"]
        .as_i64()
        .unwrap();
    let mut leases = Vec::new();
    while let Some(l) = s.claim("w").await {
        leases.push(l);
    }
    assert_eq!(leases.len(), 6);
    let job = |i: usize| leases[i]["job"].as_i64().unwrap();
    // Later jobs finish first.
    for i in [5, 2, 4] {
        assert_eq!(post_result(&s, &leases[i], json!({})).await.0, 200);
    }
    let jobs_of = |rows: &Value| -> Vec<i64> {
        rows.as_array()
            .unwrap()
            .iter()
            .map(|r| r["job"].as_i64().unwrap())
            .collect()
    };
    let first = s
        .get_json(&format!("/sweeps/{id}/results?format=json&since=0"))
        .await;
    assert_eq!(
        jobs_of(&first),
        vec![job(2), job(4), job(5)],
        "ordered by job"
    );
    assert_eq!(first, s.get_json(&format!("/sweeps/{id}/results")).await);
    let cursor = first
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["seq"].as_i64().unwrap())
        .max()
        .unwrap();
    // Nothing new yet.
    assert_eq!(
        s.get_json(&format!("/sweeps/{id}/results?since={cursor}"))
            .await,
        json!([])
    );
    // Earlier jobs arrive now: they come after the cursor although their job ids are lower.
    for i in [3, 0] {
        assert_eq!(post_result(&s, &leases[i], json!({})).await.0, 200);
    }
    let next = s
        .get_json(&format!("/sweeps/{id}/results?since={cursor}"))
        .await;
    assert_eq!(jobs_of(&next), vec![job(0), job(3)]);
    assert!(
        next.as_array()
            .unwrap()
            .iter()
            .all(|r| r["seq"].as_i64().unwrap() > cursor)
    );
    // The rows are the same as in the full export.
    let all = s.get_json(&format!("/sweeps/{id}/results")).await;
    for r in next.as_array().unwrap() {
        assert!(all.as_array().unwrap().contains(r), "{r}");
    }
    // CSV takes the cursor as well.
    let csv = s
        .get(&format!("/sweeps/{id}/results?format=csv&since={cursor}"))
        .await
        .text()
        .await
        .unwrap();
    assert_eq!(csv.lines().count(), 3, "{csv}");

    for bad in ["abc", "-1", "1.5", "", "99999999999999999999"] {
        let r = s
            .get(&format!("/sweeps/{id}/results?format=json&since={bad}"))
            .await;
        assert_eq!(r.status(), 422, "since={bad}");
        let v: Value = r.json().await.unwrap();
        assert_eq!(v["error"]["field"], "since", "since={bad}: {v}");
        assert_eq!(v["error"]["code"], "invalid_value", "{v}");
    }
    // An unknown sweep is still a 404.
    assert_eq!(s.get("/sweeps/9999/results?since=0").await.status(), 404);
    s.stop().await;
}
