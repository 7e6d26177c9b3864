//! `grainfrac-worker`: local runs and the pull loop (see the README).

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    // First, before any simulation: a binary built for a newer CPU than this one says so.
    if let Err(e) = grainfrac_core::cpu::check() {
        eprintln!("error: {e}");
        return ExitCode::from(2);
    }
    grainfrac_worker::run_cli(grainfrac_worker::Cli::parse())
}
