//! `grainfrac-worker study SCENE.json --out DIR [--threads N]`: speed against error of the
//! numerical knobs (docs/physics.md §6: "mass scaling is allowed only where the speed-vs-error study
//! shows its cost").
//!
//! The scene itself is the **reference** (treat it as the finest, slowest, most accurate set-up
//! you would trust). Each variant changes one knob from the reference, same seed and
//! realization:
//!
//! | axis | variants |
//! |---|---|
//! | `mesh.element_size_mm` | ×1.25 (capped by the scene's size rules) |
//! | `loading.platen_velocity_m_s` | ×2, ×4, ×8 |
//! | `numerics.time_step_safety` | ×1.6 (at most 0.9; the granite reference 0.5 becomes the default 0.8) |
//! | `numerics.mass_scaling` | ×4 |
//! | `numerics.selective_mass_scaling` | q = 0.1, 0.2 (set, not scaled) |
//! | `numerics.penalty_factor` | ×0.5 |
//!
//! `--compare SCENE` adds runs of other scenes (same comparison), typically the production
//! defaults, which coarsen several knobs at once; they run on the reference's seed and
//! realization whatever their files name, so every set-up sees the same grain structures.
//! `--only-compare` leaves the one-knob variants out (for a reference too slow to vary each knob
//! from, such as the converged one). `--realizations N` runs every set-up on the reference's
//! realization and the N − 1 after it, each measured against the reference of its own
//! realization: a statistic from one grain structure is an anecdote.
//!
//! For every run: wall time, element-steps (a cost that does not depend on the machine) and the
//! signed errors against the reference: relative in Young's modulus, peak stress, the
//! broken-joint count at the stop and at the peak, CI and CD, and absolute in the share of
//! grain-boundary joints at the peak (docs/physics.md §8.7: the stop is the most rate-sensitive
//! moment; the peak is defined). Per set-up the table gives the mean (the bias), the rms and the
//! largest error over the realizations, and whether the set-up is on the front: no other is at
//! most as costly and at most as wrong (rms) in peak and in cracks at the peak. Writes
//! `DIR/study.csv` (one line per run), `DIR/study.md` (one line per set-up), `DIR/study.svg` (rms
//! error against element-steps, one panel per quantity) and every run's own result files in
//! `DIR/<axis>_<factor>/` (`…_r<realization>` with several realizations). A
//! variant the scene rules reject (e.g. an element size too coarse for the grains) is skipped
//! with a note; a run that fails is reported as failed. `--resume` reuses the runs an earlier
//! study of the same scenes left in DIR, made by this very build (`<run>/build.txt`). `--jobs N`
//! runs N at once; each run is deterministic on its own, so the results do not depend on N (wall
//! times do, when N × threads exceeds the cores).

use std::fmt::Write as _;
use std::fs;
use std::path::PathBuf;
use std::sync::Mutex;

use grainfrac_core::Scene;
use grainfrac_core::labtest::{RunOptions, run_scene};
use grainfrac_core::output::write_results;
use grainfrac_core::summary::Summary;

use crate::CliError;
use crate::batch::run_parallel;
use crate::cli::StudyArgs;
use crate::run_cmd::{check_outputs, init_logging, load_scene};

/// How a knob is varied.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Variation {
    /// Multiply the reference value by each factor.
    Factors(&'static [f64]),
    /// Set each value (the "factor" column then holds the value too).
    Values(&'static [f64]),
}

/// The knobs and how each is varied. One or a few steps per knob: at full size every run costs
/// about a minute, and the reference several.
pub const AXES: [(&str, Variation); 6] = [
    ("mesh.element_size_mm", Variation::Factors(&[1.25])),
    (
        "loading.platen_velocity_m_s",
        Variation::Factors(&[2.0, 4.0, 8.0]),
    ),
    ("numerics.time_step_safety", Variation::Factors(&[1.6])),
    ("numerics.mass_scaling", Variation::Factors(&[4.0])),
    (
        "numerics.selective_mass_scaling",
        Variation::Values(&[0.1, 0.2]),
    ),
    ("numerics.penalty_factor", Variation::Factors(&[0.5])),
];

/// Axis name of the `--compare` rows.
pub const COMPARE: &str = "compare";

/// Axis name of the reference rows.
pub const REFERENCE: &str = "reference";

/// One run of the study.
#[derive(Debug, Clone)]
pub struct StudyRow {
    /// Dotted path of the knob (`reference` for the reference run, `compare` for `--compare`).
    pub axis: String,
    /// Factor applied to the reference value (the value itself for [`Variation::Values`]).
    pub factor: f64,
    /// The knob's value in this run.
    pub value: f64,
    /// The realization it ran (the reference's seed throughout).
    pub realization: u64,
    /// The run's summary (None when it failed or was skipped).
    pub summary: Option<Summary>,
    /// Why it has no summary (or, for `compare`, which scene it was).
    pub note: String,
}

impl StudyRow {
    /// Whether `self` and `other` are runs of the same set-up (on any realization).
    fn same_setup(&self, other: &StudyRow) -> bool {
        self.axis == other.axis
            && self.factor == other.factor
            && (self.axis != COMPARE || self.note == other.note)
    }
}

fn get_mut<'a>(v: &'a mut serde_json::Value, path: &str) -> &'a mut serde_json::Value {
    path.split('.').fold(v, |v, k| &mut v[k])
}

/// One planned run: (axis, factor, value, realization, output folder name, scene or why it was
/// rejected, note).
struct Planned {
    axis: String,
    factor: f64,
    value: f64,
    realization: u64,
    name: String,
    scene: Result<Scene, String>,
    note: String,
}

/// The variants of the reference, in table order (none with `only_reference`), on the
/// reference's own realization.
fn plan(scene: &Scene, only_reference: bool) -> Vec<Planned> {
    let base = scene.to_value();
    let mut out = vec![Planned {
        axis: REFERENCE.into(),
        factor: 1.0,
        value: 0.0,
        realization: scene.realization,
        name: REFERENCE.into(),
        scene: Ok(scene.clone()),
        note: String::new(),
    }];
    if only_reference {
        return out;
    }
    for (axis, variation) in AXES {
        let reference = get_mut(&mut base.clone(), axis).as_f64().unwrap_or(0.0);
        let (factors, set) = match variation {
            Variation::Factors(f) => (f, false),
            Variation::Values(v) => (v, true),
        };
        for &f in factors {
            let mut x = if set { f } else { reference * f };
            if axis == "numerics.time_step_safety" {
                x = x.min(0.9);
            }
            if set && x == reference {
                continue;
            }
            let mut v = base.clone();
            *get_mut(&mut v, axis) = x.into();
            out.push(Planned {
                axis: axis.to_string(),
                factor: f,
                value: x,
                realization: scene.realization,
                name: format!("{}_{}", axis.rsplit('.').next().unwrap_or(axis), f),
                scene: Scene::from_value(&v).map_err(|e| e.to_string()),
                note: String::new(),
            });
        }
    }
    out
}

/// `scene` on the grain structure of `seed`, `realization`.
fn on_structure(scene: &Scene, seed: u64, realization: u64) -> Result<Scene, String> {
    let mut v = scene.to_value();
    v["seed"] = seed.into();
    v["realization"] = realization.into();
    Scene::from_value(&v).map_err(|e| e.to_string())
}

/// Run `study`.
pub fn run(args: &StudyArgs) -> Result<(), CliError> {
    let scene = load_scene(&args.scene)?;
    check_outputs(&scene)?;
    if args.realizations == 0 {
        return Err(CliError::BadInput(
            "--realizations: must be at least 1".into(),
        ));
    }
    let mut setups = plan(&scene, args.only_compare);
    for (i, path) in args.compare.iter().enumerate() {
        let other = load_scene(path)?;
        check_outputs(&other)?;
        setups.push(Planned {
            axis: COMPARE.into(),
            factor: 1.0,
            value: 0.0,
            realization: scene.realization,
            name: format!("compare_{i}"),
            scene: Ok(other),
            note: path.display().to_string(),
        });
    }
    // Every set-up on every realization, set-up by set-up (the slow reference runs first), on
    // the reference's grain structures whatever seed a compare file names.
    let mut planned = Vec::new();
    for p in setups {
        for k in 0..args.realizations {
            let realization = scene.realization + k;
            planned.push(Planned {
                axis: p.axis.clone(),
                name: if args.realizations == 1 {
                    p.name.clone()
                } else {
                    format!("{}_r{realization}", p.name)
                },
                scene: p
                    .scene
                    .clone()
                    .and_then(|s| on_structure(&s, scene.seed, realization)),
                realization,
                note: p.note.clone(),
                ..p
            });
        }
    }
    init_logging(false);
    if args.threads == 0 || args.jobs == 0 {
        return Err(CliError::BadInput(
            "--threads and --jobs: must be at least 1".into(),
        ));
    }
    let failed = |e: std::io::Error| CliError::Failed(format!("{}: {e}", args.out.display()));
    fs::create_dir_all(&args.out).map_err(failed)?;
    let build = build_id()?;
    let build = build.as_str();

    let write_error = Mutex::new(None::<String>);
    let out_dirs: Vec<PathBuf> = planned.iter().map(|p| args.out.join(&p.name)).collect();
    let rows = run_parallel(planned.len(), args.jobs, args.threads, |i| {
        let p = &planned[i];
        let row = |summary, note| StudyRow {
            axis: p.axis.clone(),
            factor: p.factor,
            value: p.value,
            realization: p.realization,
            summary,
            note,
        };
        let previous = match &p.scene {
            Ok(s) if args.tables_only => summary_in(&out_dirs[i], s),
            Ok(s) if args.resume => previous_run(&out_dirs[i], s, build),
            _ => None,
        };
        match &p.scene {
            Err(e) => row(None, format!("skipped: {e}")),
            Ok(_) if args.tables_only && previous.is_none() => row(None, "not run".into()),
            Ok(_) if previous.is_some() => {
                tracing::info!(axis = p.axis.as_str(), factor = p.factor, "reused");
                row(previous, p.note.clone())
            }
            Ok(s) => {
                tracing::info!(axis = p.axis.as_str(), factor = p.factor, "study run");
                match run_and_write(s, &out_dirs[i], build, &write_error) {
                    Ok(summary) => row(Some(summary), p.note.clone()),
                    Err(e) => row(None, e),
                }
            }
        }
    })
    .map_err(CliError::Failed)?;
    if let Some(e) = write_error.into_inner().unwrap() {
        return Err(CliError::Failed(e));
    }
    if let Some(r) = rows
        .iter()
        .find(|r| r.axis == REFERENCE && r.summary.is_none())
    {
        return Err(CliError::Failed(format!(
            "the reference run of realization {} failed: {}",
            r.realization, r.note
        )));
    }
    fs::write(args.out.join("study.csv"), study_csv(&rows)).map_err(failed)?;
    let md = study_markdown(&rows);
    fs::write(args.out.join("study.md"), &md).map_err(failed)?;
    fs::write(args.out.join("study.svg"), study_svg(&rows)).map_err(failed)?;
    print!("{md}");
    Ok(())
}

/// Runs `scene` and writes its result files and [`BUILD_FILE`] (naming `build`) into `dir`:
/// its summary, or "failed: …" when the run failed. A write error does not lose the summary:
/// it goes to `write_error` (the last one kept), for the caller to report once every run is
/// done.
pub(crate) fn run_and_write(
    scene: &Scene,
    dir: &std::path::Path,
    build: &str,
    write_error: &Mutex<Option<String>>,
) -> Result<Summary, String> {
    let r = run_scene(scene, RunOptions::default()).map_err(|e| format!("failed: {e}"))?;
    let written = write_results(dir, &r, scene)
        .map_err(|e| e.to_string())
        .and_then(|_| fs::write(dir.join(BUILD_FILE), build).map_err(|e| e.to_string()));
    if let Err(e) = written {
        *write_error.lock().unwrap() = Some(format!("{}: {e}", dir.display()));
    }
    Ok(r.summary)
}

/// The summary a previous study left in `dir`, when this same build (its [`build_id`], which
/// names the core version too) ran `scene` there.
pub(crate) fn previous_run(dir: &std::path::Path, scene: &Scene, build: &str) -> Option<Summary> {
    if fs::read_to_string(dir.join(BUILD_FILE)).ok()? != build {
        return None;
    }
    summary_in(dir, scene)
}

/// The summary of a run of `scene` in `dir`, whichever build made it.
pub(crate) fn summary_in(dir: &std::path::Path, scene: &Scene) -> Option<Summary> {
    let text = fs::read_to_string(dir.join("summary.json")).ok()?;
    let summary: Summary = serde_json::from_str(&text).ok()?;
    (summary.scene == scene.to_value()).then_some(summary)
}

/// The file in a run's directory that names the build that made it (see `build_id`).
pub const BUILD_FILE: &str = "build.txt";

/// What identifies this build of the worker for `--resume`: the core version and a hash of
/// the executable itself. The crate version alone did not change when the solver did, so a
/// rebuilt worker would have reused runs of the old solver.
pub(crate) fn build_id() -> Result<String, CliError> {
    use std::hash::Hasher;
    let exe = std::env::current_exe().and_then(fs::read).map_err(|e| {
        CliError::Failed(format!("cannot read this executable to identify it: {e}"))
    })?;
    // SipHash with fixed keys: the same bytes give the same hash in the same build.
    let mut h = std::hash::DefaultHasher::new();
    h.write(&exe);
    Ok(format!(
        "grainfrac-core {} executable {:016x} ({} bytes)\n",
        grainfrac_core::summary::CORE_VERSION,
        h.finish(),
        exe.len()
    ))
}

/// Broken joints at the peak, and the fraction of them on grain boundaries (NaN without any).
pub(crate) fn at_peak(s: &Summary) -> (f64, f64) {
    match &s.crack_states.peak {
        Some(p) => {
            let j = &p.joints;
            let boundary = (j.homophase.total() + j.interphase.total()) as f64;
            let total = j.total as f64;
            (
                total,
                if total > 0.0 {
                    boundary / total
                } else {
                    f64::NAN
                },
            )
        }
        None => (f64::NAN, f64::NAN),
    }
}

/// Signed relative error (a − b)/b (0 when both are 0; NaN when either is missing).
pub fn signed_err(a: f64, b: f64) -> f64 {
    if b == 0.0 {
        if a == 0.0 { 0.0 } else { f64::INFINITY }
    } else {
        (a - b) / b
    }
}

/// Names of the errors a run is measured by, in the order of `study.csv` and the statistics.
pub const ERRORS: [&str; 7] = [
    "Young's modulus",
    "peak stress",
    "cracks at the stop",
    "cracks at the peak",
    "boundary share at the peak",
    "crack initiation",
    "crack damage",
];

/// Errors of a run against the reference: signed relative in E, peak, cracks at the stop,
/// cracks at the peak (index 3), absolute in the grain-boundary fraction of the cracks at the
/// peak (4), signed relative in CI and CD (5, 6). NaN where either lacks the quantity.
fn errors(s: &Summary, r: &Summary) -> [f64; 7] {
    let opt = |x: Option<f64>| x.unwrap_or(f64::NAN);
    let (cs, fs) = at_peak(s);
    let (cr, fr) = at_peak(r);
    [
        signed_err(opt(s.youngs_modulus_gpa), opt(r.youngs_modulus_gpa)),
        signed_err(s.peak_stress_mpa, r.peak_stress_mpa),
        signed_err(s.cracks.total as f64, r.cracks.total as f64),
        signed_err(cs, cr),
        (fs - fr).abs(),
        signed_err(opt(s.crack_initiation_mpa), opt(r.crack_initiation_mpa)),
        signed_err(opt(s.crack_damage_mpa), opt(r.crack_damage_mpa)),
    ]
}

/// Element-steps of a run: (triangles + cohesive elements) × steps, a cost that does not depend
/// on the machine.
pub fn element_steps(s: &Summary) -> f64 {
    (s.triangles + s.cohesive_elements) as f64 * s.steps as f64
}

/// The reference run of `realization` among `rows`.
fn reference_of(rows: &[StudyRow], realization: u64) -> Option<&Summary> {
    rows.iter()
        .find(|r| r.axis == REFERENCE && r.realization == realization)?
        .summary
        .as_ref()
}

/// A row's summary and its errors against the reference of its realization.
fn with_errors<'a>(rows: &'a [StudyRow], r: &'a StudyRow) -> Option<(&'a Summary, [f64; 7])> {
    let s = r.summary.as_ref()?;
    Some((s, errors(s, reference_of(rows, r.realization)?)))
}

/// A note as a CSV field: quoted (its quotes made single), empty when there is none.
fn csv_note(note: &str) -> String {
    if note.is_empty() {
        String::new()
    } else {
        format!("\"{}\"", note.replace('"', "'"))
    }
}

/// `study.csv`: one line per run (a compare run's note names its scene).
pub fn study_csv(rows: &[StudyRow]) -> String {
    let mut out = String::from(
        "axis,factor,value,wall_s,steps,youngs_modulus_gpa,peak_stress_mpa,cracks,err_youngs_modulus,err_peak_stress,err_cracks,cracks_at_peak,boundary_fraction_at_peak,err_cracks_at_peak,abs_err_boundary_fraction_at_peak,realization,element_steps,err_crack_initiation,err_crack_damage,note\n",
    );
    for r in rows {
        match with_errors(rows, r) {
            Some((s, e)) => {
                let (cp, fp) = at_peak(s);
                let _ = writeln!(
                    out,
                    "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                    r.axis,
                    r.factor,
                    r.value,
                    s.wall_s,
                    s.steps,
                    s.youngs_modulus_gpa.unwrap_or(f64::NAN),
                    s.peak_stress_mpa,
                    s.cracks.total,
                    e[0],
                    e[1],
                    e[2],
                    cp,
                    fp,
                    e[3],
                    e[4],
                    r.realization,
                    element_steps(s),
                    e[5],
                    e[6],
                    csv_note(&r.note)
                );
            }
            None => {
                let _ = writeln!(
                    out,
                    "{},{},{},,,,,,,,,,,,,{},,,,{}",
                    r.axis,
                    r.factor,
                    r.value,
                    r.realization,
                    csv_note(&r.note)
                );
            }
        }
    }
    out
}

/// One set-up's runs over the realizations, summarised.
#[derive(Debug, Clone)]
pub struct SetupStats {
    /// Its first row (axis, factor, value, note).
    pub row: StudyRow,
    /// Runs with a result, and runs in all.
    pub ok: usize,
    /// Runs in all.
    pub runs: usize,
    /// Mean element-steps of its runs.
    pub element_steps: f64,
    /// Median wall time of its runs, s.
    pub wall_s: f64,
    /// Mean steps.
    pub steps: f64,
    /// Per error of [`ERRORS`]: mean (signed), rms and largest magnitude over the runs that
    /// have it (NaN when none does).
    pub mean: [f64; 7],
    /// See `mean`.
    pub rms: [f64; 7],
    /// See `mean`.
    pub max: [f64; 7],
    /// No other set-up is at most as costly and at most as wrong in peak and in cracks at the
    /// peak (rms), and better in one of them.
    pub on_front: bool,
}

/// The set-ups of `rows` in order of first appearance, each summarised over its realizations.
pub fn setup_stats(rows: &[StudyRow]) -> Vec<SetupStats> {
    let mut out: Vec<SetupStats> = Vec::new();
    let mut firsts: Vec<&StudyRow> = Vec::new();
    for r in rows {
        if !firsts.iter().any(|f| f.same_setup(r)) {
            firsts.push(r);
        }
    }
    for first in firsts {
        let group: Vec<&StudyRow> = rows.iter().filter(|r| r.same_setup(first)).collect();
        let done: Vec<(&Summary, [f64; 7])> =
            group.iter().filter_map(|r| with_errors(rows, r)).collect();
        let mut walls: Vec<f64> = done.iter().map(|(s, _)| s.wall_s).collect();
        walls.sort_by(f64::total_cmp);
        let n = done.len().max(1) as f64;
        let (mut mean, mut rms, mut max) = ([f64::NAN; 7], [f64::NAN; 7], [f64::NAN; 7]);
        for k in 0..7 {
            let v: Vec<f64> = done
                .iter()
                .map(|(_, e)| e[k])
                .filter(|e| e.is_finite())
                .collect();
            if !v.is_empty() {
                let m = v.len() as f64;
                mean[k] = v.iter().sum::<f64>() / m;
                rms[k] = (v.iter().map(|e| e * e).sum::<f64>() / m).sqrt();
                max[k] = v.iter().fold(0.0, |a, e| a.max(e.abs()));
            }
        }
        out.push(SetupStats {
            row: first.clone(),
            ok: done.len(),
            runs: group.len(),
            element_steps: done.iter().map(|(s, _)| element_steps(s)).sum::<f64>() / n,
            wall_s: if walls.is_empty() {
                f64::NAN
            } else {
                walls[walls.len() / 2]
            },
            steps: done.iter().map(|(s, _)| s.steps as f64).sum::<f64>() / n,
            mean,
            rms,
            max,
            on_front: false,
        });
    }
    // The front over cost, peak error and crack error at the peak (rms; a missing one counts as
    // infinitely wrong, so it decides nothing between set-ups that all lack it).
    let key = |s: &SetupStats| {
        [s.element_steps, s.rms[1], s.rms[3]].map(|v| if v.is_nan() { f64::INFINITY } else { v })
    };
    let complete: Vec<bool> = out.iter().map(|s| s.ok == s.runs && s.ok > 0).collect();
    for i in 0..out.len() {
        let ki = key(&out[i]);
        out[i].on_front = complete[i]
            && !(0..out.len()).any(|j| {
                let kj = key(&out[j]);
                j != i
                    && complete[j]
                    && kj.iter().zip(&ki).all(|(a, b)| a <= b)
                    && kj.iter().zip(&ki).any(|(a, b)| a < b)
            });
    }
    out
}

/// A set-up's name in the tables: the knob, or `compare: <scene>`.
fn setup_name(r: &StudyRow) -> String {
    if r.axis == COMPARE {
        format!("{COMPARE}: {}", r.note)
    } else {
        r.axis.clone()
    }
}

/// The table as Markdown: one line per set-up, its errors over the realizations.
pub fn study_markdown(rows: &[StudyRow]) -> String {
    let stats = setup_stats(rows);
    let reference_work = stats
        .iter()
        .find(|s| s.row.axis == REFERENCE)
        .map_or(f64::NAN, |s| s.element_steps);
    let realizations = stats.iter().map(|s| s.runs).max().unwrap_or(0);
    let mut out = format!(
        "Errors against the reference of the same realization over {realizations} realization(s): \
         mean (bias) and rms in %; the boundary share in percentage points; front: no other \
         set-up is as cheap and as close in peak and in cracks at the peak.\n\n\
         | set-up | factor | value | runs | steps | element-steps (1e9) | cheaper | wall s (median) | E mean % | peak mean % | peak rms % | peak max % | CI rms % | CD rms % | cracks at peak mean % | cracks at peak rms % | boundary share rms | front |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    );
    // A fraction in per cent, signed or not; a dash where no run had it.
    let percent = |v: f64, signed: bool| match (v.is_finite(), signed) {
        (false, _) => "–".to_string(),
        (true, true) => format!("{:+.2}", 100.0 * v),
        (true, false) => format!("{:.2}", 100.0 * v),
    };
    let pct = |v: f64| percent(v, true);
    let mag = |v: f64| percent(v, false);
    for s in &stats {
        if s.ok == 0 {
            let _ = writeln!(
                out,
                "| {} | {} | {:.4} | 0/{} | – | – | – | – | – | – | – | – | – | – | – | – | – | {} |",
                setup_name(&s.row),
                s.row.factor,
                s.row.value,
                s.runs,
                s.row.note
            );
            continue;
        }
        let _ = writeln!(
            out,
            "| {} | {} | {:.4} | {}/{} | {:.0} | {:.3} | {:.2}× | {:.1} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            setup_name(&s.row),
            s.row.factor,
            s.row.value,
            s.ok,
            s.runs,
            s.steps,
            s.element_steps / 1e9,
            reference_work / s.element_steps,
            s.wall_s,
            pct(s.mean[0]),
            pct(s.mean[1]),
            mag(s.rms[1]),
            mag(s.max[1]),
            mag(s.rms[5]),
            mag(s.rms[6]),
            pct(s.mean[3]),
            mag(s.rms[3]),
            mag(s.rms[4]),
            if s.on_front { "yes" } else { "" }
        );
    }
    out
}

/// Short label of a compare set-up in the plot: its scene file's stem.
fn compare_label(r: &StudyRow) -> String {
    std::path::Path::new(&r.note)
        .file_stem()
        .map_or_else(|| r.note.clone(), |s| s.to_string_lossy().into_owned())
}

/// `study.svg`: three panels (E, peak, cracks at the peak), the rms error over the
/// realizations (%) of each set-up against its cost in element-steps (log x); compare set-ups
/// are labelled with their scene's name, set-ups on the front drawn with a ring.
pub fn study_svg(rows: &[StudyRow]) -> String {
    const COLOURS: [&str; AXES.len() + 2] = [
        "#111111", "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#17becf", "#8c564b", "#e377c2",
    ];
    let stats = setup_stats(rows);
    let pts: Vec<(usize, f64, [f64; 3], &SetupStats)> = stats
        .iter()
        .filter(|s| s.ok > 0)
        .map(|s| {
            let axis = match s.row.axis.as_str() {
                REFERENCE => 0,
                COMPARE => AXES.len() + 1,
                a => 1 + AXES.iter().position(|(x, _)| *x == a).unwrap_or(0),
            };
            (
                axis,
                (s.element_steps / 1e9).max(1e-6),
                [s.rms[0], s.rms[1], s.rms[3]],
                s,
            )
        })
        .collect();
    let (w, h, pad) = (300.0, 240.0, 50.0);
    let tmin = pts
        .iter()
        .map(|p| p.1)
        .fold(f64::MAX, f64::min)
        .log10()
        .floor();
    let tmax = pts
        .iter()
        .map(|p| p.1)
        .fold(f64::MIN, f64::max)
        .log10()
        .ceil();
    let tmax = if tmax <= tmin { tmin + 1.0 } else { tmax };
    let mut out = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" font-family=\"sans-serif\" font-size=\"11\">\n<rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>\n",
        3.0 * (w + pad) + pad + 190.0,
        h + 2.0 * pad
    );
    for (k, name) in ["Young's modulus", "peak stress", "cracks at the peak"]
        .iter()
        .enumerate()
    {
        let x0 = pad + k as f64 * (w + pad);
        let emax = pts
            .iter()
            .map(|p| 100.0 * p.2[k])
            .filter(|e| e.is_finite())
            .fold(1.0, f64::max);
        let emax = (emax * 1.1).ceil();
        let _ = writeln!(
            out,
            "<rect x=\"{x0}\" y=\"{pad}\" width=\"{w}\" height=\"{h}\" fill=\"none\" stroke=\"#555555\"/>\n<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">rms error in {name} (%) vs element-steps (1e9)</text>",
            x0 + 0.5 * w,
            pad - 8.0
        );
        let _ = writeln!(
            out,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{emax:.0}</text><text x=\"{}\" y=\"{}\" text-anchor=\"end\">0</text>",
            x0 - 4.0,
            pad + 10.0,
            x0 - 4.0,
            pad + h
        );
        let mut d = tmin;
        while d <= tmax {
            let x = x0 + (d - tmin) / (tmax - tmin) * w;
            let _ = writeln!(
                out,
                "<text x=\"{x:.1}\" y=\"{}\" text-anchor=\"middle\">1e{d:.0}</text>",
                pad + h + 14.0
            );
            d += 1.0;
        }
        let mut labelled = 0;
        for (axis, t, e, s) in &pts {
            let x = x0 + (t.log10() - tmin) / (tmax - tmin) * w;
            let ev = if e[k].is_finite() { 100.0 * e[k] } else { emax };
            let y = pad + h - (ev / emax).min(1.0) * h;
            let _ = writeln!(
                out,
                "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"4\" fill=\"{}\"/>",
                COLOURS[*axis]
            );
            if s.on_front {
                let _ = writeln!(
                    out,
                    "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"7\" fill=\"none\" stroke=\"#111111\"/>"
                );
            }
            if s.row.axis == COMPARE {
                // Labels alternate above and below their points, so neighbours stay legible.
                let dy = if labelled % 2 == 0 { -5.0 } else { 12.0 };
                labelled += 1;
                let _ = writeln!(
                    out,
                    "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"9\">{}</text>",
                    x + 6.0,
                    y + dy,
                    compare_label(&s.row)
                );
            }
        }
    }
    let lx = pad + 3.0 * (w + pad);
    // The legend names the kinds of set-up the plot shows.
    let names = std::iter::once("reference")
        .chain(AXES.iter().map(|(a, _)| *a))
        .chain(std::iter::once("compare (labelled)"));
    let mut entries = 0;
    for (i, n) in names.enumerate() {
        if !pts.iter().any(|p| p.0 == i) {
            continue;
        }
        let y = pad + 14.0 + 18.0 * entries as f64;
        entries += 1;
        let _ = writeln!(
            out,
            "<circle cx=\"{lx}\" cy=\"{:.1}\" r=\"4\" fill=\"{}\"/><text x=\"{}\" y=\"{y:.1}\">{n}</text>",
            y - 4.0,
            COLOURS[i],
            lx + 8.0
        );
    }
    let y = pad + 14.0 + 18.0 * entries as f64;
    let _ = writeln!(
        out,
        "<circle cx=\"{lx}\" cy=\"{:.1}\" r=\"7\" fill=\"none\" stroke=\"#111111\"/><text x=\"{}\" y=\"{y:.1}\">on the front</text>",
        y - 4.0,
        lx + 8.0
    );
    out.push_str("</svg>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary(e: f64, peak: f64, cracks: u64, wall: f64) -> Summary {
        let v = serde_json::json!({
            "version": 1, "test": "ucs", "seed": 1, "realization": 0, "grains": 1,
            "triangles": 1, "cohesive_elements": 1, "nodes": 3, "steps": 10,
            "time_step_s": 1e-9, "wall_s": wall, "element_steps_per_s": 1.0,
            "peak_stress_mpa": peak, "strain_at_peak": 0.001, "youngs_modulus_gpa": e,
            "poisson_ratio": 0.25, "crack_initiation_mpa": null, "crack_damage_mpa": null,
            "cracks": {"intraphase": {"mode_i": cracks, "mode_ii": 0, "mixed": 0},
                       "homophase": {"mode_i": 0, "mode_ii": 0, "mixed": 0},
                       "interphase": {"mode_i": 0, "mode_ii": 0, "mixed": 0}, "total": cracks},
            "energy": {"external_j": 0.0, "strain_j": 0.0, "kinetic_j": 0.0, "damping_j": 0.0,
                       "fracture_j": 0.0, "friction_j": 0.0, "contact_j": 0.0,
                       "balance_error": 0.0},
            "stopped_because": "post_peak_drop", "scene": {}, "core_version": "0"
        });
        serde_json::from_value(v).unwrap()
    }

    /// A reference-like run: 100 steps (the others have 10), so it is the dearest.
    fn slow(mut s: Summary) -> Summary {
        s.steps = 100;
        s
    }

    fn row(axis: &str, factor: f64, realization: u64, summary: Option<Summary>) -> StudyRow {
        StudyRow {
            axis: axis.into(),
            factor,
            value: factor,
            realization,
            summary,
            note: String::new(),
        }
    }

    #[test]
    fn errors_against_the_reference_of_each_realization() {
        assert_eq!(signed_err(110.0, 100.0), 0.1);
        assert_eq!(signed_err(90.0, 100.0), -0.1);
        assert_eq!(signed_err(0.0, 0.0), 0.0);
        assert!(signed_err(1.0, 0.0).is_infinite());
        let rows = vec![
            row(
                REFERENCE,
                1.0,
                0,
                Some(slow(summary(70.0, 200.0, 100, 10.0))),
            ),
            row(
                REFERENCE,
                1.0,
                1,
                Some(slow(summary(70.0, 100.0, 100, 10.0))),
            ),
            row(
                "numerics.mass_scaling",
                4.0,
                0,
                Some(summary(63.0, 220.0, 150, 5.0)),
            ),
            // Against realization 1's own reference: −10 % in the peak.
            row(
                "numerics.mass_scaling",
                4.0,
                1,
                Some(summary(63.0, 90.0, 50, 3.0)),
            ),
            StudyRow {
                note: "skipped: too coarse".into(),
                ..row("mesh.element_size_mm", 2.0, 0, None)
            },
        ];
        let csv = study_csv(&rows);
        let field = |line: usize, col: usize| -> f64 {
            csv.lines()
                .nth(line)
                .unwrap()
                .split(',')
                .nth(col)
                .unwrap()
                .parse()
                .unwrap()
        };
        assert_eq!(
            csv.lines().nth(3).unwrap().split(',').next(),
            Some("numerics.mass_scaling")
        );
        assert!((field(3, 8) + 0.1).abs() < 1e-12, "E error");
        assert!((field(3, 9) - 0.1).abs() < 1e-12, "peak error");
        assert!((field(3, 10) - 0.5).abs() < 1e-12, "crack error");
        assert!(
            (field(4, 9) + 0.1).abs() < 1e-12,
            "peak error against realization 1's reference"
        );
        assert_eq!(field(4, 15), 1.0, "realization column");
        assert_eq!(
            field(4, 16),
            2.0 * 10.0,
            "element-steps: 2 elements × 10 steps"
        );
        assert!(csv.lines().nth(5).unwrap().contains("skipped"));
        assert_eq!(
            csv.lines().nth(5).unwrap().split(',').count(),
            csv.lines().next().unwrap().split(',').count(),
            "a skipped row has every column"
        );

        let stats = setup_stats(&rows);
        assert_eq!(stats.len(), 3, "reference, mass scaling, element size");
        let ms = &stats[1];
        assert_eq!((ms.ok, ms.runs), (2, 2));
        assert!(ms.mean[1].abs() < 1e-12, "+10 % and −10 %: no bias");
        assert!((ms.rms[1] - 0.1).abs() < 1e-12 && (ms.max[1] - 0.1).abs() < 1e-12);
        assert_eq!(ms.wall_s, 5.0, "median of 3 s and 5 s (upper)");
        assert!(stats[0].on_front, "the reference has no error");
        assert!(ms.on_front, "ten times cheaper than the reference");
        assert!(!stats[2].on_front, "no result, not on the front");

        let md = study_markdown(&rows);
        assert!(md.contains("over 2 realization(s)"), "{md}");
        assert!(
            md.contains("| numerics.mass_scaling | 4 | 4.0000 | 2/2 | 10 | 0.000 | 10.00× | 5.0 | -10.00 | +0.00 | 10.00 | 10.00 |"),
            "{md}"
        );
        assert!(
            md.contains("| 0/1 |") && md.contains("skipped: too coarse"),
            "{md}"
        );
        let svg = study_svg(&rows);
        assert_eq!(
            svg.matches("<circle").count(),
            2 * 3 + 2 * 3 + 2 + 1,
            "two set-ups × three panels, each ringed (both on the front), + legend (the two kinds shown, the ring)"
        );
    }

    #[test]
    fn a_cheaper_and_closer_set_up_pushes_another_off_the_front() {
        let rows = vec![
            row(
                REFERENCE,
                1.0,
                0,
                Some(slow(summary(70.0, 200.0, 100, 100.0))),
            ),
            row("a", 1.0, 0, Some(summary(70.0, 210.0, 110, 5.0))),
            // Dearer and further off than "a" in the peak: dominated.
            row("b", 1.0, 0, Some(summary(70.0, 220.0, 110, 20.0))),
        ];
        let s = setup_stats(&rows);
        assert!(s[1].on_front);
        assert!(!s[2].on_front);
    }
}
