//! `grainfrac-worker soak SCENE.json --out DIR [--seeds A..B] [--realizations N] [--jobs J]`:
//! many realizations of one scene, each checked for what an unattended Monte Carlo service
//! cannot see (docs/design.md §2, docs/physics.md §6.3, §7.8).
//!
//! Every run carries an [`EnergyTrace`]: at each energy monitor (every `energy_interval` steps)
//! it records the budget, the change of every term since the previous monitor (the largest is a
//! term's *jump*) and the balance error. A run **passes** when it ends by `post_peak_drop` or
//! `max_axial_strain` and its balance error stays at or below `--max-balance-error` (0.5 %) at
//! every monitor whose work put in is at least 1 % of the run's final work (before that both
//! sides of the budget are round-off). Its *first anomaly* is the first such monitor above the
//! limit, or the step the solver's energy check fired.
//!
//! Writes `DIR/soak.csv` and `DIR/soak.md` (one row per run: seed, realization, stop reason,
//! peak, balance error at the end and its maximum, kinetic over external work before the peak,
//! the largest jump of each energy term, the first anomaly, wall time) and, for every failing
//! run, its result files in `DIR/seed<S>_r<R>/` with `anomaly.txt` and `energy.csv` (the budget
//! at every monitor). Exits 1 when a run failed, after writing everything.

use std::fmt::Write as _;
use std::fs;
use std::time::Instant;

use grainfrac_core::labtest::curve::ENERGY_CHECK_MIN_WORK_FRACTION;
use grainfrac_core::labtest::{RunOptions, run_scene};
use grainfrac_core::output::write_results;
use grainfrac_core::solver::{Control, Hook, Solver, SolverError};
use grainfrac_core::summary::{EnergyBudget, StopReason, Summary};

use crate::CliError;
use crate::batch::run_parallel;
use crate::cli::SoakArgs;
use crate::run_cmd::{check_outputs, init_logging, load_scene};

/// The energy terms in the order of the tables.
pub const TERMS: [&str; 7] = [
    "external", "strain", "kinetic", "damping", "fracture", "friction", "contact",
];

fn terms(b: &EnergyBudget) -> [f64; 7] {
    [
        b.external_j,
        b.strain_j,
        b.kinetic_j,
        b.damping_j,
        b.fracture_j,
        b.friction_j,
        b.contact_j,
    ]
}

/// One energy monitor of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Monitor {
    /// Its step.
    pub step: u64,
    /// Work put in: external work plus the initial energy, J.
    pub input_j: f64,
    /// Its balance error.
    pub balance_error: f64,
    /// The budget's terms in [`TERMS`] order, J.
    pub terms: [f64; 7],
}

/// A solver hook that records the energy budget at every monitor (it only observes).
#[derive(Debug, Clone, Default)]
pub struct EnergyTrace {
    /// Every monitor, in order.
    pub monitors: Vec<Monitor>,
    /// The step at which the solver's energy check fired, if it did.
    pub energy_growth_step: Option<u64>,
}

impl EnergyTrace {
    fn record(&mut self, s: &Solver) {
        let step = s.energy_step();
        if self.monitors.last().map(|m| m.step) == Some(step) {
            return;
        }
        let b = s.energy();
        self.monitors.push(Monitor {
            step,
            input_j: b.external_j + s.initial_energy_j(),
            balance_error: b.balance_error,
            terms: terms(&b),
        });
    }

    /// The largest change of each term ([`TERMS`] order) between two consecutive monitors, J,
    /// with the step of the later one (0 J at step 0 when there are fewer than two).
    pub fn jumps(&self) -> [(f64, u64); 7] {
        let mut out = [(0.0, 0); 7];
        for w in self.monitors.windows(2) {
            for (k, jump) in out.iter_mut().enumerate() {
                let d = (w[1].terms[k] - w[0].terms[k]).abs();
                if d > jump.0 {
                    *jump = (d, w[1].step);
                }
            }
        }
        out
    }

    /// The monitors that count: work put in at least 1 % of the last monitor's (the curve's
    /// rule, [`ENERGY_CHECK_MIN_WORK_FRACTION`]).
    fn counted(&self) -> impl Iterator<Item = &Monitor> {
        let floor = self.monitors.last().map_or(f64::INFINITY, |m| {
            ENERGY_CHECK_MIN_WORK_FRACTION * m.input_j
        });
        self.monitors
            .iter()
            .filter(move |m| m.input_j > 0.0 && m.input_j >= floor)
    }

    /// The largest balance error of the monitors that count.
    pub fn max_balance_error(&self) -> f64 {
        self.counted().map(|m| m.balance_error).fold(0.0, f64::max)
    }

    /// The step of the first monitor that counts with a balance error above `limit`, or of the
    /// energy check's firing, whichever came first.
    pub fn first_anomaly(&self, limit: f64) -> Option<u64> {
        let over = self
            .counted()
            .find(|m| m.balance_error > limit)
            .map(|m| m.step);
        match (over, self.energy_growth_step) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }
}

impl Hook for EnergyTrace {
    fn end_of_step(&mut self, s: &Solver) -> Control {
        self.record(s);
        Control::Continue
    }

    fn energy_growth(&mut self, s: &Solver, _error: &SolverError) -> Option<StopReason> {
        self.record(s);
        self.energy_growth_step.get_or_insert(s.energy_step());
        None
    }
}

/// One row of the soak table.
#[derive(Debug, Clone)]
pub struct SoakRow {
    /// Scene seed.
    pub seed: u64,
    /// Realization.
    pub realization: u64,
    /// The summary, or why the run failed to produce one.
    pub summary: Result<Summary, String>,
    /// Its energy trace.
    pub trace: EnergyTrace,
    /// Wall time, s.
    pub wall_s: f64,
}

impl SoakRow {
    /// Whether the run ended cleanly with its books closed.
    pub fn passed(&self, limit: f64) -> bool {
        match &self.summary {
            Ok(s) => {
                matches!(
                    s.stopped_because,
                    StopReason::PostPeakDrop | StopReason::MaxAxialStrain
                ) && self.trace.first_anomaly(limit).is_none()
            }
            Err(_) => false,
        }
    }
}

/// The seeds of `--seeds`: `A` or `A..B` (inclusive).
pub fn parse_seeds(text: &str) -> Result<Vec<u64>, CliError> {
    let bad = || CliError::BadInput(format!("--seeds: expected A or A..B, got {text:?}"));
    let (a, b) = match text.split_once("..") {
        Some((a, b)) => (a.trim(), b.trim()),
        None => (text.trim(), text.trim()),
    };
    let (a, b): (u64, u64) = (a.parse().map_err(|_| bad())?, b.parse().map_err(|_| bad())?);
    if b < a {
        return Err(bad());
    }
    Ok((a..=b).collect())
}

/// Run `soak`.
pub fn run(args: &SoakArgs) -> Result<(), CliError> {
    let scene = load_scene(&args.scene)?;
    check_outputs(&scene)?;
    let seeds = parse_seeds(&args.seeds)?;
    if args.realizations == 0 || args.jobs == 0 || args.threads == 0 {
        return Err(CliError::BadInput(
            "--realizations, --jobs and --threads: must be at least 1".into(),
        ));
    }
    if !(args.max_balance_error > 0.0 && args.max_balance_error.is_finite()) {
        return Err(CliError::BadInput(
            "--max-balance-error: must be a positive number".into(),
        ));
    }
    init_logging(false);
    let failed = |e: std::io::Error| CliError::Failed(format!("{}: {e}", args.out.display()));
    fs::create_dir_all(&args.out).map_err(failed)?;
    let plan: Vec<(u64, u64)> = seeds
        .iter()
        .flat_map(|&s| (0..args.realizations).map(move |r| (s, r)))
        .collect();
    let write_error = std::sync::Mutex::new(None::<String>);
    let rows = run_parallel(plan.len(), args.jobs, args.threads, |i| {
        let (seed, realization) = plan[i];
        let mut s = scene.clone();
        (s.seed, s.realization) = (seed, realization);
        let mut trace = EnergyTrace::default();
        let t0 = Instant::now();
        let result = run_scene(
            &s,
            RunOptions {
                observers: vec![&mut trace],
                ..RunOptions::default()
            },
        );
        let wall_s = t0.elapsed().as_secs_f64();
        let row = SoakRow {
            seed,
            realization,
            summary: result
                .as_ref()
                .map(|r| r.summary.clone())
                .map_err(|e| e.to_string()),
            trace,
            wall_s,
        };
        tracing::info!(
            seed,
            realization,
            passed = row.passed(args.max_balance_error),
            "soak run"
        );
        if !row.passed(args.max_balance_error) {
            let dir = args.out.join(format!("seed{seed}_r{realization}"));
            let written = fs::create_dir_all(&dir)
                .map_err(|e| e.to_string())
                .and_then(|_| match &result {
                    Ok(r) => write_results(&dir, r, &s)
                        .map(|_| ())
                        .map_err(|e| e.to_string()),
                    Err(_) => Ok(()),
                })
                .and_then(|_| {
                    fs::write(
                        dir.join("anomaly.txt"),
                        anomaly(&row, args.max_balance_error),
                    )
                    .and_then(|_| fs::write(dir.join("energy.csv"), energy_csv(&row.trace)))
                    .map_err(|e| e.to_string())
                });
            if let Err(e) = written {
                *write_error.lock().unwrap() = Some(format!("{}: {e}", dir.display()));
            }
        }
        row
    })
    .map_err(CliError::Failed)?;
    if let Some(e) = write_error.into_inner().unwrap() {
        return Err(CliError::Failed(e));
    }
    fs::write(
        args.out.join("soak.csv"),
        soak_csv(&rows, args.max_balance_error),
    )
    .map_err(failed)?;
    let md = soak_markdown(&rows, args.max_balance_error);
    fs::write(args.out.join("soak.md"), &md).map_err(failed)?;
    print!("{md}");
    let bad = rows
        .iter()
        .filter(|r| !r.passed(args.max_balance_error))
        .count();
    if bad > 0 {
        return Err(CliError::Failed(format!(
            "{bad} of {} runs failed; their files are in {}",
            rows.len(),
            args.out.display()
        )));
    }
    Ok(())
}

/// `energy.csv` of a failing run: every monitor's step, work put in, terms and balance error.
pub fn energy_csv(trace: &EnergyTrace) -> String {
    let mut out = String::from("step,input_j");
    for t in TERMS {
        let _ = write!(out, ",{t}_j");
    }
    out.push_str(",balance_error\n");
    for m in &trace.monitors {
        let _ = write!(out, "{},{:e}", m.step, m.input_j);
        for v in m.terms {
            let _ = write!(out, ",{v:e}");
        }
        let _ = writeln!(out, ",{:e}", m.balance_error);
    }
    out
}

/// `anomaly.txt` of a failing run.
fn anomaly(row: &SoakRow, limit: f64) -> String {
    let mut out = format!(
        "seed {} realization {}\nfirst anomaly at step {}\nlargest balance error {:.6}\n",
        row.seed,
        row.realization,
        row.trace
            .first_anomaly(limit)
            .map_or("-".into(), |s| s.to_string()),
        row.trace.max_balance_error()
    );
    match &row.summary {
        Ok(s) => {
            let _ = writeln!(out, "stopped because {}", s.stopped_because);
        }
        Err(e) => {
            let _ = writeln!(out, "failed: {e}");
        }
    }
    for (name, (j, step)) in TERMS.iter().zip(row.trace.jumps()) {
        let _ = writeln!(out, "largest {name} jump {j:.6e} J at step {step}");
    }
    out
}

/// The columns every table row has, as text: `(seed, realization, passed, stop, peak, end
/// error, max error, kinetic ratio, jumps, first anomaly, wall)`.
fn cells(r: &SoakRow, limit: f64) -> Vec<String> {
    let (stop, peak, end, kin) = match &r.summary {
        Ok(s) => (
            s.stopped_because.to_string(),
            format!("{:.2}", s.peak_stress_mpa),
            format!("{:.5}", s.energy.balance_error),
            format!("{:.4}", s.max_kinetic_ratio_before_peak),
        ),
        Err(e) => (
            format!("error: {}", e.replace([',', '|', '\n'], " ")),
            String::new(),
            String::new(),
            String::new(),
        ),
    };
    let mut c = vec![
        r.seed.to_string(),
        r.realization.to_string(),
        if r.passed(limit) { "yes" } else { "no" }.to_string(),
        stop,
        peak,
        end,
        format!("{:.5}", r.trace.max_balance_error()),
        kin,
    ];
    c.extend(r.trace.jumps().iter().map(|(j, _)| format!("{j:.3e}")));
    c.push(
        r.trace
            .first_anomaly(limit)
            .map_or(String::new(), |s| s.to_string()),
    );
    c.push(format!("{:.1}", r.wall_s));
    c
}

fn header() -> Vec<String> {
    let mut h: Vec<String> = [
        "seed",
        "realization",
        "passed",
        "stopped_because",
        "peak_stress_mpa",
        "balance_error_end",
        "balance_error_max",
        "kinetic_ratio_before_peak",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    h.extend(TERMS.iter().map(|t| format!("max_jump_{t}_j")));
    h.push("first_anomaly_step".into());
    h.push("wall_s".into());
    h
}

/// `soak.csv`.
pub fn soak_csv(rows: &[SoakRow], limit: f64) -> String {
    let mut out = header().join(",");
    out.push('\n');
    for r in rows {
        out.push_str(&cells(r, limit).join(","));
        out.push('\n');
    }
    out
}

/// `soak.md`: the table and a line of totals.
pub fn soak_markdown(rows: &[SoakRow], limit: f64) -> String {
    let h = header();
    let mut out = format!("| {} |\n|{}\n", h.join(" | "), "---|".repeat(h.len()));
    for r in rows {
        let _ = writeln!(out, "| {} |", cells(r, limit).join(" | "));
    }
    let passed = rows.iter().filter(|r| r.passed(limit)).count();
    let worst = rows
        .iter()
        .map(|r| r.trace.max_balance_error())
        .fold(0.0, f64::max);
    let _ = writeln!(
        out,
        "\n{passed} of {} runs passed (stop by post_peak_drop or max_axial_strain, balance error ≤ {:.2} % throughout); largest balance error {:.3} %.",
        rows.len(),
        100.0 * limit,
        100.0 * worst
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_are_one_or_an_inclusive_range() {
        assert_eq!(parse_seeds("2").unwrap(), vec![2]);
        assert_eq!(parse_seeds("2..4").unwrap(), vec![2, 3, 4]);
        for bad in ["", "a", "4..2", "1..x"] {
            let e = parse_seeds(bad).unwrap_err().to_string();
            assert!(e.starts_with("--seeds:"), "{e}");
        }
    }

    #[test]
    fn anomalies_skip_the_start_and_take_the_earliest_cause() {
        let mut t = EnergyTrace::default();
        for (step, input, err) in [
            (0, 0.0, 0.9),
            (100, 0.001, 0.5),
            (200, 1.0, 0.001),
            (300, 2.0, 0.007),
            (400, 3.0, 0.002),
        ] {
            t.monitors.push(Monitor {
                step,
                input_j: input,
                balance_error: err,
                terms: [0.0; 7],
            });
        }
        assert_eq!(t.max_balance_error(), 0.007);
        assert_eq!(t.first_anomaly(0.005), Some(300));
        assert_eq!(t.first_anomaly(0.01), None);
        assert_eq!(t.jumps(), [(0.0, 0); 7], "no terms, no jumps");
        t.monitors[2].terms[4] = 3.0;
        t.monitors[3].terms[4] = 2.0;
        assert_eq!(t.jumps()[4], (3.0, 200));
        t.energy_growth_step = Some(250);
        assert_eq!(t.first_anomaly(0.005), Some(250));
        assert_eq!(t.first_anomaly(0.01), Some(250));
    }
}
