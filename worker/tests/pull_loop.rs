//! The pull loop's lease handling against the real server in this process (127.0.0.1:0, a temp
//! SQLite file). The runner here is a stepping stand-in (sleeps per step, honours the cancel
//! flag) so lease timing is under the test's control; the real FDEM core runs in the
//! end-to-end tests of `grainfrac-tests`.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use grainfrac_core::Summary;
use grainfrac_core::summary::{CrackCounts, EnergyBudget};
use grainfrac_server::Config;
use grainfrac_worker::pull::{PullConfig, pull};
use grainfrac_worker::runner::{RunControl, RunFailure, RunOutput, Runner};
use grainfrac_worker::shutdown::Shutdown;
use serde_json::{Value, json};

/// Steps of `step` each; records when it noticed a cancel. Its specimen picture names the
/// realization, padded with a comment of `svg_pad` bytes.
struct Stepper {
    steps: u64,
    step: Duration,
    svg_pad: usize,
    started: AtomicU64,
    noticed_cancel: Mutex<Vec<Instant>>,
}

impl Stepper {
    fn new(steps: u64, step: Duration) -> Arc<Self> {
        Self::with_svg_pad(steps, step, 0)
    }

    fn with_svg_pad(steps: u64, step: Duration, svg_pad: usize) -> Arc<Self> {
        Arc::new(Stepper {
            steps,
            step,
            svg_pad,
            started: AtomicU64::new(0),
            noticed_cancel: Mutex::new(Vec::new()),
        })
    }
}

impl Stepper {
    /// Wait until `n` solves have begun. The server's "running" count is not enough: it moves
    /// when the lease is committed, before the worker has read the claim's answer, and a drain
    /// in that gap hands the job straight back without running it.
    async fn wait_started(&self, n: u64) {
        let t = Instant::now();
        while self.started.load(Ordering::SeqCst) < n {
            assert!(
                t.elapsed() < Duration::from_secs(20),
                "only {} of {n} solves began",
                self.started.load(Ordering::SeqCst)
            );
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
    }
}

impl Runner for Stepper {
    fn run(&self, scene: &Value, control: &RunControl) -> Result<RunOutput, RunFailure> {
        self.started.fetch_add(1, Ordering::SeqCst);
        for i in 0..self.steps {
            if control.is_cancelled() {
                self.noticed_cancel.lock().unwrap().push(Instant::now());
                return Err(RunFailure::Cancelled);
            }
            control.set_progress(i as f64 / self.steps as f64);
            std::thread::sleep(self.step);
        }
        Ok(RunOutput {
            summary: summary_of(scene),
            curve: Some(
                "time_s,axial_strain,lateral_strain,axial_stress_mpa,broken_total\n0,0,0,0,0\n"
                    .into(),
            ),
            specimen_svg: Some(specimen_of(scene, self.svg_pad)),
        })
    }
}

fn specimen_of(scene: &Value, pad: usize) -> String {
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"40\" height=\"20\"><!--{}-->\
         <text x=\"2\" y=\"14\">r{}</text></svg>\n",
        "x".repeat(pad),
        scene["realization"]
    )
}

fn summary_of(scene: &Value) -> Summary {
    Summary {
        version: 1,
        test: "ucs".into(),
        seed: scene["seed"].as_u64().unwrap(),
        realization: scene["realization"].as_u64().unwrap(),
        grains: 1,
        triangles: 1,
        cohesive_elements: 1,
        nodes: 3,
        steps: 1,
        time_step_s: 1e-8,
        added_mass_fraction: 0.0,
        wall_s: 0.01,
        element_steps_per_s: 1.0,
        peak_stress_mpa: 100.0 + scene["realization"].as_f64().unwrap(),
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
        stopped_because: "post_peak_drop".into(),
        scene: scene.clone(),
        core_version: "test".into(),
    }
}

struct Server {
    base: String,
    http: reqwest::Client,
    _dir: tempfile::TempDir,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
}

impl Server {
    async fn start(lease_s: f64) -> Server {
        Self::start_with(lease_s, |_| {}).await
    }

    async fn start_with(lease_s: f64, tweak: impl FnOnce(&mut Config)) -> Server {
        let dir = tempfile::tempdir().unwrap();
        let mut config = Config::with_db(dir.path().join("q.sqlite"));
        tweak(&mut config);
        config.lease_s = lease_s;
        config.reap_interval_s = 0.05;
        config.backoff_s = 0.0;
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let base = format!("http://{}", listener.local_addr().unwrap());
        let (tx, rx) = tokio::sync::oneshot::channel::<()>();
        tokio::spawn(async move {
            grainfrac_server::serve(config, listener, async {
                let _ = rx.await;
            })
            .await
            .unwrap();
        });
        let http = reqwest::Client::new();
        for _ in 0..500 {
            if let Ok(r) = http.get(format!("{base}/healthz")).send().await
                && r.status().is_success()
            {
                return Server {
                    base,
                    http,
                    _dir: dir,
                    stop: Some(tx),
                };
            }
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
        panic!("server did not come up");
    }

    async fn submit(&self, realizations: u32) -> i64 {
        let scene: Value = serde_json::from_str(
            &std::fs::read_to_string(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../scenes/ucs-granite.json"
            ))
            .unwrap(),
        )
        .unwrap();
        let r = self
            .http
            .post(format!("{}/api/v1/sweeps", self.base))
            .json(&json!({"name": "pull-loop", "scene": scene, "realizations": realizations, "seed": 3}))
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 201);
        r.json::<Value>().await.unwrap()["id"].as_i64().unwrap()
    }

    async fn counts(&self, sweep: i64) -> Value {
        let v: Value = self
            .http
            .get(format!("{}/api/v1/sweeps/{sweep}", self.base))
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        v["counts"].clone()
    }

    /// Status and body of `GET /api/v1{path}`.
    async fn get_text(&self, path: &str) -> (u16, String) {
        let r = self
            .http
            .get(format!("{}/api/v1{path}", self.base))
            .send()
            .await
            .unwrap();
        (r.status().as_u16(), r.text().await.unwrap())
    }

    async fn wait_for(&self, sweep: i64, state: &str, n: u64) {
        let t = Instant::now();
        while t.elapsed() < Duration::from_secs(20) {
            if self.counts(sweep).await[state].as_u64() == Some(n) {
                return;
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        panic!(
            "sweep {sweep}: {state} never reached {n}: {}",
            self.counts(sweep).await
        );
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
    }
}

fn config(base: &str, concurrency: usize) -> PullConfig {
    let mut c = PullConfig::new(base);
    c.concurrency = concurrency;
    c.name = "test".into();
    c.poll = Duration::from_millis(50);
    c.empty_wait = Duration::from_millis(300);
    c.backoff_base = Duration::from_millis(20);
    c.backoff_max = Duration::from_millis(200);
    c
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn until_empty_runs_every_job_once_and_exits() {
    let server = Server::start(5.0).await;
    let sweep = server.submit(7).await;
    let runner = Stepper::new(3, Duration::from_millis(5));
    let mut c = config(&server.base, 3);
    c.until_empty = true;
    let report = tokio::time::timeout(
        Duration::from_secs(30),
        pull(c, runner.clone(), Shutdown::new()),
    )
    .await
    .expect("exits on an empty queue")
    .unwrap();
    assert_eq!(report.delivered, 7, "{report:?}");
    assert_eq!(runner.started.load(Ordering::SeqCst), 7);
    let counts = server.counts(sweep).await;
    assert_eq!(counts["succeeded"], 7, "{counts}");
    assert_eq!(counts["running"], 0, "{counts}");
    // Each result went in with its runner's specimen picture.
    let (_, rows) = server.get_text(&format!("/sweeps/{sweep}/results")).await;
    let rows: Value = serde_json::from_str(&rows).unwrap();
    for row in rows.as_array().unwrap() {
        let (code, svg) = server
            .get_text(&format!("/sweeps/{sweep}/jobs/{}/specimen.svg", row["job"]))
            .await;
        assert_eq!(code, 200, "{svg}");
        assert_eq!(
            svg,
            specimen_of(&json!({"realization": row["realization"]}), 0)
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_picture_past_the_body_limit_is_dropped_and_the_result_kept() {
    let server = Server::start_with(5.0, |c| c.max_body_bytes = 64 * 1024).await;
    let sweep = server.submit(2).await;
    let runner = Stepper::with_svg_pad(1, Duration::from_millis(1), 128 * 1024);
    let mut c = config(&server.base, 1);
    c.until_empty = true;
    let report = tokio::time::timeout(Duration::from_secs(30), pull(c, runner, Shutdown::new()))
        .await
        .expect("exits on an empty queue")
        .unwrap();
    assert_eq!(report.delivered, 2, "{report:?}");
    assert_eq!(server.counts(sweep).await["succeeded"], 2);
    let (_, rows) = server.get_text(&format!("/sweeps/{sweep}/results")).await;
    let rows: Value = serde_json::from_str(&rows).unwrap();
    assert_eq!(rows.as_array().unwrap().len(), 2);
    let (code, body) = server
        .get_text(&format!(
            "/sweeps/{sweep}/jobs/{}/specimen.svg",
            rows[0]["job"]
        ))
        .await;
    assert_eq!(code, 404, "{body}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cancelling_the_sweep_stops_every_solve_within_one_heartbeat() {
    let server = Server::start(0.9).await; // heartbeat every 0.3 s
    let sweep = server.submit(2).await;
    let runner = Stepper::new(4000, Duration::from_millis(5)); // 20 s if never cancelled
    let shutdown = Shutdown::new();
    let task = tokio::spawn(pull(
        config(&server.base, 2),
        runner.clone(),
        shutdown.clone(),
    ));
    server.wait_for(sweep, "running", 2).await;
    runner.wait_started(2).await;
    let r = server
        .http
        .post(format!("{}/api/v1/sweeps/{sweep}/cancel", server.base))
        .send()
        .await
        .unwrap();
    assert!(r.status().is_success(), "{}", r.status());
    let cancelled_at = Instant::now();
    let t = Instant::now();
    while runner.noticed_cancel.lock().unwrap().len() < 2 && t.elapsed() < Duration::from_secs(5) {
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let noticed = runner.noticed_cancel.lock().unwrap().clone();
    assert_eq!(noticed.len(), 2, "both solves stop");
    for n in noticed {
        let after = n.duration_since(cancelled_at);
        assert!(
            after < Duration::from_millis(300 + 250),
            "stopped {after:?} after the cancel"
        );
    }
    shutdown.drain(Duration::from_secs(1));
    let report = tokio::time::timeout(Duration::from_secs(10), task)
        .await
        .unwrap()
        .unwrap()
        .unwrap();
    assert_eq!(report.dropped, 2, "{report:?}");
    assert_eq!(report.delivered, 0, "{report:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shutdown_lets_short_jobs_finish_and_hands_long_ones_back_at_once() {
    // A 0.2 s job finishes inside a 10 s grace (the drain ends when it does, so the grace is
    // generous to keep a loaded machine's scheduling out of it); a 20 s job is cancelled at the
    // end of a 0.5 s grace and handed back.
    let server = Server::start(30.0).await;
    let short_sweep = server.submit(1).await;
    let short = Stepper::new(40, Duration::from_millis(5));
    let shutdown = Shutdown::new();
    let task = tokio::spawn(pull(
        config(&server.base, 1),
        short.clone(),
        shutdown.clone(),
    ));
    server.wait_for(short_sweep, "running", 1).await;
    short.wait_started(1).await;
    let t = Instant::now();
    shutdown.drain(Duration::from_secs(10));
    let report = tokio::time::timeout(Duration::from_secs(20), task)
        .await
        .unwrap()
        .unwrap()
        .unwrap();
    assert_eq!(report.delivered, 1, "{report:?}");
    assert!(
        t.elapsed() < Duration::from_secs(8),
        "a drain waits for the job, not for the grace: {:?}",
        t.elapsed()
    );
    assert_eq!(server.counts(short_sweep).await["succeeded"], 1);

    let long_sweep = server.submit(1).await;
    let long = Stepper::new(4000, Duration::from_millis(5));
    let shutdown = Shutdown::new();
    let task = tokio::spawn(pull(
        config(&server.base, 1),
        long.clone(),
        shutdown.clone(),
    ));
    server.wait_for(long_sweep, "running", 1).await;
    long.wait_started(1).await;
    let t = Instant::now();
    shutdown.drain(Duration::from_millis(500));
    let report = tokio::time::timeout(Duration::from_secs(10), task)
        .await
        .unwrap()
        .unwrap()
        .unwrap();
    assert!(
        t.elapsed() < Duration::from_secs(3),
        "stopped in {:?}",
        t.elapsed()
    );
    assert_eq!(report.handed_back, 1, "{report:?}");
    // Handed back (retryable), not left leased until a 30 s lease expires.
    let counts = server.counts(long_sweep).await;
    assert_eq!(counts["queued"], 1, "{counts}");
    assert_eq!(counts["running"], 0, "{counts}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_unreachable_server_is_retried_with_backoff_until_it_appears() {
    // Reserve a port, start the worker against it, then start the server there.
    let probe = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = probe.local_addr().unwrap();
    drop(probe);
    let runner = Stepper::new(2, Duration::from_millis(5));
    let shutdown = Shutdown::new();
    let task = tokio::spawn(pull(
        config(&format!("http://{addr}"), 1),
        runner.clone(),
        shutdown.clone(),
    ));
    tokio::time::sleep(Duration::from_millis(700)).await;
    assert!(!task.is_finished(), "keeps retrying while nobody listens");

    let dir = tempfile::tempdir().unwrap();
    let mut config = Config::with_db(dir.path().join("q.sqlite"));
    config.lease_s = 5.0;
    let listener = tokio::net::TcpListener::bind(addr).await.unwrap();
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    tokio::spawn(async move {
        grainfrac_server::serve(config, listener, async {
            let _ = rx.await;
        })
        .await
        .unwrap();
    });
    let server = Server {
        base: format!("http://{addr}"),
        http: reqwest::Client::new(),
        _dir: dir,
        stop: Some(tx),
    };
    let sweep = server.submit(3).await;
    server.wait_for(sweep, "succeeded", 3).await;
    shutdown.drain(Duration::from_secs(1));
    let report = tokio::time::timeout(Duration::from_secs(20), task)
        .await
        .unwrap()
        .unwrap()
        .unwrap();
    assert_eq!(report.delivered, 3, "{report:?}");
    assert_eq!(server.counts(sweep).await["succeeded"], 3);
}

#[tokio::test]
async fn unusable_server_urls_and_zero_slots_are_refused_up_front() {
    let runner = Stepper::new(1, Duration::from_millis(1));
    for (url, slots, needle) in [
        ("https://127.0.0.1:1", 1, "plain HTTP only"),
        ("127.0.0.1:8080", 1, "give an http:// URL"),
        ("http://127.0.0.1:1", 0, "at least 1"),
    ] {
        let r = pull(config(url, slots), runner.clone(), Shutdown::new()).await;
        match r {
            Err(e) => assert!(e.to_string().contains(needle), "{url}: {e}"),
            Ok(r) => panic!("{url}: accepted ({r:?})"),
        }
    }
}

/// Lease a job by hand as `worker` and never heartbeat it: a holder that died.
async fn claim_and_die(server: &Server, worker: &str) -> i64 {
    let r = server
        .http
        .post(format!("{}/api/v1/jobs/claim", server.base))
        .json(&json!({ "worker": worker }))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    r.json::<Value>().await.unwrap()["job"].as_i64().unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn until_empty_waits_for_a_lease_held_elsewhere_and_runs_it_once_it_expires() {
    // A 1.5 s lease held by a dead worker; the queue looks empty long before it expires.
    let server = Server::start(1.5).await;
    let sweep = server.submit(1).await;
    claim_and_die(&server, "dead").await;
    let runner = Stepper::new(3, Duration::from_millis(5));
    let mut c = config(&server.base, 1);
    c.until_empty = true;
    let t = Instant::now();
    let report = tokio::time::timeout(
        Duration::from_secs(30),
        pull(c, runner.clone(), Shutdown::new()),
    )
    .await
    .expect("exits once the requeued job is done")
    .unwrap();
    assert!(
        t.elapsed() >= Duration::from_millis(1000),
        "stayed past --empty-wait-s until the lease expired: {:?}",
        t.elapsed()
    );
    assert_eq!(report.delivered, 1, "{report:?}");
    let counts = server.counts(sweep).await;
    assert_eq!(counts["succeeded"], 1, "{counts}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn until_empty_gives_up_after_max_idle_while_a_lease_is_held_elsewhere() {
    // The dead holder's lease (60 s) outlives the idle limit (0.6 s).
    let server = Server::start(60.0).await;
    let sweep = server.submit(1).await;
    claim_and_die(&server, "dead").await;
    let runner = Stepper::new(3, Duration::from_millis(5));
    let mut c = config(&server.base, 2);
    c.until_empty = true;
    c.max_idle = Duration::from_millis(600);
    let t = Instant::now();
    let report = tokio::time::timeout(
        Duration::from_secs(20),
        pull(c, runner.clone(), Shutdown::new()),
    )
    .await
    .expect("the idle limit ends the wait")
    .unwrap();
    assert!(
        t.elapsed() >= Duration::from_millis(600),
        "{:?}",
        t.elapsed()
    );
    assert_eq!(report, Default::default());
    assert_eq!(runner.started.load(Ordering::SeqCst), 0);
    assert_eq!(server.counts(sweep).await["running"], 1);
}
