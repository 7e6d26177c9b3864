//! A small WebDriver client for the dashboard's browser tests: starts Debian's `chromedriver`
//! on a free loopback port, opens one headless Chromium session with a fresh profile, and
//! offers navigation, script execution, clicks, polling and screenshots.
//!
//! No Chromium: [`Browser::start`] prints that the test is skipped and the packages to install,
//! and returns `None` (the test returns early), unless `GRAINFRAC_REQUIRE_ALL=1` (CI), where it
//! panics with the same message. Programs named explicitly ([`Browser::start_with`]) must exist.

#![allow(dead_code)]

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

/// The W3C key of an element reference.
const ELEMENT: &str = "element-6066-11e4-a52e-4f735466cecf";

/// What to install when the browser is missing.
const INSTALL: &str = "the dashboard tests drive headless Chromium: install it with \
    `apt-get update && apt-get install -y chromium chromium-driver` (Debian), or point \
    GRAINFRAC_CHROMIUM and GRAINFRAC_CHROMEDRIVER at a Chromium and its matching ChromeDriver";

#[path = "../../../tests/src/needs.rs"]
mod skip;

/// `found` if it is `Ok`; otherwise skip the current test (named by its thread), or panic under
/// `GRAINFRAC_REQUIRE_ALL=1` ([`skip::needs`]).
pub fn needs<T>(found: Result<T, String>) -> Option<T> {
    let thread = std::thread::current();
    skip::needs(thread.name().unwrap_or("this test"), found)
}

/// A program from an environment variable, else the first of `candidates` that exists, else
/// `name` on `PATH`.
fn find_program(var: &str, candidates: &[&str], name: &str) -> Option<PathBuf> {
    if let Ok(p) = std::env::var(var) {
        let p = PathBuf::from(p);
        return p.is_file().then_some(p);
    }
    candidates
        .iter()
        .map(PathBuf::from)
        .chain(
            std::env::var_os("PATH")
                .map(|paths| {
                    std::env::split_paths(&paths)
                        .map(|d| d.join(name))
                        .collect::<Vec<_>>()
                })
                .unwrap_or_default(),
        )
        .find(|p| p.is_file())
}

/// One headless Chromium session behind its own chromedriver.
pub struct Browser {
    driver: Child,
    port: u16,
    session: String,
    http: reqwest::Client,
    _profile: tempfile::TempDir,
}

impl Browser {
    /// Start chromedriver and a headless Chromium session with a `width` × `height` window,
    /// from `GRAINFRAC_CHROMIUM` / `GRAINFRAC_CHROMEDRIVER`, Debian's paths or `PATH`; `None`
    /// (skip the test) when either is not installed, see [`needs`].
    pub async fn start(width: u32, height: u32) -> Option<Browser> {
        let chromium = find_program(
            "GRAINFRAC_CHROMIUM",
            &["/usr/bin/chromium", "/usr/bin/chromium-browser"],
            "chromium",
        );
        let chromedriver = find_program(
            "GRAINFRAC_CHROMEDRIVER",
            &["/usr/bin/chromedriver"],
            "chromedriver",
        );
        let found = match (&chromium, &chromedriver) {
            (Some(_), Some(_)) => Ok(()),
            (None, _) => Err(format!("Chromium not found: {INSTALL}")),
            (_, None) => Err(format!("chromedriver not found: {INSTALL}")),
        };
        needs(found)?;
        Some(Browser::start_with(chromium, chromedriver, width, height).await)
    }

    /// [`Browser::start`] with the programs given; `None` (not found) panics naming what to
    /// install.
    pub async fn start_with(
        chromium: Option<PathBuf>,
        chromedriver: Option<PathBuf>,
        width: u32,
        height: u32,
    ) -> Browser {
        let chromium = chromium
            .filter(|p| p.is_file())
            .unwrap_or_else(|| panic!("Chromium not found: {INSTALL}"));
        let chromedriver = chromedriver
            .filter(|p| p.is_file())
            .unwrap_or_else(|| panic!("chromedriver not found: {INSTALL}"));
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .expect("a free port")
            .port();
        let driver = Command::new(&chromedriver)
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap_or_else(|e| panic!("starting {}: {e}; {INSTALL}", chromedriver.display()));
        let http = reqwest::Client::new();
        let profile = tempfile::tempdir().expect("profile dir");
        let mut b = Browser {
            driver,
            port,
            session: String::new(),
            http,
            _profile: profile,
        };
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            if let Ok(r) = b.http.get(b.url("/status")).send().await
                && let Ok(v) = r.json::<Value>().await
                && v["value"]["ready"] == true
            {
                break;
            }
            assert!(
                Instant::now() < deadline,
                "chromedriver did not answer on port {port}; {INSTALL}"
            );
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        let args = [
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-quic",
            "--disable-dev-shm-usage",
            "--hide-scrollbars",
            "--force-device-scale-factor=1",
            &format!("--window-size={width},{height}"),
            &format!("--user-data-dir={}", b._profile.path().display()),
        ];
        let caps = json!({"capabilities": {"alwaysMatch": {
            "browserName": "chrome",
            "goog:chromeOptions": {"binary": chromium, "args": args}
        }}});
        let v = b.call("POST", "/session", Some(caps)).await;
        b.session = v["value"]["sessionId"]
            .as_str()
            .unwrap_or_else(|| panic!("no session from chromedriver: {v}; {INSTALL}"))
            .to_string();
        b
    }

    fn url(&self, path: &str) -> String {
        format!("http://127.0.0.1:{}{path}", self.port)
    }

    /// One WebDriver command; returns the whole answer, panicking on a WebDriver error.
    async fn call(&self, method: &str, path: &str, body: Option<Value>) -> Value {
        let url = self.url(path);
        let req = match method {
            "GET" => self.http.get(&url),
            "DELETE" => self.http.delete(&url),
            _ => self.http.post(&url).json(&body.unwrap_or(json!({}))),
        };
        let r = req
            .send()
            .await
            .unwrap_or_else(|e| panic!("webdriver {method} {path}: {e}"));
        let v: Value = r.json().await.expect("webdriver answers JSON");
        if v["value"]["error"].is_string() {
            panic!("webdriver {method} {path}: {}", v["value"]);
        }
        v
    }

    /// A command on this session; returns its `value`.
    async fn cmd(&self, method: &str, path: &str, body: Option<Value>) -> Value {
        let path = format!("/session/{}{path}", self.session);
        self.call(method, &path, body).await["value"].clone()
    }

    /// Load `url` and wait for the document.
    pub async fn goto(&self, url: &str) {
        self.cmd("POST", "/url", Some(json!({ "url": url }))).await;
    }

    /// Run `script` (a function body; `arguments` holds `args`) and return what it returns.
    pub async fn exec(&self, script: &str, args: Value) -> Value {
        self.cmd(
            "POST",
            "/execute/sync",
            Some(json!({"script": script, "args": args})),
        )
        .await
    }

    /// Evaluate a JavaScript expression.
    pub async fn eval(&self, expr: &str) -> Value {
        self.exec(&format!("return ({expr});"), json!([])).await
    }

    /// Poll `expr` until it is truthy, panicking with `what` and the last value after `timeout`.
    pub async fn wait_for(&self, expr: &str, timeout: Duration, what: &str) -> Value {
        let deadline = Instant::now() + timeout;
        loop {
            let v = self.eval(expr).await;
            let truthy = match &v {
                Value::Null => false,
                Value::Bool(b) => *b,
                Value::Number(n) => n.as_f64() != Some(0.0),
                Value::String(s) => !s.is_empty(),
                _ => true,
            };
            if truthy {
                return v;
            }
            if Instant::now() > deadline {
                let errors = self.eval("window.grainfracErrors || null").await;
                panic!("timed out waiting for {what} ({expr}); last {v}; page errors {errors}");
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }

    /// Click the first element matching a CSS selector, as a user would.
    pub async fn click(&self, css: &str) {
        let el = self
            .cmd(
                "POST",
                "/element",
                Some(json!({"using": "css selector", "value": css})),
            )
            .await;
        let id = el[ELEMENT]
            .as_str()
            .unwrap_or_else(|| panic!("no element {css}: {el}"));
        self.cmd("POST", &format!("/element/{id}/click"), None)
            .await;
    }

    /// Resize the window to `width` × `height` (CSS pixels, the window's outer size).
    pub async fn resize(&self, width: u32, height: u32) {
        self.cmd(
            "POST",
            "/window/rect",
            Some(json!({"width": width, "height": height})),
        )
        .await;
    }

    /// Resize the window to the whole page height, then save a PNG screenshot at `path`.
    pub async fn screenshot(&self, path: &Path) {
        // The content's own height (the document's is at least the current window's).
        let height = self
            .eval("Math.ceil(document.body.getBoundingClientRect().bottom + window.scrollY)")
            .await
            .as_u64()
            .unwrap_or(1600)
            .clamp(600, 8000);
        let width = self
            .eval("window.outerWidth")
            .await
            .as_u64()
            .unwrap_or(1360);
        self.cmd(
            "POST",
            "/window/rect",
            Some(json!({"width": width, "height": height + 120})),
        )
        .await;
        tokio::time::sleep(Duration::from_millis(200)).await;
        let b64 = self.cmd("GET", "/screenshot", None).await;
        let png = base64_decode(b64.as_str().expect("screenshot is base64"));
        assert!(png.starts_with(b"\x89PNG"), "screenshot is a PNG");
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).expect("screenshot dir");
        }
        std::fs::write(path, png).expect("write screenshot");
    }
}

impl Drop for Browser {
    /// Close the session (so Chromium exits) over a plain socket, then stop chromedriver.
    fn drop(&mut self) {
        if !self.session.is_empty()
            && let Ok(mut s) = std::net::TcpStream::connect(("127.0.0.1", self.port))
        {
            let _ = s.set_read_timeout(Some(Duration::from_secs(5)));
            let _ = write!(
                s,
                "DELETE /session/{} HTTP/1.1\r\nHost: 127.0.0.1:{}\r\nConnection: close\r\n\r\n",
                self.session, self.port
            );
            let mut sink = Vec::new();
            let _ = s.read_to_end(&mut sink);
        }
        let _ = self.driver.kill();
        let _ = self.driver.wait();
    }
}

/// Where screenshots go: `target/dashboard-screenshots/` (or under `CARGO_TARGET_DIR`).
pub fn screenshot_dir() -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../target"));
    target.join("dashboard-screenshots")
}

/// Standard base64 (RFC 4648) to bytes; whitespace is skipped.
pub fn base64_decode(text: &str) -> Vec<u8> {
    let value = |c: u8| -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        } as u32)
    };
    let mut out = Vec::with_capacity(text.len() * 3 / 4);
    let (mut acc, mut bits) = (0u32, 0u32);
    for c in text.bytes() {
        if c == b'=' {
            break;
        }
        let Some(v) = value(c) else { continue };
        acc = (acc << 6) | v;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    out
}

#[test]
fn base64_decodes_the_rfc_4648_vectors() {
    for (plain, coded) in [
        ("", ""),
        ("f", "Zg=="),
        ("fo", "Zm8="),
        ("foo", "Zm9v"),
        ("foob", "Zm9vYg=="),
        ("fooba", "Zm9vYmE="),
        ("foobar", "Zm9vYmFy"),
    ] {
        assert_eq!(base64_decode(coded), plain.as_bytes());
    }
}
