//! Command-line arguments (clap derive). SPEC.md "Commands".

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

/// grainfrac worker: local runs, meshing, and the pull loop against a server.
#[derive(Debug, Parser)]
#[command(name = "grainfrac-worker", version, about)]
pub struct Cli {
    /// What to do; without one, `--server` starts the pull loop.
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Pull-loop options (used when no subcommand is given).
    #[command(flatten)]
    pub pull: PullArgs,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Grains and mesh only: write DIR/mesh.json (statistics) and DIR/specimen.svg.
    Mesh(MeshArgs),
}

/// Arguments of `mesh`.
#[derive(Debug, Args)]
pub struct MeshArgs {
    /// The scene (JSON, "version": 1).
    pub scene: PathBuf,
    /// Output directory (created; not touched when the scene is rejected).
    #[arg(long)]
    pub out: PathBuf,
}

/// Arguments of the pull loop (`grainfrac-worker --server URL`).
#[derive(Debug, Args)]
pub struct PullArgs {
    /// Server base URL, e.g. http://127.0.0.1:8080.
    #[arg(long, global = false)]
    pub server: Option<String>,
    /// Worker bearer token.
    #[arg(long, env = "GRAINFRAC_WORKER_TOKEN")]
    pub token: Option<String>,
    /// Jobs run at once.
    #[arg(long, default_value_t = 1)]
    pub concurrency: usize,
    /// Exit when the queue is empty instead of waiting for more work.
    #[arg(long)]
    pub until_empty: bool,
}
