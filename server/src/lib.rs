//! grainfrac-server: the sweep service. Researchers submit sweeps and read statistics over
//! REST; workers lease realizations from a SQLite-backed job queue over HTTP. This process is
//! the only one that touches the database.
//!
//! Layout: [`routes`] holds one module per resource (its routes, request/response types and
//! SQL); [`queue`] holds the queue's statements; [`expand`] and [`sampling`] turn axes into
//! points; [`stats`] is the numerics of the statistics endpoint.

pub mod auth;
pub mod config;
pub mod db;
pub mod error;
pub mod expand;
pub mod extract;
pub mod metrics;
pub mod queue;
pub mod routes;
pub mod sampling;
pub mod stats;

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

/// Shared state of every handler.
#[derive(Clone)]
pub struct AppState {
    /// The database.
    pub db: Db,
    /// Queue timing.
    pub queue: queue::QueueConfig,
    /// Attempts given to new jobs.
    pub max_attempts: u32,
    /// Counters for `/metrics`.
    pub metrics: Arc<metrics::Metrics>,
    /// Cached statistics per sweep, tagged with the sweep's result generation.
    pub stats_cache: Arc<Mutex<HashMap<i64, (u64, Arc<routes::results::StatsResponse>)>>>,
    /// Results stored per sweep since start-up (bumped after each commit).
    pub generations: Arc<Mutex<HashMap<i64, u64>>>,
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
    if config.local_workers > 0 {
        tracing::warn!(
            requested = config.local_workers,
            "--local-workers is not available yet: no workers were started; run \
             `grainfrac-worker --server http://{addr}` instead"
        );
    }
    let state = AppState {
        db: db.clone(),
        queue: config.queue(),
        max_attempts: config.max_attempts.max(1),
        metrics: Arc::new(metrics::Metrics::default()),
        stats_cache: Arc::default(),
        generations: Arc::default(),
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
    tokio::spawn(async move {
        shutdown.await;
        let _ = stop_tx.send(true);
    });
    let result = axum::serve(listener, app)
        .with_graceful_shutdown(async move {
            let _ = rx.wait_for(|&v| v).await;
        })
        .await;
    let _ = reaper.await;
    db.close().await;
    tracing::info!("grainfrac-server stopped");
    result.map_err(StartError::Io)
}

/// Return expired leases to the queue every `every` until told to stop.
async fn reaper(state: AppState, every: Duration, mut stop: tokio::sync::watch::Receiver<bool>) {
    let mut tick = tokio::time::interval(every);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        tokio::select! {
            _ = tick.tick() => {}
            _ = stop.wait_for(|&v| v) => return,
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
    }
}

/// One reaper pass at `now`.
pub async fn reap_once(state: &AppState, now: i64) -> Result<queue::Reaped, sqlx::Error> {
    let mut tx = state.db.begin_write().await?;
    let r = queue::reap(&mut tx, &state.queue, now).await?;
    tx.commit().await?;
    state.metrics.lease_expired(r.requeued + r.failed);
    Ok(r)
}
