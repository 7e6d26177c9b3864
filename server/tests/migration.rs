//! Migration 0005 on a database written by schema 4: a file made by applying migrations 1–4
//! with sqlx and filled with a sweep, two results and their aggregates the way schema 4 kept
//! them, then opened by the server (which applies 0005). The rows, their ids and the indexes
//! survive, E and ν become nullable, `point_stats` counts them (`e_n`, `nu_n`) and the stop
//! reasons are backfilled; a Brazilian result then stores with null E and ν and the kept
//! aggregates still equal a rebuild.

mod common;

use std::borrow::Cow;

use grainfrac_api::Axis;
use grainfrac_server::queue::{self, Completed, QueueConfig};
use grainfrac_server::routes::sweeps::{NewSweep, insert_sweep};
use grainfrac_server::stats::compute_stats;
use grainfrac_server::{Db, expand};
use sqlx::Row;
use sqlx::sqlite::{SqliteConnectOptions, SqlitePoolOptions};

/// The schema-4 results insert of one job's row (the columns as 0001 made them).
const INSERT_V4_RESULT: &str = "
INSERT INTO results (job_id, sweep_id, point_id, seed, realization, attempt, worker,
     peak_stress_mpa, youngs_modulus_gpa, poisson_ratio, strain_at_peak,
     crack_initiation_mpa, crack_damage_mpa,
     intraphase_mode_i, intraphase_mode_ii, intraphase_mixed,
     homophase_mode_i, homophase_mode_ii, homophase_mixed,
     interphase_mode_i, interphase_mode_ii, interphase_mixed, cracks_total,
     grains, triangles, cohesive_elements, steps, wall_s, element_steps_per_s,
     energy_balance_error, stopped_because, created_at, summary, curve)
 SELECT id, sweep_id, point_id, 7, realization, 1, 'old', ?2, ?3, ?4, 0.003, 40, NULL,
     1, 2, 3, 4, 5, 6, 7, 8, 9, 45, 160, 14000, 20500, 300000, 25, 1.7e8, 0.004, ?5, 5, ?6,
     'time_s,axial_strain\n0,0\n'
 FROM jobs WHERE id = ?1";

#[tokio::test]
async fn migration_5_keeps_a_schema_4_database_and_makes_e_and_nu_optional() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("v4.sqlite");
    // Schema 4: migrations 1–4 only.
    let pool = SqlitePoolOptions::new()
        .max_connections(1)
        .connect_with(
            SqliteConnectOptions::new()
                .filename(&path)
                .create_if_missing(true)
                .foreign_keys(true),
        )
        .await
        .unwrap();
    let mut v4 = sqlx::migrate!("../migrations");
    v4.migrations = Cow::Owned(
        v4.migrations
            .iter()
            .filter(|m| m.version <= 4)
            .cloned()
            .collect(),
    );
    assert_eq!(v4.migrations.len(), 4);
    v4.run(&pool).await.unwrap();

    let base = expand::base_scene(&common::granite()).unwrap();
    let axes = vec![Axis {
        path: "boundaries.interphase.tensile_strength_mpa".into(),
        values: Some(vec![4.0.into()]),
        min: None,
        max: None,
        samples: None,
        sampling: None,
    }];
    let points = expand::expand(&base, &axes, 7).unwrap();
    let axes_json = serde_json::to_string(&axes).unwrap();
    let mut tx = pool.begin().await.unwrap();
    let sweep = insert_sweep(
        &mut tx,
        &NewSweep {
            name: "old",
            base_scene: &base,
            axes_json: &axes_json,
            points: &points,
            realizations: 3,
            seed: 7,
            priority: 0,
            max_attempts: 3,
        },
        0,
    )
    .await
    .unwrap();
    let jobs: Vec<(i64, i64)> =
        sqlx::query_as("SELECT id, point_id FROM jobs WHERE sweep_id = ?1 ORDER BY realization")
            .bind(sweep)
            .fetch_all(&mut *tx)
            .await
            .unwrap();
    // Two results stored by schema 4 (summaries of the old layout), the third job queued.
    let old = [
        (150.0, 60.0, 0.25, "post_peak_drop"),
        (170.0, 62.0, 0.27, "max_axial_strain"),
    ];
    for ((job, _), (peak, e, nu, stop)) in jobs.iter().zip(old) {
        sqlx::query("UPDATE jobs SET state = 'succeeded' WHERE id = ?1")
            .bind(job)
            .execute(&mut *tx)
            .await
            .unwrap();
        sqlx::query(INSERT_V4_RESULT)
            .bind(job)
            .bind(peak)
            .bind(e)
            .bind(nu)
            .bind(stop)
            .bind(format!(
                r#"{{"peak_stress_mpa":{peak},"youngs_modulus_gpa":{e},"poisson_ratio":{nu}}}"#
            ))
            .execute(&mut *tx)
            .await
            .unwrap();
    }
    let point = jobs[0].1;
    // The schema-4 aggregates: point_stats (24 columns) and one value chunk.
    sqlx::query(
        "INSERT INTO point_stats
         SELECT point_id, sweep_id, COUNT(*),
                SUM(peak_stress_mpa), SUM(peak_stress_mpa * peak_stress_mpa),
                MIN(peak_stress_mpa), MAX(peak_stress_mpa),
                SUM(youngs_modulus_gpa), SUM(youngs_modulus_gpa * youngs_modulus_gpa),
                MIN(youngs_modulus_gpa), MAX(youngs_modulus_gpa),
                SUM(poisson_ratio), SUM(poisson_ratio * poisson_ratio),
                MIN(poisson_ratio), MAX(poisson_ratio),
                SUM(intraphase_mode_i), SUM(intraphase_mode_ii), SUM(intraphase_mixed),
                SUM(homophase_mode_i), SUM(homophase_mode_ii), SUM(homophase_mixed),
                SUM(interphase_mode_i), SUM(interphase_mode_ii), SUM(interphase_mixed)
         FROM results GROUP BY point_id",
    )
    .execute(&mut *tx)
    .await
    .unwrap();
    let le = |xs: &[f64]| -> Vec<u8> { xs.iter().flat_map(|x| x.to_le_bytes()).collect() };
    sqlx::query("INSERT INTO point_values VALUES (?1, ?2, 0, ?3, ?4, ?5)")
        .bind(point)
        .bind(sweep)
        .bind(le(&[150.0, 170.0]))
        .bind(le(&[60.0, 62.0]))
        .bind(le(&[0.25, 0.27]))
        .execute(&mut *tx)
        .await
        .unwrap();
    tx.commit().await.unwrap();
    let ids_before: Vec<(i64, i64)> = sqlx::query_as("SELECT id, job_id FROM results ORDER BY id")
        .fetch_all(&pool)
        .await
        .unwrap();
    pool.close().await;

    // The server opens it: migration 5 runs.
    let db = Db::open(&path, 1).await.unwrap();
    let version: i64 = sqlx::query_scalar("SELECT MAX(version) FROM _sqlx_migrations")
        .fetch_one(&db.reader)
        .await
        .unwrap();
    assert_eq!(version, 5);
    let ids_after: Vec<(i64, i64)> = sqlx::query_as("SELECT id, job_id FROM results ORDER BY id")
        .fetch_all(&db.reader)
        .await
        .unwrap();
    assert_eq!(
        ids_after, ids_before,
        "results keep their ids (the seq cursor)"
    );
    let kept: (f64, f64, f64, String) = sqlx::query_as(
        "SELECT peak_stress_mpa, youngs_modulus_gpa, poisson_ratio, curve FROM results
         WHERE job_id = ?1",
    )
    .bind(jobs[1].0)
    .fetch_one(&db.reader)
    .await
    .unwrap();
    assert_eq!(
        kept,
        (170.0, 62.0, 0.27, "time_s,axial_strain\n0,0\n".into())
    );
    // Same columns in the same order, the two moduli now nullable.
    let cols: Vec<(String, i64)> =
        sqlx::query_as("SELECT name, \"notnull\" FROM pragma_table_info('results') ORDER BY cid")
            .fetch_all(&db.reader)
            .await
            .unwrap();
    assert_eq!(cols.len(), 35);
    assert_eq!(cols[8], ("peak_stress_mpa".into(), 1));
    assert_eq!(cols[9], ("youngs_modulus_gpa".into(), 0));
    assert_eq!(cols[10], ("poisson_ratio".into(), 0));
    assert_eq!(cols[11], ("strain_at_peak".into(), 1));
    assert_eq!(cols[34].0, "curve");
    let mut indexes: Vec<String> = sqlx::query_scalar(
        "SELECT name FROM sqlite_master WHERE type = 'index' AND tbl_name IN ('results', 'point_stats')
         AND name NOT LIKE 'sqlite_autoindex%' ORDER BY name",
    )
    .fetch_all(&db.reader)
    .await
    .unwrap();
    indexes.sort();
    assert_eq!(
        indexes,
        ["point_stats_sweep", "results_recent", "results_sweep"]
    );
    let fk: Vec<sqlx::sqlite::SqliteRow> = sqlx::query("PRAGMA foreign_key_check")
        .fetch_all(&db.reader)
        .await
        .unwrap();
    assert!(fk.is_empty(), "foreign keys broken by the rebuild");
    let ok: String = sqlx::query_scalar("PRAGMA integrity_check")
        .fetch_one(&db.reader)
        .await
        .unwrap();
    assert_eq!(ok, "ok");
    // point_stats: E and ν counted for both old rows; the stop reasons backfilled.
    let (n, e_n, nu_n, e_min): (i64, i64, i64, Option<f64>) =
        sqlx::query_as("SELECT n, e_n, nu_n, e_min FROM point_stats WHERE point_id = ?1")
            .bind(point)
            .fetch_one(&db.reader)
            .await
            .unwrap();
    assert_eq!((n, e_n, nu_n, e_min), (2, 2, 2, Some(60.0)));
    let stops: Vec<(String, i64)> =
        sqlx::query_as("SELECT reason, n FROM point_stop_reasons ORDER BY reason")
            .fetch_all(&db.reader)
            .await
            .unwrap();
    assert_eq!(
        stops,
        [("max_axial_strain".into(), 1), ("post_peak_drop".into(), 1)]
    );
    let stats = compute_stats(&db.reader, sweep).await.unwrap();
    let p = &stats.points[0];
    assert_eq!(p.youngs_modulus_gpa.n, 2);
    assert_eq!(p.youngs_modulus_gpa.mean, Some(61.0));
    assert_eq!(p.youngs_modulus_gpa.median, Some(61.0));

    // A Brazilian result on the migrated file: E and ν null, counted nowhere.
    let token = queue::new_token();
    let mut tx = db.begin_write().await.unwrap();
    let lease = queue::claim(&mut tx, &QueueConfig::default(), "new", &token, 1_000)
        .await
        .unwrap()
        .unwrap();
    tx.commit().await.unwrap();
    let mut s = common::summary(7, lease.realization, 12.0, 0.0, 0.0);
    s.test = "brazilian".into();
    s.youngs_modulus_gpa = None;
    s.poisson_ratio = None;
    s.crack_states.peak = Some(common::crack_state(12.0, 2));
    let mut tx = db.begin_write().await.unwrap();
    let done = queue::complete(
        &mut tx,
        lease.job,
        &token,
        &s,
        &serde_json::to_string(&s).unwrap(),
        None,
        2_000,
    )
    .await
    .unwrap();
    tx.commit().await.unwrap();
    assert_eq!(done, Ok(Completed::Stored(sweep)));
    let stats = compute_stats(&db.reader, sweep).await.unwrap();
    let p = &stats.points[0];
    assert_eq!(p.n, 3);
    assert_eq!(p.peak_stress_mpa.n, 3);
    assert_eq!(p.youngs_modulus_gpa.n, 2);
    assert_eq!(p.youngs_modulus_gpa.mean, Some(61.0));
    assert_eq!(p.youngs_modulus_gpa.min, Some(60.0));
    assert_eq!(p.poisson_ratio.n, 2);
    assert_eq!(p.poisson_ratio.max, Some(0.27));
    assert_eq!(p.crack_states.peak.n, 1);
    assert_eq!(p.crack_states.crack_initiation.n, 0);
    assert_eq!(p.stop_reasons.values().sum::<u64>(), 3);
    let row =
        sqlx::query("SELECT youngs_modulus_gpa, poisson_ratio FROM results WHERE job_id = ?1")
            .bind(lease.job)
            .fetch_one(&db.reader)
            .await
            .unwrap();
    assert_eq!(row.get::<Option<f64>, _>(0), None);
    assert_eq!(row.get::<Option<f64>, _>(1), None);

    // What the queue kept equals a rebuild from the rows (old and new).
    let snapshot = |db: &Db| {
        let db = db.clone();
        async move {
            sqlx::query_as::<
                _,
                (
                    i64,
                    i64,
                    i64,
                    f64,
                    Option<f64>,
                    Option<f64>,
                    Vec<u8>,
                    Vec<u8>,
                ),
            >(
                "SELECT s.n, s.e_n, s.nu_n, s.e_sum, s.e_min, s.nu_max, v.e, v.peak
                 FROM point_stats s JOIN point_values v USING (point_id)",
            )
            .fetch_all(&db.reader)
            .await
            .unwrap()
        }
    };
    let kept = snapshot(&db).await;
    assert_eq!(kept[0].6.len(), 16, "two E values");
    assert_eq!(kept[0].7.len(), 24, "three peaks");
    let mut tx = db.begin_write().await.unwrap();
    queue::rebuild_point_stats(&mut tx, sweep).await.unwrap();
    tx.commit().await.unwrap();
    assert_eq!(snapshot(&db).await, kept);
    db.close().await;
}
