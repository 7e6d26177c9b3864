//! The embedded default: `grainfrac-server --local-workers N` also runs N workers in this
//! process (the pull loop of `grainfrac-worker`, over loopback HTTP like any other worker, with
//! the real FDEM core), so one command on a laptop is a complete installation.
//!
//! With `--submit SWEEP.json` the server submits that sweep once it listens (a sweep request
//! whose `scene` may be a file name relative to the sweep file); with `--exit-when-done` it
//! waits until the submitted sweep has no queued or running job, writes its results CSV next to
//! the database, prints its statistics table and where the results are, and shuts down (exit
//! code 1 when a job failed). stdout holds only the table and the results lines; progress and
//! logs go to stderr. The sweep is posted with an `Idempotency-Key` derived from the request
//! ([`submit_key`]), so running the same command again on the same database watches the sweep
//! it already queued instead of queueing it twice. On shutdown the
//! local workers drain first: running realizations get a short grace, then are handed back,
//! and only then does the HTTP server stop.

use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use grainfrac_api::{SweepCreated, SweepStatus};
use grainfrac_worker::pull::{PullConfig, PullError, PullReport, available_cores, pull};
use grainfrac_worker::runner::CoreRunner;
use grainfrac_worker::shutdown::Shutdown;
use serde_json::Value;

use crate::{Config, canonical};

/// Grace of running local realizations when the server is stopped.
const LOCAL_GRACE: Duration = Duration::from_secs(10);

static DEMO_FAILED: AtomicBool = AtomicBool::new(false);

/// Whether the `--submit … --exit-when-done` sweep ended with failed jobs (or could not be
/// submitted); `main` turns this into exit code 1.
pub fn demo_failed() -> bool {
    DEMO_FAILED.load(Ordering::SeqCst)
}

/// What the server runs besides the API: local workers and the submitted sweep.
pub struct Embedded {
    workers: Option<(
        Shutdown,
        tokio::task::JoinHandle<Result<PullReport, PullError>>,
    )>,
    demo: Option<tokio::task::JoinHandle<()>>,
}

/// The URL the embedded parts use to reach this server (loopback when it listens on any).
pub fn self_url(addr: SocketAddr) -> String {
    let ip = if addr.ip().is_unspecified() {
        IpAddr::V4(Ipv4Addr::LOCALHOST)
    } else {
        addr.ip()
    };
    format!("http://{}", SocketAddr::new(ip, addr.port()))
}

/// Start the local workers and the `--submit` task, as `config` asks (nothing when it asks
/// for neither). Needs the tokio runtime the server runs on.
pub fn start(config: &Config, addr: SocketAddr) -> Embedded {
    let url = self_url(addr);
    let workers = (config.local_workers > 0).then(|| {
        let n = config.local_workers as usize;
        let mut c = PullConfig::new(url.clone());
        c.token = config.worker_token().map(str::to_string);
        c.concurrency = n;
        c.threads_per_job = (available_cores() / n).max(1);
        c.name = format!("local-{}", std::process::id());
        c.poll = Duration::from_millis(500);
        c.grace = LOCAL_GRACE;
        tracing::info!(
            workers = n,
            threads_per_job = c.threads_per_job,
            "starting local workers"
        );
        let shutdown = Shutdown::new();
        let task = tokio::spawn(pull(c, Arc::new(CoreRunner), shutdown.clone()));
        (shutdown, task)
    });
    let demo = config.submit.clone().map(|file| {
        let token = config.submitter_token().map(str::to_string);
        let exit = config.exit_when_done;
        let default_listen = SocketAddr::from((Ipv4Addr::LOCALHOST, 8080));
        let place = ResultsPlace {
            db: std::path::absolute(&config.db).unwrap_or_else(|_| config.db.clone()),
            listen: (addr != default_listen).then_some(addr),
        };
        tokio::spawn(async move {
            if let Err(e) = submit_and_watch(&url, token, &file, exit, place).await {
                eprintln!("grainfrac-server: --submit {}: {e}", file.display());
                DEMO_FAILED.store(true, Ordering::SeqCst);
            }
        })
    });
    if config.exit_when_done && demo.is_none() {
        tracing::warn!("--exit-when-done has no effect without --submit");
    }
    Embedded {
        workers,
        demo: if config.exit_when_done { demo } else { None },
    }
}

impl Embedded {
    /// Wait for `shutdown` (or, with `--exit-when-done`, for the submitted sweep to finish),
    /// then drain the local workers. The HTTP server must still be up while this runs.
    pub async fn run_until(mut self, shutdown: impl std::future::Future<Output = ()>) {
        match self.demo.take() {
            Some(demo) => {
                tokio::select! {
                    _ = shutdown => {}
                    _ = demo => {}
                }
            }
            None => shutdown.await,
        }
        if let Some((stop, task)) = self.workers.take() {
            stop.drain(LOCAL_GRACE);
            match task.await {
                Ok(Ok(r)) => tracing::info!(
                    delivered = r.delivered,
                    handed_back = r.handed_back,
                    "local workers stopped"
                ),
                Ok(Err(e)) => tracing::error!(error = %e, "local workers failed"),
                Err(e) => tracing::error!(error = %e, "local workers panicked"),
            }
        }
    }
}

/// Read a sweep file; a string `scene` is a scene file relative to the sweep file.
pub fn read_sweep_file(path: &Path) -> Result<Value, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read: {e}"))?;
    let mut v: Value = serde_json::from_str(&text).map_err(|e| format!("not JSON: {e}"))?;
    if let Some(name) = v.get("scene").and_then(Value::as_str) {
        let scene_path: PathBuf = path.parent().unwrap_or(Path::new(".")).join(name);
        let scene_text = std::fs::read_to_string(&scene_path)
            .map_err(|e| format!("scene {}: {e}", scene_path.display()))?;
        v["scene"] = serde_json::from_str(&scene_text)
            .map_err(|e| format!("scene {}: not JSON: {e}", scene_path.display()))?;
    }
    Ok(v)
}

/// The `Idempotency-Key` that `--submit` sends for a sweep request: a SHA-256 of its canonical
/// JSON (object keys sorted, no whitespace; after the scene file has been inlined), so the
/// same file with the same contents, and the scene file it names, is the same sweep.
pub fn submit_key(body: &Value) -> String {
    format!(
        "submit-sha256-{}",
        canonical::sha256_hex(&canonical::json(body))
    )
}

/// Where `--exit-when-done` leaves its results, for the lines it prints at the end.
#[derive(Debug, Clone)]
pub struct ResultsPlace {
    /// The database file (absolute where it can be made so).
    pub db: PathBuf,
    /// The address to give `--listen` when re-opening (`None`: the default).
    pub listen: Option<SocketAddr>,
}

impl ResultsPlace {
    /// The CSV export of sweep `id`, written next to the database.
    pub fn csv_path(&self, id: i64) -> PathBuf {
        let dir = self
            .db
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        dir.join(format!("sweep-{id}-results.csv"))
    }
}

async fn submit_and_watch(
    url: &str,
    token: Option<String>,
    file: &Path,
    wait: bool,
    place: ResultsPlace,
) -> Result<(), String> {
    let body = read_sweep_file(file)?;
    let key = submit_key(&body);
    let http = reqwest::Client::builder()
        .timeout(Duration::from_secs(30))
        .build()
        .map_err(|e| e.to_string())?;
    let with_auth = |r: reqwest::RequestBuilder| match &token {
        Some(t) => r.bearer_auth(t),
        None => r,
    };
    let resp = with_auth(
        http.post(format!("{url}/api/v1/sweeps"))
            .header("Idempotency-Key", &key)
            .json(&body),
    )
    .send()
    .await
    .map_err(|e| e.to_string())?;
    let status = resp.status();
    if status != reqwest::StatusCode::CREATED && status != reqwest::StatusCode::OK {
        return Err(format!(
            "submission refused ({status}): {}",
            resp.text().await.unwrap_or_default()
        ));
    }
    let created: SweepCreated = resp.json().await.map_err(|e| e.to_string())?;
    // Everything but the table and where the results are goes to stderr, so that stdout can be
    // piped.
    if status == reqwest::StatusCode::CREATED {
        eprintln!(
            "submitted sweep {} ({} points, {} jobs)",
            created.id, created.points, created.jobs
        );
    } else {
        eprintln!(
            "sweep {} ({} points, {} jobs) was already submitted from this file: nothing new \
             queued, watching it",
            created.id, created.points, created.jobs
        );
    }
    if !wait {
        eprintln!("dashboard: {url}/sweeps/{}", created.id);
        return Ok(());
    }
    let t0 = Instant::now();
    let mut last_done = u64::MAX;
    let status = loop {
        let s: SweepStatus =
            match with_auth(http.get(format!("{url}/api/v1/sweeps/{}", created.id)))
                .send()
                .await
            {
                Ok(r) => r.json().await.map_err(|e| e.to_string())?,
                Err(e) => return Err(e.to_string()),
            };
        let c = s.counts;
        let done = c.succeeded + c.failed + c.cancelled;
        if done != last_done {
            last_done = done;
            eprintln!(
                "[{:6.1} s] {done}/{} done ({} running, {} failed)",
                t0.elapsed().as_secs_f64(),
                s.jobs,
                c.running,
                c.failed
            );
        }
        if c.queued + c.running == 0 {
            break s;
        }
        tokio::time::sleep(Duration::from_millis(500)).await;
    };
    let wall = t0.elapsed().as_secs_f64();
    let get_text = |path: String| {
        let req = with_auth(http.get(format!("{url}/api/v1/sweeps/{}{path}", created.id)));
        async move {
            let r = req.send().await.map_err(|e| e.to_string())?;
            if !r.status().is_success() {
                return Err(format!("GET {path}: {}", r.status()));
            }
            r.text().await.map_err(|e| e.to_string())
        }
    };
    let stats: Value = serde_json::from_str(&get_text("/stats".into()).await?)
        .map_err(|e| format!("statistics: {e}"))?;
    eprintln!(
        "sweep {}: {} succeeded, {} failed, {} cancelled; watched for {wall:.1} s",
        created.id, status.counts.succeeded, status.counts.failed, status.counts.cancelled,
    );
    // The table first: it is still printed when the CSV cannot be written.
    print!("{}", stats_table(&stats));
    // The export, byte for byte as the server answers it.
    let csv = get_text("/results?format=csv".into()).await?;
    let csv_path = place.csv_path(created.id);
    std::fs::write(&csv_path, &csv)
        .map_err(|e| format!("cannot write the results CSV {}: {e}", csv_path.display()))?;
    let rows = csv.lines().count().saturating_sub(1);
    print!("{}", results_lines(&place, created.id, &csv_path, rows));
    if status.counts.failed > 0 {
        DEMO_FAILED.store(true, Ordering::SeqCst);
    }
    Ok(())
}

/// The lines after the table: where the database and the CSV are, and how to read them again
/// once this server has shut down.
pub fn results_lines(place: &ResultsPlace, id: i64, csv: &Path, rows: usize) -> String {
    let db = place.db.display();
    let listen = place
        .listen
        .map(|a| format!(" --listen {a}"))
        .unwrap_or_default();
    let base = self_url(
        place
            .listen
            .unwrap_or(SocketAddr::from(([127, 0, 0, 1], 8080))),
    );
    format!(
        "\nresults of sweep {id}:\n\
         \x20 database: {db}\n\
         \x20 csv:      {} ({rows} rows, one per realization)\n\
         \x20 re-open:  grainfrac-server --db {db}{listen}\n\
         \x20           then {base}/api/v1/sweeps/{id}/results?format=csv\n\
         \x20           and  {base}/api/v1/sweeps/{id}/stats\n",
        csv.display()
    )
}

/// The statistics of a sweep as a plain-text table: one row per point. Every CI and Weibull
/// modulus stands in the row of its n; one from fewer values than the server calls meaningful
/// (`ci95_meaningful`, `weibull.meaningful`: n < 5 and n < 10) is marked with `*`, and a
/// footnote under the table says so.
pub fn stats_table(stats: &Value) -> String {
    let f = |v: &Value, d: usize| match v.as_f64() {
        Some(x) => format!("{x:.d$}"),
        None => "-".into(),
    };
    let min_ci = stats["min_n"]["ci95"]
        .as_u64()
        .unwrap_or(crate::stats::MIN_N_CI95);
    let min_weibull = stats["min_n"]["weibull"]
        .as_u64()
        .unwrap_or(crate::stats::MIN_N_WEIBULL);
    let mut marked = false;
    let mut mark = |shown: bool, meaningful: &Value| {
        if shown && meaningful.as_bool() != Some(true) {
            marked = true;
            "*"
        } else {
            " "
        }
    };
    let mut out = String::new();
    out.push_str(&format!(
        "{:<40} {:>3} {:>9} {:>7} {:>20} {:>8} {:>6} {:>8} {:>8}\n",
        "point", "n", "UCS MPa", "sd", "95% CI ", "E GPa", "nu", "Weib m ", "cracks"
    ));
    for p in stats["points"].as_array().into_iter().flatten() {
        let params = match p["params"].as_object() {
            Some(m) if !m.is_empty() => m
                .iter()
                .map(|(k, v)| {
                    // The last two path segments: `interphase.tensile_strength_mpa=6`.
                    let short: Vec<&str> = k.rsplitn(3, '.').take(2).collect();
                    format!(
                        "{}={v}",
                        short.into_iter().rev().collect::<Vec<_>>().join(".")
                    )
                })
                .collect::<Vec<_>>()
                .join(" "),
            _ => format!("point {}", p["point"]),
        };
        let ps = &p["peak_stress_mpa"];
        let ci = match ps["ci95"].as_array() {
            Some(a) if a.len() == 2 => format!(
                "[{}, {}]{}",
                f(&a[0], 1),
                f(&a[1], 1),
                mark(true, &ps["ci95_meaningful"])
            ),
            _ => "- ".into(),
        };
        let w = &p["weibull"];
        let weibull = format!(
            "{}{}",
            f(&w["modulus"], 1),
            mark(w["modulus"].is_number(), &w["meaningful"])
        );
        out.push_str(&format!(
            "{:<40} {:>3} {:>9} {:>7} {:>20} {:>8} {:>6} {:>8} {:>8}\n",
            params,
            p["n"].to_string(),
            f(&ps["mean"], 1),
            f(&ps["sd"], 1),
            ci,
            f(&p["youngs_modulus_gpa"]["mean"], 1),
            f(&p["poisson_ratio"]["mean"], 3),
            weibull,
            f(&p["cracks_per_realization"], 1),
        ));
    }
    if marked {
        out.push_str(&format!(
            "* not meaningful: 95% CI from n < {min_ci}, Weibull m from n < {min_weibull} \
             realizations\n"
        ));
    }
    out
}
