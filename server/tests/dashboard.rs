//! The dashboard in headless Chromium against a real server (in-process on 127.0.0.1:0 over a
//! temporary SQLite file). Results go in through the worker API like a worker's would; their
//! summaries, curves and specimen pictures are made up here (the solver is not under test),
//! every sweep these tests make is named "synthetic …" and every specimen picture says
//! "synthetic test picture", so no picture passes for a real simulation.
//!
//! Screenshots: `target/dashboard-screenshots/*.png`. Without Chromium and chromedriver the
//! browser tests skip, saying what to install, unless `GRAINFRAC_REQUIRE_ALL=1` (CI).

mod common;
mod dashboard_support;

use std::collections::HashMap;
use std::time::Duration;

use common::{TestServer, granite, summary};
use dashboard_support::{Browser, screenshot_dir};
use grainfrac_core::summary::{CrackCounts, ModeCounts};
use serde_json::{Value, json};

const WAIT: Duration = Duration::from_secs(15);

/// A deterministic pseudo-random number in [0, 1) from `k` (SplitMix64).
fn unit(k: u64) -> f64 {
    let mut z = k.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

/// Jobs whose made-up result comes without a specimen picture (as from an older worker).
fn without_picture(job: i64) -> bool {
    job % 10 == 7
}

/// A made-up specimen picture: a 12 × 24 mosaic of "grains" in the core's mineral colours with
/// one crack across, titled as a synthetic test picture of `job`.
fn synthetic_specimen(job: i64) -> String {
    const MINERALS: [&str; 4] = ["#eeeeea", "#e8b7a8", "#efe3c4", "#4a3426"];
    let (cell, cols, rows, top) = (20.0, 12, 24, 26.0);
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>\n\
         <text x=\"4\" y=\"17\" font-family=\"sans-serif\" font-size=\"13\">synthetic test picture, job {job}</text>\n",
        w = cell * cols as f64 + 8.0,
        h = cell * rows as f64 + top + 4.0,
    );
    for r in 0..rows {
        for c in 0..cols {
            let k = (job as u64) * 1000 + (r * cols + c) as u64;
            let colour = MINERALS[(unit(k) * 3.999) as usize];
            svg.push_str(&format!(
                "<rect x=\"{}\" y=\"{}\" width=\"{cell}\" height=\"{cell}\" fill=\"{colour}\" stroke=\"#555\" stroke-width=\"0.4\"/>\n",
                4.0 + cell * c as f64,
                top + cell * r as f64
            ));
        }
    }
    // One inclined crack through the mosaic, its angle varying with the job.
    let (x0, x1) = (4.0, 4.0 + cell * cols as f64);
    let y0 = top + cell * rows as f64 * (0.2 + 0.2 * unit(job as u64 + 5));
    let y1 = top + cell * rows as f64 * (0.6 + 0.3 * unit(job as u64 + 6));
    svg.push_str(&format!(
        "<polyline points=\"{x0},{y0} {},{} {x1},{y1}\" fill=\"none\" stroke=\"#a8434f\" stroke-width=\"2.5\"/>\n</svg>\n",
        (x0 + x1) / 2.0 + 10.0,
        (y0 + y1) / 2.0 - 15.0
    ));
    svg
}

/// Post a made-up result for `lease` whose strength grows with the swept interphase tensile
/// strength, with a synthetic specimen picture unless [`without_picture`]; returns the peak
/// stress posted.
async fn post_synthetic(s: &TestServer, lease: &Value) -> f64 {
    let scene = &lease["scene"];
    let job = lease["job"].as_i64().unwrap();
    let strength = scene["boundaries"]["interphase"]["tensile_strength_mpa"]
        .as_f64()
        .unwrap();
    let cohesion = scene["boundaries"]["interphase"]["cohesion_mpa"]
        .as_f64()
        .unwrap();
    let noise = unit(job as u64) - 0.5;
    let peak = 110.0 + 9.0 * strength + 0.8 * cohesion + 28.0 * noise;
    let e_gpa = 52.0 + 0.9 * strength + 4.0 * (unit(job as u64 + 99) - 0.5);
    let nu = 0.21 + 0.004 * strength + 0.02 * (unit(job as u64 + 7) - 0.5);
    let mut sm = summary(
        scene["seed"].as_u64().unwrap(),
        scene["realization"].as_u64().unwrap(),
        peak,
        e_gpa,
        nu,
    );
    // Weaker interphase boundaries break more often between minerals.
    let n = |base: f64, k: u64| (base * (0.8 + 0.4 * unit(job as u64 * 31 + k))).round() as u64;
    let inter = 90.0 - 6.0 * strength;
    sm.cracks = CrackCounts {
        intraphase: ModeCounts {
            mode_i: n(8.0, 1),
            mode_ii: n(4.0, 2),
            mixed: n(3.0, 3),
        },
        homophase: ModeCounts {
            mode_i: n(30.0, 4),
            mode_ii: n(12.0, 5),
            mixed: n(8.0, 6),
        },
        interphase: ModeCounts {
            mode_i: n(inter, 7),
            mode_ii: n(inter * 0.4, 8),
            mixed: n(inter * 0.25, 9),
        },
        total: 0,
    }
    .with_total();
    // A linear rise to the peak, then softening to 70 % of it.
    let strain_at_peak = peak / (e_gpa * 1000.0);
    // The summary's peak, CI and CD on that curve: the peak is its highest sample (i = 48).
    sm.strain_at_peak = strain_at_peak * 1.25 * 48.0 / 60.0;
    sm.crack_initiation_mpa = Some(0.45 * peak);
    sm.crack_damage_mpa = Some(0.8 * peak);
    if job % 4 == 1 {
        sm.stopped_because = "max_axial_strain".into();
    }
    let mut curve =
        String::from("time_s,axial_strain,lateral_strain,axial_stress_mpa,broken_total\n");
    for i in 0..=60 {
        let eps = strain_at_peak * 1.25 * f64::from(i) / 60.0;
        let stress = if eps <= strain_at_peak {
            peak * (eps / strain_at_peak) * (1.0 - 0.08 * (eps / strain_at_peak - 1.0).powi(2))
        } else {
            peak * (1.0 - 1.2 * (eps / strain_at_peak - 1.0))
        };
        curve.push_str(&format!(
            "{},{eps},{},{stress},{}\n",
            f64::from(i) * 1e-5,
            -nu * eps,
            i * 2
        ));
    }
    let mut result = json!({"lease_token": lease["lease_token"], "summary": sm, "curve": curve});
    if !without_picture(job) {
        result["specimen_svg"] = json!(synthetic_specimen(job));
    }
    let r = s.post(&format!("/jobs/{job}/result"), &result).await;
    assert_eq!(r.status(), 200, "{}", r.text().await.unwrap());
    peak
}

/// A sweep named `name` over the interphase tensile strength (and, given, cohesion).
fn body(name: &str, strengths: &[f64], cohesions: Option<&[f64]>, realizations: u32) -> Value {
    let mut axes =
        vec![json!({"path": "boundaries.interphase.tensile_strength_mpa", "values": strengths})];
    if let Some(c) = cohesions {
        axes.push(json!({"path": "boundaries.interphase.cohesion_mpa", "values": c}));
    }
    json!({"name": name, "scene": granite(), "axes": axes, "realizations": realizations, "seed": 11})
}

/// Claim up to `n` jobs (any sweep, in queue order).
async fn claim_n(s: &TestServer, n: usize) -> Vec<Value> {
    let mut out = Vec::new();
    while out.len() < n {
        match s.claim("synthetic-worker").await {
            Some(l) => out.push(l),
            None => break,
        }
    }
    out
}

/// The progress bar segments under `root` as (state, count, width %).
async fn segments(b: &Browser, root: &str) -> Vec<(String, u64, f64)> {
    let v = b
        .exec(
            "return [...document.querySelectorAll(arguments[0] + ' .progress .seg')].map(e =>
               [e.dataset.state, +e.dataset.count, parseFloat(e.style.width)]);",
            json!([root]),
        )
        .await;
    v.as_array()
        .unwrap()
        .iter()
        .map(|t| {
            (
                t[0].as_str().unwrap().to_string(),
                t[1].as_u64().unwrap(),
                t[2].as_f64().unwrap(),
            )
        })
        .collect()
}

/// Assert the bar under `root` shows exactly the non-zero `counts`, each as its share of `jobs`.
async fn assert_bar_matches(b: &Browser, root: &str, counts: &Value, jobs: u64) {
    let segs = segments(b, root).await;
    let expected: Vec<(String, u64)> = ["succeeded", "running", "queued", "failed", "cancelled"]
        .iter()
        .map(|k| (k.to_string(), counts[k].as_u64().unwrap()))
        .filter(|(_, n)| *n > 0)
        .collect();
    let got: Vec<(String, u64)> = segs.iter().map(|(k, n, _)| (k.clone(), *n)).collect();
    assert_eq!(got, expected, "progress bar of {root}");
    for (k, n, w) in &segs {
        let want = 100.0 * *n as f64 / jobs as f64;
        assert!(
            (w - want).abs() < 0.01,
            "{root} {k}: width {w} %, want {want} %"
        );
    }
}

/// The job ids of the scatter's marks, sorted.
async fn mark_jobs(b: &Browser) -> Vec<i64> {
    let v = b
        .eval(
            "[...document.querySelectorAll('#scatter-card .result-mark')].map(e => +e.dataset.job)",
        )
        .await;
    let mut jobs: Vec<i64> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j.as_i64().unwrap())
        .collect();
    jobs.sort();
    jobs
}

async fn assert_no_page_errors(b: &Browser) {
    let errors = b.eval("window.grainfracErrors").await;
    assert_eq!(errors, json!([]), "the page reported errors");
}

#[tokio::test]
async fn sweep_page_draws_one_mark_per_result_and_updates_live() {
    let s = TestServer::start(|_| {}).await;
    let created = s
        .submit(&body(
            "synthetic: interphase tensile strength (test data)",
            &[4.0, 6.0, 8.0, 10.0, 12.0],
            None,
            6,
        ))
        .await;
    let id = created["id"].as_i64().unwrap();
    let leases = claim_n(&s, 30).await;
    assert_eq!(leases.len(), 30);
    for lease in &leases[..29] {
        post_synthetic(&s, lease).await;
    }

    let Some(b) = Browser::start(1360, 1800).await else {
        return;
    };
    b.goto(&s.url(&format!("/sweeps/{id}"))).await;
    b.wait_for(
        "document.querySelectorAll('#scatter-card .result-mark').length === 29",
        WAIT,
        "29 marks",
    )
    .await;
    // Every stored result is one mark, and no mark is anything else.
    let rows = s.get_json(&format!("/sweeps/{id}/results")).await;
    let mut want: Vec<i64> = rows
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["job"].as_i64().unwrap())
        .collect();
    want.sort();
    assert_eq!(mark_jobs(&b).await, want);
    let counts = s.counts(id).await;
    assert_eq!(counts["succeeded"], 29);
    assert_eq!(counts["running"], 1);
    assert_bar_matches(&b, "#sweep-progress", &counts, 30).await;
    // One mean ± CI per point, one crack bar per point, labelled axes with units.
    assert_eq!(
        b.eval("document.querySelectorAll('#scatter-card .mean-mark').length")
            .await,
        5
    );
    assert_eq!(
        b.eval("document.querySelectorAll('#cracks-card .crack-bar').length")
            .await,
        5
    );
    assert_eq!(
        b.eval("document.querySelector('#scatter-card .xlabel').textContent")
            .await,
        "interphase tensile strength (MPa)"
    );
    assert_eq!(
        b.eval("document.querySelector('#scatter-card .ylabel').textContent")
            .await,
        "peak stress (MPa)"
    );
    assert!(
        b.eval("document.querySelectorAll('#hist-card rect.bar').length > 0")
            .await
            == true
    );
    assert!(
        b.eval("document.querySelectorAll('#weibull-card circle').length >= 29")
            .await
            == true
    );
    // Before any click the Specimen card says how to get a picture.
    assert!(
        b.eval(
            "document.querySelector('#specimen-card .empty').textContent.includes('Click a point')"
        )
        .await
            == true
    );
    let links = b
        .eval("[...document.querySelectorAll('.downloads a')].map(a => a.getAttribute('href'))")
        .await;
    assert_eq!(
        links,
        json!([
            format!("/api/v1/sweeps/{id}/results?format=csv"),
            format!("/api/v1/sweeps/{id}/results?format=json"),
            format!("/api/v1/sweeps/{id}/stats")
        ])
    );
    b.screenshot(&screenshot_dir().join("sweep-running.png"))
        .await;

    // The last result arrives while the page is open: it appears without a reload.
    b.eval("(window.__sameDocument = 'yes')").await;
    post_synthetic(&s, &leases[29]).await;
    b.wait_for(
        "document.querySelectorAll('#scatter-card .result-mark').length === 30",
        WAIT,
        "the 30th mark",
    )
    .await;
    assert_eq!(
        b.eval("window.__sameDocument").await,
        "yes",
        "the page was reloaded"
    );
    // It came in through an incremental fetch (?since= a cursor past 0), not a full refetch.
    assert!(
        b.eval("performance.getEntriesByType('resource').some(e => /\\/results\\?format=json&since=[1-9]/.test(e.name))")
            .await
            == true,
        "no incremental results fetch"
    );
    b.wait_for(
        "document.getElementById('sweep-state').textContent === 'finished'",
        WAIT,
        "the finished badge",
    )
    .await;
    let counts = s.counts(id).await;
    assert_eq!(counts["succeeded"], 30);
    assert_bar_matches(&b, "#sweep-progress", &counts, 30).await;
    assert_eq!(
        b.eval("document.getElementById('eta').textContent").await,
        "done"
    );

    // Click two marks: their curves overlay; clicking one again removes it. Each click also
    // shows that realization's specimen picture; job 27's worker posted none.
    assert!(without_picture(27) && !without_picture(3));
    let no_picture_of = |job: i64| {
        format!(
            "!!document.getElementById('no-specimen') && document.getElementById('no-specimen')
               .textContent.startsWith('No picture for this realization (job {job},')"
        )
    };
    b.click("#scatter-card .result-mark[data-job='27']").await;
    b.wait_for(
        "document.querySelectorAll('#curves-card polyline.curve').length === 1",
        WAIT,
        "one curve",
    )
    .await;
    b.wait_for(&no_picture_of(27), WAIT, "the no-picture note of job 27")
        .await;
    assert_eq!(
        b.eval("document.getElementById('specimen-img')").await,
        Value::Null
    );
    b.click("#scatter-card .result-mark[data-job='3']").await;
    b.wait_for(
        "document.querySelectorAll('#curves-card polyline.curve').length === 2",
        WAIT,
        "two curves",
    )
    .await;
    b.wait_for(
        "(() => { const i = document.getElementById('specimen-img');
                  return !!i && i.dataset.job === '3' && i.complete && i.naturalWidth > 0; })()",
        WAIT,
        "the specimen picture of job 3",
    )
    .await;
    assert_eq!(
        b.eval("document.getElementById('specimen-img').getAttribute('src')")
            .await,
        format!("/api/v1/sweeps/{id}/jobs/3/specimen.svg")
    );
    let alt = b.eval("document.getElementById('specimen-img').alt").await;
    assert!(alt.as_str().unwrap().contains("job 3,"), "{alt}");
    let caption = b
        .eval("document.getElementById('specimen-caption').textContent")
        .await;
    let row3 = rows
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["job"] == 3)
        .unwrap();
    for part in [
        "Job 3 ·".to_string(),
        format!("point {}", row3["point"]),
        format!("realization {}", row3["realization"]),
        "interphase tensile strength (MPa) = ".to_string(),
    ] {
        assert!(
            caption.as_str().unwrap().contains(&part),
            "{caption} lacks {part}"
        );
    }
    b.screenshot(&screenshot_dir().join("sweep-specimen.png"))
        .await;
    assert_eq!(
        b.eval("[...document.querySelectorAll('#curves-card polyline.curve')].map(p => +p.dataset.job).sort((a, b) => a - b)")
            .await,
        json!([3, 27])
    );
    assert_eq!(
        b.eval("document.querySelectorAll('#scatter-card .result-mark.picked').length")
            .await,
        2
    );
    // The overlay and the picture survive the next poll.
    tokio::time::sleep(Duration::from_millis(2300)).await;
    assert_eq!(
        b.eval("document.querySelectorAll('#curves-card polyline.curve').length")
            .await,
        2
    );
    assert_eq!(
        b.eval("document.getElementById('specimen-img').dataset.job")
            .await,
        "3"
    );
    b.screenshot(&screenshot_dir().join("sweep-finished.png"))
        .await;
    // Removing job 3's curve: the picture falls back to the curve left (job 27, none).
    b.click("#scatter-card .result-mark[data-job='3']").await;
    b.wait_for(
        "document.querySelectorAll('#curves-card polyline.curve').length === 1",
        WAIT,
        "curve removed",
    )
    .await;
    b.wait_for(
        &no_picture_of(27),
        WAIT,
        "the picture falls back to job 27's (none)",
    )
    .await;
    assert_no_page_errors(&b).await;
    drop(b);
    s.stop().await;
}

#[tokio::test]
async fn sweep_list_and_empty_failed_cancelled_and_two_axis_sweeps() {
    let s = TestServer::start(|c| c.max_attempts = 1).await;
    // Submitted in this order; the queue serves higher ids only after lower ones are claimed.
    let two_axis = s
        .submit(&body(
            "synthetic: strength × cohesion (test data)",
            &[4.0, 8.0, 12.0],
            Some(&[15.0, 25.0]),
            4,
        ))
        .await["id"]
        .as_i64()
        .unwrap();
    for lease in claim_n(&s, 24).await {
        post_synthetic(&s, &lease).await;
    }
    let failing = s
        .submit(&body("synthetic: with failed jobs", &[4.0, 8.0], None, 3))
        .await["id"]
        .as_i64()
        .unwrap();
    let leases = claim_n(&s, 5).await;
    for lease in &leases[..3] {
        post_synthetic(&s, lease).await;
    }
    for lease in &leases[3..] {
        let (code, _) = s
            .fail(lease, "mesh: element quality below min_angle_deg", false)
            .await;
        assert_eq!(code, 200);
    }
    let cancelled = s
        .submit(&body("synthetic: cancelled", &[4.0, 8.0], None, 3))
        .await["id"]
        .as_i64()
        .unwrap();
    // The failing sweep's last job is still queued; take it and one of the cancelled sweep's.
    let more = claim_n(&s, 3).await;
    post_synthetic(&s, &more[0]).await;
    post_synthetic(&s, &more[1]).await;
    let r = s
        .post(&format!("/sweeps/{cancelled}/cancel"), &json!({}))
        .await;
    assert_eq!(r.status(), 200);
    let empty = s
        .submit(&body(
            "synthetic: empty, no worker yet",
            &[5.0, 7.0],
            None,
            2,
        ))
        .await["id"]
        .as_i64()
        .unwrap();

    let Some(b) = Browser::start(1360, 900).await else {
        return;
    };
    b.goto(&s.url("/")).await;
    b.wait_for(
        "document.querySelectorAll('#sweep-list .sweep-row').length === 4",
        WAIT,
        "4 rows",
    )
    .await;
    for id in [two_axis, failing, cancelled, empty] {
        let st = s.get_json(&format!("/sweeps/{id}")).await;
        let row = format!("#sweep-list .sweep-row[data-sweep='{id}']");
        assert_bar_matches(&b, &row, &st["counts"], st["jobs"].as_u64().unwrap()).await;
        assert_eq!(
            b.exec(
                "return document.querySelector(arguments[0] + ' a').getAttribute('href');",
                json!([row])
            )
            .await,
            format!("/sweeps/{id}")
        );
    }
    let badges = b
        .eval("[...document.querySelectorAll('#sweep-list .badge')].map(e => e.textContent)")
        .await;
    assert_eq!(
        badges,
        json!([
            "waiting for workers",
            "cancelled",
            "finished with failures",
            "finished"
        ])
    );
    b.screenshot(&screenshot_dir().join("sweep-list.png")).await;
    assert_no_page_errors(&b).await;

    // Follow a link like a user.
    b.click(&format!(
        "#sweep-list .sweep-row[data-sweep='{two_axis}'] a"
    ))
    .await;
    b.wait_for(
        "document.querySelectorAll('#scatter-card .result-mark').length === 24",
        WAIT,
        "24 marks of the two-axis sweep",
    )
    .await;
    // The second axis colours the marks: one legend entry per cohesion value.
    assert_eq!(
        b.eval("new Set([...document.querySelectorAll('#scatter-card .result-mark')].map(e => e.getAttribute('fill'))).size")
            .await,
        2
    );
    assert_eq!(
        b.eval("document.querySelectorAll('#cracks-card .crack-bar').length")
            .await,
        6
    );
    // The colour axis's title is whole, inside its card.
    let title = b
        .eval("(() => { const t = document.getElementById('colour-axis-title'), c = document.getElementById('scatter-card');
                 const r = t.getBoundingClientRect(), k = c.getBoundingClientRect();
                 return {text: t.textContent, inside: r.left >= k.left && r.right <= k.right && r.width > 0,
                         whole: t.scrollWidth <= Math.ceil(r.width) + 1}; })()")
        .await;
    assert_eq!(
        title,
        json!({"text": "interphase cohesion (MPa):", "inside": true, "whole": true})
    );
    // The Weibull legend names both swept parameters of each point, in its marks' colour.
    let legend = b
        .eval("[...document.querySelectorAll('#weibull-legend li[data-point]')].map(li => [li.textContent, li.dataset.colour, document.querySelector(`#scatter-card .result-mark[data-point='${li.dataset.point}']`).getAttribute('fill')])")
        .await;
    let legend = legend.as_array().unwrap();
    assert_eq!(legend.len(), 6);
    for li in legend {
        let text = li[0].as_str().unwrap();
        assert!(
            text.starts_with("interphase tensile strength ")
                && text.contains(" MPa, interphase cohesion ")
                && text.contains("(n = 4, fewer than 10: not meaningful)"),
            "{text}"
        );
        assert_eq!(li[1], li[2], "{text}");
    }
    b.screenshot(&screenshot_dir().join("sweep-two-axes.png"))
        .await;

    b.goto(&s.url(&format!("/sweeps/{failing}"))).await;
    b.wait_for(
        "document.querySelectorAll('#failed-jobs tbody tr').length === 2",
        WAIT,
        "2 failed jobs",
    )
    .await;
    assert!(
        b.eval("document.getElementById('failed-jobs').textContent.includes('element quality below min_angle_deg')")
            .await
            == true
    );
    assert_eq!(
        b.eval("document.querySelectorAll('#scatter-card .result-mark').length")
            .await,
        4
    );
    assert_eq!(
        b.eval("document.getElementById('sweep-state').textContent")
            .await,
        "finished with failures"
    );
    assert_bar_matches(&b, "#sweep-progress", &s.counts(failing).await, 6).await;
    b.screenshot(&screenshot_dir().join("sweep-failed-jobs.png"))
        .await;

    b.goto(&s.url(&format!("/sweeps/{cancelled}"))).await;
    b.wait_for(
        "!!document.getElementById('cancelled-note')",
        WAIT,
        "the cancelled note",
    )
    .await;
    b.wait_for(
        "document.querySelectorAll('#scatter-card .result-mark').length === 1",
        WAIT,
        "1 mark",
    )
    .await;
    assert_eq!(
        b.eval("document.getElementById('sweep-state').textContent")
            .await,
        "cancelled"
    );
    assert_bar_matches(&b, "#sweep-progress", &s.counts(cancelled).await, 6).await;
    b.screenshot(&screenshot_dir().join("sweep-cancelled.png"))
        .await;

    b.goto(&s.url(&format!("/sweeps/{empty}"))).await;
    b.wait_for(
        "document.getElementById('sweep-state') !== null",
        WAIT,
        "the empty sweep's head",
    )
    .await;
    b.wait_for(
        "document.querySelector('#scatter-card .empty') !== null",
        WAIT,
        "the empty note",
    )
    .await;
    assert_eq!(
        b.eval("document.querySelectorAll('#scatter-card .result-mark').length")
            .await,
        0
    );
    assert_eq!(
        b.eval("document.getElementById('eta').textContent").await,
        "unknown"
    );
    assert_bar_matches(&b, "#sweep-progress", &s.counts(empty).await, 4).await;
    b.screenshot(&screenshot_dir().join("sweep-empty.png"))
        .await;
    assert_no_page_errors(&b).await;

    // An unknown sweep says so instead of spinning.
    b.goto(&s.url("/sweeps/999")).await;
    b.wait_for(
        "document.querySelector('h1') && document.querySelector('h1').textContent === 'Not found'",
        WAIT,
        "not found",
    )
    .await;
    drop(b);
    s.stop().await;
}

#[tokio::test]
async fn dashboard_is_served_from_the_binary_with_no_external_assets() {
    let s = TestServer::start(|_| {}).await;
    for (path, kind) in [
        ("/", "text/html"),
        ("/sweeps/1", "text/html"),
        ("/dashboard/app.js", "text/javascript"),
        ("/dashboard/app.css", "text/css"),
        ("/dashboard/favicon.svg", "image/svg+xml"),
    ] {
        let r = s.http.get(s.url(path)).send().await.unwrap();
        assert_eq!(r.status(), 200, "{path}");
        let ct = r.headers()["content-type"].to_str().unwrap().to_string();
        assert!(ct.starts_with(kind), "{path}: {ct}");
        let text = r.text().await.unwrap();
        // Nothing is fetched from elsewhere: the only absolute URL is the SVG namespace.
        let outside = text
            .replace("http://www.w3.org/2000/svg", "")
            .matches("://")
            .count();
        assert_eq!(outside, 0, "{path} refers to another host");
    }
    s.stop().await;
}

#[tokio::test]
#[should_panic(expected = "apt-get update && apt-get install -y chromium chromium-driver")]
async fn a_missing_browser_fails_naming_the_packages_to_install() {
    Browser::start_with(
        Some("/nonexistent/chromium".into()),
        Some("/nonexistent/chromedriver".into()),
        800,
        600,
    )
    .await;
}

#[tokio::test]
async fn with_a_submitter_token_the_page_asks_for_it_once() {
    let s = TestServer::start(|c| {
        c.submitter_token = Some("s3cret".into());
        c.worker_token = Some("w0rker".into());
    })
    .await;
    let r = s
        .http
        .post(s.url("/api/v1/sweeps"))
        .bearer_auth("s3cret")
        .json(&body("synthetic: behind a token", &[4.0], None, 2))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 201);
    let id = r.json::<Value>().await.unwrap()["id"].as_i64().unwrap();
    // One result with a picture, posted with the worker token.
    let lease: Value = s
        .http
        .post(s.url("/api/v1/jobs/claim"))
        .bearer_auth("w0rker")
        .json(&json!({"worker": "synthetic-worker"}))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let job = lease["job"].as_i64().unwrap();
    let sm = summary(
        lease["scene"]["seed"].as_u64().unwrap(),
        lease["scene"]["realization"].as_u64().unwrap(),
        160.0,
        60.0,
        0.25,
    );
    let r = s
        .http
        .post(s.url(&format!("/api/v1/jobs/{job}/result")))
        .bearer_auth("w0rker")
        .json(&json!({"lease_token": lease["lease_token"], "summary": sm,
                      "specimen_svg": synthetic_specimen(job)}))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    let Some(b) = Browser::start(1200, 700).await else {
        return;
    };
    b.goto(&s.url("/")).await;
    b.wait_for(
        "document.querySelector('#banner input[type=password]') !== null",
        WAIT,
        "the token prompt",
    )
    .await;
    assert_eq!(
        b.eval("document.querySelectorAll('#sweep-list .sweep-row').length")
            .await,
        0
    );
    b.exec(
        "const f = document.querySelector('#banner form');
         f.querySelector('input').value = 's3cret';
         f.requestSubmit();",
        json!([]),
    )
    .await;
    b.wait_for(
        "document.querySelectorAll('#sweep-list .sweep-row').length === 1",
        WAIT,
        "the sweep behind the token",
    )
    .await;
    assert_eq!(
        b.eval("document.getElementById('banner').hidden").await,
        true
    );
    // An <img> cannot send the token: the picture is fetched with it and shown from a blob.
    b.goto(&s.url(&format!("/sweeps/{id}"))).await;
    b.wait_for(
        "document.querySelectorAll('#scatter-card .result-mark').length === 1",
        WAIT,
        "the mark behind the token",
    )
    .await;
    b.click(&format!("#scatter-card .result-mark[data-job='{job}']"))
        .await;
    b.wait_for(
        "(() => { const i = document.getElementById('specimen-img');
                  return !!i && i.src.startsWith('blob:') && i.complete && i.naturalWidth > 0; })()",
        WAIT,
        "the picture behind the token",
    )
    .await;
    // The cancel button sends the token too.
    b.click("#cancel-sweep").await;
    b.wait_for(
        "!!document.getElementById('cancel-confirm')",
        WAIT,
        "the confirmation",
    )
    .await;
    b.click("#cancel-confirm").await;
    b.wait_for(
        "document.getElementById('sweep-state').textContent === 'cancelled'",
        WAIT,
        "the sweep behind the token cancelled",
    )
    .await;
    let st: Value = s
        .http
        .get(s.url(&format!("/api/v1/sweeps/{id}")))
        .bearer_auth("s3cret")
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(st["cancelled"], true);
    assert_eq!(st["counts"]["cancelled"], 1);
    assert_no_page_errors(&b).await;
    drop(b);
    s.stop().await;
}

/// Where the strength chart draws each point's mean: per mean box, the point, its
/// `data-x-value`, the box's centre in screen pixels, the pixel x the axis ticks give that
/// value (linear between the first and last tick, from their drawn positions), and the mean
/// screen x and count of that point's realization dots.
async fn mean_positions(b: &Browser) -> Vec<Value> {
    let v = b
        .eval(
            "(() => {
               const svg = document.querySelector('#scatter-card svg.chart');
               const mid = (e) => { const r = e.getBoundingClientRect(); return r.left + r.width / 2; };
               const ticks = [...svg.querySelectorAll('line.xtick')].map(l => [+l.dataset.value, mid(l)]);
               const [t0, t1] = [ticks[0], ticks[ticks.length - 1]];
               const px = (v) => t0[1] + (v - t0[0]) / (t1[0] - t0[0]) * (t1[1] - t0[1]);
               return [...svg.querySelectorAll('.mean-mark')].map(m => {
                 const dots = [...svg.querySelectorAll(`.result-mark[data-point='${m.dataset.point}']`)].map(mid);
                 return { point: +m.dataset.point, x_value: +m.dataset.xValue, at: mid(m),
                          expected: px(+m.dataset.xValue), ticks: ticks.length, tick_span: t1[1] - t0[1],
                          dots_mean: dots.reduce((a, b) => a + b, 0) / dots.length, dots: dots.length };
               });
             })()",
        )
        .await;
    v.as_array().unwrap().clone()
}

/// Every mean box sits at its point's tensile strength on the axis, within half a pixel, with
/// its realizations spread symmetrically about it.
fn assert_means_at_their_values(
    positions: &[Value],
    strength_of: &HashMap<i64, f64>,
    dots_of: &HashMap<i64, u64>,
) {
    assert_eq!(positions.len(), strength_of.len(), "one mean per point");
    for p in positions {
        let point = p["point"].as_i64().unwrap();
        assert!(
            p["ticks"].as_u64().unwrap() >= 2 && p["tick_span"].as_f64().unwrap() > 100.0,
            "{p}"
        );
        assert_eq!(p["x_value"].as_f64().unwrap(), strength_of[&point], "{p}");
        let (at, want) = (p["at"].as_f64().unwrap(), p["expected"].as_f64().unwrap());
        assert!(
            (at - want).abs() < 0.5,
            "point {point}: mean at {at} px, its value is at {want} px"
        );
        assert_eq!(p["dots"].as_u64().unwrap(), dots_of[&point], "{p}");
        let dots = p["dots_mean"].as_f64().unwrap();
        assert!(
            (dots - at).abs() < 0.5,
            "point {point}: realizations centred at {dots} px, mean at {at} px"
        );
    }
}

#[tokio::test]
async fn means_sit_at_their_values_small_samples_are_flagged_and_the_sweep_can_be_cancelled() {
    let s = TestServer::start(|_| {}).await;
    let strengths = [4.0, 6.0, 8.0, 10.0, 12.0];
    let id = s
        .submit(&body(
            "synthetic: positions and small samples (test data)",
            &strengths,
            None,
            12,
        ))
        .await["id"]
        .as_i64()
        .unwrap();
    // 4–8 MPa get all 12 realizations; 10 MPa seven (a CI, but too few for Weibull); 12 MPa
    // three (too few for either). The other 14 jobs stay running.
    let leases = claim_n(&s, 60).await;
    assert_eq!(leases.len(), 60);
    let mut posted = 0;
    for lease in &leases {
        let strength = lease["scene"]["boundaries"]["interphase"]["tensile_strength_mpa"]
            .as_f64()
            .unwrap();
        let r = lease["scene"]["realization"].as_u64().unwrap();
        let keep = if strength == 12.0 {
            r < 3
        } else if strength == 10.0 {
            r < 7
        } else {
            true
        };
        if keep {
            post_synthetic(&s, lease).await;
            posted += 1;
        }
    }
    assert_eq!(posted, 46);
    let stats = s.get_json(&format!("/sweeps/{id}/stats")).await;
    let path = "boundaries.interphase.tensile_strength_mpa";
    let mut strength_of = HashMap::new();
    let mut n_of = HashMap::new();
    for p in stats["points"].as_array().unwrap() {
        let point = p["point"].as_i64().unwrap();
        strength_of.insert(point, p["params"][path].as_f64().unwrap());
        n_of.insert(point, p["n"].as_u64().unwrap());
    }
    let point_at = |v: f64| *strength_of.iter().find(|(_, s)| **s == v).unwrap().0;
    assert_eq!(n_of[&point_at(12.0)], 3);
    assert_eq!(n_of[&point_at(10.0)], 7);
    let rows = s.get_json(&format!("/sweeps/{id}/results")).await;
    let rows = rows.as_array().unwrap();

    let Some(b) = Browser::start(800, 1000).await else {
        return;
    };
    b.goto(&s.url(&format!("/sweeps/{id}"))).await;
    b.wait_for(
        "document.querySelectorAll('#scatter-card .result-mark').length === 46",
        WAIT,
        "46 marks",
    )
    .await;
    assert_means_at_their_values(&mean_positions(&b).await, &strength_of, &n_of);
    // Drawn at the card's width: the 800 px page is not a shrunken desktop chart.
    let drawn = b
        .eval("document.querySelector('#scatter-card svg.chart').viewBox.baseVal.width / document.querySelector('#scatter-card svg.chart').getBoundingClientRect().width")
        .await;
    assert!(
        (drawn.as_f64().unwrap() - 1.0).abs() < 0.02,
        "scale {drawn}"
    );

    // Small samples: the 12 MPa point's CI is dashed and labelled with its n; the others are not.
    let small = b
        .eval("[...document.querySelectorAll('#scatter-card .mean.small-n')].map(g => +g.dataset.point)")
        .await;
    assert_eq!(small, json!([point_at(12.0)]));
    let p12 = point_at(12.0);
    assert_eq!(
        b.exec(
            "return document.querySelector(`#scatter-card .mean[data-point='${arguments[0]}'] .n-label`).textContent;",
            json!([p12])
        )
        .await,
        "n=3"
    );
    assert!(
        b.exec(
            "return !!document.querySelector(`#scatter-card .mean[data-point='${arguments[0]}'] line.ci.small-n[stroke-dasharray]`);",
            json!([p12])
        )
        .await
            == true
    );
    let titles = b
        .eval("Object.fromEntries([...document.querySelectorAll('#scatter-card .mean-mark')].map(m => [m.dataset.point, m.querySelector('title').textContent]))")
        .await;
    for (point, n) in &n_of {
        let title = titles[point.to_string()].as_str().unwrap();
        if *n < 5 {
            assert!(
                title.contains(&format!("(n = {n}, fewer than 5: not meaningful)")),
                "{title}"
            );
        } else {
            assert!(
                title.contains(&format!("(n = {n})")) && title.contains("95 % CI "),
                "{title}"
            );
        }
    }
    // The Weibull legend: each point's parameter, its m with n, in the strength chart's colour;
    // below 10 realizations marked as not meaningful.
    let legend = b
        .eval("[...document.querySelectorAll('#weibull-legend li[data-point]')].map(li => ({point: +li.dataset.point, colour: li.dataset.colour, small: li.classList.contains('small-n'), text: li.textContent, mark: document.querySelector(`#scatter-card .result-mark[data-point='${li.dataset.point}']`).getAttribute('fill')}))")
        .await;
    let legend = legend.as_array().unwrap();
    assert_eq!(legend.len(), 5);
    for li in legend {
        let point = li["point"].as_i64().unwrap();
        let (n, text) = (n_of[&point], li["text"].as_str().unwrap());
        assert!(
            text.starts_with(&format!(
                "interphase tensile strength {} MPa: ",
                strength_of[&point]
            )),
            "{text}"
        );
        assert_eq!(li["colour"], li["mark"], "{text}");
        assert_eq!(li["small"], n < 10, "{text}");
        if n < 10 {
            assert!(
                text.contains(&format!("n = {n}, fewer than 10: not meaningful")),
                "{text}"
            );
        } else {
            assert!(
                text.contains("m = ") && text.ends_with(&format!("(n = {n})")),
                "{text}"
            );
        }
    }
    assert_eq!(
        legend
            .iter()
            .map(|li| li["colour"].as_str().unwrap())
            .collect::<std::collections::HashSet<_>>()
            .len(),
        5,
        "one colour per point"
    );

    // The realizations table: one row per result, sortable, with the stop reason.
    assert_eq!(
        b.eval("document.querySelectorAll('#realizations tbody tr').length")
            .await,
        46
    );
    let column = |key: &str| {
        format!(
            "[...document.querySelectorAll('#realizations tbody td[data-key=\"{key}\"]')].map(td => td.dataset.value)"
        )
    };
    let mut peaks: Vec<f64> = rows
        .iter()
        .map(|r| r["peak_stress_mpa"].as_f64().unwrap())
        .collect();
    peaks.sort_by(f64::total_cmp);
    b.click("#realizations th[data-key='peak'] button").await;
    b.wait_for(
        "document.querySelector('#realizations th[data-key=\"peak\"]').getAttribute('aria-sort') === 'ascending'",
        WAIT,
        "sorted by peak",
    )
    .await;
    let got: Vec<f64> = b
        .eval(&column("peak"))
        .await
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().parse().unwrap())
        .collect();
    assert_eq!(got, peaks, "ascending peaks");
    b.click("#realizations th[data-key='peak'] button").await;
    b.wait_for(
        "document.querySelector('#realizations th[data-key=\"peak\"]').getAttribute('aria-sort') === 'descending'",
        WAIT,
        "sorted by peak, descending",
    )
    .await;
    let got: Vec<f64> = b
        .eval(&column("peak"))
        .await
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().parse().unwrap())
        .collect();
    peaks.reverse();
    assert_eq!(got, peaks, "descending peaks");
    b.click("#realizations th[data-key='stop'] button").await;
    let stops: Vec<String> = b
        .eval(&column("stop"))
        .await
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    let mut want: Vec<String> = rows
        .iter()
        .map(|r| r["stopped_because"].as_str().unwrap().to_string())
        .collect();
    want.sort();
    assert_eq!(stops, want);
    assert!(stops.first() != stops.last(), "both stop reasons appear");
    assert!(
        b.eval("!!document.querySelector('#realizations th[data-key=\"energy\"]')")
            .await
            == true,
        "the energy balance column"
    );

    // A clicked curve marks its peak, CI and CD, on a strain axis in % like cracks.svg.
    let row = &rows[0];
    let job = row["job"].as_i64().unwrap();
    b.click(&format!("#scatter-card .result-mark[data-job='{job}']"))
        .await;
    b.wait_for(
        "!!document.querySelector('#curves-card .peak-mark')",
        WAIT,
        "the peak mark",
    )
    .await;
    assert_eq!(
        b.eval("document.querySelector('#curves-card .xlabel').textContent")
            .await,
        "axial strain (%)"
    );
    let marks = b
        .eval("Object.fromEntries(['peak', 'ci', 'cd'].map(k => { const e = document.querySelector(`#curves-card .${k}-mark`); return [k, e && {job: +e.dataset.job, strain_pct: +e.dataset.strainPct, stress: +e.dataset.stress, x: +(e.getAttribute('cx') || e.getAttribute('x1'))}]; }))")
        .await;
    let close = |a: &Value, b: f64| (a.as_f64().unwrap() - b).abs() <= 1e-6 * b.abs();
    assert_eq!(marks["peak"]["job"], job);
    assert!(
        close(
            &marks["peak"]["strain_pct"],
            100.0 * row["strain_at_peak"].as_f64().unwrap()
        ),
        "{marks}"
    );
    assert!(
        close(
            &marks["peak"]["stress"],
            row["peak_stress_mpa"].as_f64().unwrap()
        ),
        "{marks}"
    );
    assert!(
        close(
            &marks["ci"]["stress"],
            row["crack_initiation_mpa"].as_f64().unwrap()
        ),
        "{marks}"
    );
    assert!(
        close(
            &marks["cd"]["stress"],
            row["crack_damage_mpa"].as_f64().unwrap()
        ),
        "{marks}"
    );
    let x = |k: &str| marks[k]["x"].as_f64().unwrap();
    assert!(
        x("ci") < x("cd") && x("cd") < x("peak"),
        "CI, CD, peak in loading order: {marks}"
    );
    assert!(
        b.exec("return document.querySelector(`#realizations tr[data-job='${arguments[0]}']`).classList.contains('picked');", json!([job]))
            .await
            == true
    );
    b.screenshot(&screenshot_dir().join("sweep-800px.png"))
        .await;

    // At a desktop width the charts are redrawn to it, and the means still sit at their values.
    b.resize(1360, 1000).await;
    b.wait_for(
        "document.querySelector('#scatter-card svg.chart').viewBox.baseVal.width > 1200",
        WAIT,
        "the charts redrawn at 1360 px",
    )
    .await;
    assert_means_at_their_values(&mean_positions(&b).await, &strength_of, &n_of);
    b.screenshot(&screenshot_dir().join("sweep-1360px.png"))
        .await;

    // Cancel, as the submitter: asked once more, then the sweep is cancelled.
    b.click("#cancel-sweep").await;
    b.wait_for(
        "!!document.getElementById('cancel-confirm')",
        WAIT,
        "the confirmation",
    )
    .await;
    assert_eq!(
        s.get_json(&format!("/sweeps/{id}")).await["cancelled"],
        false
    );
    b.click("#cancel-confirm").await;
    b.wait_for(
        "document.getElementById('sweep-state').textContent === 'cancelled'",
        WAIT,
        "the cancelled badge",
    )
    .await;
    assert_eq!(
        s.get_json(&format!("/sweeps/{id}")).await["cancelled"],
        true
    );
    assert_eq!(
        b.eval("document.getElementById('cancel-sweep')").await,
        Value::Null
    );
    assert_no_page_errors(&b).await;
    drop(b);
    s.stop().await;
}

/// The fraction cells of the crack-state table as `{point: {metric: [data-mean, text]}}`.
async fn state_cells(b: &Browser) -> Value {
    b.eval(
        "(() => { const out = {};
          for (const tr of document.querySelectorAll('#crack-state-table tbody tr')) {
            const row = {};
            for (const td of tr.querySelectorAll('td[data-metric]')) {
              const m = td.getAttribute('data-mean');
              row[td.dataset.metric] = [m === null ? null : parseFloat(m), td.textContent];
            }
            out[tr.dataset.point] = row;
          }
          return out; })()",
    )
    .await
}

/// The cells must show the API's mean ± half CI (in %) of `state` for every point.
fn assert_cells_match(cells: &Value, stats: &Value, state: &str) {
    let groups: [(&str, &[&str]); 3] = [
        ("kind_fractions", &["intraphase", "homophase", "interphase"]),
        ("mode_fractions", &["mode_i", "mode_ii", "mixed"]),
        (
            "kranz_fractions",
            &[
                "grain_boundary",
                "intragranular",
                "intergranular",
                "transgranular",
            ],
        ),
    ];
    let points = stats["points"].as_array().unwrap();
    assert_eq!(cells.as_object().unwrap().len(), points.len(), "{cells}");
    for p in points {
        let row = &cells[p["point"].to_string()];
        let st = &p["crack_states"][state];
        assert_eq!(
            row["n"][1],
            st["n"].to_string(),
            "{state} n of {}",
            p["point"]
        );
        for (group, keys) in groups {
            for k in keys {
                let m = &st[group][*k];
                let cell = &row[format!("{group}.{k}")];
                match m["mean"].as_f64() {
                    None => assert_eq!(cell[1], "–", "{state} {group}.{k}"),
                    Some(mean) => {
                        assert_eq!(cell[0].as_f64(), Some(mean), "{state} {group}.{k}");
                        let ci = m["ci95"].as_array().unwrap();
                        let half = (ci[1].as_f64().unwrap() - ci[0].as_f64().unwrap()) / 2.0;
                        let text = format!("{:.1} ± {:.1}", 100.0 * mean, 100.0 * half);
                        assert!(
                            cell[1].as_str().unwrap().starts_with(&text),
                            "{state} {group}.{k}: {} shown, {text} from the API",
                            cell[1]
                        );
                    }
                }
            }
        }
    }
}

#[tokio::test]
async fn the_crack_state_selector_shows_that_states_fractions_from_the_api() {
    let s = TestServer::start(|_| {}).await;
    let created = s
        .submit(&body(
            "synthetic: crack states (test data)",
            &[4.0, 8.0],
            None,
            6,
        ))
        .await;
    let id = created["id"].as_i64().unwrap();
    let mut brazilian = 0;
    for lease in claim_n(&s, 12).await {
        let r = lease["scene"]["realization"].as_u64().unwrap();
        let strength = lease["scene"]["boundaries"]["interphase"]["tensile_strength_mpa"]
            .as_f64()
            .unwrap();
        let peak = 140.0 + 5.0 * r as f64 + 2.0 * strength;
        let mut sm = common::summary_for(&lease, peak);
        // Different joints and cracks at each state, CI on odd realizations only.
        let k = r + strength as u64;
        sm.crack_states.peak = Some(common::crack_state(peak, k));
        sm.crack_states.stop = Some(common::crack_state(0.4 * peak, 5 * k + 7));
        sm.crack_states.crack_damage = Some(common::crack_state(0.8 * peak, 2 * k));
        if r % 2 == 1 {
            sm.crack_states.crack_initiation = Some(common::crack_state(0.4 * peak, k / 2));
        }
        if r == 3 {
            sm.stopped_because = "max_axial_strain".into();
        }
        // The second point's E and ν are not measured (as for a Brazilian disc).
        if strength == 8.0 {
            sm.youngs_modulus_gpa = None;
            sm.poisson_ratio = None;
            brazilian += 1;
        }
        let job = lease["job"].as_i64().unwrap();
        let resp = s
            .post(
                &format!("/jobs/{job}/result"),
                &json!({"lease_token": lease["lease_token"], "summary": sm}),
            )
            .await;
        assert_eq!(resp.status(), 200);
    }
    assert_eq!(brazilian, 6);
    let stats = s.get_json(&format!("/sweeps/{id}/stats")).await;

    let Some(b) = Browser::start(1360, 2400).await else {
        return;
    };
    b.goto(&s.url(&format!("/sweeps/{id}"))).await;
    b.wait_for(
        "document.querySelectorAll('#crack-state-table tbody tr').length === 2",
        WAIT,
        "the crack-state table",
    )
    .await;
    // Peak by default.
    assert_eq!(
        b.eval("document.getElementById('crack-state').value").await,
        "peak"
    );
    let peak = state_cells(&b).await;
    assert_cells_match(&peak, &stats, "peak");
    for state in ["stop", "crack_initiation", "crack_damage", "peak"] {
        b.exec(
            "const sel = document.getElementById('crack-state');
             sel.value = arguments[0];
             sel.dispatchEvent(new Event('change'));",
            json!([state]),
        )
        .await;
        assert_eq!(
            b.eval("document.getElementById('crack-state').value").await,
            state
        );
        let cells = state_cells(&b).await;
        assert_cells_match(&cells, &stats, state);
        if state != "peak" {
            assert_ne!(cells, peak, "switching to {state} changed nothing");
        }
    }
    // Stop reasons under the realization table, summed over the points.
    let reasons = b
        .eval(
            "Object.fromEntries([...document.querySelectorAll('#stop-reasons [data-reason]')]
               .map((e) => [e.dataset.reason, +e.dataset.count]))",
        )
        .await;
    assert_eq!(
        reasons,
        json!({"post_peak_drop": 10, "max_axial_strain": 2})
    );
    // E: marks only for the six realizations that measured it, and no page error.
    assert_eq!(
        b.eval("document.querySelectorAll('#e-card .value-mark').length")
            .await,
        6
    );
    assert!(
        b.eval("[...document.querySelectorAll('#e-card .value-mark')].every((c) => isFinite(+c.getAttribute('cy')))")
            .await
            .as_bool()
            .unwrap()
    );
    b.screenshot(&screenshot_dir().join("crack-states.png"))
        .await;
    assert_no_page_errors(&b).await;
    s.stop().await;
}
