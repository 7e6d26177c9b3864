//! Small-sample flags of `GET /sweeps/{id}/stats` and of the `--exit-when-done` table, against a
//! real server over a real SQLite file: a CI is meaningful from n = 5 on, a Weibull modulus from
//! n = 10 on (`grainfrac_server::stats::MIN_N_CI95`, `MIN_N_WEIBULL`); below that the numbers
//! are still given, flagged, and the table marks them with `*` and a footnote.

mod common;

use common::{TestServer, sweep_body};
use grainfrac_server::local_workers::stats_table;
use grainfrac_server::stats::{MIN_N_CI95, MIN_N_WEIBULL};
use serde_json::{Value, json};

/// Results kept per point (the other realizations fail): around both thresholds.
const KEEP: [(f64, u64); 5] = [(4.0, 1), (5.0, 4), (6.0, 5), (7.0, 9), (8.0, 10)];

async fn sweep_with_sizes(s: &TestServer) -> (i64, Value) {
    let strengths: Vec<f64> = KEEP.iter().map(|k| k.0).collect();
    let id = s.submit(&sweep_body(&strengths, 10)).await["id"]
        .as_i64()
        .unwrap();
    while let Some(lease) = s.claim("w").await {
        let r = lease["scene"]["realization"].as_u64().unwrap();
        let strength = lease["scene"]["boundaries"]["interphase"]["tensile_strength_mpa"]
            .as_f64()
            .unwrap();
        let keep = KEEP.iter().find(|k| k.0 == strength).unwrap().1;
        if r >= keep {
            s.fail(&lease, "not needed", false).await;
            continue;
        }
        // Distinct peaks, so every point of n ≥ 2 has a Weibull fit.
        let (code, body) = s.result(&lease, 150.0 + 7.0 * r as f64 + strength).await;
        assert_eq!(code, 200, "{body}");
    }
    let stats = s.get_json(&format!("/sweeps/{id}/stats")).await;
    (id, stats)
}

#[tokio::test]
async fn stats_flag_cis_below_5_and_weibull_moduli_below_10_and_keep_the_numbers() {
    assert_eq!((MIN_N_CI95, MIN_N_WEIBULL), (5, 10));
    let s = TestServer::start(|_| {}).await;
    let (_, stats) = sweep_with_sizes(&s).await;
    assert_eq!(stats["min_n"], json!({"ci95": 5, "weibull": 10}));
    let points = stats["points"].as_array().unwrap();
    assert_eq!(points.len(), KEEP.len());
    for (p, &(strength, n)) in points.iter().zip(&KEEP) {
        assert_eq!(p["n"], n, "{strength}");
        for key in ["peak_stress_mpa", "youngs_modulus_gpa", "poisson_ratio"] {
            let d = &p[key];
            assert_eq!(d["n"], n);
            assert_eq!(d["ci95_meaningful"], n >= 5, "{key} at n = {n}: {d}");
            // The interval itself is there from n = 2 on, meaningful or not.
            assert_eq!(d["ci95"].is_array(), n >= 2, "{key} at n = {n}: {d}");
        }
        let w = &p["weibull"];
        if n < 2 {
            assert!(w.is_null(), "{w}");
        } else {
            assert_eq!(w["n"], n, "{w}");
            assert_eq!(w["meaningful"], n >= 10, "n = {n}: {w}");
            assert!(w["modulus"].as_f64().unwrap() > 0.0, "{w}");
        }
    }
}

/// The table row of the point whose strength is `v`.
fn row(table: &str, v: f64) -> &str {
    let prefix = format!("interphase.tensile_strength_mpa={v:.1} ");
    table
        .lines()
        .find(|l| l.starts_with(&prefix))
        .unwrap_or_else(|| panic!("no row {prefix:?} in\n{table}"))
}

#[tokio::test]
async fn the_table_prints_every_ci_and_modulus_with_its_n_and_stars_small_ones() {
    let s = TestServer::start(|_| {}).await;
    let (_, stats) = sweep_with_sizes(&s).await;
    let table = stats_table(&stats);
    eprintln!("{table}");
    let header: Vec<&str> = table.lines().next().unwrap().split_whitespace().collect();
    assert_eq!(&header[..2], ["point", "n"], "the n column comes first");
    for &(v, n) in &KEEP {
        let r = row(&table, v);
        let cols: Vec<&str> = r.split_whitespace().collect();
        assert_eq!(cols[1], n.to_string(), "{r}");
        // cols: point n UCS sd [lo, hi] E nu m cracks
        let (ci_hi, m) = (cols[5], cols[8]);
        if n < 2 {
            // point n UCS sd CI E nu m cracks: no sd, no interval, no fit.
            assert_eq!([cols[3], cols[4], cols[7]], ["-", "-", "-"], "{r}");
            assert!(!r.contains('*'), "{r}");
            continue;
        }
        assert_eq!(ci_hi.ends_with("]*"), n < 5, "CI at n = {n}: {r}");
        assert!(ci_hi.trim_end_matches('*').ends_with(']'), "{r}");
        assert_eq!(m.ends_with('*'), n < 10, "Weibull m at n = {n}: {r}");
        assert!(m.trim_end_matches('*').parse::<f64>().is_ok(), "{r}");
    }
    let foot: Vec<&str> = table.lines().filter(|l| l.starts_with("* ")).collect();
    assert_eq!(
        foot,
        ["* not meaningful: 95% CI from n < 5, Weibull m from n < 10 realizations"],
        "{table}"
    );
    assert!(
        table.ends_with("realizations\n"),
        "the footnote is the last line"
    );

    // Only the point of n = 10: nothing is marked and there is no footnote.
    let mut big = stats.clone();
    big["points"] = json!([stats["points"][4].clone()]);
    let table = stats_table(&big);
    assert!(!table.contains('*'), "{table}");
    assert_eq!(table.lines().count(), 2, "{table}");
}

#[tokio::test]
async fn stats_have_no_csv_form_and_refuse_it_with_422() {
    let s = TestServer::start(|_| {}).await;
    let (id, _) = sweep_with_sizes(&s).await;
    let r = s.get(&format!("/sweeps/{id}/stats?format=csv")).await;
    assert_eq!(r.status(), 422);
    let v: Value = r.json().await.unwrap();
    assert_eq!(v["error"]["field"], "format", "{v}");
    let r = s.get(&format!("/sweeps/{id}/stats?format=json")).await;
    assert_eq!(r.status(), 200);
}
