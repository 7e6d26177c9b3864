//! Storing a result through the queue's own statements (no HTTP): every column of the results
//! row comes back as posted, a repeated post stores nothing more, and the per-point aggregates
//! kept result by result equal a rebuild from the results rows.

mod common;

use grainfrac_api::Axis;
use grainfrac_server::queue::{self, Completed, QueueConfig};
use grainfrac_server::routes::sweeps::{NewSweep, insert_sweep};
use grainfrac_server::{Db, expand};
use sqlx::{Column, Row};

const SEED: u64 = 7;

/// A database with one sweep over the interphase tensile strength (`values`), `realizations`
/// jobs per point; the sweep id.
async fn setup(dir: &std::path::Path, values: &[f64], realizations: u32) -> (Db, i64) {
    let db = Db::open(&dir.join("store.sqlite"), 1).await.unwrap();
    let base = expand::base_scene(&common::granite()).unwrap();
    let axes = vec![Axis {
        path: "boundaries.interphase.tensile_strength_mpa".into(),
        values: Some(values.iter().map(|&v| v.into()).collect()),
        min: None,
        max: None,
        samples: None,
        sampling: None,
    }];
    let points = expand::expand(&base, &axes, SEED).unwrap();
    let axes_json = serde_json::to_string(&axes).unwrap();
    let mut tx = db.begin_write().await.unwrap();
    let sweep = insert_sweep(
        &mut tx,
        &NewSweep {
            name: "store",
            base_scene: &base,
            axes_json: &axes_json,
            points: &points,
            realizations,
            seed: SEED,
            priority: 0,
            max_attempts: 3,
        },
        0,
    )
    .await
    .unwrap();
    tx.commit().await.unwrap();
    (db, sweep)
}

/// Claim the next job at `now` in its own transaction: (job, its realization, token).
async fn claim(db: &Db, worker: &str, now: i64) -> Option<(i64, u64, String)> {
    let token = queue::new_token();
    let mut tx = db.begin_write().await.unwrap();
    let lease = queue::claim(&mut tx, &QueueConfig::default(), worker, &token, now)
        .await
        .unwrap();
    tx.commit().await.unwrap();
    lease.map(|l| (l.job, l.realization, token))
}

/// A summary with every optional field set and every count distinct, so that a column taking
/// another's value shows.
fn full_summary(realization: u64) -> grainfrac_core::Summary {
    let mut s = common::summary(SEED, realization, 181.25, 62.5, 0.2375);
    s.crack_initiation_mpa = Some(81.5);
    s.crack_damage_mpa = Some(150.75);
    s.strain_at_peak = 0.003125;
    s.wall_s = 12.5;
    s.element_steps_per_s = 1.25e8;
    s.energy.balance_error = 0.0078125;
    s.grains = 161;
    s.triangles = 14_001;
    s.cohesive_elements = 20_501;
    s.steps = 300_001;
    s
}

#[tokio::test]
async fn a_stored_result_keeps_every_column() {
    let dir = tempfile::tempdir().unwrap();
    let (db, sweep) = setup(dir.path(), &[4.0], 1).await;
    let (job, realization, token) = claim(&db, "host-3/slot-1", 1_000).await.unwrap();
    let s = full_summary(realization);
    let summary_json = serde_json::to_string(&s).unwrap();
    let curve = "axial_strain,stress_mpa\n0,0\n0.001,50\n";
    let svg = "<svg xmlns=\"http://www.w3.org/2000/svg\"><!-- é, \"quoted\" --></svg>";
    let now = 2_000;
    let mut tx = db.begin_write().await.unwrap();
    let done = queue::complete_with_specimen(
        &mut tx,
        job,
        &token,
        &s,
        &summary_json,
        Some(curve),
        Some(svg),
        now,
    )
    .await
    .unwrap();
    tx.commit().await.unwrap();
    assert_eq!(done, Ok(Completed::Stored(sweep)));

    let point: i64 = sqlx::query_scalar("SELECT point_id FROM jobs WHERE id = ?1")
        .bind(job)
        .fetch_one(&db.reader)
        .await
        .unwrap();
    let r = sqlx::query("SELECT * FROM results WHERE job_id = ?1")
        .bind(job)
        .fetch_one(&db.reader)
        .await
        .unwrap();
    let int = |c: &str| r.get::<i64, _>(c);
    let real = |c: &str| r.get::<f64, _>(c);
    assert!(int("id") > 0, "the storage sequence number");
    assert_eq!(int("job_id"), job);
    assert_eq!(int("sweep_id"), sweep);
    assert_eq!(int("point_id"), point);
    assert_eq!(int("seed"), SEED as i64);
    assert_eq!(int("realization"), realization as i64);
    assert_eq!(int("attempt"), 1);
    assert_eq!(
        r.get::<Option<String>, _>("worker").as_deref(),
        Some("host-3/slot-1")
    );
    assert_eq!(real("peak_stress_mpa"), s.peak_stress_mpa);
    assert_eq!(
        r.get::<Option<f64>, _>("youngs_modulus_gpa"),
        s.youngs_modulus_gpa
    );
    assert_eq!(r.get::<Option<f64>, _>("poisson_ratio"), s.poisson_ratio);
    assert_eq!(real("strain_at_peak"), s.strain_at_peak);
    assert_eq!(
        r.get::<Option<f64>, _>("crack_initiation_mpa"),
        s.crack_initiation_mpa
    );
    assert_eq!(
        r.get::<Option<f64>, _>("crack_damage_mpa"),
        s.crack_damage_mpa
    );
    let c = &s.cracks;
    for (kind, counts) in [
        ("intraphase", c.intraphase),
        ("homophase", c.homophase),
        ("interphase", c.interphase),
    ] {
        assert_eq!(
            int(&format!("{kind}_mode_i")),
            counts.mode_i as i64,
            "{kind}"
        );
        assert_eq!(
            int(&format!("{kind}_mode_ii")),
            counts.mode_ii as i64,
            "{kind}"
        );
        assert_eq!(int(&format!("{kind}_mixed")), counts.mixed as i64, "{kind}");
    }
    assert_eq!(int("cracks_total"), c.total as i64);
    assert_eq!(int("grains"), s.grains as i64);
    assert_eq!(int("triangles"), s.triangles as i64);
    assert_eq!(int("cohesive_elements"), s.cohesive_elements as i64);
    assert_eq!(int("steps"), s.steps as i64);
    assert_eq!(real("wall_s"), s.wall_s);
    assert_eq!(real("element_steps_per_s"), s.element_steps_per_s);
    assert_eq!(real("energy_balance_error"), s.energy.balance_error);
    // Compared as JSON: the stop reason is stored as its JSON string.
    assert_eq!(
        serde_json::Value::from(r.get::<String, _>("stopped_because")),
        serde_json::to_value(&s.stopped_because).unwrap()
    );
    assert_eq!(int("created_at"), now);
    assert_eq!(r.get::<String, _>("summary"), summary_json);
    assert_eq!(r.get::<Option<String>, _>("curve").as_deref(), Some(curve));
    // Every column was checked above: a new one must be added here too.
    assert_eq!(
        r.columns().len(),
        35,
        "results has a column this test does not check"
    );

    let stored_svg: String = sqlx::query_scalar("SELECT svg FROM specimens WHERE job_id = ?1")
        .bind(job)
        .fetch_one(&db.reader)
        .await
        .unwrap();
    assert_eq!(stored_svg, svg);
    let (state, progress, finished, expires): (String, f64, Option<i64>, Option<i64>) =
        sqlx::query_as(
            "SELECT state, progress, finished_at, lease_expires_at FROM jobs WHERE id = ?1",
        )
        .bind(job)
        .fetch_one(&db.reader)
        .await
        .unwrap();
    assert_eq!(
        (state.as_str(), progress, finished, expires),
        ("succeeded", 1.0, Some(now), None)
    );

    // The same post again stores nothing more: no second row, no second value.
    let mut tx = db.begin_write().await.unwrap();
    let again = queue::complete_with_specimen(
        &mut tx,
        job,
        &token,
        &s,
        &summary_json,
        Some(curve),
        Some("<svg>another</svg>"),
        now + 1,
    )
    .await
    .unwrap();
    tx.commit().await.unwrap();
    assert_eq!(again, Ok(Completed::Repeat));
    let counts: (i64, i64, i64, i64) = sqlx::query_as(
        "SELECT (SELECT COUNT(*) FROM results), (SELECT n FROM point_stats),
                (SELECT length(peak) / 8 FROM point_values), (SELECT COUNT(*) FROM specimens)",
    )
    .fetch_one(&db.reader)
    .await
    .unwrap();
    assert_eq!(counts, (1, 1, 1, 1));
    db.close().await;
}

/// A row as (column name, value as JSON).
type Named = Vec<(String, serde_json::Value)>;

/// Every row of `table` of `sweep` in `order`, as named JSON values (integers, reals, text or
/// null).
async fn named_rows(db: &Db, table: &str, sweep: i64, order: &str) -> Vec<Named> {
    let rows = sqlx::query(sqlx::AssertSqlSafe(format!(
        "SELECT * FROM {table} WHERE sweep_id = ?1 ORDER BY {order}"
    )))
    .bind(sweep)
    .fetch_all(&db.reader)
    .await
    .unwrap();
    rows.iter()
        .map(|r| {
            r.columns()
                .iter()
                .map(|c| {
                    let i = c.ordinal();
                    let v: serde_json::Value = if let Ok(n) = r.try_get::<i64, _>(i) {
                        n.into()
                    } else if let Ok(x) = r.try_get::<f64, _>(i) {
                        x.into()
                    } else if let Ok(t) = r.try_get::<String, _>(i) {
                        t.into()
                    } else {
                        assert!(r.get::<Option<f64>, _>(i).is_none(), "{}", c.name());
                        serde_json::Value::Null
                    };
                    (c.name().to_string(), v)
                })
                .collect()
        })
        .collect()
}

/// Every row of `point_stats` and of `point_values` of `sweep`, in key order (the value rows
/// as their key and blobs, in bytes).
async fn point_aggregates(db: &Db, sweep: i64) -> (Vec<Named>, Vec<Vec<u8>>) {
    let stats = named_rows(db, "point_stats", sweep, "point_id").await;
    let values = sqlx::query(
        "SELECT point_id, sweep_id, chunk, peak, e, nu FROM point_values WHERE sweep_id = ?1
         ORDER BY point_id, chunk",
    )
    .bind(sweep)
    .fetch_all(&db.reader)
    .await
    .unwrap();
    let values = values
        .iter()
        .map(|r| {
            let mut bytes = Vec::new();
            for i in 0..3 {
                bytes.extend(r.get::<i64, _>(i).to_le_bytes());
            }
            for i in 3..6 {
                bytes.extend(r.get::<Vec<u8>, _>(i));
            }
            bytes
        })
        .collect();
    (stats, values)
}

#[tokio::test]
async fn a_rebuild_equals_the_aggregates_kept_result_by_result() {
    let dir = tempfile::tempdir().unwrap();
    // Three points, some with more results than others, and more than one value chunk on none
    // (a_point_with_more_results_than_one_chunk_keeps_every_value covers chunks).
    let (db, sweep) = setup(dir.path(), &[3.0, 4.0, 5.0], 5).await;
    let mut now = 10_000;
    let (mut claimed, mut stored) = (0u64, 0u64);
    while let Some((job, realization, token)) = claim(&db, "w", now).await {
        now += 1;
        claimed += 1;
        // Leave one job without a result: its point has fewer.
        if claimed == 8 {
            continue;
        }
        let k = stored as f64;
        let mut s = common::summary(
            SEED,
            realization,
            150.0 + 7.3 * k - 0.41 * k * k,
            55.0 + 0.37 * k,
            0.2 + 0.003 * k,
        );
        s.cracks.interphase.mode_i = stored;
        s.cracks.homophase.mixed = 2 * stored + 1;
        s.cracks = s.cracks.with_total();
        // Every third a Brazilian disc (no E, no ν); crack states present or not by turns,
        // one with no joints and no cracks at all; two stop reasons.
        if stored % 3 == 1 {
            s.test = "brazilian".into();
            s.youngs_modulus_gpa = None;
            s.poisson_ratio = None;
        }
        let peak = s.peak_stress_mpa;
        s.crack_states.peak = Some(common::crack_state(peak, stored));
        s.crack_states.stop = Some(common::crack_state(0.4 * peak, stored + 3));
        if stored.is_multiple_of(2) {
            s.crack_states.crack_initiation = Some(common::crack_state(0.4 * peak, stored));
        }
        if stored == 5 {
            s.crack_states.crack_damage = Some(grainfrac_core::summary::CrackState {
                stress_mpa: 0.8 * peak,
                ..Default::default()
            });
        }
        if stored % 4 == 3 {
            s.stopped_because = "max_axial_strain".into();
        }
        let summary_json = serde_json::to_string(&s).unwrap();
        let mut tx = db.begin_write().await.unwrap();
        let done = queue::complete(&mut tx, job, &token, &s, &summary_json, None, now)
            .await
            .unwrap();
        tx.commit().await.unwrap();
        assert_eq!(done, Ok(Completed::Stored(sweep)));
        stored += 1;
    }
    assert_eq!((claimed, stored), (15, 14));
    let (stats, values) = point_aggregates(&db, sweep).await;
    assert_eq!(stats.len(), 3);
    assert_eq!(values.len(), 3);
    let states = named_rows(&db, "point_state_stats", sweep, "point_id, state").await;
    let stops = named_rows(&db, "point_stop_reasons", sweep, "point_id, reason").await;
    // Peak and stop at every point, CI at each, CD at the one point that had it.
    assert_eq!(states.len(), 3 * 3 + 1, "{states:?}");
    assert!(stops.len() > 3, "{stops:?}");
    // E and ν counted only where measured: fewer than n at some point, and the E lists
    // shorter than the peak lists by as many values.
    let count = |row: &Named, c: &str| {
        row.iter()
            .find(|(n, _)| n == c)
            .unwrap()
            .1
            .as_i64()
            .unwrap()
    };
    assert!(stats.iter().any(|r| count(r, "e_n") < count(r, "n")));
    assert_eq!(
        stats
            .iter()
            .map(|r| count(r, "n") - count(r, "e_n"))
            .sum::<i64>(),
        14 / 3 + 1,
        "results without E"
    );

    let mut tx = db.begin_write().await.unwrap();
    queue::rebuild_point_stats(&mut tx, sweep).await.unwrap();
    tx.commit().await.unwrap();
    let (rebuilt_stats, rebuilt_values) = point_aggregates(&db, sweep).await;

    // The value lists byte for byte, in storing order; the state sums exactly (the rebuild
    // adds them in storing order too) and the stop reason counts.
    assert_eq!(rebuilt_values, values);
    assert_eq!(
        named_rows(&db, "point_state_stats", sweep, "point_id, state").await,
        states
    );
    assert_eq!(
        named_rows(&db, "point_stop_reasons", sweep, "point_id, reason").await,
        stops
    );
    // Counts, extremes and crack sums exactly; the sums up to the order of addition (SQL's
    // SUM adds in its own order, and with compensation).
    assert_eq!(rebuilt_stats.len(), stats.len());
    for (kept, rebuilt) in stats.iter().zip(&rebuilt_stats) {
        assert_eq!(kept.len(), rebuilt.len());
        for ((name, x), (rebuilt_name, y)) in kept.iter().zip(rebuilt) {
            assert_eq!(name, rebuilt_name);
            if name.ends_with("_sum") || name.ends_with("_sum_sq") {
                let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
                assert!(
                    (x - y).abs() <= 1e-12 * x.abs(),
                    "{name}: {x} kept, {y} rebuilt"
                );
            } else {
                assert_eq!(x, y, "{name} of {kept:?}");
            }
        }
    }
    db.close().await;
}
