//! grainfrac-server: the sweep service. Researchers submit sweeps and read statistics over
//! REST; workers lease realizations from a SQLite-backed job queue over HTTP. This process is
//! the only one that touches the database.
//!
//! Layout, in layers from the bottom; a module uses only modules of its own layer or below:
//! 1. [`db`] (the pools, time), [`error`], [`metrics`], [`auth`], [`extract`], [`canonical`]
//!    (canonical JSON and SHA-256 of a request);
//! 2. [`queue`] (one statement per operation; storing a result in [`queue::store`]), [`writer`]
//!    (the single writer: typed queue operations over group commit), [`results`] (stored
//!    results read back), [`sampling`] and [`expand`] (axes into points);
//! 3. [`stats`] (numerics and per-point assembly), [`csv`], [`scene_template`] and [`state`]
//!    (what every handler shares, caches included);
//! 4. [`routes`] (one module per resource: its handlers, query types and SQL) and
//!    [`dashboard`];
//! 5. [`config`] (flags), [`local_workers`] (the embedded pull loop and `--submit`) and this
//!    file (router, [`serve`], the reaper).

#![warn(missing_docs)]

pub mod auth;
pub mod canonical;
pub mod config;
pub mod csv;
pub mod dashboard;
pub mod db;
pub mod error;
pub mod expand;
pub mod extract;
pub mod local_workers;
pub mod metrics;
pub mod queue;
pub mod results;
pub mod routes;
pub mod sampling;
pub mod scene_template;
pub mod state;
pub mod stats;
pub mod writer;

use std::future::Future;
use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use tokio::net::TcpListener;

pub use config::Config;
pub use db::Db;
pub use error::AppError;
pub use state::AppState;

/// Why the server would not start.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    /// Listening beyond loopback without tokens (or with an empty one).
    #[error(
        "refusing to listen on {0} without authentication: set --submitter-token and \
         --worker-token to non-empty tokens (or GRAINFRAC_SUBMITTER_TOKEN / GRAINFRAC_WORKER_TOKEN), or listen on \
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
        token: config.submitter_token().map(str::to_string),
        who: "submitter",
    };
    let worker = auth::Required {
        token: config.worker_token().map(str::to_string),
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
        // After every route: axum's 405 is an empty body; this one is the JSON envelope (the
        // method router still adds `Allow`).
        .method_not_allowed_fallback(routes::ops::method_not_allowed)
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
        && (config.submitter_token().is_none() || config.worker_token().is_none())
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
