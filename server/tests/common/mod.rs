//! Shared helpers of the server's integration tests: a real server on 127.0.0.1:0 over a
//! temporary SQLite file, an HTTP client, and summaries built in the test (no solver needed).

#![allow(dead_code)]

use grainfrac_core::summary::{CrackCounts, EnergyBudget, ModeCounts, Summary};
use grainfrac_server::Config;
use serde_json::{Value, json};

/// A running server and what it needs to stay alive.
pub struct TestServer {
    /// `http://127.0.0.1:PORT`.
    pub base: String,
    /// HTTP client.
    pub http: reqwest::Client,
    /// Keeps the database directory alive.
    pub dir: tempfile::TempDir,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    task: Option<tokio::task::JoinHandle<()>>,
}

impl TestServer {
    /// Start with the defaults, changed by `tweak`.
    pub async fn start(tweak: impl FnOnce(&mut Config)) -> TestServer {
        TestServer::start_on(&tokio::runtime::Handle::current(), tweak).await
    }

    /// Start with the defaults, changed by `tweak`, the server running on `rt` (the benchmark
    /// gives the server its own runtime so that its CPU time can be told from the clients').
    pub async fn start_on(
        rt: &tokio::runtime::Handle,
        tweak: impl FnOnce(&mut Config),
    ) -> TestServer {
        let dir = tempfile::tempdir().unwrap();
        let mut config = Config::with_db(dir.path().join("test.sqlite"));
        config.reap_interval_s = 0.05;
        tweak(&mut config);
        let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        listener.set_nonblocking(true).unwrap();
        let base = format!("http://{}", listener.local_addr().unwrap());
        let (tx, rx) = tokio::sync::oneshot::channel::<()>();
        let task = rt.spawn(async move {
            let listener = tokio::net::TcpListener::from_std(listener).unwrap();
            grainfrac_server::serve(config, listener, async {
                let _ = rx.await;
            })
            .await
            .unwrap();
        });
        let http = reqwest::Client::builder()
            .pool_max_idle_per_host(256)
            .build()
            .unwrap();
        let s = TestServer {
            base,
            http,
            dir,
            stop: Some(tx),
            task: Some(task),
        };
        // Wait until it answers.
        for _ in 0..200 {
            if let Ok(r) = s.http.get(s.url("/healthz")).send().await
                && r.status().is_success()
            {
                return s;
            }
            tokio::time::sleep(std::time::Duration::from_millis(10)).await;
        }
        panic!("server did not come up");
    }

    /// Absolute URL of `path`.
    pub fn url(&self, path: &str) -> String {
        format!("{}{}", self.base, path)
    }

    /// POST JSON to `/api/v1{path}`.
    pub async fn post(&self, path: &str, body: &Value) -> reqwest::Response {
        self.http
            .post(self.url(&format!("/api/v1{path}")))
            .json(body)
            .send()
            .await
            .unwrap()
    }

    /// GET `/api/v1{path}`.
    pub async fn get(&self, path: &str) -> reqwest::Response {
        self.http
            .get(self.url(&format!("/api/v1{path}")))
            .send()
            .await
            .unwrap()
    }

    /// GET `/api/v1{path}` as JSON, asserting 200.
    pub async fn get_json(&self, path: &str) -> Value {
        let r = self.get(path).await;
        assert_eq!(r.status(), 200, "GET {path}");
        r.json().await.unwrap()
    }

    /// Submit a sweep, asserting 201.
    pub async fn submit(&self, body: &Value) -> Value {
        let r = self.post("/sweeps", body).await;
        let status = r.status();
        let v: Value = r.json().await.unwrap();
        assert_eq!(status, 201, "{v}");
        v
    }

    /// Claim a job; `None` on 204.
    pub async fn claim(&self, worker: &str) -> Option<Value> {
        let r = self.post("/jobs/claim", &json!({ "worker": worker })).await;
        match r.status().as_u16() {
            200 => Some(r.json().await.unwrap()),
            204 => None,
            s => panic!("claim: {s} {}", r.text().await.unwrap()),
        }
    }

    /// Post the result of a lease, returning the status and body.
    pub async fn result(&self, lease: &Value, peak: f64) -> (u16, Value) {
        let summary = summary_for(lease, peak);
        let job = lease["job"].as_i64().unwrap();
        let r = self
            .post(
                &format!("/jobs/{job}/result"),
                &json!({"lease_token": lease["lease_token"], "summary": summary,
                        "curve": "time_s,axial_strain,lateral_strain,axial_stress_mpa,broken_total\n0,0,0,0,0\n1e-3,0.001,-0.0002,60.5,3\n"}),
            )
            .await;
        let status = r.status().as_u16();
        (status, r.json().await.unwrap_or(Value::Null))
    }

    /// Report a failure of a lease, returning the status and body.
    pub async fn fail(&self, lease: &Value, message: &str, retryable: bool) -> (u16, Value) {
        let job = lease["job"].as_i64().unwrap();
        let r = self
            .post(
                &format!("/jobs/{job}/fail"),
                &json!({"lease_token": lease["lease_token"], "message": message, "retryable": retryable}),
            )
            .await;
        let status = r.status().as_u16();
        (status, r.json().await.unwrap_or(Value::Null))
    }

    /// Job counts of a sweep.
    pub async fn counts(&self, sweep: i64) -> Value {
        self.get_json(&format!("/sweeps/{sweep}")).await["counts"].clone()
    }

    /// Stop the server gracefully and wait for it.
    pub async fn stop(mut self) {
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
        if let Some(t) = self.task.take() {
            t.await.unwrap();
        }
    }
}

/// The example granite UCS scene.
pub fn granite() -> Value {
    serde_json::from_str(include_str!("../../../scenes/ucs-granite.json")).unwrap()
}

/// A sweep over the interphase tensile strength.
pub fn sweep_body(values: &[f64], realizations: u32) -> Value {
    json!({
        "name": "interphase strength",
        "scene": granite(),
        "axes": [{"path": "boundaries.interphase.tensile_strength_mpa", "values": values}],
        "realizations": realizations,
        "seed": 7
    })
}

/// A plausible summary with the given scalars.
pub fn summary(seed: u64, realization: u64, peak: f64, e_gpa: f64, nu: f64) -> Summary {
    let cracks = CrackCounts {
        intraphase: ModeCounts {
            mode_i: 1,
            mode_ii: 2,
            mixed: 3,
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
    Summary {
        version: 1,
        test: "ucs".into(),
        seed,
        realization,
        grains: 160,
        triangles: 14_000,
        cohesive_elements: 20_500,
        nodes: 42_000,
        steps: 300_000,
        time_step_s: 1.1e-8,
        added_mass_fraction: 0.0,
        wall_s: 25.0,
        element_steps_per_s: 1.7e8,
        peak_stress_mpa: peak,
        strain_at_peak: 0.0032,
        youngs_modulus_gpa: Some(e_gpa),
        poisson_ratio: Some(nu),
        crack_initiation_mpa: Some(0.45 * peak),
        crack_initiation_lsr_mpa: None,
        crack_initiation_count_mpa: None,
        crack_damage_mpa: None,
        cracks,
        cracks_ygeo: CrackCounts::default(),
        mode_mixity_deciles: None,
        crack_states: Default::default(),
        energy: EnergyBudget {
            balance_error: 0.004,
            ..EnergyBudget::default()
        },
        max_balance_error: 0.004,
        max_kinetic_ratio_before_peak: 0.0,
        stopped_because: "post_peak_drop".into(),
        scene: json!({}),
        core_version: "0.1.0".into(),
    }
}

/// A summary matching a lease's scene (seed and realization).
pub fn summary_for(lease: &Value, peak: f64) -> Summary {
    let scene = &lease["scene"];
    summary(
        scene["seed"].as_u64().unwrap(),
        scene["realization"].as_u64().unwrap(),
        peak,
        60.0 + peak / 100.0,
        0.25,
    )
}

/// A crack state at `stress` MPa whose counts all differ and grow with `k`: joints by kind and
/// mode (intraphase k+1, k+2, k+3; homophase 2k+1, …; interphase 3k, …) and Kranz cracks
/// (grain boundary k+2, intragranular 1, intergranular k, transgranular 3).
pub fn crack_state(stress: f64, k: u64) -> grainfrac_core::summary::CrackState {
    use grainfrac_core::summary::{CrackState, KranzCount, KranzCounts};
    let kc = |cracks: u64| KranzCount {
        cracks,
        length_mm: cracks as f64 * 0.5,
    };
    CrackState {
        time_s: 1e-3 * stress,
        axial_strain: 1e-5 * stress,
        stress_mpa: stress,
        joints: CrackCounts {
            intraphase: ModeCounts {
                mode_i: k + 1,
                mode_ii: k + 2,
                mixed: k + 3,
            },
            homophase: ModeCounts {
                mode_i: 2 * k + 1,
                mode_ii: 2 * k + 2,
                mixed: 0,
            },
            interphase: ModeCounts {
                mode_i: 3 * k,
                mode_ii: 1,
                mixed: 2,
            },
            total: 0,
        }
        .with_total(),
        kranz: KranzCounts {
            grain_boundary: kc(k + 2),
            intragranular: kc(1),
            intergranular: kc(k),
            transgranular: kc(3),
        },
    }
}

/// Fractions of a crack state as the server computes them per realization: joints by kind
/// (intraphase, homophase, interphase), by mode (I, II, mixed), cracks by Kranz type
/// (grain boundary, intragranular, intergranular, transgranular).
pub fn state_fractions(s: &grainfrac_core::summary::CrackState) -> ([f64; 3], [f64; 3], [f64; 4]) {
    let j = s.joints.with_total();
    let t = j.total as f64;
    let kinds = [j.intraphase, j.homophase, j.interphase];
    let kc = s.kranz.total() as f64;
    (
        kinds.map(|m| m.total() as f64 / t),
        [
            kinds.iter().map(|m| m.mode_i).sum::<u64>() as f64 / t,
            kinds.iter().map(|m| m.mode_ii).sum::<u64>() as f64 / t,
            kinds.iter().map(|m| m.mixed).sum::<u64>() as f64 / t,
        ],
        s.kranz.all().map(|c| c.cracks as f64 / kc),
    )
}
