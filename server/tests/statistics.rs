//! `GET /sweeps/{id}/stats` checked against values computed independently here: two-pass
//! mean and standard deviation, a tabulated Student t, percentiles by direct interpolation,
//! and the Weibull fit by a fine grid search on the profile log-likelihood.

mod common;

use common::{TestServer, sweep_body};
use serde_json::{Value, json};

/// Peak stresses of the 12 realizations of the first point (a skewed, Weibull-like sample).
const PEAKS: [f64; 12] = [
    182.0, 195.5, 201.2, 171.3, 208.9, 190.0, 199.7, 187.4, 215.2, 178.8, 204.1, 193.6,
];

fn approx(a: &Value, b: f64, tol: f64) {
    let a = a.as_f64().unwrap_or_else(|| panic!("{a} is not a number"));
    assert!((a - b).abs() <= tol * b.abs().max(1.0), "{a} vs {b}");
}

/// Percentile by the textbook rule: rank h = (n − 1)p, interpolate its neighbours.
fn percentile(xs: &[f64], p: f64) -> f64 {
    let mut v = xs.to_vec();
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let h = (v.len() - 1) as f64 * p;
    let (lo, frac) = (h.floor() as usize, h - h.floor());
    if lo + 1 < v.len() {
        v[lo] * (1.0 - frac) + v[lo + 1] * frac
    } else {
        v[lo]
    }
}

/// Weibull (modulus, scale) maximising the log-likelihood over a grid of moduli (step 1e-3),
/// with the scale at its closed-form optimum for each modulus.
fn weibull_grid(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let sum_ln: f64 = xs.iter().map(|x| x.ln()).sum();
    let mut best = (f64::NEG_INFINITY, 0.0, 0.0);
    let mut k = 0.5;
    while k < 80.0 {
        let lambda = (xs.iter().map(|x| x.powf(k)).sum::<f64>() / n).powf(1.0 / k);
        let ll = n * k.ln() - n * k * lambda.ln() + (k - 1.0) * sum_ln
            - xs.iter().map(|x| (x / lambda).powf(k)).sum::<f64>();
        if ll > best.0 {
            best = (ll, k, lambda);
        }
        k += 1e-3;
    }
    (best.1, best.2)
}

/// Recursive equality, numbers to a relative 1e-12.
fn same_within(a: &Value, b: &Value) {
    match (a, b) {
        (Value::Number(_), Value::Number(y)) => approx(a, y.as_f64().unwrap(), 1e-12),
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len());
            x.iter().zip(y).for_each(|(p, q)| same_within(p, q));
        }
        (Value::Object(x), Value::Object(y)) => {
            assert_eq!(x.len(), y.len(), "{a} vs {b}");
            for (k, v) in x {
                same_within(v, &y[k]);
            }
        }
        _ => assert_eq!(a, b),
    }
}

#[tokio::test]
async fn stats_match_independent_computations() {
    let s = TestServer::start(|_| {}).await;
    // Point 0 (strength 4) gets 12 realizations; point 1 (strength 6) gets only its first.
    let id = s.submit(&sweep_body(&[4.0, 6.0], 12)).await["id"]
        .as_i64()
        .unwrap();
    let mut e_values = Vec::new();
    while let Some(lease) = s.claim("w").await {
        let r = lease["scene"]["realization"].as_u64().unwrap() as usize;
        let strength = lease["scene"]["boundaries"]["interphase"]["tensile_strength_mpa"]
            .as_f64()
            .unwrap();
        let job = lease["job"].as_i64().unwrap();
        if strength == 6.0 && r > 0 {
            s.fail(&lease, "not needed", false).await;
            continue;
        }
        let peak = if strength == 4.0 { PEAKS[r] } else { 150.0 };
        let e = 55.0 + r as f64 * 1.5;
        let nu = 0.2 + r as f64 * 0.01;
        if strength == 4.0 {
            e_values.push(e);
        }
        let mut summary = common::summary(7, r as u64, peak, e, nu);
        // Point 0: realization r has r interphase mode-I cracks and 2 homophase mixed ones.
        summary.cracks = grainfrac_core::summary::CrackCounts {
            interphase: grainfrac_core::summary::ModeCounts {
                mode_i: r as u64,
                mode_ii: 0,
                mixed: 0,
            },
            homophase: grainfrac_core::summary::ModeCounts {
                mode_i: 0,
                mode_ii: 0,
                mixed: 2,
            },
            ..Default::default()
        }
        .with_total();
        let resp = s
            .post(
                &format!("/jobs/{job}/result"),
                &json!({"lease_token": lease["lease_token"], "summary": summary}),
            )
            .await;
        assert_eq!(resp.status(), 200);
    }
    let stats = s.get_json(&format!("/sweeps/{id}/stats")).await;
    let p0 = &stats["points"][0];
    assert_eq!(p0["n"], 12);
    let peak = &p0["peak_stress_mpa"];

    let n = PEAKS.len() as f64;
    let mean = PEAKS.iter().sum::<f64>() / n;
    let sd = (PEAKS.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    // t_{0.975, 11} from tables.
    let half = 2.200_985 * sd / n.sqrt();
    approx(&peak["mean"], mean, 1e-12);
    approx(&peak["sd"], sd, 1e-9);
    approx(&peak["ci95"][0], mean - half, 1e-6);
    approx(&peak["ci95"][1], mean + half, 1e-6);
    approx(&peak["min"], 171.3, 0.0);
    approx(&peak["max"], 215.2, 0.0);
    approx(&peak["median"], percentile(&PEAKS, 0.5), 1e-12);
    approx(&peak["p05"], percentile(&PEAKS, 0.05), 1e-12);
    approx(&peak["p95"], percentile(&PEAKS, 0.95), 1e-12);

    let (k, lambda) = weibull_grid(&PEAKS);
    approx(&p0["weibull"]["modulus"], k, 2e-4);
    approx(&p0["weibull"]["scale_mpa"], lambda, 1e-5);

    let e_mean = e_values.iter().sum::<f64>() / n;
    approx(&p0["youngs_modulus_gpa"]["mean"], e_mean, 1e-12);
    approx(
        &p0["youngs_modulus_gpa"]["median"],
        percentile(&e_values, 0.5),
        1e-12,
    );
    approx(&p0["poisson_ratio"]["max"], 0.31, 1e-12);

    // Cracks: Σr = 66 interphase mode I, 24 homophase mixed.
    assert_eq!(p0["cracks"]["interphase"]["mode_i"], 66);
    assert_eq!(p0["cracks"]["homophase"]["mixed"], 24);
    assert_eq!(p0["cracks"]["total"], 90);
    approx(
        &p0["crack_fractions"]["by_kind"]["interphase"],
        66.0 / 90.0,
        1e-12,
    );
    approx(
        &p0["crack_fractions"]["by_mode"]["mixed"],
        24.0 / 90.0,
        1e-12,
    );
    approx(&p0["crack_fractions"]["by_kind"]["intraphase"], 0.0, 0.0);
    approx(&p0["cracks_per_realization"], 7.5, 1e-12);

    // A single realization: no spread, no interval, no Weibull fit.
    let p1 = &stats["points"][1];
    assert_eq!(p1["n"], 1);
    assert_eq!(p1["peak_stress_mpa"]["mean"], 150.0);
    assert_eq!(p1["peak_stress_mpa"]["median"], 150.0);
    assert!(p1["peak_stress_mpa"]["sd"].is_null());
    assert!(p1["peak_stress_mpa"]["ci95"].is_null());
    assert!(p1["weibull"].is_null());

    // The per-point aggregates kept result by result equal a rebuild from the results rows.
    let db = grainfrac_server::Db::open(&s.dir.path().join("test.sqlite"), 1)
        .await
        .unwrap();
    let incremental = grainfrac_server::stats::compute_stats(&db.reader, id)
        .await
        .unwrap();
    let mut tx = db.begin_write().await.unwrap();
    grainfrac_server::queue::rebuild_point_stats(&mut tx, id)
        .await
        .unwrap();
    tx.commit().await.unwrap();
    let rebuilt = grainfrac_server::stats::compute_stats(&db.reader, id)
        .await
        .unwrap();
    // Equal up to the order of floating-point summation.
    same_within(
        &serde_json::to_value(&incremental).unwrap(),
        &serde_json::to_value(&rebuilt).unwrap(),
    );
    same_within(&serde_json::to_value(&rebuilt).unwrap(), &stats);
    db.close().await;
    s.stop().await;
}

#[tokio::test]
async fn a_point_with_more_results_than_one_chunk_keeps_every_value() {
    // 1,100 results on one point span two chunks of the value lists (1,024 values each): the
    // order statistics see all of them, and a rebuild writes the same chunks.
    let s = TestServer::start(|_| {}).await;
    let n = 1_100;
    let id = s.submit(&sweep_body(&[4.0], n)).await["id"]
        .as_i64()
        .unwrap();
    let peak_of = |r: u64| 150.0 + ((r * 7919) % 1000) as f64 / 10.0;
    let mut peaks = Vec::new();
    while let Some(lease) = s.claim("w").await {
        let r = lease["scene"]["realization"].as_u64().unwrap();
        peaks.push(peak_of(r));
        let (code, body) = s.result(&lease, peak_of(r)).await;
        assert_eq!(code, 200, "{body}");
    }
    assert_eq!(peaks.len(), n as usize);
    let stats = s.get_json(&format!("/sweeps/{id}/stats")).await;
    let p = &stats["points"][0];
    assert_eq!(p["n"], n);
    approx(
        &p["peak_stress_mpa"]["median"],
        percentile(&peaks, 0.5),
        1e-12,
    );
    approx(
        &p["peak_stress_mpa"]["p05"],
        percentile(&peaks, 0.05),
        1e-12,
    );
    approx(
        &p["peak_stress_mpa"]["p95"],
        percentile(&peaks, 0.95),
        1e-12,
    );
    let (k, lambda) = weibull_grid(&peaks);
    approx(&p["weibull"]["modulus"], k, 2e-4);
    approx(&p["weibull"]["scale_mpa"], lambda, 1e-5);

    let db = grainfrac_server::Db::open(&s.dir.path().join("test.sqlite"), 1)
        .await
        .unwrap();
    let chunks = || async {
        sqlx::query_as::<_, (i64, i64)>(
            "SELECT chunk, length(peak) / 8 FROM point_values WHERE sweep_id = ?1 ORDER BY chunk",
        )
        .bind(id)
        .fetch_all(&db.reader)
        .await
        .unwrap()
    };
    let appended = chunks().await;
    assert_eq!(appended, vec![(0, 1024), (1, 76)]);
    let mut tx = db.begin_write().await.unwrap();
    grainfrac_server::queue::rebuild_point_stats(&mut tx, id)
        .await
        .unwrap();
    tx.commit().await.unwrap();
    assert_eq!(chunks().await, appended);
    let rebuilt = grainfrac_server::stats::compute_stats(&db.reader, id)
        .await
        .unwrap();
    // The statistics of the value lists come out the same, to the JSON text's round trip (the
    // sums' differ in more digits: SQL adds them in another order, and sd amplifies that).
    let rebuilt = serde_json::to_value(&rebuilt).unwrap();
    let q = &rebuilt["points"][0];
    for (quantity, field) in [
        ("peak_stress_mpa", "median"),
        ("peak_stress_mpa", "p05"),
        ("peak_stress_mpa", "p95"),
        ("youngs_modulus_gpa", "median"),
        ("poisson_ratio", "p95"),
    ] {
        approx(
            &q[quantity][field],
            p[quantity][field].as_f64().unwrap(),
            1e-15,
        );
    }
    for field in ["modulus", "scale_mpa"] {
        approx(
            &q["weibull"][field],
            p["weibull"][field].as_f64().unwrap(),
            1e-12,
        );
    }
    db.close().await;
    s.stop().await;
}
