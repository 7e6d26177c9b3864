//! Queue and statistics benchmark (harness = false; `cargo bench -p grainfrac-server`).
//!
//! 1. Claim + result pairs per second over HTTP on loopback with 1, 16 and 64 concurrent
//!    clients against a real server (in this process, on a temporary SQLite file).
//! 2. The statistics query over one sweep of 1,000,000 results inserted directly (cold: computed
//!    from SQLite; warm: from the per-sweep cache).
//! 3. Heartbeats per second at 64 clients, and from these how many workers one server
//!    sustains at 10 s and 60 s per job.
//!
//! Each HTTP row also gives the CPU time per pair of the whole process (server, clients and
//! SQLite share it), the part of it in the SQLite connection threads, the cores the process
//! kept busy, and the mean number of operations per write transaction (group commit).
//!
//! Every figure is the median of several runs. `GRAINFRAC_BENCH_RESULTS` changes the size of
//! the statistics sweep (default 1,000,000).

#[path = "../tests/common/mod.rs"]
mod common;

use std::sync::Arc;
use std::time::Instant;

use common::{TestServer, granite};
use grainfrac_server::routes::sweeps::{NewSweep, insert_sweep};
use grainfrac_server::stats::compute_stats;
use grainfrac_server::{Db, expand};
use serde_json::json;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// CPU seconds this process has used, by where they went. Linux `/proc`; `None` elsewhere.
/// Ticks are USER_HZ (100 per second).
#[derive(Debug, Clone, Copy)]
struct Cpu {
    /// All threads.
    total: f64,
    /// SQLite connection threads (sqlx's `sqlx-sqlite-worker-N`).
    sqlite: f64,
    /// The server's own runtime threads (`gf-server`): HTTP, JSON, the queue's Rust side.
    server: f64,
}

fn cpu_seconds() -> Option<Cpu> {
    // Fields after the parenthesised thread name: state is the 1st, utime the 12th, stime the 13th.
    fn times(stat: &str) -> Option<(String, f64)> {
        let (head, rest) = stat.rsplit_once(')')?;
        let name = head.split_once('(')?.1.to_string();
        let f: Vec<&str> = rest.split_whitespace().collect();
        let ticks = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
        Some((name, ticks / 100.0))
    }
    let total = times(&std::fs::read_to_string("/proc/self/stat").ok()?)?.1;
    let (mut sqlite, mut server) = (0.0, 0.0);
    for task in std::fs::read_dir("/proc/self/task").ok()? {
        let stat = std::fs::read_to_string(task.ok()?.path().join("stat")).ok()?;
        if let Some((name, t)) = times(&stat) {
            if name.starts_with("sqlx-sqlite") {
                sqlite += t;
            } else if name.starts_with(SERVER_THREADS) {
                server += t;
            }
        }
    }
    Some(Cpu {
        total,
        sqlite,
        server,
    })
}

/// Thread name of the server's runtime (the clients run on the main runtime).
const SERVER_THREADS: &str = "gf-server";

/// The runtime the benchmarked servers run on: two worker threads, like the clients'.
fn server_runtime() -> &'static tokio::runtime::Runtime {
    static RT: std::sync::OnceLock<tokio::runtime::Runtime> = std::sync::OnceLock::new();
    RT.get_or_init(|| {
        tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .thread_name(SERVER_THREADS)
            .enable_all()
            .build()
            .unwrap()
    })
}

/// One HTTP run: pairs per second, and where the CPU went.
struct Run {
    rate: f64,
    /// CPU µs per pair, whole process (server, clients, SQLite).
    cpu_us: f64,
    /// Of which the server's: its runtime threads and the SQLite connection threads.
    server_us: f64,
    /// Of which in the SQLite connection threads.
    sqlite_us: f64,
    /// Cores busy on average (CPU seconds / wall seconds).
    cores: f64,
    /// Mean operations per write transaction.
    batch: f64,
}

/// The value of a counter in Prometheus text.
fn counter(metrics: &str, name: &str) -> f64 {
    metrics
        .lines()
        .find_map(|l| l.strip_prefix(name)?.trim().parse().ok())
        .unwrap_or(0.0)
}

/// Pairs per second for `clients` concurrent claim → result loops over `jobs` jobs, spread
/// over `points` points.
async fn pairs_per_second(clients: usize, jobs: usize, points: usize) -> Run {
    let s = Arc::new(TestServer::start_on(server_runtime().handle(), |_| {}).await);
    let values: Vec<f64> = (0..points).map(|i| 2.0 + i as f64 * 0.05).collect();
    s.submit(&json!({
        "name": "bench", "scene": granite(), "realizations": jobs / points, "seed": 1,
        "axes": [{"path": "boundaries.interphase.tensile_strength_mpa", "values": values}]
    }))
    .await;
    let metrics = |s: Arc<TestServer>| async move {
        let m = s.http.get(s.url("/metrics")).send().await.unwrap();
        let m = m.text().await.unwrap();
        (
            counter(&m, "grainfrac_write_batches_total"),
            counter(&m, "grainfrac_write_ops_total"),
        )
    };
    let (batches0, ops0) = metrics(s.clone()).await;
    let cpu0 = cpu_seconds();
    let t0 = Instant::now();
    let mut tasks = Vec::new();
    for c in 0..clients {
        let s = s.clone();
        tasks.push(tokio::spawn(async move {
            let name = format!("bench-{c}");
            let mut n = 0usize;
            while let Some(lease) = s.claim(&name).await {
                let (code, _) = s.result(&lease, 100.0).await;
                assert_eq!(code, 200);
                n += 1;
            }
            n
        }));
    }
    let mut done = 0;
    for t in tasks {
        done += t.await.unwrap();
    }
    let secs = t0.elapsed().as_secs_f64();
    let cpu1 = cpu_seconds();
    let (batches1, ops1) = metrics(s.clone()).await;
    assert_eq!(done, jobs / points * points);
    Arc::try_unwrap(s).ok().unwrap().stop().await;
    let n = done as f64;
    let (total, server, sqlite) = match (cpu0, cpu1) {
        (Some(a), Some(b)) => (
            b.total - a.total,
            b.server + b.sqlite - a.server - a.sqlite,
            b.sqlite - a.sqlite,
        ),
        _ => (f64::NAN, f64::NAN, f64::NAN),
    };
    Run {
        rate: n / secs,
        cpu_us: total / n * 1e6,
        server_us: server / n * 1e6,
        sqlite_us: sqlite / n * 1e6,
        cores: total / secs,
        batch: (ops1 - ops0) / (batches1 - batches0).max(1.0),
    }
}

/// Heartbeats per second: `clients` leases, each heartbeated `per_client` times in a loop.
async fn heartbeats_per_second(clients: usize, per_client: usize) -> f64 {
    let s = Arc::new(TestServer::start_on(server_runtime().handle(), |_| {}).await);
    s.submit(&json!({"name": "hb", "scene": granite(), "realizations": clients, "seed": 1}))
        .await;
    let mut leases = Vec::new();
    for c in 0..clients {
        leases.push(s.claim(&format!("hb-{c}")).await.unwrap());
    }
    let t0 = Instant::now();
    let mut tasks = Vec::new();
    for lease in leases {
        let s = s.clone();
        tasks.push(tokio::spawn(async move {
            let job = lease["job"].as_i64().unwrap();
            let body = json!({"lease_token": lease["lease_token"], "progress": 0.5});
            for _ in 0..per_client {
                let r = s.post(&format!("/jobs/{job}/heartbeat"), &body).await;
                assert_eq!(r.status(), 200);
                r.bytes().await.unwrap();
            }
        }));
    }
    for t in tasks {
        t.await.unwrap();
    }
    let rate = (clients * per_client) as f64 / t0.elapsed().as_secs_f64();
    Arc::try_unwrap(s).ok().unwrap().stop().await;
    rate
}

/// Pairs per second calling the queue functions directly (no HTTP), one task, `jobs` jobs.
async fn direct_pairs_per_second(jobs: usize) -> f64 {
    let dir = tempfile::tempdir().unwrap();
    let db = Db::open(&dir.path().join("direct.sqlite"), 1)
        .await
        .unwrap();
    let id = big_sweep_empty(&db, 100, (jobs / 100) as u32).await;
    let cfg = grainfrac_server::queue::QueueConfig::default();
    let t0 = Instant::now();
    let mut n = 0;
    loop {
        let now = grainfrac_server::db::now_ms();
        let token = grainfrac_server::queue::new_token();
        let mut tx = db.begin_write().await.unwrap();
        let lease = grainfrac_server::queue::claim(&mut tx, &cfg, "direct", &token, now)
            .await
            .unwrap();
        tx.commit().await.unwrap();
        let Some(lease) = lease else { break };
        let r = lease.realization;
        let summary = common::summary(1, r, 100.0, 60.0, 0.25);
        let text = serde_json::to_string(&summary).unwrap();
        let mut tx = db.begin_write().await.unwrap();
        let done = grainfrac_server::queue::complete(
            &mut tx, lease.job, &token, &summary, &text, None, now,
        )
        .await
        .unwrap();
        assert!(matches!(done, Ok(grainfrac_server::queue::Completed::Stored(s)) if s == id));
        tx.commit().await.unwrap();
        n += 1;
    }
    let rate = n as f64 / t0.elapsed().as_secs_f64();
    db.close().await;
    rate
}

/// A sweep of `points × realizations` queued jobs; its id.
async fn big_sweep_empty(db: &Db, points: usize, realizations: u32) -> i64 {
    let base = expand::base_scene(&granite()).unwrap();
    let values: Vec<serde_json::Value> =
        (0..points).map(|i| json!(2.0 + i as f64 * 0.01)).collect();
    let axes = vec![grainfrac_api::Axis {
        path: "boundaries.interphase.tensile_strength_mpa".into(),
        values: Some(values),
        min: None,
        max: None,
        samples: None,
        sampling: None,
    }];
    let pts = expand::expand(&base, &axes, 1).unwrap();
    let mut tx = db.begin_write().await.unwrap();
    let id = insert_sweep(
        &mut tx,
        &NewSweep {
            name: "big",
            base_scene: &base,
            axes_json: &serde_json::to_string(&axes).unwrap(),
            points: &pts,
            realizations,
            seed: 1,
            priority: 0,
            max_attempts: 3,
        },
        0,
    )
    .await
    .unwrap();
    tx.commit().await.unwrap();
    id
}

/// The summary JSON of every benchmark result: only its crack states (all four defined, so
/// each point has four `point_state_stats` rows, as a UCS sweep does).
fn bench_summary() -> String {
    let states = grainfrac_core::summary::CrackStates {
        crack_initiation: Some(common::crack_state(70.0, 1)),
        crack_damage: Some(common::crack_state(130.0, 4)),
        peak: Some(common::crack_state(160.0, 9)),
        stop: Some(common::crack_state(60.0, 20)),
    };
    serde_json::json!({ "crack_states": states }).to_string()
}

/// Build a sweep of `points × realizations` results directly in SQL; its id.
async fn big_sweep(db: &Db, points: usize, realizations: u32) -> i64 {
    let id = big_sweep_empty(db, points, realizations).await;
    let mut tx = db.begin_write().await.unwrap();
    // Pseudo-random but plausible scalars, all computed inside SQLite.
    sqlx::query(
        "INSERT INTO results (job_id, sweep_id, point_id, seed, realization, attempt, worker,
             peak_stress_mpa, youngs_modulus_gpa, poisson_ratio, strain_at_peak,
             intraphase_mode_i, intraphase_mode_ii, intraphase_mixed,
             homophase_mode_i, homophase_mode_ii, homophase_mixed,
             interphase_mode_i, interphase_mode_ii, interphase_mixed, cracks_total,
             grains, triangles, cohesive_elements, steps, wall_s, element_steps_per_s,
             energy_balance_error, stopped_because, created_at, summary)
         SELECT id, sweep_id, point_id, 1, realization, 1, 'bench',
             150.0 + (abs(random()) % 100000) / 1000.0, 55.0 + (abs(random()) % 10000) / 1000.0,
             0.2 + (abs(random()) % 1000) / 10000.0, 0.003,
             abs(random()) % 50, abs(random()) % 50, abs(random()) % 50,
             abs(random()) % 50, abs(random()) % 50, abs(random()) % 50,
             abs(random()) % 50, abs(random()) % 50, abs(random()) % 50, 0,
             160, 14000, 20500, 300000, 25.0, 1.7e8, 0.004,
             CASE WHEN random() % 10 = 0 THEN 'max_axial_strain' ELSE 'post_peak_drop' END, 0, ?2
         FROM jobs WHERE sweep_id = ?1",
    )
    .bind(id)
    .bind(bench_summary())
    .execute(&mut *tx)
    .await
    .unwrap();
    sqlx::query("UPDATE jobs SET state = 'succeeded' WHERE sweep_id = ?1")
        .bind(id)
        .execute(&mut *tx)
        .await
        .unwrap();
    // The per-point aggregates the server keeps up to date result by result.
    grainfrac_server::queue::rebuild_point_stats(&mut tx, id)
        .await
        .unwrap();
    tx.commit().await.unwrap();
    sqlx::query("ANALYZE").execute(&db.writer).await.unwrap();
    id
}

#[tokio::main]
async fn main() {
    // `cargo bench` passes `--bench`; nothing else is accepted.
    let runs = 3;
    println!(
        "grainfrac-server queue benchmark ({} CPUs)",
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    );
    println!();
    println!(
        "| clients | jobs per run | claim+result pairs/s (median of {runs}) | CPU µs/pair | of which server | of which SQLite thread | cores busy | ops per commit |"
    );
    println!(
        "|--------:|-------------:|---------------------------------:|------------:|----------------:|-------------:|-----------:|---------------:|"
    );
    let mut at64 = 0.0;
    // GRAINFRAC_BENCH_ONLY_STATS=1 skips the throughput part.
    // GRAINFRAC_BENCH_CLIENTS=64 (a comma-separated list) runs only those rows.
    let only: Option<Vec<usize>> = std::env::var("GRAINFRAC_BENCH_CLIENTS")
        .ok()
        .map(|v| v.split(',').filter_map(|c| c.trim().parse().ok()).collect());
    let http_sizes: Vec<(usize, usize, usize)> =
        if std::env::var_os("GRAINFRAC_BENCH_ONLY_STATS").is_some() {
            vec![]
        } else {
            // (clients, jobs, points): 100 points, then all the jobs on one point (its value
            // lists grow to 10,000 entries).
            [
                (1, 3_000, 100),
                (16, 10_000, 100),
                (64, 20_000, 100),
                (64, 10_000, 1),
            ]
            .into_iter()
            .filter(|(c, _, _)| only.as_ref().is_none_or(|o| o.contains(c)))
            .collect()
        };
    for &(clients, jobs, points) in &http_sizes {
        let mut all = Vec::new();
        for _ in 0..runs {
            all.push(pairs_per_second(clients, jobs, points).await);
        }
        let med = |f: fn(&Run) -> f64| median(all.iter().map(f).collect());
        let m = med(|r| r.rate);
        if clients == 64 && points > 1 {
            at64 = m;
        }
        let clients = if points == 1 {
            format!("{clients}, one point")
        } else {
            clients.to_string()
        };
        println!(
            "| {clients:>7} | {jobs:>12} | {m:>32.0} | {:>11.0} | {:>15.0} | {:>12.0} | {:>10.2} | {:>14.1} |",
            med(|r| r.cpu_us),
            med(|r| r.server_us),
            med(|r| r.sqlite_us),
            med(|r| r.cores),
            med(|r| r.batch),
        );
    }

    let mut hb = 0.0;
    // The heartbeat and direct rows run with the full table only.
    let extras = only.is_none() && !http_sizes.is_empty();
    if extras {
        let mut rates = Vec::new();
        for _ in 0..runs {
            rates.push(heartbeats_per_second(64, 300).await);
        }
        hb = median(rates);
        println!("| heartbeats, 64 clients | 19200 | {hb:>32.0} (heartbeats/s) |");
    }

    let mut direct = Vec::new();
    for _ in 0..if extras { runs } else { 0 } {
        direct.push(direct_pairs_per_second(5_000).await);
    }
    if !direct.is_empty() {
        println!("| direct (no HTTP) | 5000 | {:>32.0} |", median(direct));
    }

    let total: usize = std::env::var("GRAINFRAC_BENCH_RESULTS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1_000_000);
    if total == 0 {
        return;
    }
    let points = 1_000.min(total);
    let realizations = (total / points) as u32;
    let dir = tempfile::tempdir().unwrap();
    let db = Db::open(&dir.path().join("stats.sqlite"), 2).await.unwrap();
    let t0 = Instant::now();
    let id = big_sweep(&db, points, realizations).await;
    let setup = t0.elapsed().as_secs_f64();
    let mut cold = Vec::new();
    for _ in 0..5 {
        let t = Instant::now();
        let s = compute_stats(&db.reader, id).await.unwrap();
        cold.push(t.elapsed().as_secs_f64() * 1000.0);
        assert_eq!(
            s.points.iter().map(|p| p.n).sum::<u64>() as usize,
            points * realizations as usize
        );
    }
    // Where the time goes: reading the per-point rows, and the Weibull fits alone.
    let mut fetch = Vec::new();
    let mut fits = Vec::new();
    let mut states = Vec::new();
    for _ in 0..5 {
        let t = Instant::now();
        let n_states = sqlx::query("SELECT * FROM point_state_stats WHERE sweep_id = ?1")
            .bind(id)
            .fetch_all(&db.reader)
            .await
            .unwrap()
            .len();
        let n_stops = sqlx::query("SELECT * FROM point_stop_reasons WHERE sweep_id = ?1")
            .bind(id)
            .fetch_all(&db.reader)
            .await
            .unwrap()
            .len();
        states.push(t.elapsed().as_secs_f64() * 1000.0);
        assert_eq!(n_states, 4 * points);
        assert!(n_stops >= points);
        let t = Instant::now();
        // (point, peak, E, ν) per chunk.
        type Chunk = (i64, Vec<u8>, Vec<u8>, Vec<u8>);
        let blobs: Vec<Chunk> = sqlx::query_as(
            "SELECT point_id, peak, e, nu FROM point_values WHERE sweep_id = ?1
             ORDER BY point_id, chunk",
        )
        .bind(id)
        .fetch_all(&db.reader)
        .await
        .unwrap();
        fetch.push(t.elapsed().as_secs_f64() * 1000.0);
        // One list per point, from its chunks.
        let mut peaks: Vec<Vec<f64>> = Vec::new();
        let mut last = None;
        for (p, b, _, _) in &blobs {
            if last != Some(*p) {
                peaks.push(Vec::new());
                last = Some(*p);
            }
            let list = peaks.last_mut().unwrap();
            list.extend(
                b.chunks_exact(8)
                    .map(|c| f64::from_le_bytes(c.try_into().unwrap())),
            );
        }
        let t = Instant::now();
        let n_fit = peaks
            .iter()
            .filter_map(|p| grainfrac_server::stats::math::weibull_mle(p))
            .count();
        fits.push(t.elapsed().as_secs_f64() * 1000.0);
        assert_eq!(n_fit, points);
    }
    println!();
    println!("| statistics over one sweep | results | points | median ms (of 5) |");
    println!("|---------------------------|--------:|-------:|-----------------:|");
    println!(
        "| cold (SQL + Rust)         | {:>7} | {points:>6} | {:>16.1} |",
        points * realizations as usize,
        median(cold)
    );
    println!(
        "| of which: reading the point rows |  |  | {:>16.1} |",
        median(fetch)
    );
    println!(
        "| of which: Weibull fits          |  |  | {:>16.1} |",
        median(fits)
    );
    println!(
        "| of which: crack-state and stop-reason rows |  |  | {:>16.1} |",
        median(states)
    );
    println!("(setup: {setup:.1} s to insert the sweep and its results directly)");
    println!(
        "(warm: the server caches a sweep's statistics until its next result; a cache hit is an Arc clone)"
    );

    if extras {
        println!();
        println!(
            "Workers one server sustains at 64 clients: {at64:.0} claim+result pairs/s and {hb:.0} \
             heartbeats/s. Each job costs one claim, one result and a heartbeat every lease/3 = 20 s \
             (the worker's default with the server's 60 s lease; the first comes 20 s into a job), \
             so a job of T seconds sends h = floor(T/20) heartbeats and W workers need W/T pairs/s \
             and W·h/T heartbeats/s: W = T / (1/pairs + h/heartbeats)."
        );
        println!(
            "| seconds per job | heartbeats per job | workers at 100 % of capacity | at 50 % |"
        );
        println!(
            "|----------------:|-------------------:|-----------------------------:|--------:|"
        );
        for t in [10.0f64, 60.0] {
            let h = (t / 20.0).floor();
            let w = t / (1.0 / at64 + h / hb);
            println!("| {t:>15.0} | {h:>18.0} | {w:>28.0} | {:>7.0} |", w / 2.0);
        }
    }
    db.close().await;
}
