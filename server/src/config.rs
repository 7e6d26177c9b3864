//! Command-line and environment configuration of the server.

use std::net::SocketAddr;
use std::path::PathBuf;

use clap::Parser;

use crate::queue::QueueConfig;

/// `grainfrac-server`: the sweep API, the SQLite job queue and the statistics.
#[derive(Debug, Clone, Parser)]
#[command(name = "grainfrac-server", version, about)]
pub struct Config {
    /// SQLite database file, created and migrated if missing.
    #[arg(long, env = "GRAINFRAC_DB", default_value = "grainfrac.sqlite")]
    pub db: PathBuf,
    /// Address to listen on. Anything but loopback needs both tokens.
    #[arg(long, env = "GRAINFRAC_LISTEN", default_value = "127.0.0.1:8080")]
    pub listen: SocketAddr,
    /// Bearer token required on every `/api/v1/sweeps` request (submit, read, cancel). Must not
    /// be empty.
    #[arg(long, env = "GRAINFRAC_SUBMITTER_TOKEN", hide_env_values = true, value_parser = non_empty_token)]
    pub submitter_token: Option<String>,
    /// Bearer token required on every `/api/v1/jobs` request (the workers). Must not be empty.
    #[arg(long, env = "GRAINFRAC_WORKER_TOKEN", hide_env_values = true, value_parser = non_empty_token)]
    pub worker_token: Option<String>,
    /// Lease length in seconds granted by a claim or heartbeat.
    #[arg(long, env = "GRAINFRAC_LEASE_S", default_value_t = 60.0)]
    pub lease_s: f64,
    /// Attempts per job before it is marked failed.
    #[arg(long, env = "GRAINFRAC_MAX_ATTEMPTS", default_value_t = 3)]
    pub max_attempts: u32,
    /// Retry backoff after an expired lease: base · 2^(attempt − 1) seconds.
    #[arg(long, env = "GRAINFRAC_BACKOFF_S", default_value_t = 1.0)]
    pub backoff_s: f64,
    /// Upper bound of the retry backoff, seconds.
    #[arg(long, env = "GRAINFRAC_BACKOFF_MAX_S", default_value_t = 300.0)]
    pub backoff_max_s: f64,
    /// How often the reaper looks for expired leases, seconds.
    #[arg(long, env = "GRAINFRAC_REAP_INTERVAL_S", default_value_t = 1.0)]
    pub reap_interval_s: f64,
    /// Largest accepted request body, bytes (413 beyond).
    #[arg(long, env = "GRAINFRAC_MAX_BODY_BYTES", default_value_t = 16 * 1024 * 1024)]
    pub max_body_bytes: usize,
    /// Read-only database connections for queries.
    #[arg(long, env = "GRAINFRAC_READ_CONNECTIONS", default_value_t = 4)]
    pub read_connections: u32,
    /// Workers to run inside this process (the embedded default; one realization each, the
    /// cores shared among them). 0: none, run `grainfrac-worker --server URL` elsewhere.
    #[arg(long, env = "GRAINFRAC_LOCAL_WORKERS", default_value_t = 0)]
    pub local_workers: u32,
    /// Submit this sweep file once listening (a sweep request; a string `scene` is a scene file
    /// relative to it). It is sent with an Idempotency-Key hashed from the request, so the same
    /// file on the same database is not queued twice: a restart watches the existing sweep.
    #[arg(long, value_name = "SWEEP.json")]
    pub submit: Option<PathBuf>,
    /// With --submit: wait until that sweep is done, write `sweep-<id>-results.csv` beside the
    /// database, print its statistics table and where the results are on stdout (progress and
    /// logs on stderr), then shut down (exit code 1 if a job failed).
    #[arg(long, requires = "submit")]
    pub exit_when_done: bool,
}

/// A token given on the command line or in the environment: surrounding whitespace dropped,
/// empty refused (an empty token would be no protection at all).
fn non_empty_token(s: &str) -> Result<String, String> {
    let t = s.trim();
    if t.is_empty() {
        Err("a token must not be empty (leave the option out on a loopback address)".into())
    } else {
        Ok(t.to_string())
    }
}

/// A configured token, `None` when absent or blank: a blank token protects nothing and counts
/// as missing.
pub fn effective_token(token: Option<&str>) -> Option<&str> {
    token.map(str::trim).filter(|t| !t.is_empty())
}

impl Config {
    /// The submitter token, `None` when absent or blank.
    pub fn submitter_token(&self) -> Option<&str> {
        effective_token(self.submitter_token.as_deref())
    }

    /// The worker token, `None` when absent or blank.
    pub fn worker_token(&self) -> Option<&str> {
        effective_token(self.worker_token.as_deref())
    }

    /// A configuration with every default and the database at `db` (for tests and embedding).
    pub fn with_db(db: impl Into<PathBuf>) -> Config {
        let mut c = Config::parse_from(["grainfrac-server"]);
        c.db = db.into();
        c
    }

    /// The queue timing derived from the flags.
    pub fn queue(&self) -> QueueConfig {
        let ms = |s: f64| (s * 1000.0).round() as i64;
        QueueConfig {
            lease_ms: ms(self.lease_s).max(1),
            backoff_base_ms: ms(self.backoff_s).max(0),
            backoff_max_ms: ms(self.backoff_max_s).max(0),
        }
    }
}
