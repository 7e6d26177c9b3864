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
//! defaults, which coarsen several knobs at once. For every run: wall time and the relative error
//! against the reference of Young's modulus, peak stress, the broken-joint count at the stop and
//! at the peak, and the absolute error of the share of grain-boundary joints at the peak
//! (docs/physics.md §8.7: the stop is the most rate-sensitive moment; the peak is defined).
//! Writes
//! `DIR/study.csv`, `DIR/study.md` (the table), `DIR/study.svg` (wall time against relative
//! error, one panel per quantity) and every run's own result files in `DIR/<axis>_<factor>/`. A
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

/// One run of the study.
#[derive(Debug, Clone)]
pub struct StudyRow {
    /// Dotted path of the knob (`reference` for the reference run, `compare` for `--compare`).
    pub axis: String,
    /// Factor applied to the reference value (the value itself for [`Variation::Values`]).
    pub factor: f64,
    /// The knob's value in this run.
    pub value: f64,
    /// The run's summary (None when it failed or was skipped).
    pub summary: Option<Summary>,
    /// Why it has no summary (or, for `compare`, which scene it was).
    pub note: String,
}

fn get_mut<'a>(v: &'a mut serde_json::Value, path: &str) -> &'a mut serde_json::Value {
    path.split('.').fold(v, |v, k| &mut v[k])
}

/// Relative error |a − b|/|b| (0 when both are 0).
pub fn rel_err(a: f64, b: f64) -> f64 {
    if b == 0.0 {
        if a == 0.0 { 0.0 } else { f64::INFINITY }
    } else {
        ((a - b) / b).abs()
    }
}

/// One planned run: (axis, factor, value, output folder name, scene or why it was rejected, note).
struct Planned {
    axis: String,
    factor: f64,
    value: f64,
    name: String,
    scene: Result<Scene, String>,
    note: String,
}

/// The variants of the reference, in table order.
fn plan(scene: &Scene) -> Vec<Planned> {
    let base = scene.to_value();
    let mut out = vec![Planned {
        axis: "reference".into(),
        factor: 1.0,
        value: 0.0,
        name: "reference".into(),
        scene: Ok(scene.clone()),
        note: String::new(),
    }];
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
                name: format!("{}_{}", axis.rsplit('.').next().unwrap_or(axis), f),
                scene: Scene::from_value(&v).map_err(|e| e.to_string()),
                note: String::new(),
            });
        }
    }
    out
}

/// Run `study`.
pub fn run(args: &StudyArgs) -> Result<(), CliError> {
    let scene = load_scene(&args.scene)?;
    check_outputs(&scene)?;
    let mut planned = plan(&scene);
    for (i, path) in args.compare.iter().enumerate() {
        let other = load_scene(path)?;
        check_outputs(&other)?;
        planned.push(Planned {
            axis: COMPARE.into(),
            factor: 1.0,
            value: 0.0,
            name: format!("compare_{i}"),
            scene: Ok(other),
            note: path.display().to_string(),
        });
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
            summary,
            note,
        };
        let previous = match &p.scene {
            Ok(s) if args.resume => previous_run(&out_dirs[i], s, build),
            _ => None,
        };
        match &p.scene {
            Err(e) => row(None, format!("skipped: {e}")),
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
    let reference = rows[0]
        .summary
        .clone()
        .ok_or_else(|| CliError::Failed(format!("the reference run failed: {}", rows[0].note)))?;
    fs::write(args.out.join("study.csv"), study_csv(&rows, &reference)).map_err(failed)?;
    let md = study_markdown(&rows, &reference);
    fs::write(args.out.join("study.md"), &md).map_err(failed)?;
    fs::write(args.out.join("study.svg"), study_svg(&rows, &reference)).map_err(failed)?;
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

/// Errors of a run against the reference: relative in E, peak, cracks at the stop and cracks at
/// the peak; absolute in the grain-boundary fraction of the cracks at the peak.
fn errors(s: &Summary, r: &Summary) -> [f64; 5] {
    let e = |x: &Summary| x.youngs_modulus_gpa.unwrap_or(f64::NAN);
    let (cs, fs) = at_peak(s);
    let (cr, fr) = at_peak(r);
    [
        rel_err(e(s), e(r)),
        rel_err(s.peak_stress_mpa, r.peak_stress_mpa),
        rel_err(s.cracks.total as f64, r.cracks.total as f64),
        rel_err(cs, cr),
        (fs - fr).abs(),
    ]
}

/// `study.csv`: one line per run.
pub fn study_csv(rows: &[StudyRow], reference: &Summary) -> String {
    let mut out = String::from(
        "axis,factor,value,wall_s,steps,youngs_modulus_gpa,peak_stress_mpa,cracks,err_youngs_modulus,err_peak_stress,err_cracks,cracks_at_peak,boundary_fraction_at_peak,err_cracks_at_peak,abs_err_boundary_fraction_at_peak,note\n",
    );
    for r in rows {
        match &r.summary {
            Some(s) => {
                let e = errors(s, reference);
                let (cp, fp) = at_peak(s);
                let _ = writeln!(
                    out,
                    "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},",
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
                    e[4]
                );
            }
            None => {
                let _ = writeln!(
                    out,
                    "{},{},{},,,,,,,,,,,,,\"{}\"",
                    r.axis,
                    r.factor,
                    r.value,
                    r.note.replace('"', "'")
                );
            }
        }
    }
    out
}

/// The table as Markdown.
pub fn study_markdown(rows: &[StudyRow], reference: &Summary) -> String {
    let mut out = String::from(
        "| knob | factor | value | wall s | speed-up | E GPa | err E % | peak MPa | err peak % | cracks | err cracks % | at peak | err % | boundary share at peak | err (points) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        match &r.summary {
            Some(s) => {
                let e = errors(s, reference);
                let knob = if r.axis == COMPARE {
                    format!("{COMPARE}: {}", r.note)
                } else {
                    r.axis.clone()
                };
                let (cp, fp) = at_peak(s);
                let _ = writeln!(
                    out,
                    "| {} | {} | {:.4} | {:.1} | {:.2} | {:.2} | {:.1} | {:.1} | {:.1} | {} | {:.1} | {} | {:.1} | {:.1} % | {:.1} |",
                    knob,
                    r.factor,
                    r.value,
                    s.wall_s,
                    reference.wall_s / s.wall_s,
                    s.youngs_modulus_gpa.unwrap_or(f64::NAN),
                    100.0 * e[0],
                    s.peak_stress_mpa,
                    100.0 * e[1],
                    s.cracks.total,
                    100.0 * e[2],
                    cp,
                    100.0 * e[3],
                    100.0 * fp,
                    100.0 * e[4]
                );
            }
            None => {
                let _ = writeln!(
                    out,
                    "| {} | {} | {:.4} | – | – | – | – | – | – | – | – | – | – | – | {} |",
                    r.axis, r.factor, r.value, r.note
                );
            }
        }
    }
    out
}

/// `study.svg`: three panels (E, peak, cracks at the peak), wall time (log x) against relative error (%).
pub fn study_svg(rows: &[StudyRow], reference: &Summary) -> String {
    const COLOURS: [&str; AXES.len() + 2] = [
        "#111111", "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#17becf", "#8c564b", "#e377c2",
    ];
    let pts: Vec<(usize, f64, [f64; 3])> = rows
        .iter()
        .filter_map(|r| {
            let s = r.summary.as_ref()?;
            let axis = match r.axis.as_str() {
                "reference" => 0,
                COMPARE => AXES.len() + 1,
                a => 1 + AXES.iter().position(|(x, _)| *x == a).unwrap_or(0),
            };
            let e = errors(s, reference);
            Some((axis, s.wall_s.max(1e-3), [e[0], e[1], e[3]]))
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
            "<rect x=\"{x0}\" y=\"{pad}\" width=\"{w}\" height=\"{h}\" fill=\"none\" stroke=\"#555555\"/>\n<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">relative error in {name} (%) vs wall time (s)</text>",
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
        for (axis, t, e) in &pts {
            let x = x0 + (t.log10() - tmin) / (tmax - tmin) * w;
            let ev = if e[k].is_finite() { 100.0 * e[k] } else { emax };
            let y = pad + h - (ev / emax).min(1.0) * h;
            let _ = writeln!(
                out,
                "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"4\" fill=\"{}\"/>",
                COLOURS[*axis]
            );
        }
    }
    let lx = pad + 3.0 * (w + pad);
    let names = std::iter::once("reference")
        .chain(AXES.iter().map(|(a, _)| *a))
        .chain(std::iter::once("compare (defaults)"));
    for (i, n) in names.enumerate() {
        let y = pad + 14.0 + 18.0 * i as f64;
        let _ = writeln!(
            out,
            "<circle cx=\"{lx}\" cy=\"{:.1}\" r=\"4\" fill=\"{}\"/><text x=\"{}\" y=\"{y:.1}\">{n}</text>",
            y - 4.0,
            COLOURS[i],
            lx + 8.0
        );
    }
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

    #[test]
    fn relative_errors_against_the_reference() {
        assert_eq!(rel_err(110.0, 100.0), 0.1);
        assert_eq!(rel_err(0.0, 0.0), 0.0);
        assert!(rel_err(1.0, 0.0).is_infinite());
        let r = summary(70.0, 200.0, 100, 10.0);
        let rows = vec![
            StudyRow {
                axis: "reference".into(),
                factor: 1.0,
                value: 0.0,
                summary: Some(r.clone()),
                note: String::new(),
            },
            StudyRow {
                axis: "numerics.mass_scaling".into(),
                factor: 4.0,
                value: 4.0,
                summary: Some(summary(63.0, 220.0, 150, 5.0)),
                note: String::new(),
            },
            StudyRow {
                axis: "mesh.element_size_mm".into(),
                factor: 2.0,
                value: 1.0,
                summary: None,
                note: "skipped: too coarse".into(),
            },
        ];
        let csv = study_csv(&rows, &r);
        let line = csv.lines().nth(2).unwrap();
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f[0], "numerics.mass_scaling");
        assert!(
            (f[8].parse::<f64>().unwrap() - 0.1).abs() < 1e-12,
            "E error"
        );
        assert!(
            (f[9].parse::<f64>().unwrap() - 0.1).abs() < 1e-12,
            "peak error"
        );
        assert!(
            (f[10].parse::<f64>().unwrap() - 0.5).abs() < 1e-12,
            "crack error"
        );
        assert!(csv.lines().nth(3).unwrap().contains("skipped"));
        assert_eq!(
            csv.lines().nth(3).unwrap().split(',').count(),
            csv.lines().next().unwrap().split(',').count(),
            "a skipped row has every column"
        );
        let md = study_markdown(&rows, &r);
        assert!(
            md.contains("| numerics.mass_scaling | 4 | 4.0000 | 5.0 | 2.00 |"),
            "{md}"
        );
        let svg = study_svg(&rows, &r);
        assert_eq!(
            svg.matches("<circle").count(),
            2 * 3 + AXES.len() + 2,
            "two runs × three panels + legend"
        );
    }
}
