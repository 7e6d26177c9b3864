//! `grainfrac-server`: the sweep API (see the README). Parses flags, sets up logging, binds the
//! socket and runs [`grainfrac_server::serve`] until SIGINT or SIGTERM.

use std::io::IsTerminal;

use clap::Parser;
use grainfrac_server::Config;

#[tokio::main]
async fn main() {
    // First: a binary built for a newer CPU than this one says so (the local workers run the
    // core in this process).
    if let Err(e) = grainfrac_core::cpu::check() {
        eprintln!("grainfrac-server: {e}");
        std::process::exit(2);
    }
    // Logs go to stderr, coloured only on a terminal: stdout is the `--exit-when-done` table.
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| "info,sqlx=warn,tower_http=info".into()),
        )
        .init();
    let config = Config::parse();
    let listener = match tokio::net::TcpListener::bind(config.listen).await {
        Ok(l) => l,
        Err(e) => {
            eprintln!("grainfrac-server: cannot listen on {}: {e}", config.listen);
            std::process::exit(2);
        }
    };
    if let Err(e) = grainfrac_server::serve(config, listener, shutdown_signal()).await {
        eprintln!("grainfrac-server: {e}");
        std::process::exit(2);
    }
    if grainfrac_server::local_workers::demo_failed() {
        std::process::exit(1);
    }
}

/// Resolves on SIGINT (Ctrl-C) or SIGTERM.
async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {}
        _ = term => {}
    }
    tracing::info!("shutdown signal received; finishing in-flight requests");
}
