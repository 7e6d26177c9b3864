//! A sweep of 24 real realizations (scenes/tiny-sweep.json: 2 interphase strengths × 12) run by
//! three worker processes with `--until-empty`: every job succeeds once, every worker exits 0,
//! the statistics agree with the result rows, a realization's specimen picture is served, and
//! the dashboard in headless Chromium draws this real sweep.

#[path = "../../server/tests/dashboard_support/mod.rs"]
mod dashboard_support;

use std::time::{Duration, Instant};

use dashboard_support::{Browser, screenshot_dir};
use grainfrac_tests::{Api, Server, sweep, worker};
use serde_json::json;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn three_workers_complete_a_24_job_sweep_and_its_stats_match_its_results() {
    let dir = tempfile::tempdir().unwrap();
    let server = Server::start(dir.path(), &["--lease-s", "20"]).await;
    let api = Api::new(&server.url);
    let body = sweep("tiny-sweep.json");
    let id = api.submit(&body).await;
    let t = Instant::now();
    let mut workers: Vec<_> = (0..3)
        .map(|i| {
            worker(
                dir.path(),
                &format!("w{i}"),
                &server.url,
                &["--concurrency", "1", "--until-empty", "--empty-wait-s", "1"],
            )
        })
        .collect();
    for w in &mut workers {
        let code = w.wait_exit(Duration::from_secs(400));
        assert_eq!(code, Some(0), "{} exit; log:\n{}", w.name, w.log_text());
    }
    let wall = t.elapsed().as_secs_f64();
    let counts = api.counts(id).await;
    assert_eq!(counts["succeeded"], 24, "{counts}");
    for s in ["queued", "running", "failed", "cancelled"] {
        assert_eq!(counts[s], 0, "{counts}");
    }

    let rows = api.get(&format!("/sweeps/{id}/results?format=json")).await;
    let rows = rows.as_array().expect("rows").clone();
    assert_eq!(rows.len(), 24);
    let mut jobs: Vec<i64> = rows.iter().map(|r| r["job"].as_i64().unwrap()).collect();
    jobs.sort();
    jobs.dedup();
    assert_eq!(jobs.len(), 24, "one row per job");
    // Every worker did some of the work.
    for i in 0..3 {
        let n = rows
            .iter()
            .filter(|r| {
                r["worker"]
                    .as_str()
                    .unwrap_or("")
                    .starts_with(&format!("w{i}/"))
            })
            .count();
        assert!(n > 0, "worker w{i} ran nothing");
    }
    for r in &rows {
        assert_eq!(
            r["stopped_because"].as_str().map(|s| s != "cancelled"),
            Some(true),
            "{r}"
        );
        assert!(r["peak_stress_mpa"].as_f64().unwrap() > 10.0, "{r}");
    }
    // The workers posted each realization's specimen picture; the server serves it back.
    let r = &rows[0];
    let (code, kind, svg) = api
        .get_text(&format!("/sweeps/{id}/jobs/{}/specimen.svg", r["job"]))
        .await;
    assert_eq!((code, kind.as_str()), (200, "image/svg+xml"), "{svg}");
    assert!(svg.starts_with("<svg"), "{}", &svg[..svg.len().min(200)]);
    let title = format!("seed {} realization {}:", r["seed"], r["realization"]);
    assert!(svg.contains(&title), "the picture is not of {title}");

    let stats = api.get(&format!("/sweeps/{id}/stats")).await;
    let points = stats["points"].as_array().expect("points");
    assert_eq!(points.len(), 2);
    for p in points {
        let pid = p["point"].as_i64().unwrap();
        let mine: Vec<f64> = rows
            .iter()
            .filter(|r| r["point"].as_i64() == Some(pid))
            .map(|r| r["peak_stress_mpa"].as_f64().unwrap())
            .collect();
        assert_eq!(mine.len(), 12);
        assert_eq!(p["n"], 12);
        let ps = &p["peak_stress_mpa"];
        let mean = mine.iter().sum::<f64>() / 12.0;
        let min = mine.iter().cloned().fold(f64::INFINITY, f64::min);
        let max = mine.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let sd = (mine.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 11.0).sqrt();
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs().max(1.0);
        assert!(
            close(ps["mean"].as_f64().unwrap(), mean),
            "mean {ps} vs {mean}"
        );
        assert!(close(ps["min"].as_f64().unwrap(), min), "min {ps} vs {min}");
        assert!(close(ps["max"].as_f64().unwrap(), max), "max {ps} vs {max}");
        assert!(close(ps["sd"].as_f64().unwrap(), sd), "sd {ps} vs {sd}");
    }
    eprintln!(
        "24 realizations, 3 workers: {wall:.1} s wall ({:.2} realizations/s)",
        24.0 / wall
    );

    // The dashboard on this real finished sweep: one mark per result, a bar of 24 succeeded,
    // and a clicked mark overlays its real curve and shows the specimen picture its worker posted.
    let wait = Duration::from_secs(30);
    // Without Chromium only this part is skipped (see dashboard_support), the sweep checked.
    let Some(b) = Browser::start(1360, 1800).await else {
        return;
    };
    b.goto(&format!("{}/sweeps/{id}", server.url)).await;
    b.wait_for(
        "document.querySelectorAll('#scatter-card .result-mark').length === 24",
        wait,
        "24 marks",
    )
    .await;
    let segs = b
        .eval(
            "[...document.querySelectorAll('#sweep-progress .progress .seg')]
               .map(e => [e.dataset.state, +e.dataset.count])",
        )
        .await;
    assert_eq!(segs, json!([["succeeded", 24]]));
    let job = r["job"].as_i64().unwrap();
    b.click(&format!("#scatter-card .result-mark[data-job='{job}']"))
        .await;
    b.wait_for(
        &format!(
            "(() => {{ const i = document.getElementById('specimen-img');
                      return !!i && i.dataset.job === '{job}' && i.complete && i.naturalWidth > 0; }})()"
        ),
        wait,
        "the real specimen picture",
    )
    .await;
    b.wait_for(
        "document.querySelectorAll('#curves-card polyline.curve').length === 1",
        wait,
        "its stress-strain curve",
    )
    .await;
    assert_eq!(b.eval("window.grainfracErrors").await, json!([]));
    b.screenshot(&screenshot_dir().join("fleet-real-sweep.png"))
        .await;
}
