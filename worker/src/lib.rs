//! grainfrac-worker: the command line (`mesh`, later `run` and the `--server` pull loop).
//!
//! `main.rs` only parses arguments and exits with [`run_cli`]'s code; every command lives in
//! its own module with a `run(args) -> Result<(), CliError>` entry, so a new subcommand is one
//! enum variant and one module.

pub mod backoff;
pub mod batch;
pub mod cli;
pub mod client;
pub mod converge_cmd;
pub mod logging;
pub mod mesh_cmd;
pub mod pull;
pub mod pull_cmd;
pub mod run_cmd;
pub mod runner;
pub mod shutdown;
pub mod soak_cmd;
pub mod study_cmd;

use std::process::ExitCode;

pub use cli::{Cli, Command};

/// A failed command: what to print (one line) and which exit code to use.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CliError {
    /// The input is wrong (unknown field, impossible geometry, …): exit code 2, nothing written.
    #[error("{0}")]
    BadInput(String),
    /// Something else failed (an output directory that cannot be written, …): exit code 1.
    #[error("{0}")]
    Failed(String),
}

impl CliError {
    /// The process exit code of this error.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::BadInput(_) => 2,
            CliError::Failed(_) => 1,
        }
    }
}

impl From<grainfrac_core::SceneError> for CliError {
    fn from(e: grainfrac_core::SceneError) -> Self {
        if e.field.is_empty() {
            CliError::BadInput(e.message)
        } else {
            CliError::BadInput(format!("{}: {}", e.field, e.message))
        }
    }
}

/// Run a parsed command line; print a failure as one `error: …` line on stderr.
pub fn run_cli(cli: Cli) -> ExitCode {
    let result = match cli.command {
        Some(Command::Mesh(args)) => mesh_cmd::run(&args),
        Some(Command::Run(args)) => run_cmd::run(&args),
        Some(Command::Study(args)) => study_cmd::run(&args),
        Some(Command::Soak(args)) => soak_cmd::run(&args),
        Some(Command::Converge(args)) => converge_cmd::run(&args),
        None => match cli.pull.server {
            Some(_) => pull_cmd::run(&cli.pull),
            None => Err(CliError::BadInput(
                "nothing to do: give a subcommand (see --help) or --server URL".into(),
            )),
        },
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One line, whatever the message holds.
            eprintln!("error: {}", e.to_string().replace('\n', " "));
            ExitCode::from(e.exit_code())
        }
    }
}
