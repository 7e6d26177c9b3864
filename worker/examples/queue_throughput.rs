//! How many claim + result pairs per second one server sustains through the real pull loop:
//! an in-process server on a temporary SQLite file, `C` worker slots with an instant runner
//! (the solver is not what is measured here), `N` jobs.
//!
//! `cargo run --release -p grainfrac-worker --example queue_throughput -- [JOBS] [SLOTS...]`

use std::sync::Arc;
use std::time::{Duration, Instant};

use grainfrac_core::Summary;
use grainfrac_core::summary::{CrackCounts, EnergyBudget};
use grainfrac_worker::pull::{PullConfig, pull};
use grainfrac_worker::runner::{RunControl, RunFailure, RunOutput, Runner};
use grainfrac_worker::shutdown::Shutdown;
use serde_json::{Value, json};

/// Returns a summary at once.
struct Instant0;

impl Runner for Instant0 {
    fn run(&self, scene: &Value, _: &RunControl) -> Result<RunOutput, RunFailure> {
        Ok(RunOutput {
            summary: Summary {
                version: 1,
                test: "ucs".into(),
                seed: scene["seed"].as_u64().unwrap_or(0),
                realization: scene["realization"].as_u64().unwrap_or(0),
                grains: 1,
                triangles: 1,
                cohesive_elements: 1,
                nodes: 3,
                steps: 1,
                time_step_s: 1e-8,
                added_mass_fraction: 0.0,
                wall_s: 0.0,
                element_steps_per_s: 0.0,
                peak_stress_mpa: 100.0,
                strain_at_peak: 0.003,
                youngs_modulus_gpa: Some(60.0),
                poisson_ratio: Some(0.25),
                crack_initiation_mpa: None,
                crack_initiation_lsr_mpa: None,
                crack_initiation_count_mpa: None,
                crack_damage_mpa: None,
                cracks: CrackCounts::default(),
                cracks_ygeo: CrackCounts::default(),
                mode_mixity_deciles: None,
                crack_states: Default::default(),
                energy: EnergyBudget::default(),
                max_balance_error: 0.0,
                max_kinetic_ratio_before_peak: 0.0,
                stopped_because: "benchmark".into(),
                scene: Value::Null,
                core_version: "bench".into(),
            },
            curve: Some(
                "time_s,axial_strain,lateral_strain,axial_stress_mpa,broken_total\n0,0,0,0,0\n"
                    .into(),
            ),
            specimen_svg: None,
        })
    }
}

async fn run(jobs: u32, slots: usize) -> f64 {
    let dir = tempfile::tempdir().unwrap();
    let config = grainfrac_server::Config::with_db(dir.path().join("bench.sqlite"));
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let url = format!("http://{}", listener.local_addr().unwrap());
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(grainfrac_server::serve(config, listener, async {
        let _ = rx.await;
    }));
    let http = reqwest::Client::new();
    while http.get(format!("{url}/healthz")).send().await.is_err() {
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let scene: Value = serde_json::from_str(include_str!("../../scenes/tiny-ucs.json")).unwrap();
    let points = 50;
    let values: Vec<f64> = (0..points).map(|i| 2.0 + i as f64 * 0.1).collect();
    let r = http
        .post(format!("{url}/api/v1/sweeps"))
        .json(&json!({"name": "bench", "scene": scene, "realizations": jobs / points, "seed": 1,
                      "axes": [{"path": "boundaries.interphase.tensile_strength_mpa", "values": values}]}))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 201);
    let mut c = PullConfig::new(url);
    c.concurrency = slots;
    c.until_empty = true;
    c.empty_wait = Duration::ZERO;
    c.name = "bench".into();
    let t = Instant::now();
    let report = pull(c, Arc::new(Instant0), Shutdown::new()).await.unwrap();
    let wall = t.elapsed().as_secs_f64();
    assert_eq!(report.delivered, u64::from(jobs / points * points));
    let _ = tx.send(());
    let _ = server.await;
    report.delivered as f64 / wall
}

#[tokio::main]
async fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let jobs: u32 = args.first().and_then(|s| s.parse().ok()).unwrap_or(5000);
    let slots: Vec<usize> = if args.len() > 1 {
        args[1..].iter().filter_map(|s| s.parse().ok()).collect()
    } else {
        vec![1, 16, 64]
    };
    println!("slots  pairs/s  (claim + result through the pull loop, {jobs} jobs)");
    for s in slots {
        let rate = run(jobs, s).await;
        println!("{s:>5}  {rate:>7.0}");
    }
}
