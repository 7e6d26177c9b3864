//! Log setup of the worker: `tracing` to stderr, human-readable or one JSON object per line
//! (`--log-format json`, for log shippers). Spans carry `job`, `sweep`, `attempt` and `worker`.

use std::io::IsTerminal;

use clap::ValueEnum;

/// How log lines look.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ValueEnum)]
pub enum LogFormat {
    /// `2026-01-01T00:00:00Z  INFO job{job=3}: result delivered ...`.
    #[default]
    Text,
    /// One JSON object per line with `timestamp`, `level`, `fields`, `span` and `spans`.
    Json,
}

/// Install the global subscriber (filter from `RUST_LOG`, default `info`). A second call is a
/// no-op, so embedding code that already set one up keeps its own.
pub fn init(format: LogFormat) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| "info,reqwest=warn,hyper=warn".into());
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        // Colour codes only for a person at a terminal, never into a file or a pipe.
        .with_ansi(std::io::stderr().is_terminal());
    let _ = match format {
        LogFormat::Text => builder.try_init(),
        LogFormat::Json => builder.json().with_current_span(true).try_init(),
    };
}
