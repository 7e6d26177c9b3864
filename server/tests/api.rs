//! The REST API end to end against a real server and a real SQLite file: the happy path of a
//! sweep, then every error path with its status, its code and the field it names, and that a
//! rejected request writes nothing.

mod common;

use common::{TestServer, granite, sweep_body};
use serde_json::{Value, json};

/// The `error` object of a JSON error response, after checking the status.
async fn error_of(r: reqwest::Response, status: u16) -> Value {
    assert_eq!(r.status().as_u16(), status);
    let v: Value = r.json().await.expect("errors are JSON");
    v["error"].clone()
}

#[tokio::test]
async fn sweep_round_trip_submit_claim_heartbeat_result_stats_export() {
    let s = TestServer::start(|_| {}).await;
    let created = s.submit(&sweep_body(&[4.0, 6.0], 3)).await;
    assert_eq!(created["points"], 2);
    assert_eq!(created["jobs"], 6);
    let id = created["id"].as_i64().unwrap();

    let status = s.get_json(&format!("/sweeps/{id}")).await;
    assert_eq!(status["counts"]["queued"], 6);
    assert_eq!(status["name"], "interphase strength");
    assert!(status["created_at"].as_str().unwrap().ends_with('Z'));

    let mut seen = Vec::new();
    while let Some(lease) = s.claim("w1").await {
        assert_eq!(lease["attempt"], 1);
        let job = lease["job"].as_i64().unwrap();
        // The job's scene is the point's scene with the sweep seed and its realization.
        assert_eq!(lease["scene"]["seed"], 7);
        let strength = lease["scene"]["boundaries"]["interphase"]["tensile_strength_mpa"]
            .as_f64()
            .unwrap();
        assert!(strength == 4.0 || strength == 6.0);
        seen.push((strength, lease["scene"]["realization"].as_u64().unwrap()));

        let hb = s
            .post(
                &format!("/jobs/{job}/heartbeat"),
                &json!({"lease_token": lease["lease_token"], "progress": 0.5}),
            )
            .await;
        assert_eq!(hb.status(), 200);
        let hb: Value = hb.json().await.unwrap();
        assert!(hb["lease_expires_at"].as_str().is_some());

        let (code, body) = s.result(&lease, 150.0 + 10.0 * strength).await;
        assert_eq!(code, 200, "{body}");
        assert_eq!(body["stored"], true);
        // Statistics follow every stored result (the per-sweep cache is invalidated).
        let stats = s.get_json(&format!("/sweeps/{id}/stats")).await;
        let n: u64 = stats["points"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["n"].as_u64().unwrap())
            .sum();
        assert_eq!(n, seen.len() as u64);
    }
    seen.sort_by(|a, b| a.partial_cmp(b).unwrap());
    assert_eq!(
        seen,
        vec![(4.0, 0), (4.0, 1), (4.0, 2), (6.0, 0), (6.0, 1), (6.0, 2)]
    );

    let status = s.get_json(&format!("/sweeps/{id}")).await;
    assert_eq!(status["counts"]["succeeded"], 6);
    assert_eq!(status["eta_s"], 0.0);
    let list = s.get_json("/sweeps").await;
    assert_eq!(list.as_array().unwrap().len(), 1);

    let stats = s.get_json(&format!("/sweeps/{id}/stats")).await;
    let pts = stats["points"].as_array().unwrap();
    assert_eq!(pts.len(), 2);
    assert_eq!(
        pts[0]["params"]["boundaries.interphase.tensile_strength_mpa"],
        4.0
    );
    assert_eq!(pts[0]["n"], 3);
    assert_eq!(pts[0]["peak_stress_mpa"]["mean"], 190.0);
    assert_eq!(pts[1]["peak_stress_mpa"]["mean"], 210.0);
    assert_eq!(pts[0]["peak_stress_mpa"]["sd"], 0.0);
    assert_eq!(pts[0]["cracks"]["interphase"]["mixed"], 27);
    assert_eq!(pts[0]["cracks"]["total"], 3 * 45);

    let rows = s
        .get_json(&format!("/sweeps/{id}/results?format=json"))
        .await;
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 6);
    assert_eq!(rows[0]["worker"], "w1");
    assert!(rows.iter().all(|r| r["seed"] == 7));
    let csv = s.get(&format!("/sweeps/{id}/results?format=csv")).await;
    assert_eq!(csv.status(), 200);
    assert!(
        csv.headers()["content-type"]
            .to_str()
            .unwrap()
            .starts_with("text/csv")
    );
    let text = csv.text().await.unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    assert!(
        header.starts_with("job,point,boundaries.interphase.tensile_strength_mpa,seed,realization"),
        "{header}"
    );
    assert_eq!(lines.count(), 6);

    let job = rows[0]["job"].as_i64().unwrap();
    let curve = s.get(&format!("/sweeps/{id}/jobs/{job}/curve")).await;
    assert_eq!(curve.status(), 200);
    assert!(
        curve
            .text()
            .await
            .unwrap()
            .starts_with("time_s,axial_strain")
    );
    let curve = s
        .get_json(&format!("/sweeps/{id}/jobs/{job}/curve?format=json"))
        .await;
    assert_eq!(curve["axial_stress_mpa"][1], 60.5);

    assert_eq!(s.claim("w1").await, None, "queue drained: 204");
    s.stop().await;
}

#[tokio::test]
async fn rejected_submissions_name_the_field_and_write_nothing() {
    let s = TestServer::start(|_| {}).await;
    let raw = |body: &'static str| {
        s.http
            .post(s.url("/api/v1/sweeps"))
            .header("content-type", "application/json")
            .body(body)
            .send()
    };
    // Malformed JSON.
    let e = error_of(raw("{\"name\": \"x\", ").await.unwrap(), 400).await;
    assert_eq!(e["code"], "malformed_json");

    // Unknown top-level field.
    let mut body = sweep_body(&[4.0], 1);
    body["colour"] = json!("red");
    let e = error_of(s.post("/sweeps", &body).await, 422).await;
    assert_eq!(e["field"], "colour");
    assert!(e["message"].as_str().unwrap().contains("colour"));

    // Unknown axis path.
    let mut body = sweep_body(&[4.0], 1);
    body["axes"][0]["path"] = json!("boundaries.interphase.strength_mpa");
    let e = error_of(s.post("/sweeps", &body).await, 422).await;
    assert_eq!(e["field"], "axes[0].path");
    assert!(
        e["message"].as_str().unwrap().contains("strength_mpa"),
        "{e}"
    );

    // Bad sampling.
    let mut body = sweep_body(&[4.0], 1);
    body["axes"] = json!([{"path": "phases.0.cohesion_mpa", "min": 30, "max": 50, "samples": 4, "sampling": "halton"}]);
    let e = error_of(s.post("/sweeps", &body).await, 422).await;
    assert_eq!(e["field"], "axes[0].sampling");
    assert!(e["message"].as_str().unwrap().contains("halton"));

    // A value the scene rejects, named by its axis.
    let e = error_of(s.post("/sweeps", &sweep_body(&[4.0, -2.0], 1)).await, 422).await;
    assert_eq!(e["field"], "axes[0].values[1]");
    assert!(
        e["message"]
            .as_str()
            .unwrap()
            .contains("boundaries.interphase.tensile_strength_mpa"),
        "{e}"
    );

    // An invalid base scene: the same field and message as the CLI.
    let mut body = sweep_body(&[4.0], 1);
    body["scene"]["grains"]["mean_size_mm"] = json!(-1.0);
    let e = error_of(s.post("/sweeps", &body).await, 422).await;
    let cli = grainfrac_core::Scene::from_value(&body["scene"]).unwrap_err();
    assert_eq!(e["field"], cli.field.as_str());
    assert_eq!(e["message"], cli.message.as_str());
    assert_eq!(e["code"], "invalid_scene");

    // Zero realizations.
    let e = error_of(s.post("/sweeps", &sweep_body(&[4.0], 0)).await, 422).await;
    assert_eq!(e["field"], "realizations");

    // Oversize body.
    let mut body = sweep_body(&[4.0], 1);
    body["name"] = json!("x".repeat(17 * 1024 * 1024));
    let e = error_of(s.post("/sweeps", &body).await, 413).await;
    assert_eq!(e["code"], "body_too_large");

    // Nothing was written by any of them.
    assert_eq!(s.get_json("/sweeps").await, json!([]));
    assert_eq!(s.claim("w").await, None);

    // Unknown sweep and unknown route are JSON 404s.
    let e = error_of(s.get("/sweeps/999").await, 404).await;
    assert_eq!(e["code"], "not_found");
    let e = error_of(s.get("/nowhere").await, 404).await;
    assert_eq!(e["code"], "not_found");
    s.stop().await;
}

#[tokio::test]
async fn tokens_guard_submitters_and_workers_separately() {
    let s = TestServer::start(|c| {
        c.submitter_token = Some("sub-secret".into());
        c.worker_token = Some("work-secret".into());
    })
    .await;
    let post = |path: &str, token: Option<&str>, body: Value| {
        let mut r = s.http.post(s.url(&format!("/api/v1{path}"))).json(&body);
        if let Some(t) = token {
            r = r.bearer_auth(t);
        }
        r.send()
    };
    let e = error_of(
        post("/sweeps", None, sweep_body(&[4.0], 1)).await.unwrap(),
        401,
    )
    .await;
    assert_eq!(e["code"], "unauthorized");
    let e = error_of(
        post("/sweeps", Some("work-secret"), sweep_body(&[4.0], 1))
            .await
            .unwrap(),
        401,
    )
    .await;
    assert!(e["message"].as_str().unwrap().contains("submitter"));
    let e = error_of(s.get("/sweeps").await, 401).await;
    assert_eq!(e["code"], "unauthorized");
    let r = post("/sweeps", Some("sub-secret"), sweep_body(&[4.0], 1))
        .await
        .unwrap();
    assert_eq!(r.status(), 201);

    let e = error_of(
        post("/jobs/claim", None, json!({"worker": "w"}))
            .await
            .unwrap(),
        401,
    )
    .await;
    assert!(e["message"].as_str().unwrap().contains("worker"));
    let e = error_of(
        post("/jobs/claim", Some("sub-secret"), json!({"worker": "w"}))
            .await
            .unwrap(),
        401,
    )
    .await;
    assert_eq!(e["code"], "unauthorized");
    let r = post("/jobs/claim", Some("work-secret"), json!({"worker": "w"}))
        .await
        .unwrap();
    assert_eq!(r.status(), 200);

    // Operations stay open.
    assert_eq!(
        s.http.get(s.url("/healthz")).send().await.unwrap().status(),
        200
    );
    s.stop().await;
}

#[tokio::test]
async fn without_tokens_the_server_refuses_non_loopback_addresses() {
    let dir = tempfile::tempdir().unwrap();
    let config = grainfrac_server::Config::with_db(dir.path().join("x.sqlite"));
    let listener = tokio::net::TcpListener::bind("0.0.0.0:0").await.unwrap();
    let err = grainfrac_server::serve(config, listener, async {})
        .await
        .unwrap_err();
    assert!(
        matches!(err, grainfrac_server::StartError::Unprotected(_)),
        "{err}"
    );
    assert!(
        !dir.path().join("x.sqlite").exists(),
        "refused before touching the database"
    );
}

/// One error envelope: what axum would answer in text/plain (a path parameter that does not
/// parse, a method the path lacks, a query string it cannot read) is the JSON envelope, and
/// query parameters are named like fields.
#[tokio::test]
async fn every_error_is_the_json_envelope_naming_the_parameter() {
    let s = TestServer::start(|_| {}).await;
    let id = s.submit(&sweep_body(&[4.0], 1)).await["id"]
        .as_i64()
        .unwrap();
    async fn json_error(r: reqwest::Response, status: u16) -> Value {
        let ct = r.headers()[reqwest::header::CONTENT_TYPE].clone();
        assert_eq!(ct, "application/json", "{ct:?}");
        error_of(r, status).await
    }

    // Path parameters that are not integers, or past i64.
    for (path, field) in [
        ("/sweeps/abc".to_string(), "id"),
        ("/sweeps/9223372036854775808".to_string(), "id"),
        ("/sweeps/abc/jobs".to_string(), "id"),
        ("/sweeps/1.5/stats".to_string(), "id"),
        (format!("/sweeps/{id}/jobs/x/curve"), "job"),
        ("/sweeps/x/jobs/1/specimen.svg".to_string(), "id"),
        (
            format!("/sweeps/{id}/jobs/99999999999999999999/specimen.svg"),
            "job",
        ),
    ] {
        let e = json_error(s.get(&path).await, 422).await;
        assert_eq!(e["code"], "invalid_value", "{path}: {e}");
        assert_eq!(e["field"], field, "{path}: {e}");
    }
    let e = json_error(s.get("/sweeps/%FF").await, 422).await;
    assert_eq!(e["field"], "id");
    let e = json_error(s.post("/sweeps/abc/cancel", &json!({})).await, 422).await;
    assert_eq!(e["field"], "id");
    let e = json_error(
        s.post("/jobs/abc/heartbeat", &json!({"lease_token": "t"}))
            .await,
        422,
    )
    .await;
    assert_eq!(e["field"], "job");

    // Query parameters: a bad state or format is a 422 naming it, as `since` is.
    for (query, field) in [
        (format!("/sweeps/{id}/jobs?state=done"), "state"),
        (format!("/sweeps/{id}/jobs?state="), "state"),
        (
            format!("/sweeps/{id}/jobs?state=queued&state=running"),
            "state",
        ),
        (format!("/sweeps/{id}/results?format=xml"), "format"),
        (format!("/sweeps/{id}/results?since=-1"), "since"),
        (format!("/sweeps/{id}/jobs/1/curve?format=null"), "format"),
    ] {
        let e = json_error(s.get(&query).await, 422).await;
        assert_eq!(e["code"], "invalid_value", "{query}: {e}");
        assert_eq!(e["field"], field, "{query}: {e}");
        assert!(e["message"].as_str().unwrap().len() > 5, "{e}");
    }
    // The good values still work.
    assert_eq!(
        s.get(&format!("/sweeps/{id}/jobs?state=queued"))
            .await
            .status(),
        200
    );
    assert_eq!(
        s.get(&format!("/sweeps/{id}/results?format=csv"))
            .await
            .status(),
        200
    );

    // 405 is JSON too, and still lists the allowed methods.
    let r = s
        .http
        .delete(s.url(&format!("/api/v1/sweeps/{id}")))
        .send()
        .await
        .unwrap();
    let allow = r.headers()[reqwest::header::ALLOW]
        .to_str()
        .unwrap()
        .to_string();
    assert!(allow.contains("GET"), "{allow}");
    let e = json_error(r, 405).await;
    assert_eq!(e["code"], "method_not_allowed");
    let r = s
        .http
        .get(s.url("/api/v1/jobs/claim"))
        .send()
        .await
        .unwrap();
    assert_eq!(json_error(r, 405).await["code"], "method_not_allowed");
    s.stop().await;
}

#[tokio::test]
async fn the_bearer_scheme_is_case_insensitive() {
    let s = TestServer::start(|c| {
        c.submitter_token = Some("sub-secret".into());
        c.worker_token = Some("work-secret".into());
    })
    .await;
    for scheme in ["Bearer", "bearer", "BEARER"] {
        let r = s
            .http
            .get(s.url("/api/v1/sweeps"))
            .header("Authorization", format!("{scheme} sub-secret"))
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 200, "{scheme}");
    }
    for bad in [
        "Basic sub-secret",
        "bearer",
        "bearer ",
        "bearer work-secret",
    ] {
        let r = s
            .http
            .get(s.url("/api/v1/sweeps"))
            .header("Authorization", bad)
            .send()
            .await
            .unwrap();
        assert_eq!(error_of(r, 401).await["code"], "unauthorized", "{bad}");
    }
    s.stop().await;
}

#[tokio::test]
async fn empty_tokens_are_refused_like_missing_ones() {
    use clap::Parser;
    // On the command line or in the environment: refused before anything starts.
    for flag in ["--submitter-token", "--worker-token"] {
        for value in ["", "  "] {
            let err = grainfrac_server::Config::try_parse_from(["grainfrac-server", flag, value])
                .unwrap_err();
            assert!(
                err.to_string().contains("must not be empty"),
                "{flag} {value:?}: {err}"
            );
        }
    }
    // Set in code (embedding): an empty token counts as none, so a non-loopback address is
    // refused exactly as without tokens.
    for (sub, work) in [("", "w"), ("s", ""), (" ", " ")] {
        let dir = tempfile::tempdir().unwrap();
        let mut config = grainfrac_server::Config::with_db(dir.path().join("x.sqlite"));
        config.submitter_token = Some(sub.into());
        config.worker_token = Some(work.into());
        let listener = tokio::net::TcpListener::bind("0.0.0.0:0").await.unwrap();
        let err = grainfrac_server::serve(config, listener, async {})
            .await
            .unwrap_err();
        assert!(
            matches!(err, grainfrac_server::StartError::Unprotected(_)),
            "{sub:?} {work:?}: {err}"
        );
    }
}

#[tokio::test]
async fn sampled_axes_expand_deterministically() {
    let s = TestServer::start(|_| {}).await;
    let body = json!({
        "name": "lhs", "scene": granite(), "realizations": 2, "seed": 11, "priority": 5,
        "axes": [
            {"path": "boundaries.interphase.tensile_strength_mpa", "min": 3, "max": 9, "samples": 8, "sampling": "lhs"},
            {"path": "phases.0.cohesion_mpa", "min": 30, "max": 50, "samples": 8, "sampling": "lhs"},
            {"path": "phases[1].friction_angle_deg", "values": [30, 35]}
        ]
    });
    let a = s.submit(&body).await;
    assert_eq!(a["points"], 16);
    assert_eq!(a["jobs"], 32);
    let b = s.submit(&body).await;
    let sa = s.get_json(&format!("/sweeps/{}/stats", a["id"])).await;
    let sb = s.get_json(&format!("/sweeps/{}/stats", b["id"])).await;
    let params = |v: &Value| {
        v["points"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["params"].clone())
            .collect::<Vec<_>>()
    };
    assert_eq!(params(&sa), params(&sb), "same seed, same design");
    // The Latin hypercube puts one sample in each eighth of the first axis' range.
    let mut strata: Vec<usize> = params(&sa)
        .iter()
        .filter(|p| p["phases[1].friction_angle_deg"] == 30)
        .map(|p| {
            ((p["boundaries.interphase.tensile_strength_mpa"]
                .as_f64()
                .unwrap()
                - 3.0)
                / 6.0
                * 8.0) as usize
        })
        .collect();
    strata.sort();
    assert_eq!(strata, (0..8).collect::<Vec<_>>());
    s.stop().await;
}

#[tokio::test]
async fn operations_endpoints_answer() {
    let s = TestServer::start(|_| {}).await;
    s.submit(&sweep_body(&[4.0], 2)).await;
    let lease = s.claim("w").await.unwrap();
    s.result(&lease, 100.0).await;
    // Workers are recorded by the reaper's next pass (every 50 ms here).
    tokio::time::sleep(std::time::Duration::from_millis(300)).await;
    let m = s
        .http
        .get(s.url("/metrics"))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert!(m.contains("grainfrac_jobs{state=\"queued\"} 1"), "{m}");
    assert!(m.contains("grainfrac_jobs{state=\"succeeded\"} 1"), "{m}");
    assert!(m.contains("grainfrac_results_total 1"), "{m}");
    assert!(m.contains("grainfrac_lease_expiries_total 0"), "{m}");
    assert!(m.contains("grainfrac_workers_seen 1"), "{m}");
    assert!(m.contains("grainfrac_active_leases 0"), "{m}");
    // The claim, the result, the reaper's passes and the workers' flush went through the writer.
    let counter = |name: &str| -> u64 {
        let line = m
            .lines()
            .find(|l| l.starts_with(name))
            .unwrap_or_else(|| panic!("{m}"));
        line[name.len()..].trim().parse().unwrap()
    };
    let (batches, ops) = (
        counter("grainfrac_write_batches_total"),
        counter("grainfrac_write_ops_total"),
    );
    assert!(ops >= 4 && batches >= 1 && batches <= ops, "{m}");
    let doc = s.get_json("/openapi.json").await;
    assert!(
        doc["paths"]["/api/v1/jobs/claim"]["post"].is_object(),
        "{doc}"
    );
    assert!(doc["paths"]["/api/v1/sweeps/{id}/stats"]["get"].is_object());
    assert!(doc["components"]["schemas"]["StatsResponse"].is_object());
    let page = s
        .http
        .get(s.url("/"))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert!(page.contains("/dashboard/app.js"), "{page}");
    s.stop().await;
}

/// Every request and response body of the worker and sweep endpoints has a schema in the
/// OpenAPI document, and the operations point at them.
#[tokio::test]
async fn openapi_document_has_schemas_for_every_wire_body() {
    let s = TestServer::start(|_| {}).await;
    let doc = s.get_json("/openapi.json").await;
    let schemas = &doc["components"]["schemas"];
    for name in [
        "ClaimRequest",
        "ClaimResponse",
        "HeartbeatRequest",
        "HeartbeatResponse",
        "ResultRequest",
        "ResultResponse",
        "FailRequest",
        "FailResponse",
        "SweepRequest",
        "SweepCreated",
        "SweepStatus",
        "StateCounts",
        "Axis",
        "ErrorBody",
        "ErrorDetail",
        "Summary",
        "CrackCounts",
    ] {
        assert!(schemas[name].is_object(), "no schema {name}");
    }
    // Fields are described, required ones listed.
    let claim = &schemas["ClaimResponse"];
    assert_eq!(
        claim["properties"]["lease_token"]["type"], "string",
        "{claim}"
    );
    let required: Vec<&str> = claim["required"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert!(required.contains(&"lease_token") && required.contains(&"scene"));
    assert_eq!(
        schemas["ResultRequest"]["properties"]["summary"]["$ref"],
        "#/components/schemas/Summary"
    );

    let paths = &doc["paths"];
    let op = |path: &str, method: &str| paths[path][method].clone();
    let body_ref = |path: &str, method: &str| {
        op(path, method)["requestBody"]["content"]["application/json"]["schema"]["$ref"].clone()
    };
    let answer_ref = |path: &str, method: &str, status: &str| {
        let content = &op(path, method)["responses"][status]["content"]["application/json"];
        content["schema"]["$ref"].clone()
    };
    let r = |name: &str| json!(format!("#/components/schemas/{name}"));
    for (path, request, response) in [
        ("/api/v1/jobs/claim", "ClaimRequest", "ClaimResponse"),
        (
            "/api/v1/jobs/{job}/heartbeat",
            "HeartbeatRequest",
            "HeartbeatResponse",
        ),
        (
            "/api/v1/jobs/{job}/result",
            "ResultRequest",
            "ResultResponse",
        ),
        ("/api/v1/jobs/{job}/fail", "FailRequest", "FailResponse"),
    ] {
        assert_eq!(body_ref(path, "post"), r(request), "{path} request");
        assert_eq!(answer_ref(path, "post", "200"), r(response), "{path} 200");
        let conflict = answer_ref(path, "post", "409");
        assert!(
            conflict == r("ErrorBody") || path.ends_with("/claim"),
            "{path} 409"
        );
    }
    assert_eq!(body_ref("/api/v1/sweeps", "post"), r("SweepRequest"));
    assert_eq!(
        answer_ref("/api/v1/sweeps", "post", "201"),
        r("SweepCreated")
    );
    assert_eq!(answer_ref("/api/v1/sweeps", "post", "422"), r("ErrorBody"));
    assert_eq!(
        op("/api/v1/sweeps", "get")["responses"]["200"]["content"]["application/json"]["schema"]["items"]
            ["$ref"],
        r("SweepStatus")
    );
    assert_eq!(
        answer_ref("/api/v1/sweeps/{id}", "get", "200"),
        r("SweepStatus")
    );
    assert_eq!(
        answer_ref("/api/v1/sweeps/{id}/cancel", "post", "200"),
        r("SweepStatus")
    );
    assert_eq!(
        answer_ref("/api/v1/jobs/{job}/result", "post", "409"),
        r("ErrorBody")
    );
    s.stop().await;
}
