//! The harness of the end-to-end tests in `tests/tests/`: real `grainfrac-server` and
//! `grainfrac-worker` processes over loopback, each killed when its handle drops.
//!
//! The binaries are the real ones of the workspace. [`bin`] runs `cargo build --bins` for the
//! two packages once per test process (a no-op when they are up to date, so a stale binary is
//! never tested), into the target directory this test executable lives in.

use std::io::{BufRead, BufReader};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use serde_json::Value;

mod needs;
pub use needs::{needs, require_all};

/// The repository root.
pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// `scenes/NAME` as JSON.
pub fn scene(name: &str) -> Value {
    let p = repo().join("scenes").join(name);
    serde_json::from_str(
        &std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display())),
    )
    .unwrap()
}

/// A sweep file of `scenes/` with its `scene` (a file name next to it) inlined.
pub fn sweep(name: &str) -> Value {
    let mut s = scene(name);
    if let Some(f) = s["scene"].as_str() {
        s["scene"] = scene(f);
    }
    s
}

/// The path of a workspace binary, built (once per process) if needed.
pub fn bin(name: &str) -> PathBuf {
    static BUILT: OnceLock<PathBuf> = OnceLock::new();
    let dir = BUILT.get_or_init(|| {
        // target/<profile>/deps/<test-exe> → target/<profile>
        let exe = std::env::current_exe().expect("test executable path");
        let profile_dir = exe
            .parent()
            .and_then(Path::parent)
            .expect("target/<profile>/deps")
            .to_path_buf();
        let target_dir = profile_dir.parent().expect("target dir").to_path_buf();
        let profile = profile_dir
            .file_name()
            .unwrap()
            .to_string_lossy()
            .to_string();
        let mut cmd = Command::new(env!("CARGO"));
        cmd.current_dir(repo())
            .args([
                "build",
                "--bins",
                "-p",
                "grainfrac-server",
                "-p",
                "grainfrac-worker",
            ])
            .arg("--target-dir")
            .arg(&target_dir);
        if profile == "release" {
            cmd.arg("--release");
        }
        let status = cmd.status().expect("run cargo build");
        assert!(status.success(), "cargo build of the binaries failed");
        profile_dir
    });
    let p = dir.join(name);
    assert!(p.exists(), "{} missing after cargo build", p.display());
    p
}

/// A free loopback port (bound, then released).
pub fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A child process killed (SIGKILL) and reaped on drop, its stderr in `log`.
pub struct Proc {
    /// What it is, for messages.
    pub name: String,
    /// The process.
    pub child: Child,
    /// stdout + stderr of the process.
    pub log: PathBuf,
}

impl Proc {
    /// Spawn `program args` with stdout and stderr appended to `log`.
    pub fn spawn(
        name: &str,
        program: &Path,
        args: &[String],
        envs: &[(&str, &str)],
        log: &Path,
    ) -> Proc {
        let out = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(log)
            .unwrap();
        let err = out.try_clone().unwrap();
        let mut cmd = Command::new(program);
        cmd.args(args)
            .stdin(Stdio::null())
            .stdout(out)
            .stderr(err)
            .env("RUST_LOG", "info,sqlx=warn,tower_http=warn");
        for (k, v) in envs {
            cmd.env(k, v);
        }
        let child = cmd
            .spawn()
            .unwrap_or_else(|e| panic!("spawn {}: {e}", program.display()));
        Proc {
            name: name.into(),
            child,
            log: log.to_path_buf(),
        }
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Send `signal` (`TERM`, `INT`, ...) with the shell's built-in kill (no procps needed).
    pub fn signal(&self, signal: &str) {
        let s = Command::new("sh")
            .arg("-c")
            .arg(format!("kill -s {signal} {}", self.pid()))
            .status()
            .unwrap();
        assert!(s.success(), "kill -{signal} {}", self.pid());
    }

    /// SIGKILL and reap.
    pub fn kill9(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// Wait up to `limit` for the exit; the exit code (`None`: killed by a signal).
    pub fn wait_exit(&mut self, limit: Duration) -> Option<i32> {
        let t = Instant::now();
        loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                return s.code();
            }
            if t.elapsed() > limit {
                panic!(
                    "{} did not exit within {limit:?}; log:\n{}",
                    self.name,
                    self.log_text()
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Whether it is still running.
    pub fn running(&mut self) -> bool {
        self.child.try_wait().unwrap().is_none()
    }

    /// The log so far.
    pub fn log_text(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    /// Lines of the log containing `needle`.
    pub fn log_lines(&self, needle: &str) -> Vec<String> {
        let Ok(f) = std::fs::File::open(&self.log) else {
            return Vec::new();
        };
        BufReader::new(f)
            .lines()
            .map_while(Result::ok)
            .filter(|l| l.contains(needle))
            .collect()
    }

    /// Wait up to `limit` until the log holds `n` lines containing `needle`.
    pub fn wait_log(&self, needle: &str, n: usize, limit: Duration) -> Vec<String> {
        let t = Instant::now();
        loop {
            let l = self.log_lines(needle);
            if l.len() >= n {
                return l;
            }
            if t.elapsed() > limit {
                panic!(
                    "{}: {n} × {needle:?} not logged within {limit:?}; log:\n{}",
                    self.name,
                    self.log_text()
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        self.kill9();
    }
}

/// A server process on a fixed port over a database file.
pub struct Server {
    /// The process.
    pub proc: Proc,
    /// `http://127.0.0.1:PORT`.
    pub url: String,
    /// Its port (to restart on the same one).
    pub port: u16,
    /// The database file.
    pub db: PathBuf,
    /// Flags beyond `--db` and `--listen`.
    pub extra: Vec<String>,
}

impl Server {
    /// Start on a free port over `dir/queue.sqlite` with `extra` flags; waits for /healthz.
    pub async fn start(dir: &Path, extra: &[&str]) -> Server {
        Self::start_on(
            dir.join("queue.sqlite"),
            free_port(),
            extra.iter().map(|s| s.to_string()).collect(),
        )
        .await
    }

    /// Start on `port` over `db`.
    pub async fn start_on(db: PathBuf, port: u16, extra: Vec<String>) -> Server {
        let mut args = vec![
            "--db".to_string(),
            db.display().to_string(),
            "--listen".into(),
            format!("127.0.0.1:{port}"),
        ];
        args.extend(extra.iter().cloned());
        let log = db.with_extension(format!("server-{port}.log"));
        let proc = Proc::spawn("server", &bin("grainfrac-server"), &args, &[], &log);
        let s = Server {
            proc,
            url: format!("http://127.0.0.1:{port}"),
            port,
            db,
            extra,
        };
        let http = reqwest::Client::new();
        let t = Instant::now();
        while t.elapsed() < Duration::from_secs(60) {
            if let Ok(r) = http.get(format!("{}/healthz", s.url)).send().await
                && r.status().is_success()
            {
                return s;
            }
            tokio::time::sleep(Duration::from_millis(25)).await;
        }
        panic!("server did not come up; log:\n{}", s.proc.log_text());
    }

    /// Kill -9 this one and start a new process on the same port and file.
    pub async fn restart(self) -> Server {
        let (db, port, extra) = (self.db.clone(), self.port, self.extra.clone());
        drop(self);
        Server::start_on(db, port, extra).await
    }
}

/// Start a worker against `url` with `args`, logging JSON lines to `dir/worker-NAME.log`.
pub fn worker(dir: &Path, name: &str, url: &str, args: &[&str]) -> Proc {
    let mut a = vec![
        "--server".to_string(),
        url.to_string(),
        "--name".into(),
        name.into(),
        "--log-format".into(),
        "json".into(),
    ];
    a.extend(args.iter().map(|s| s.to_string()));
    Proc::spawn(
        &format!("worker {name}"),
        &bin("grainfrac-worker"),
        &a,
        &[],
        &dir.join(format!("worker-{name}.log")),
    )
}

/// A small REST client of the submitter API.
pub struct Api {
    /// The server base URL.
    pub url: String,
    http: reqwest::Client,
}

impl Api {
    /// A client of `url`.
    pub fn new(url: &str) -> Api {
        Api {
            url: url.to_string(),
            http: reqwest::Client::builder()
                .timeout(Duration::from_secs(10))
                .build()
                .unwrap(),
        }
    }

    /// Submit a sweep; its id.
    pub async fn submit(&self, body: &Value) -> i64 {
        let r = self
            .http
            .post(format!("{}/api/v1/sweeps", self.url))
            .json(body)
            .send()
            .await
            .unwrap();
        let status = r.status();
        let v: Value = r.json().await.unwrap();
        assert_eq!(status, 201, "submit: {v}");
        v["id"].as_i64().unwrap()
    }

    /// GET `/api/v1{path}` as JSON (asserting 200).
    pub async fn get(&self, path: &str) -> Value {
        let r = self
            .http
            .get(format!("{}/api/v1{path}", self.url))
            .send()
            .await
            .unwrap();
        let status = r.status();
        let v: Value = r.json().await.unwrap();
        assert_eq!(status, 200, "GET {path}: {v}");
        v
    }

    /// GET `/api/v1{path}` as raw text: (status, content type, body).
    pub async fn get_text(&self, path: &str) -> (u16, String, String) {
        let r = self
            .http
            .get(format!("{}/api/v1{path}", self.url))
            .send()
            .await
            .unwrap();
        let status = r.status().as_u16();
        let kind = r
            .headers()
            .get("content-type")
            .and_then(|v| v.to_str().ok())
            .unwrap_or("")
            .to_string();
        (status, kind, r.text().await.unwrap())
    }

    /// POST with no body to `/api/v1{path}` (asserting success).
    pub async fn post(&self, path: &str) -> Value {
        let r = self
            .http
            .post(format!("{}/api/v1{path}", self.url))
            .send()
            .await
            .unwrap();
        let status = r.status();
        let v: Value = r.json().await.unwrap_or(Value::Null);
        assert!(status.is_success(), "POST {path}: {status} {v}");
        v
    }

    /// The job counts of a sweep.
    pub async fn counts(&self, sweep: i64) -> Value {
        self.get(&format!("/sweeps/{sweep}")).await["counts"].clone()
    }

    /// The jobs of a sweep.
    pub async fn jobs(&self, sweep: i64) -> Vec<Value> {
        let v = self.get(&format!("/sweeps/{sweep}/jobs")).await;
        v.as_array()
            .cloned()
            .or_else(|| v["jobs"].as_array().cloned())
            .expect("job list")
    }

    /// Wait up to `limit` until `counts[state] == n`.
    pub async fn wait_count(&self, sweep: i64, state: &str, n: u64, limit: Duration) -> Value {
        let t = Instant::now();
        loop {
            let c = self.counts(sweep).await;
            if c[state].as_u64() == Some(n) {
                return c;
            }
            if t.elapsed() > limit {
                panic!("sweep {sweep}: {state} != {n} after {limit:?}: {c}");
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }
}

/// The tiny scene made slow (no mass scaling, platens at 5 mm/s: over a million steps to the
/// peak), so a test can act on it mid-run; the cancel flag is still checked every few ms.
pub fn slow_tiny_scene() -> Value {
    let mut s = scene("tiny-ucs.json");
    s["numerics"]["mass_scaling"] = 1.0.into();
    s["loading"]["platen_velocity_m_s"] = 0.005.into();
    s
}

/// A single-point sweep of `scene` with `realizations` jobs.
pub fn sweep_of(scene: Value, realizations: u32) -> Value {
    serde_json::json!({"name": "e2e", "scene": scene, "realizations": realizations, "seed": 5})
}

/// Held by each test of a file so their timing claims are not skewed by each other's solves
/// (the machine may have two cores).
pub async fn one_at_a_time() -> tokio::sync::MutexGuard<'static, ()> {
    static LOCK: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());
    LOCK.lock().await
}

/// What `grainfrac-server --submit FILE --exit-when-done` printed, split as a researcher's pipe
/// sees it.
#[derive(Debug, Clone)]
pub struct ExitWhenDone {
    /// The exit status.
    pub status: std::process::ExitStatus,
    /// stdout: the statistics table, then where the results are.
    pub stdout: String,
    /// stderr: progress and logs.
    pub stderr: String,
    /// The whole run, seconds.
    pub wall_s: f64,
}

impl ExitWhenDone {
    /// Run the server binary with `args` (plus `--exit-when-done`) from the repository root,
    /// stdout and stderr on pipes (not terminals), `RUST_LOG=info` so that there are log lines
    /// to find; killed past `limit`.
    pub fn run(args: &[String], limit: Duration) -> ExitWhenDone {
        let t = Instant::now();
        let mut child = Command::new(bin("grainfrac-server"))
            .current_dir(repo())
            .args(args)
            .arg("--exit-when-done")
            .env("RUST_LOG", "info,sqlx=warn,tower_http=warn")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn grainfrac-server");
        // Drain both pipes while it runs, so a full pipe cannot stall it.
        let mut out_pipe = child.stdout.take().unwrap();
        let mut err_pipe = child.stderr.take().unwrap();
        let out = std::thread::spawn(move || {
            let mut b = Vec::new();
            std::io::Read::read_to_end(&mut out_pipe, &mut b).unwrap();
            b
        });
        let err = std::thread::spawn(move || {
            let mut b = Vec::new();
            std::io::Read::read_to_end(&mut err_pipe, &mut b).unwrap();
            b
        });
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            if t.elapsed() > limit {
                let _ = child.kill();
                let _ = child.wait();
                panic!(
                    "grainfrac-server --exit-when-done did not finish within {limit:?}; stderr:\n{}",
                    String::from_utf8_lossy(&err.join().unwrap())
                );
            }
            std::thread::sleep(Duration::from_millis(50));
        };
        let (out, err) = (out.join().unwrap(), err.join().unwrap());
        for (name, bytes) in [("stdout", &out), ("stderr", &err)] {
            assert!(
                !bytes.contains(&0x1b),
                "{name} is a pipe, yet holds ANSI escapes:\n{}",
                String::from_utf8_lossy(bytes)
            );
        }
        ExitWhenDone {
            status,
            stdout: String::from_utf8(out).expect("stdout is UTF-8"),
            stderr: String::from_utf8(err).expect("stderr is UTF-8"),
            wall_s: t.elapsed().as_secs_f64(),
        }
    }

    /// Check the split: stdout holds the statistics table, its footnote and the lines saying
    /// where the results are, and nothing else (no log or progress line); stderr holds the
    /// logs and the progress. Returns the table (stdout up to the blank line before the results
    /// lines).
    pub fn check_split(&self) -> String {
        let (out, err) = (&self.stdout, &self.stderr);
        let ctx = format!("stdout:\n{out}\nstderr:\n{err}");
        let (table, place) = out
            .split_once("\n\nresults of sweep ")
            .unwrap_or_else(|| panic!("no results lines after the table\n{ctx}"));
        let mut lines = table.lines();
        assert!(
            lines.next().is_some_and(|h| h.starts_with("point ")),
            "stdout starts with the table's header\n{ctx}"
        );
        for l in lines {
            assert!(
                l.contains('=') || l.starts_with("point ") || l.starts_with("* not meaningful"),
                "not a table line on stdout: {l:?}\n{ctx}"
            );
        }
        for l in place.lines().skip(1) {
            assert!(
                l.starts_with("  "),
                "not a results line on stdout: {l:?}\n{ctx}"
            );
        }
        for needle in [
            " INFO ",
            " WARN ",
            "listening",
            "local workers",
            "submitted sweep",
            " done (",
            "dashboard",
        ] {
            assert!(!out.contains(needle), "{needle:?} on stdout\n{ctx}");
        }
        assert!(
            err.contains(" INFO ") && err.contains("grainfrac-server listening"),
            "the logs go to stderr\n{ctx}"
        );
        assert!(err.contains(" done ("), "progress goes to stderr\n{ctx}");
        table.to_string() + "\n"
    }

    /// The value of the `  NAME: value` results line on stdout.
    pub fn place(&self, name: &str) -> String {
        let prefix = format!("  {name}:");
        self.stdout
            .lines()
            .find_map(|l| l.strip_prefix(&prefix))
            .unwrap_or_else(|| panic!("no {prefix:?} line on stdout:\n{}", self.stdout))
            .trim()
            .to_string()
    }
}
