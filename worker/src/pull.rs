//! The pull loop (`grainfrac-worker --server URL`): lease realizations from the server, run
//! them, post their results.
//!
//! One process runs `concurrency` slots; each slot claims one job at a time and runs it on its
//! own rayon pool of `threads_per_job` threads. While a job runs, its slot heartbeats every
//! third of the lease with the run's progress; a 409 (lease lost, sweep cancelled) raises the
//! run's cancel flag, which the solver checks every step, and the work is dropped.
//!
//! Nothing is lost while the server is unreachable: claims back off exponentially with jitter,
//! a finished result is kept and re-posted until the server answers or the lease (as last
//! extended) has run out, after which the server will have given the job to someone else.
//!
//! Shutdown ([`crate::shutdown`]): on SIGTERM/SIGINT slots stop claiming; running jobs have
//! `grace` to finish, then they are cancelled and reported as retryable failures so the server
//! re-leases them at once instead of waiting for the lease to expire.

use std::sync::Arc;
use std::time::{Duration, Instant};

use grainfrac_api::{ClaimResponse, FailRequest, ResultRequest};
use tracing::Instrument;

use crate::backoff::Backoff;
use crate::client::{CallError, Claimed, Client};
use crate::runner::{RunControl, RunOutput, Runner};
use crate::shutdown::{Phase, Shutdown};

/// Settings of the pull loop.
#[derive(Debug, Clone)]
pub struct PullConfig {
    /// Server base URL (`http://host:port`).
    pub server: String,
    /// Worker bearer token.
    pub token: Option<String>,
    /// Slots: jobs run at once.
    pub concurrency: usize,
    /// Rayon threads of each job's solver.
    pub threads_per_job: usize,
    /// Worker name sent with claims; slots append `/N`.
    pub name: String,
    /// Exit once the queue has stayed drained for `empty_wait`: nothing to lease and nothing
    /// queued, backing off or leased elsewhere (the claim's `Grainfrac-Pending` count is 0, or
    /// the server does not send it).
    pub until_empty: bool,
    /// How long the queue must stay drained before `until_empty` exits.
    pub empty_wait: Duration,
    /// With `until_empty`: exit anyway once a slot has found nothing to lease for this long,
    /// even though jobs are still leased elsewhere (their holders may be dead, or slow). The
    /// clock starts at the first empty answer after the slot's last job and is checked on empty
    /// answers only, so an unreachable server never ends the loop.
    pub max_idle: Duration,
    /// Pause between claims while the queue is empty (jittered).
    pub poll: Duration,
    /// Heartbeat interval; `None`: a third of the lease the server grants.
    pub heartbeat: Option<Duration>,
    /// After SIGTERM, how long running jobs may take before they are handed back.
    pub grace: Duration,
    /// First retry delay while the server is unreachable.
    pub backoff_base: Duration,
    /// Longest retry delay.
    pub backoff_max: Duration,
    /// Timeout of one HTTP request.
    pub request_timeout: Duration,
}

impl PullConfig {
    /// Defaults for `server`: one slot per core, one thread each, 30 s grace.
    pub fn new(server: impl Into<String>) -> Self {
        let cores = available_cores();
        PullConfig {
            server: server.into(),
            token: None,
            concurrency: cores,
            threads_per_job: 1,
            name: default_name(),
            until_empty: false,
            empty_wait: Duration::from_secs(5),
            max_idle: Duration::from_secs(3600),
            poll: Duration::from_secs(2),
            heartbeat: None,
            grace: Duration::from_secs(30),
            backoff_base: Duration::from_millis(250),
            backoff_max: Duration::from_secs(30),
            request_timeout: Duration::from_secs(30),
        }
    }
}

/// Cores this process may use.
pub fn available_cores() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

/// `HOST-PID`: unique per process on a cluster.
pub fn default_name() -> String {
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "worker".into());
    format!("{host}-{}", std::process::id())
}

/// What became of the jobs this process leased.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PullReport {
    /// Results the server accepted.
    pub delivered: u64,
    /// Jobs reported as failed (retryable or not), shutdown hand-backs included.
    pub failed: u64,
    /// Of those, hand-backs because the worker was stopping.
    pub handed_back: u64,
    /// Jobs dropped because the lease was lost or the sweep cancelled.
    pub dropped: u64,
    /// Jobs whose outcome could not be delivered before their lease ran out.
    pub undelivered: u64,
}

impl PullReport {
    fn add(&mut self, o: &PullReport) {
        self.delivered += o.delivered;
        self.failed += o.failed;
        self.handed_back += o.handed_back;
        self.dropped += o.dropped;
        self.undelivered += o.undelivered;
    }
}

/// Why the pull loop gave up.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PullError {
    /// The settings are unusable.
    #[error("{0}")]
    Config(String),
    /// The server refused the token.
    #[error("the server refused the worker token ({0}); set --token or GRAINFRAC_WORKER_TOKEN")]
    Unauthorized(String),
}

/// What one slot shares with the others.
struct Slot {
    client: Client,
    runner: Arc<dyn Runner>,
    pool: Arc<rayon::ThreadPool>,
    config: PullConfig,
    name: String,
    shutdown: Shutdown,
}

/// Run the pull loop until the queue stays empty (`until_empty`) or `shutdown` is drained and
/// every running job is finished or handed back.
pub async fn pull(
    config: PullConfig,
    runner: Arc<dyn Runner>,
    shutdown: Shutdown,
) -> Result<PullReport, PullError> {
    if config.concurrency == 0 {
        return Err(PullError::Config("--concurrency must be at least 1".into()));
    }
    if config.server.starts_with("https://") {
        // reqwest is built without TLS (see the workspace dependencies).
        return Err(PullError::Config(format!(
            "--server {}: this build speaks plain HTTP only; use http:// inside the cluster or \
             put a TLS-terminating proxy next to the worker",
            config.server
        )));
    }
    if !config.server.starts_with("http://") {
        return Err(PullError::Config(format!(
            "--server {}: give an http:// URL, e.g. http://127.0.0.1:8080",
            config.server
        )));
    }
    let client = Client::new(&config.server, config.token.clone(), config.request_timeout)
        .map_err(PullError::Config)?;
    tracing::info!(
        server = %config.server,
        worker = %config.name,
        concurrency = config.concurrency,
        threads_per_job = config.threads_per_job,
        until_empty = config.until_empty,
        build = %grainfrac_core::cpu::build_level(),
        "worker started"
    );
    let mut tasks = tokio::task::JoinSet::new();
    for i in 0..config.concurrency {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(config.threads_per_job.max(1))
            .thread_name(move |t| format!("solve-{i}-{t}"))
            .build()
            .map_err(|e| PullError::Config(format!("thread pool: {e}")))?;
        let slot = Slot {
            client: client.clone(),
            runner: runner.clone(),
            pool: Arc::new(pool),
            name: format!("{}/{i}", config.name),
            config: config.clone(),
            shutdown: shutdown.clone(),
        };
        let span = tracing::info_span!("slot", worker = %slot.name);
        tasks.spawn(slot.run().instrument(span));
    }
    let mut report = PullReport::default();
    let mut error = None;
    while let Some(r) = tasks.join_next().await {
        match r {
            Ok(Ok(r)) => report.add(&r),
            Ok(Err(e)) => {
                // One slot with a bad token means all of them: stop everything.
                shutdown.abort();
                error.get_or_insert(e);
            }
            Err(e) => {
                tracing::error!(error = %e, "slot task died");
                shutdown.abort();
                error.get_or_insert(PullError::Config(format!("slot task died: {e}")));
            }
        }
    }
    tracing::info!(
        delivered = report.delivered,
        failed = report.failed,
        handed_back = report.handed_back,
        dropped = report.dropped,
        undelivered = report.undelivered,
        "worker stopped"
    );
    match error {
        Some(e) => Err(e),
        None => Ok(report),
    }
}

/// How one leased job ended.
enum JobEnd {
    Delivered,
    Failed { handed_back: bool },
    Dropped,
    Undelivered,
}

/// Why the loop stopped a running solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stop {
    LeaseLost,
    SweepCancelled,
    Shutdown,
}

impl Slot {
    fn seed(&self) -> u64 {
        let t = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(0);
        t ^ (u64::from(std::process::id()) << 32) ^ self.name.len() as u64
    }

    async fn run(self) -> Result<PullReport, PullError> {
        let mut report = PullReport::default();
        let mut backoff = Backoff::new(
            self.config.backoff_base,
            self.config.backoff_max,
            self.seed(),
        );
        // Since when claims have found nothing and nothing was pending (the drain clock).
        let mut empty_since: Option<Instant> = None;
        // Since when claims have found nothing at all, pending or not (the idle clock).
        let mut idle_since: Option<Instant> = None;
        // The pending count last logged in this idle spell.
        let mut logged_pending: Option<u64> = None;
        while self.shutdown.phase() == Phase::Running {
            match self.client.claim(&self.name).await {
                Ok(Claimed::Lease(lease)) => {
                    let lease = *lease;
                    backoff.reset();
                    empty_since = None;
                    idle_since = None;
                    logged_pending = None;
                    let end = if self.shutdown.phase() != Phase::Running {
                        // Leased while the stop signal arrived: give it straight back.
                        self.hand_back(&lease).await
                    } else {
                        let span = tracing::info_span!(
                            "job",
                            job = lease.job,
                            sweep = lease.sweep,
                            attempt = lease.attempt
                        );
                        self.run_job(lease).instrument(span).await
                    };
                    match end {
                        JobEnd::Delivered => report.delivered += 1,
                        JobEnd::Failed { handed_back } => {
                            report.failed += 1;
                            report.handed_back += u64::from(handed_back);
                        }
                        JobEnd::Dropped => report.dropped += 1,
                        JobEnd::Undelivered => report.undelivered += 1,
                    }
                }
                Ok(Claimed::Empty { pending }) => {
                    backoff.reset();
                    let idle = *idle_since.get_or_insert_with(Instant::now);
                    match pending {
                        Some(n) if n > 0 => {
                            // Jobs are queued in their backoff or leased elsewhere: a lease
                            // that expires comes back to the queue and needs a worker.
                            empty_since = None;
                            if self.config.until_empty && logged_pending != Some(n) {
                                tracing::info!(
                                    pending = n,
                                    "nothing to lease; waiting for jobs still leased or backing off"
                                );
                                logged_pending = Some(n);
                            }
                            if self.config.until_empty && idle.elapsed() >= self.config.max_idle {
                                tracing::warn!(
                                    pending = n,
                                    idle_s = idle.elapsed().as_secs_f64(),
                                    max_idle_s = self.config.max_idle.as_secs_f64(),
                                    "idle limit reached with jobs still pending: slot done"
                                );
                                break;
                            }
                        }
                        _ => {
                            let since = *empty_since.get_or_insert_with(Instant::now);
                            if self.config.until_empty && since.elapsed() >= self.config.empty_wait
                            {
                                tracing::info!(
                                    empty_s = since.elapsed().as_secs_f64(),
                                    "queue stayed empty: slot done"
                                );
                                break;
                            }
                        }
                    }
                    let pause = backoff.jitter(self.config.poll);
                    self.pause(pause).await;
                }
                Err(CallError::Unauthorized(m)) => return Err(PullError::Unauthorized(m)),
                Err(e) => {
                    let d = backoff.next_delay();
                    if backoff.failures() == 1 || backoff.failures().is_multiple_of(10) {
                        tracing::warn!(
                            error = %e,
                            failures = backoff.failures(),
                            retry_in_s = d.as_secs_f64(),
                            "claim failed; backing off"
                        );
                    }
                    // Time spent unreachable is not time spent empty.
                    empty_since = None;
                    self.pause(d).await;
                }
            }
        }
        Ok(report)
    }

    /// Sleep `d`, or less if a shutdown begins.
    async fn pause(&self, d: Duration) {
        tokio::select! {
            _ = tokio::time::sleep(d) => {}
            _ = self.shutdown.reached(Phase::Draining) => {}
        }
    }

    fn heartbeat_every(&self, lease_s: f64) -> Duration {
        self.config
            .heartbeat
            .unwrap_or_else(|| Duration::from_secs_f64(lease_s / 3.0))
            .max(Duration::from_millis(20))
    }

    async fn run_job(&self, lease: ClaimResponse) -> JobEnd {
        let lease_s = lease.lease_s.max(0.05);
        let every = self.heartbeat_every(lease_s);
        let claimed_at = Instant::now();
        let mut lease_end = claimed_at + Duration::from_secs_f64(lease_s);
        tracing::info!(lease_s, heartbeat_s = every.as_secs_f64(), "job leased");

        let control = RunControl::new();
        let mut solve = {
            let (runner, pool, control) = (self.runner.clone(), self.pool.clone(), control.clone());
            let scene = lease.scene.clone();
            tokio::task::spawn_blocking(move || pool.install(|| runner.run(&scene, &control)))
        };
        let mut tick = tokio::time::interval_at(tokio::time::Instant::now() + every, every);
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        let mut stop: Option<Stop> = None;
        let outcome = loop {
            tokio::select! {
                r = &mut solve => break r,
                _ = tick.tick(), if !matches!(stop, Some(Stop::LeaseLost | Stop::SweepCancelled)) => {
                    let sent = Instant::now();
                    // A hung server must not hold up the loop past the next beat.
                    let beat = self.client.heartbeat(lease.job, &lease.lease_token, control.progress());
                    let answer = tokio::time::timeout(every.max(Duration::from_secs(1)), beat)
                        .await
                        .unwrap_or_else(|_| Err(CallError::Unreachable("heartbeat timed out".into())));
                    match answer {
                        Ok(r) => lease_end = sent + Duration::from_secs_f64(r.lease_s.max(0.05)),
                        Err(e @ (CallError::Conflict { .. } | CallError::NotFound(_))) => {
                            let why = match &e {
                                CallError::Conflict { code, .. } if code == "sweep_cancelled" => Stop::SweepCancelled,
                                _ => Stop::LeaseLost,
                            };
                            control.cancel();
                            stop = Some(why);
                            tracing::info!(reason = %e, "heartbeat refused: stopping the solve");
                        }
                        Err(e) => tracing::warn!(
                            error = %e,
                            lease_left_s = lease_end.saturating_duration_since(Instant::now()).as_secs_f64(),
                            "heartbeat failed; still running"
                        ),
                    }
                }
                _ = self.shutdown.reached(Phase::Abort), if stop.is_none() => {
                    control.cancel();
                    stop = Some(Stop::Shutdown);
                    tracing::info!("shutting down: cancelling the solve");
                }
            }
        };
        let wall_s = claimed_at.elapsed().as_secs_f64();
        match (outcome, stop) {
            (_, Some(s @ (Stop::LeaseLost | Stop::SweepCancelled))) => {
                tracing::info!(wall_s, reason = ?s, "solve stopped; work dropped");
                JobEnd::Dropped
            }
            (Ok(Ok(output)), _) => self.deliver(&lease, output, lease_end, wall_s).await,
            (Ok(Err(_)), Some(Stop::Shutdown)) => {
                self.fail(
                    &lease,
                    "worker stopped (signal) before the run finished".into(),
                    true,
                    lease_end,
                    true,
                )
                .await
            }
            (Ok(Err(f)), _) => {
                tracing::warn!(wall_s, error = %f, retryable = f.retryable(), "run failed");
                self.fail(&lease, f.to_string(), f.retryable(), lease_end, false)
                    .await
            }
            (Err(e), _) => {
                tracing::error!(error = %e, "solver thread panicked");
                self.fail(
                    &lease,
                    format!("solver panicked: {e}"),
                    true,
                    lease_end,
                    false,
                )
                .await
            }
        }
    }

    /// Give back a job leased while stopping.
    async fn hand_back(&self, lease: &ClaimResponse) -> JobEnd {
        let lease_end = Instant::now() + Duration::from_secs_f64(lease.lease_s.max(0.05));
        self.fail(
            lease,
            "worker stopping; job handed back unstarted".into(),
            true,
            lease_end,
            true,
        )
        .await
    }

    /// Keep posting `req` until the server answers or the lease has run out.
    async fn post_until<T, F, Fut>(
        &self,
        lease_end: Instant,
        what: &str,
        mut call: F,
    ) -> Option<Result<T, CallError>>
    where
        F: FnMut() -> Fut,
        Fut: std::future::Future<Output = Result<T, CallError>>,
    {
        let mut backoff = Backoff::new(
            self.config.backoff_base,
            self.config.backoff_max,
            self.seed(),
        );
        loop {
            match call().await {
                Err(CallError::Unreachable(e)) => {
                    let now = Instant::now();
                    // Past the lease the server has (or will have) requeued the job: stop.
                    // On abort keep trying only briefly; the lease expiry is the fallback.
                    let give_up = if self.shutdown.phase() == Phase::Abort {
                        lease_end.min(now + Duration::from_secs(2))
                    } else {
                        lease_end + Duration::from_secs(1)
                    };
                    if now >= give_up {
                        tracing::warn!(error = %e, "{what}: server unreachable until the lease ran out");
                        return None;
                    }
                    let d = backoff
                        .next_delay()
                        .min(give_up - now)
                        .max(Duration::from_millis(10));
                    if backoff.failures() == 1 || backoff.failures().is_multiple_of(10) {
                        tracing::warn!(
                            error = %e,
                            retry_in_s = d.as_secs_f64(),
                            lease_left_s = lease_end.saturating_duration_since(now).as_secs_f64(),
                            "{what}: server unreachable; keeping it and retrying"
                        );
                    }
                    tokio::time::sleep(d).await;
                }
                other => return Some(other),
            }
        }
    }

    async fn deliver(
        &self,
        lease: &ClaimResponse,
        output: RunOutput,
        lease_end: Instant,
        wall_s: f64,
    ) -> JobEnd {
        let peak = output.summary.peak_stress_mpa;
        let mut body = ResultRequest {
            lease_token: lease.lease_token.clone(),
            summary: output.summary,
            curve: output.curve,
            specimen_svg: output.specimen_svg,
        };
        let mut answer = self
            .post_until(lease_end, "result", || self.client.result(lease.job, &body))
            .await;
        // The picture is the only part of a result that may grow past the server's body limit:
        // rather than lose the result, post it again without the picture.
        if let Some(Err(CallError::Rejected { status: 413, .. })) = answer
            && body.specimen_svg.is_some()
        {
            let bytes = body.specimen_svg.take().map_or(0, |s| s.len());
            tracing::warn!(
                specimen_bytes = bytes,
                "result too large for the server; posting it without the specimen picture"
            );
            answer = self
                .post_until(lease_end, "result", || self.client.result(lease.job, &body))
                .await;
        }
        match answer {
            Some(Ok(r)) => {
                tracing::info!(
                    wall_s,
                    peak_stress_mpa = peak,
                    stored = r.stored,
                    "result delivered"
                );
                JobEnd::Delivered
            }
            Some(Err(e @ (CallError::Conflict { .. } | CallError::NotFound(_)))) => {
                tracing::warn!(reason = %e, "result refused; dropped (the job was re-leased or cancelled)");
                JobEnd::Dropped
            }
            Some(Err(e)) => {
                tracing::error!(error = %e, "result rejected; reporting the job as failed");
                self.fail(
                    lease,
                    format!("result rejected: {e}"),
                    false,
                    lease_end,
                    false,
                )
                .await
            }
            None => JobEnd::Undelivered,
        }
    }

    async fn fail(
        &self,
        lease: &ClaimResponse,
        message: String,
        retryable: bool,
        lease_end: Instant,
        handed_back: bool,
    ) -> JobEnd {
        let body = FailRequest {
            lease_token: lease.lease_token.clone(),
            message,
            retryable,
        };
        match self
            .post_until(lease_end, "fail", || self.client.fail(lease.job, &body))
            .await
        {
            Some(Ok(r)) => {
                tracing::info!(
                    retryable,
                    state = r.state.as_str(),
                    attempt = r.attempt,
                    message = %body.message,
                    "job reported as failed"
                );
                JobEnd::Failed { handed_back }
            }
            Some(Err(e)) => {
                tracing::warn!(error = %e, "failure report refused");
                JobEnd::Dropped
            }
            None => JobEnd::Undelivered,
        }
    }
}

/// Run [`pull`] on a fresh tokio runtime with SIGTERM/SIGINT handling (the CLI entry).
pub fn pull_blocking(config: PullConfig, runner: Arc<dyn Runner>) -> Result<PullReport, PullError> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| PullError::Config(format!("tokio runtime: {e}")))?;
    rt.block_on(async move {
        let shutdown = Shutdown::new();
        crate::shutdown::on_signals(shutdown.clone(), config.grace);
        pull(config, runner, shutdown).await
    })
}
