//! Through the real server over HTTP: a Brazilian disc's null E and ν (JSON null, empty CSV
//! cells, n = 0 and a null mean in `/stats`, where a UCS point beside it counts its own), the
//! new per-realization numbers of the export (both extra CI estimates, the Y-Geo labels, the
//! mode mixity deciles and the crack states, JSON and CSV), and the per-point statistics at each
//! crack state and the stop reason counts, against numbers computed here.

mod common;

use common::{TestServer, crack_state, state_fractions};
use grainfrac_core::summary::{CrackCounts, CrackState, ModeCounts};
use serde_json::{Value, json};

/// Realizations of the UCS point.
const R: usize = 7;

fn approx(v: &Value, want: f64, tol: f64) {
    let got = v.as_f64().unwrap_or_else(|| panic!("{v} is not a number"));
    assert!(
        (got - want).abs() <= tol * want.abs().max(1.0),
        "{got} vs {want}"
    );
}

/// Equal JSON, numbers to within 1e-14 relative.
fn same_within(a: &Value, b: &Value) {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x - y).abs() <= 1e-14 * x.abs().max(y.abs()), "{x} vs {y}");
        }
        (Value::Object(x), Value::Object(y)) => {
            assert_eq!(x.len(), y.len(), "{a} vs {b}");
            for (k, v) in x {
                same_within(v, &y[k]);
            }
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{a} vs {b}");
            for (v, w) in x.iter().zip(y) {
                same_within(v, w);
            }
        }
        _ => assert_eq!(a, b),
    }
}

/// Mean, sample sd and the 95 % CI half-width (t from tables at n = 3, 6, 7).
fn moments(xs: &[f64]) -> (f64, f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let t = match xs.len() {
        3 => 4.302_653,
        6 => 2.570_582,
        7 => 2.446_912,
        k => panic!("no t for n = {k}"),
    };
    (mean, sd, t * sd / n.sqrt())
}

fn check(summary: &Value, xs: &[f64]) {
    let (mean, sd, half) = moments(xs);
    assert_eq!(summary["n"], xs.len() as u64, "{summary}");
    approx(&summary["mean"], mean, 1e-12);
    approx(&summary["sd"], sd, 1e-9);
    approx(&summary["ci95"][0], mean - half, 1e-6);
    approx(&summary["ci95"][1], mean + half, 1e-6);
    assert_eq!(summary["ci95_meaningful"], xs.len() >= 5);
}

/// The UCS summary of realization r: every state but CD at r = 0; CI at odd r only; the
/// stop state of r = 2 has no joints and no cracks (it counts for n, not for fractions).
fn ucs_states(s: &mut grainfrac_core::Summary, r: u64) {
    let peak = s.peak_stress_mpa;
    s.crack_states.peak = Some(crack_state(peak, r));
    s.crack_states.stop = Some(if r == 2 {
        CrackState {
            stress_mpa: 0.3 * peak,
            ..Default::default()
        }
    } else {
        crack_state(0.5 * peak, r + 4)
    });
    if r % 2 == 1 {
        s.crack_states.crack_initiation = Some(crack_state((0.35 + 0.01 * r as f64) * peak, r));
    }
    if r > 0 {
        s.crack_states.crack_damage = Some(crack_state((0.7 + 0.02 * r as f64) * peak, 2 * r));
    }
}

#[tokio::test]
async fn brazilian_nulls_new_row_fields_and_statistics_at_each_crack_state() {
    let s = TestServer::start(|_| {}).await;
    // Point 0 (strength 4): UCS results; point 1 (strength 6): Brazilian discs.
    let id = s.submit(&common::sweep_body(&[4.0, 6.0], R as u32)).await["id"]
        .as_i64()
        .unwrap();
    let mut ucs: Vec<grainfrac_core::Summary> = Vec::new();
    let mut brazilian = 0;
    while let Some(lease) = s.claim("w").await {
        let r = lease["scene"]["realization"].as_u64().unwrap();
        let strength = lease["scene"]["boundaries"]["interphase"]["tensile_strength_mpa"]
            .as_f64()
            .unwrap();
        let job = lease["job"].as_i64().unwrap();
        let mut summary = common::summary_for(&lease, 150.0 + 3.0 * r as f64);
        if strength == 6.0 {
            if r >= 3 {
                s.fail(&lease, "not needed", false).await;
                continue;
            }
            summary.test = "brazilian".into();
            summary.peak_stress_mpa = 10.0 + r as f64;
            summary.youngs_modulus_gpa = None;
            summary.poisson_ratio = None;
            summary.crack_initiation_mpa = None;
            summary.crack_initiation_count_mpa = Some(4.0 + r as f64);
            summary.crack_states.peak = Some(crack_state(summary.peak_stress_mpa, r + 1));
            brazilian += 1;
        } else {
            summary.crack_initiation_lsr_mpa = Some(60.0 + r as f64);
            summary.crack_initiation_count_mpa = Some(50.0 + r as f64);
            summary.cracks_ygeo = CrackCounts {
                intraphase: ModeCounts {
                    mode_i: 1,
                    mode_ii: 2,
                    mixed: 30 + r,
                },
                homophase: ModeCounts {
                    mode_i: 4,
                    mode_ii: 5,
                    mixed: 6,
                },
                interphase: ModeCounts {
                    mode_i: 7,
                    mode_ii: 8,
                    mixed: 9,
                },
                total: 0,
            }
            .with_total();
            summary.mode_mixity_deciles = Some(
                (0..=10)
                    .map(|k| k as f64 / 10.0 + 0.001 * r as f64)
                    .collect(),
            );
            if r == 4 {
                summary.stopped_because = "max_axial_strain".into();
            }
            ucs_states(&mut summary, r);
            ucs.push(summary.clone());
        }
        let resp = s
            .post(
                &format!("/jobs/{job}/result"),
                &json!({"lease_token": lease["lease_token"], "summary": summary}),
            )
            .await;
        assert_eq!(resp.status(), 200, "{}", resp.text().await.unwrap());
    }
    assert_eq!((ucs.len(), brazilian), (R, 3));

    // The export, JSON: nulls for the Brazilian moduli, the new numbers as posted.
    let rows = s.get_json(&format!("/sweeps/{id}/results")).await;
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), R + 3);
    let bz: Vec<&Value> = rows
        .iter()
        .filter(|r| r["youngs_modulus_gpa"].is_null())
        .collect();
    assert_eq!(bz.len(), 3);
    for r in &bz {
        assert!(r["poisson_ratio"].is_null(), "{r}");
        assert!(r["crack_initiation_mpa"].is_null());
        assert!(r["crack_states"]["stop"].is_null());
        assert!(r["crack_states"]["peak"]["kranz"]["grain_boundary"]["cracks"].is_u64());
    }
    for row in rows.iter().filter(|r| !r["youngs_modulus_gpa"].is_null()) {
        let r = row["realization"].as_u64().unwrap() as usize;
        let want = &ucs[r];
        assert_eq!(
            row["crack_initiation_lsr_mpa"],
            json!(want.crack_initiation_lsr_mpa)
        );
        assert_eq!(
            row["crack_initiation_count_mpa"],
            json!(want.crack_initiation_count_mpa)
        );
        assert_eq!(row["cracks_ygeo"], json!(want.cracks_ygeo));
        same_within(
            &row["mode_mixity_deciles"],
            &json!(want.mode_mixity_deciles),
        );
        // SQLite's json_extract re-renders a subtree's numbers, which may move them by an
        // ulp: compared to within round-off.
        same_within(&row["crack_states"], &json!(want.crack_states));
    }

    // The export, CSV: the old header unchanged at the front, the new columns at the end.
    let csv = s
        .get(&format!("/sweeps/{id}/results?format=csv"))
        .await
        .text()
        .await
        .unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let old = "job,point,boundaries.interphase.tensile_strength_mpa,seed,realization,attempt,\
        peak_stress_mpa,youngs_modulus_gpa,poisson_ratio,strain_at_peak,crack_initiation_mpa,\
        crack_damage_mpa,intraphase_mode_i,intraphase_mode_ii,intraphase_mixed,\
        homophase_mode_i,homophase_mode_ii,homophase_mixed,interphase_mode_i,\
        interphase_mode_ii,interphase_mixed,cracks_total,wall_s,stopped_because,worker,steps,\
        time_step_s,added_mass_fraction,external_j,strain_j,kinetic_j,damping_j,fracture_j,\
        friction_j,contact_j,energy_balance_error";
    let old: Vec<&str> = old.split(',').collect();
    assert_eq!(&header[..old.len()], &old[..]);
    assert_eq!(header.len(), old.len() + 2 + 4 * 13 + 4 + 2);
    assert_eq!(header[old.len()], "crack_initiation_lsr_mpa");
    assert_eq!(header[old.len() + 2], "crack_initiation_stress_mpa");
    assert_eq!(
        header[old.len() + 2 + 13 + 12],
        "crack_damage_transgranular_cracks"
    );
    assert_eq!(header[old.len() + 2 + 3 * 13 + 1], "stop_axial_strain");
    assert_eq!(header[header.len() - 3], "mode_mixity_median");
    assert_eq!(header[header.len() - 4], "ygeo_mixed");
    assert_eq!(header[header.len() - 2], "max_balance_error");
    assert_eq!(header[header.len() - 1], "max_kinetic_ratio_before_peak");
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let mut seen = 0;
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(cells.len(), header.len(), "{line}");
        let job: i64 = cells[0].parse().unwrap();
        let row = rows.iter().find(|r| r["job"] == job).unwrap();
        if row["youngs_modulus_gpa"].is_null() {
            assert_eq!(cells[col("youngs_modulus_gpa")], "");
            assert_eq!(cells[col("poisson_ratio")], "");
            // No stop state: all its cells empty.
            for c in header.iter().filter(|h| h.starts_with("stop_")) {
                assert_eq!(cells[col(c)], "", "{c}");
            }
            assert_eq!(cells[col("mode_mixity_median")], "");
            continue;
        }
        seen += 1;
        let r = row["realization"].as_u64().unwrap() as usize;
        let want = &ucs[r];
        let num = |c: &str| cells[col(c)].parse::<f64>().unwrap();
        assert_eq!(num("youngs_modulus_gpa"), want.youngs_modulus_gpa.unwrap());
        assert_eq!(
            num("crack_initiation_count_mpa"),
            want.crack_initiation_count_mpa.unwrap()
        );
        let peak = want.crack_states.peak.unwrap();
        let j = peak.joints.with_total();
        assert_eq!(num("peak_stress_mpa"), want.peak_stress_mpa);
        assert_eq!(num("peak_joints"), j.total as f64);
        assert_eq!(num("peak_homophase"), j.homophase.total() as f64);
        assert_eq!(
            num("peak_mode_ii"),
            (j.intraphase.mode_ii + j.homophase.mode_ii + j.interphase.mode_ii) as f64
        );
        assert_eq!(
            num("peak_intergranular_cracks"),
            peak.kranz.intergranular.cracks as f64
        );
        approx(
            &json!(num("stop_axial_strain")),
            want.crack_states.stop.unwrap().axial_strain,
            1e-14,
        );
        assert_eq!(num("ygeo_mixed"), (30 + r + 6 + 9) as f64);
        assert_eq!(num("max_balance_error"), want.max_balance_error);
        assert_eq!(
            num("max_kinetic_ratio_before_peak"),
            want.max_kinetic_ratio_before_peak
        );
        approx(
            &json!(num("mode_mixity_median")),
            0.5 + 0.001 * r as f64,
            1e-14,
        );
        let ci_empty = cells[col("crack_initiation_joints")].is_empty();
        assert_eq!(ci_empty, r.is_multiple_of(2), "realization {r}");
    }
    assert_eq!(seen, R);

    // Statistics.
    let stats = s.get_json(&format!("/sweeps/{id}/stats")).await;
    let (p0, p1) = (&stats["points"][0], &stats["points"][1]);
    assert_eq!(p0["youngs_modulus_gpa"]["n"], R as u64);
    assert_eq!(p1["n"], 3);
    assert_eq!(p1["peak_stress_mpa"]["n"], 3);
    for m in ["youngs_modulus_gpa", "poisson_ratio"] {
        assert_eq!(p1[m]["n"], 0, "{m}");
        for k in ["mean", "sd", "ci95", "min", "median", "max"] {
            assert!(p1[m][k].is_null(), "{m}.{k}: {}", p1[m][k]);
        }
    }
    assert_eq!(
        p0["stop_reasons"],
        json!({"post_peak_drop": R - 1, "max_axial_strain": 1})
    );
    assert_eq!(p1["stop_reasons"], json!({"post_peak_drop": 3}));
    // The Brazilian point: peak only, 3 realizations.
    assert_eq!(p1["crack_states"]["peak"]["n"], 3);
    for st in ["crack_initiation", "crack_damage", "stop"] {
        let v = &p1["crack_states"][st];
        assert_eq!(v["n"], 0);
        assert!(v["kind_fractions"]["intraphase"]["mean"].is_null());
        assert_eq!(v["kind_fractions"]["intraphase"]["n"], 0);
    }

    // The UCS point, every state against numbers computed here.
    type Pick = fn(&grainfrac_core::summary::CrackStates) -> Option<CrackState>;
    let picks: [(&str, Pick); 4] = [
        ("crack_initiation", |c| c.crack_initiation),
        ("crack_damage", |c| c.crack_damage),
        ("peak", |c| c.peak),
        ("stop", |c| c.stop),
    ];
    for (name, pick) in picks {
        let got = &p0["crack_states"][name];
        let with: Vec<(f64, CrackState)> = ucs
            .iter()
            .filter_map(|u| pick(&u.crack_states).map(|c| (u.peak_stress_mpa, c)))
            .collect();
        assert_eq!(got["n"], with.len() as u64, "{name}");
        let col =
            |f: &dyn Fn(&(f64, CrackState)) -> f64| -> Vec<f64> { with.iter().map(f).collect() };
        if with.len() < 2 {
            continue;
        }
        check(&got["stress_ratio"], &col(&|(p, c)| c.stress_mpa / p));
        check(
            &got["joints"],
            &col(&|(_, c)| c.joints.with_total().total as f64),
        );
        check(&got["cracks"], &col(&|(_, c)| c.kranz.total() as f64));
        // Fractions over the realizations with joints at the state.
        let fr: Vec<_> = with
            .iter()
            .filter(|(_, c)| c.joints.with_total().total > 0)
            .map(|(_, c)| state_fractions(c))
            .collect();
        if name == "stop" {
            assert_eq!(fr.len(), R - 1, "the empty stop state counts for n only");
        }
        for (k, kind) in ["intraphase", "homophase", "interphase"].iter().enumerate() {
            let xs: Vec<f64> = fr.iter().map(|f| f.0[k]).collect();
            check(&got["kind_fractions"][kind], &xs);
        }
        for (k, mode) in ["mode_i", "mode_ii", "mixed"].iter().enumerate() {
            let xs: Vec<f64> = fr.iter().map(|f| f.1[k]).collect();
            check(&got["mode_fractions"][mode], &xs);
        }
        for (k, t) in [
            "grain_boundary",
            "intragranular",
            "intergranular",
            "transgranular",
        ]
        .iter()
        .enumerate()
        {
            let xs: Vec<f64> = fr.iter().map(|f| f.2[k]).collect();
            check(&got["kranz_fractions"][t], &xs);
        }
    }
    // The peak's kind fractions differ from the stop's (the selector has something to show).
    assert_ne!(
        p0["crack_states"]["peak"]["kind_fractions"]["intraphase"]["mean"],
        p0["crack_states"]["stop"]["kind_fractions"]["intraphase"]["mean"]
    );
    s.stop().await;
}

#[tokio::test]
async fn a_null_modulus_is_accepted_and_exported_as_null() {
    // (A non-finite E cannot be written in JSON at all: 1e999 is a 400 before the check.)
    let s = TestServer::start(|_| {}).await;
    s.submit(&common::sweep_body(&[4.0], 1)).await;
    let lease = s.claim("w").await.unwrap();
    let job = lease["job"].as_i64().unwrap();
    let mut summary = serde_json::to_value(common::summary_for(&lease, 150.0)).unwrap();
    summary["youngs_modulus_gpa"] = json!(null);
    let resp = s
        .post(
            &format!("/jobs/{job}/result"),
            &json!({"lease_token": lease["lease_token"], "summary": summary}),
        )
        .await;
    assert_eq!(resp.status(), 200);
    let rows = s.get_json("/sweeps/1/results").await;
    assert!(rows[0]["youngs_modulus_gpa"].is_null());
    assert_eq!(rows[0]["poisson_ratio"], 0.25);
    let stats = s.get_json("/sweeps/1/stats").await;
    assert_eq!(stats["points"][0]["youngs_modulus_gpa"]["n"], 0);
    assert_eq!(stats["points"][0]["poisson_ratio"]["n"], 1);
    s.stop().await;
}
