//! `grainfrac-worker --server URL ...`: the flags turned into a [`PullConfig`] and the loop run
//! with the real FDEM core.

use std::sync::Arc;
use std::time::Duration;

use crate::CliError;
use crate::cli::PullArgs;
use crate::pull::{PullConfig, PullError, available_cores, pull_blocking};
use crate::runner::CoreRunner;

fn seconds(name: &str, v: f64) -> Result<Duration, CliError> {
    if v.is_finite() && v >= 0.0 {
        Ok(Duration::from_secs_f64(v))
    } else {
        Err(CliError::BadInput(format!(
            "{name}: give a number of seconds ≥ 0, not {v}"
        )))
    }
}

/// The pull-loop settings of a command line.
pub fn config(args: &PullArgs) -> Result<PullConfig, CliError> {
    let server = args
        .server
        .clone()
        .ok_or_else(|| CliError::BadInput("--server: give the server URL".into()))?;
    let mut c = PullConfig::new(server);
    let cores = available_cores();
    c.concurrency = args.concurrency.unwrap_or(cores);
    if c.concurrency == 0 {
        return Err(CliError::BadInput(
            "--concurrency: must be at least 1".into(),
        ));
    }
    c.threads_per_job = args
        .threads_per_job
        .unwrap_or((cores / c.concurrency).max(1));
    if c.threads_per_job == 0 {
        return Err(CliError::BadInput(
            "--threads-per-job: must be at least 1".into(),
        ));
    }
    c.token = args.token.clone().filter(|t| !t.is_empty());
    if let Some(n) = &args.name {
        c.name = n.clone();
    }
    c.until_empty = args.until_empty;
    c.empty_wait = seconds("--empty-wait-s", args.empty_wait_s)?;
    c.max_idle = seconds("--max-idle-s", args.max_idle_s)?;
    c.poll = seconds("--poll-s", args.poll_s)?.max(Duration::from_millis(10));
    c.heartbeat = args
        .heartbeat_s
        .map(|s| seconds("--heartbeat-s", s))
        .transpose()?;
    c.grace = seconds("--grace-s", args.grace_s)?;
    c.backoff_max = seconds("--backoff-max-s", args.backoff_max_s)?.max(c.backoff_base);
    Ok(c)
}

/// Run the pull loop; exit 0 when it stops normally (empty queue, signal).
pub fn run(args: &PullArgs) -> Result<(), CliError> {
    let config = config(args)?;
    crate::logging::init(args.log_format);
    match pull_blocking(config, Arc::new(CoreRunner)) {
        Ok(_) => Ok(()),
        Err(PullError::Config(m)) => Err(CliError::BadInput(m)),
        Err(e) => Err(CliError::Failed(e.to_string())),
    }
}
