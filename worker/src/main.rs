//! `grainfrac-worker`: local runs and the pull loop (see the README).

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    grainfrac_worker::run_cli(grainfrac_worker::Cli::parse())
}
