//! Command-line arguments (clap derive). docs/design.md §2.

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
    /// One realization of a lab test: DIR/summary.json, curve.csv, specimen.svg, cracks.svg
    /// (+ result.h5).
    Run(RunArgs),
    /// Speed against error of the numerical knobs: DIR/study.csv, study.md, study.svg.
    Study(StudyArgs),
    /// Many realizations checked for energy growth and balance: DIR/soak.csv, soak.md, and
    /// the files of every failing run.
    Soak(SoakArgs),
    /// Mesh convergence over element sizes and realizations: DIR/converge.csv, converge.md,
    /// converge.svg.
    Converge(ConvergeArgs),
}

/// Arguments of `converge`.
#[derive(Debug, Args)]
pub struct ConvergeArgs {
    /// The scene (JSON, "version": 1): its seed, and its realization as the first one.
    pub scene: PathBuf,
    /// Output directory (created; not touched when a level's scene is rejected).
    #[arg(long)]
    pub out: PathBuf,
    /// Element sizes: the coarsest, then each `--ratio` times finer.
    #[arg(long, default_value_t = 4)]
    pub levels: usize,
    /// Refinement ratio between levels.
    #[arg(long, default_value_t = 1.25)]
    pub ratio: f64,
    /// Coarsest element size, mm (default: the scene's `mesh.element_size_mm`).
    #[arg(long)]
    pub coarsest_mm: Option<f64>,
    /// Realizations per level: the scene's `realization` and the ones after it.
    #[arg(long, default_value_t = 5)]
    pub realizations: u64,
    /// Runs at once.
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Solver threads per run.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Reuse runs this same build left in DIR (`DIR/h<size>_r<realization>/build.txt`).
    #[arg(long)]
    pub resume: bool,
    /// Run nothing: make the tables and the plot from the runs of the same scenes already in
    /// DIR, whichever build made them (a missing run is listed as not run).
    #[arg(long, conflicts_with = "resume")]
    pub tables_only: bool,
}

/// Arguments of `soak`.
#[derive(Debug, Args)]
pub struct SoakArgs {
    /// The scene (JSON, "version": 1); its `seed` and `realization` are replaced.
    pub scene: PathBuf,
    /// Output directory (created).
    #[arg(long)]
    pub out: PathBuf,
    /// Seeds to run: one (`2`) or an inclusive range (`2..5`).
    #[arg(long, default_value = "2")]
    pub seeds: String,
    /// Realizations 0..N of each seed.
    #[arg(long, default_value_t = 10)]
    pub realizations: u64,
    /// Runs at once.
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Solver threads per run.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// A run fails when its energy balance error exceeds this fraction at any energy monitor
    /// (with at least 1 % of the final work put in).
    #[arg(long, default_value_t = 0.005)]
    pub max_balance_error: f64,
}

/// Arguments of `study`.
#[derive(Debug, Args)]
pub struct StudyArgs {
    /// The reference scene (JSON, "version": 1).
    pub scene: PathBuf,
    /// Output directory (created; not touched when the scene is rejected).
    #[arg(long)]
    pub out: PathBuf,
    /// Solver threads per run.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Runs at once (each with `--threads` threads; keep jobs × threads ≤ cores for honest wall
    /// times).
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Further scenes to run and compare against the reference (e.g. the production defaults,
    /// which coarsen several knobs at once). Repeatable.
    #[arg(long)]
    pub compare: Vec<PathBuf>,
    /// Reuse a run whose `DIR/<knob>_<factor>/summary.json` is already there for the same scene,
    /// made by this same build of the worker (`DIR/<knob>_<factor>/build.txt` names it): an
    /// interrupted study goes on where it stopped, and a rebuilt solver runs everything again.
    #[arg(long)]
    pub resume: bool,
    /// Run every set-up on this many realizations (the reference's, then the next ones), each
    /// against the reference of the same realization; the table gives the rms and largest
    /// error over them. With more than one, run folders end in `_r<realization>`.
    #[arg(long, default_value_t = 1)]
    pub realizations: u64,
    /// Run only the reference and the `--compare` scenes, not the one-knob variants (for a
    /// reference too slow to vary every knob from).
    #[arg(long)]
    pub only_compare: bool,
    /// Run nothing: make the tables and the plot from the runs of the same scenes already in
    /// DIR, whichever build made them (a missing run is listed as not run). For a new table
    /// layout over old runs.
    #[arg(long, conflicts_with = "resume")]
    pub tables_only: bool,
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
    /// Server base URL, e.g. http://127.0.0.1:8080: lease realizations from it and run them.
    #[arg(long, env = "GRAINFRAC_SERVER")]
    pub server: Option<String>,
    /// Worker bearer token (the server's --worker-token).
    #[arg(long, env = "GRAINFRAC_WORKER_TOKEN", hide_env_values = true)]
    pub token: Option<String>,
    /// Jobs run at once (default: one per core).
    #[arg(long, env = "GRAINFRAC_CONCURRENCY")]
    pub concurrency: Option<usize>,
    /// Solver threads per job (default: the cores divided among the jobs, at least 1).
    #[arg(long, env = "GRAINFRAC_THREADS_PER_JOB")]
    pub threads_per_job: Option<usize>,
    /// Exit 0 once the queue has drained instead of waiting for work: nothing to lease and
    /// nothing queued, backing off or leased by other workers for --empty-wait-s. While jobs are
    /// leased elsewhere the worker stays, so a job requeued after its holder died is still run
    /// (bounded by --max-idle-s).
    #[arg(long)]
    pub until_empty: bool,
    /// With --until-empty: how long the queue must stay drained, seconds.
    #[arg(long, env = "GRAINFRAC_EMPTY_WAIT_S", default_value_t = 5.0)]
    pub empty_wait_s: f64,
    /// With --until-empty: seconds a slot may go without a job before it exits 0 anyway, even
    /// though jobs are still leased by other workers or backing off (it logs how many).
    #[arg(long, env = "GRAINFRAC_MAX_IDLE_S", default_value_t = 3600.0)]
    pub max_idle_s: f64,
    /// Pause between claims while the queue is empty, seconds (jittered ±25 %).
    #[arg(long, env = "GRAINFRAC_POLL_S", default_value_t = 2.0)]
    pub poll_s: f64,
    /// Heartbeat interval, seconds (default: a third of the server's lease).
    #[arg(long, env = "GRAINFRAC_HEARTBEAT_S")]
    pub heartbeat_s: Option<f64>,
    /// After SIGTERM/SIGINT: seconds running jobs may take to finish before they are cancelled
    /// and handed back to the queue. A second signal hands them back at once.
    #[arg(long, env = "GRAINFRAC_GRACE_S", default_value_t = 30.0)]
    pub grace_s: f64,
    /// Longest retry delay while the server is unreachable, seconds.
    #[arg(long, env = "GRAINFRAC_BACKOFF_MAX_S", default_value_t = 30.0)]
    pub backoff_max_s: f64,
    /// Worker name shown in results and logs (default: HOST-PID); slots append /N.
    #[arg(long, env = "GRAINFRAC_WORKER_NAME")]
    pub name: Option<String>,
    /// Log line format on stderr.
    #[arg(long, env = "GRAINFRAC_LOG_FORMAT", value_enum, default_value_t = crate::logging::LogFormat::Text)]
    pub log_format: crate::logging::LogFormat,
}
