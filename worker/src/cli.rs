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
    /// One realization of a lab test: DIR/summary.json, curve.csv, specimen.svg (+ result.h5).
    Run(RunArgs),
    /// Speed against error of the numerical knobs: DIR/study.csv, study.md, study.svg.
    Study(StudyArgs),
}

/// Arguments of `study`.
#[derive(Debug, Args)]
pub struct StudyArgs {
    /// The reference scene (JSON, "version": 1).
    pub scene: PathBuf,
    /// Output directory (created; not touched when the scene is rejected).
    #[arg(long)]
    pub out: PathBuf,
    /// Solver threads.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
}

/// Arguments of `run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The scene (JSON, "version": 1).
    pub scene: PathBuf,
    /// Output directory (created; not touched when the scene is rejected).
    #[arg(long)]
    pub out: PathBuf,
    /// Solver threads (results are bit-identical for any count).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Stop after this many steps (`stopped_because = "max_steps"`): for timing and smoke runs.
    #[arg(long)]
    pub max_steps: Option<u64>,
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
