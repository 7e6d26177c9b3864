//! `grainfrac-worker run SCENE.json --out DIR [--threads N]`: one realization, locally, no
//! server (docs/design.md §2).
//!
//! Writes `DIR/summary.json`, `DIR/curve.csv`, `DIR/specimen.svg`, `DIR/cracks.svg` and, with
//! `output.hdf5`, `DIR/result.h5` + `DIR/result.xdmf` (the `hdf5` feature, on by default; a
//! build without it refuses such a scene). A scene that is rejected (parse, validation or
//! meshing) exits with code 2 naming the field and writes nothing, not even DIR.
//! Progress: a bar on a terminal (stderr), plain `tracing` log lines otherwise.

use std::fs;
use std::io::IsTerminal;
use std::time::{Duration, Instant};

use grainfrac_core::Scene;
use grainfrac_core::labtest::{Progress, RunError, RunOptions, run_scene};
use grainfrac_core::output::write_results;
use indicatif::{ProgressBar, ProgressStyle};

use crate::CliError;
use crate::cli::RunArgs;

/// Resolution of the progress bar (positions per run).
const BAR_LENGTH: u64 = 1000;
/// Log-line interval without a terminal.
const LOG_EVERY: Duration = Duration::from_secs(10);

/// Read and validate a scene file; every problem is bad input (exit 2).
pub fn load_scene(path: &std::path::Path) -> Result<Scene, CliError> {
    let text = fs::read_to_string(path).map_err(|e| {
        CliError::BadInput(format!("{}: cannot read the scene: {e}", path.display()))
    })?;
    Ok(Scene::from_json_str(&text)?)
}

/// Refuse a scene whose outputs this build cannot write (bad input, exit 2): `output.hdf5`
/// needs the `hdf5` feature, and finding out only after the run would waste it.
#[cfg(feature = "hdf5")]
pub fn check_outputs(_scene: &Scene) -> Result<(), CliError> {
    Ok(())
}

/// Refuse a scene whose outputs this build cannot write (bad input, exit 2): this build has no
/// `hdf5` feature, so `output.hdf5` must be off.
#[cfg(not(feature = "hdf5"))]
pub fn check_outputs(scene: &Scene) -> Result<(), CliError> {
    if scene.output.hdf5 {
        return Err(CliError::BadInput(
            "output.hdf5: this grainfrac-worker was built without HDF5 support (feature `hdf5`); \
             set output.hdf5 to false or use a build with the feature"
                .into(),
        ));
    }
    Ok(())
}

/// Log to stderr: `info` by default (`warn` under a progress bar); `RUST_LOG` overrides.
pub fn init_logging(quiet: bool) {
    let default = if quiet { "warn" } else { "info" };
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(default));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .try_init();
}

/// Run `run`.
pub fn run(args: &RunArgs) -> Result<(), CliError> {
    let scene = load_scene(&args.scene)?;
    check_outputs(&scene)?;
    let terminal = std::io::stderr().is_terminal();
    init_logging(terminal);
    if args.threads == 0 {
        return Err(CliError::BadInput("--threads: must be at least 1".into()));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()
        .map_err(|e| CliError::Failed(format!("thread pool: {e}")))?;

    let bar = terminal.then(|| {
        let b = ProgressBar::new(BAR_LENGTH);
        b.set_style(
            ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {percent:>3}% {msg}")
                .expect("a valid template")
                .progress_chars("=> "),
        );
        b
    });
    let mut last_log = Instant::now();
    let bar_ref = bar.clone();
    let progress = move |p: &Progress| {
        let msg = format!(
            "ε {:.5}  σ {:.1} MPa  peak {:.1} MPa  cracks {}",
            p.axial_strain, p.stress_mpa, p.peak_stress_mpa, p.broken
        );
        match &bar_ref {
            Some(b) => {
                b.set_position((p.fraction * BAR_LENGTH as f64) as u64);
                b.set_message(msg);
            }
            None => {
                if last_log.elapsed() >= LOG_EVERY {
                    last_log = Instant::now();
                    tracing::info!(
                        step = p.step,
                        done = format!("{:.0} %", 100.0 * p.fraction),
                        "{msg}"
                    );
                }
            }
        }
    };
    let options = RunOptions {
        progress: Some(Box::new(progress)),
        max_steps: args.max_steps,
        ..RunOptions::default()
    };
    let result = pool.install(|| run_scene(&scene, options));
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let result = match result {
        Ok(r) => r,
        Err(RunError::Scene(e)) => return Err(e.into()),
        Err(e) => return Err(CliError::Failed(e.to_string())),
    };
    let written = write_results(&args.out, &result, &scene)
        .map_err(|e| CliError::Failed(format!("{}: {e}", args.out.display())))?;
    let s = &result.summary;
    println!(
        "{}: peak {:.2} MPa at ε {:.5}, E {} GPa, ν {}, {} cracks, {} ({} steps, {:.1} s, {:.3e} element-steps/s) → {} files in {}",
        s.test,
        s.peak_stress_mpa,
        s.strain_at_peak,
        s.youngs_modulus_gpa
            .map_or("-".into(), |e| format!("{e:.2}")),
        s.poisson_ratio.map_or("-".into(), |n| format!("{n:.3}")),
        s.cracks.total,
        s.stopped_because,
        s.steps,
        s.wall_s,
        s.element_steps_per_s,
        written.len(),
        args.out.display()
    );
    Ok(())
}
