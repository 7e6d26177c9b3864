//! grainfrac-server: the sweep service. Researchers submit sweeps and read statistics over
//! REST; workers lease realizations from a SQLite-backed job queue over HTTP. This process is
//! the only one that touches the database.
//!
//! Layout: [`routes`] holds one module per resource (its routes, request/response types and
//! SQL); [`queue`] holds the queue's statements; [`expand`] and [`sampling`] turn axes into
//! points; [`stats`] is the numerics of the statistics endpoint.

#![warn(missing_docs)]

pub mod auth;
pub mod config;
pub mod dashboard;
pub mod db;
pub mod error;
pub mod expand;
pub mod extract;
pub mod local_workers;
pub mod metrics;
pub mod queue;
pub mod routes;
pub mod sampling;
pub mod stats;
pub mod writer;

use std::collections::HashMap;
use std::future::Future;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use tokio::net::TcpListener;

pub use config::Config;
pub use db::Db;
pub use error::AppError;

/// A sweep's statistics and the result generation they were computed at.
pub type CachedStats = (u64, Arc<routes::results::StatsResponse>);

/// Shared state of every handler.
#[derive(Clone)]
pub struct AppState {
    /// The database.
    pub db: Db,
    /// Group commit of the queue's writes (claim, heartbeat, result, fail, reaper).
    pub writer: writer::Writer,
    /// Queue timing.
    pub queue: queue::QueueConfig,
    /// Attempts given to new jobs.
    pub max_attempts: u32,
    /// Counters for `/metrics`.
    pub metrics: Arc<metrics::Metrics>,
    /// Cached statistics per sweep, tagged with the sweep's result generation.
    pub stats_cache: Arc<Mutex<HashMap<i64, CachedStats>>>,
    /// Results stored per sweep since start-up (bumped after each commit).
    pub generations: Arc<Mutex<HashMap<i64, u64>>>,
    /// Workers seen since the last flush to the `workers` table: name → (last seen, claims).
    pub workers_seen: Arc<Mutex<HashMap<String, (i64, u64)>>>,
    /// Each point's scene as JSON text cut where a job's seed and realization go, so a claim
    /// answers without parsing and re-serialising the scene.
    pub scene_templates: Arc<routes::jobs::SceneTemplates>,
}

impl AppState {
    /// The result generation of a sweep.
    pub fn generation(&self, sweep: i64) -> u64 {
        *self
            .generations
            .lock()
            .expect("generation lock")
            .get(&sweep)
            .unwrap_or(&0)
    }

    /// Note a worker's claim at `now`; written to the `workers` table by the reaper's next tick,
    /// so claims do not pay for it.
    pub fn worker_seen(&self, name: &str, now: i64, granted: bool) {
        let mut seen = self.workers_seen.lock().expect("workers lock");
        let e = seen.entry(name.to_string()).or_insert((now, 0));
        e.0 = e.0.max(now);
        e.1 += u64::from(granted);
    }

    /// Write the workers seen since the last flush.
    pub async fn flush_workers(&self) -> Result<(), sqlx::Error> {
        let seen: Vec<(String, i64, u64)> = {
            let mut map = self.workers_seen.lock().expect("workers lock");
            map.drain().map(|(k, (t, n))| (k, t, n)).collect()
        };
        if seen.is_empty() {
            return Ok(());
        }
        self.writer.record_workers(seen).await
    }

    /// Record that a result of `sweep` was committed.
    pub fn bump_generation(&self, sweep: i64) {
        *self
            .generations
            .lock()
            .expect("generation lock")
            .entry(sweep)
            .or_insert(0) += 1;
    }
}

/// Why the server would not start.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    /// Listening beyond loopback without tokens.
    #[error(
        "refusing to listen on {0} without authentication: set --submitter-token and \
         --worker-token (or GRAINFRAC_SUBMITTER_TOKEN / GRAINFRAC_WORKER_TOKEN), or listen on \
         127.0.0.1"
    )]
    Unprotected(std::net::SocketAddr),
    /// Database could not be opened or migrated.
    #[error("database {path}: {source}")]
    Db {
        /// The file.
        path: String,
        /// The error.
        source: sqlx::Error,
    },
    /// Socket trouble.
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

/// Build the application router over `state`.
pub fn router(state: AppState, config: &Config) -> Router {
    let submitter = auth::Required {
        token: config.submitter_token.clone(),
        who: "submitter",
    };
    let worker = auth::Required {
        token: config.worker_token.clone(),
        who: "worker",
    };
    let api = Router::new()
        .merge(
            routes::sweeps::routes()
                .merge(routes::results::routes())
                .layer(axum::middleware::from_fn_with_state(
                    submitter,
                    auth::require_token,
                )),
        )
        .merge(
            routes::jobs::routes().layer(axum::middleware::from_fn_with_state(
                worker,
                auth::require_token,
            )),
        )
        .merge(routes::ops::api_routes());
    Router::new()
        .nest("/api/v1", api)
        .merge(routes::ops::routes())
        .merge(dashboard::routes())
        .fallback(routes::ops::not_found)
        .layer(DefaultBodyLimit::max(config.max_body_bytes))
        .layer(
            tower_http::trace::TraceLayer::new_for_http().make_span_with(
                |req: &axum::http::Request<_>| {
                    tracing::info_span!("http", method = %req.method(), path = %req.uri().path())
                },
            ),
        )
        .with_state(state)
}

/// Run the server on `listener` until `shutdown` resolves, then finish in-flight requests,
/// stop the reaper and close the database.
pub async fn serve(
    config: Config,
    listener: TcpListener,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> Result<(), StartError> {
    let addr = listener.local_addr()?;
    if !addr.ip().is_loopback()
        && (config.submitter_token.is_none() || config.worker_token.is_none())
    {
        return Err(StartError::Unprotected(addr));
    }
    let db = Db::open(&config.db, config.read_connections)
        .await
        .map_err(|source| StartError::Db {
            path: config.db.display().to_string(),
            source,
        })?;
    let (writer_stop, writer_stopped) = tokio::sync::watch::channel(false);
    let (writer, writer_task) =
        writer::Writer::start(db.writer.clone(), config.queue(), writer_stopped);
    let state = AppState {
        db: db.clone(),
        writer,
        queue: config.queue(),
        max_attempts: config.max_attempts.max(1),
        metrics: Arc::new(metrics::Metrics::default()),
        stats_cache: Arc::default(),
        generations: Arc::default(),
        workers_seen: Arc::default(),
        scene_templates: Arc::default(),
    };
    let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
    let reaper = tokio::spawn(reaper(
        state.clone(),
        Duration::from_secs_f64(config.reap_interval_s.max(0.01)),
        stop_rx.clone(),
    ));
    let app = router(state, &config);
    tracing::info!(%addr, db = %config.db.display(), "grainfrac-server listening");
    let mut rx = stop_rx;
    // Local workers and --submit; on shutdown they drain before the HTTP server stops.
    let embedded = local_workers::start(&config, addr);
    tokio::spawn(async move {
        embedded.run_until(shutdown).await;
        let _ = stop_tx.send(true);
    });
    let result = axum::serve(listener, app)
        .with_graceful_shutdown(async move {
            let _ = rx.wait_for(|&v| v).await;
        })
        .await;
    let _ = reaper.await;
    // Every request is answered and the reaper has stopped: let the writer finish its queue.
    let _ = writer_stop.send(true);
    let _ = writer_task.await;
    db.close().await;
    tracing::info!("grainfrac-server stopped");
    result.map_err(StartError::Io)
}

/// Return expired leases to the queue every `every` until told to stop.
async fn reaper(state: AppState, every: Duration, mut stop: tokio::sync::watch::Receiver<bool>) {
    loop {
        if *stop.borrow() {
            let _ = state.flush_workers().await;
            return;
        }
        match reap_once(&state, db::now_ms()).await {
            Ok(r) if r.requeued + r.failed > 0 => {
                tracing::info!(
                    requeued = r.requeued,
                    failed = r.failed,
                    "expired leases reaped"
                );
            }
            Ok(_) => {}
            Err(e) => tracing::error!(error = %e, "reaper pass failed"),
        }
        if let Err(e) = state.flush_workers().await {
            tracing::error!(error = %e, "recording workers failed");
        }
        tokio::select! {
            _ = tokio::time::sleep(every) => {}
            _ = stop.changed() => {}
        }
    }
}

/// One reaper pass at `now`.
pub async fn reap_once(state: &AppState, now: i64) -> Result<queue::Reaped, sqlx::Error> {
    let r = state.writer.reap(now).await?;
    state.metrics.lease_expired(r.requeued + r.failed);
    Ok(r)
}
