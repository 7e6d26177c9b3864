//! `grainfrac-worker converge SCENE.json --out DIR [--levels 4] [--ratio 1.25]
//! [--realizations 5] [--coarsest-mm H] [--jobs J]`: mesh convergence of a scene's lab numbers
//! (docs/physics.md §8.8).
//!
//! The scene is run at element sizes H, H/r, H/r², … (`--levels` of them; H is the scene's own
//! `mesh.element_size_mm` unless `--coarsest-mm` says otherwise) over realizations
//! `realization`, `realization + 1`, … of its seed: the same grain structures at every level, so
//! a change between levels is the mesh's alone. For every level and quantity (peak stress, E,
//! CI, CD, broken joints at the peak, their grain-boundary fraction) it reports the mean, the
//! 95 % confidence interval of the mean (Student t), the change of the mean from the previous
//! level, and the spread of the realizations' own changes; for the sequence of means, the
//! observed order of convergence p from the three finest levels,
//! p = ln(|m₂ − m₁| / |m₃ − m₂|) / ln r, and, when the last two changes have the same sign and
//! shrink, the Richardson extrapolation m₃ + (m₃ − m₂)/(rᵖ − 1).
//!
//! Writes `DIR/converge.csv` (one row per run), `DIR/converge.md` (the tables), `DIR/converge.svg`
//! (peak stress against element size: every realization and the mean with its interval) and each
//! run's result files in `DIR/h<size>_r<realization>/`. Every level's scene is checked before
//! anything runs: a size the scene rules reject is an error naming it. `--resume` reuses runs
//! this same build left there (`build.txt`), as `study` does; `--tables-only` runs nothing and
//! tabulates the runs there whichever build made them.

use std::fmt::Write as _;
use std::fs;
use std::path::PathBuf;
use std::sync::Mutex;

use grainfrac_core::Scene;
use grainfrac_core::stats::ci95_half_width;
use grainfrac_core::summary::Summary;

use crate::CliError;
use crate::batch::run_parallel;
use crate::cli::ConvergeArgs;
use crate::run_cmd::{check_outputs, init_logging, load_scene};
use crate::study_cmd::{at_peak, build_id, element_steps, previous_run, run_and_write, summary_in};

/// Reads one quantity from a summary.
pub type Reader = fn(&Summary) -> f64;

/// The quantities of the tables: name, unit, and how to read one from a summary (NaN when the
/// run has none).
pub const QUANTITIES: [(&str, &str, Reader); 6] = [
    ("peak stress", "MPa", |s| s.peak_stress_mpa),
    ("E", "GPa", |s| s.youngs_modulus_gpa.unwrap_or(f64::NAN)),
    ("CI", "MPa", |s| s.crack_initiation_mpa.unwrap_or(f64::NAN)),
    ("CD", "MPa", |s| s.crack_damage_mpa.unwrap_or(f64::NAN)),
    ("broken joints at the peak", "", |s| at_peak(s).0),
    ("grain-boundary fraction at the peak", "", |s| at_peak(s).1),
];

/// One run: its level, element size, realization, and summary (or why it has none).
#[derive(Debug, Clone)]
pub struct ConvergeRow {
    /// Level index, 0 = coarsest.
    pub level: usize,
    /// Element size, mm.
    pub h_mm: f64,
    /// Realization number.
    pub realization: u64,
    /// The run's summary, None when it failed.
    pub summary: Option<Summary>,
    /// Why it failed.
    pub note: String,
}

/// Element sizes of the levels, mm: `coarsest`, `coarsest/ratio`, … (`levels` of them).
pub fn level_sizes(coarsest: f64, ratio: f64, levels: usize) -> Vec<f64> {
    (0..levels)
        .map(|k| coarsest / ratio.powi(k as i32))
        .collect()
}

/// Mean, sample standard deviation and 95 % half-width of the finite values of `xs`, with how
/// many there were.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stat {
    /// Finite values.
    pub n: usize,
    /// Their mean (NaN without any).
    pub mean: f64,
    /// Sample standard deviation (NaN below 2).
    pub sd: f64,
    /// Half-width of the 95 % confidence interval of the mean (NaN below 2).
    pub ci: f64,
}

/// [`Stat`] of the finite values of `xs`.
pub fn stat(xs: &[f64]) -> Stat {
    let v: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    let n = v.len();
    let mean = if n > 0 {
        v.iter().sum::<f64>() / n as f64
    } else {
        f64::NAN
    };
    let sd = if n > 1 {
        (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        f64::NAN
    };
    Stat {
        n,
        mean,
        sd,
        ci: ci95_half_width(n, sd).unwrap_or(f64::NAN),
    }
}

/// What the three finest means say about convergence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Order {
    /// Observed order p (NaN when a change is zero or not finite).
    pub p: f64,
    /// Richardson extrapolation of the mean to h → 0, when the last two changes have the same
    /// sign and shrink (the sequence behaves as m(h) = m₀ + C hᵖ); None otherwise.
    pub extrapolated: Option<f64>,
}

/// Observed order and extrapolation from the means `m` of the levels (coarsest first) with
/// refinement ratio `r`: uses the last three.
pub fn observed_order(m: &[f64], r: f64) -> Option<Order> {
    let [m1, m2, m3] = *m.get(m.len().checked_sub(3)?..)? else {
        return None;
    };
    let (d1, d2) = (m2 - m1, m3 - m2);
    let p = (d1.abs() / d2.abs()).ln() / r.ln();
    let monotone = d1 * d2 > 0.0 && d2.abs() < d1.abs();
    Some(Order {
        p: if p.is_finite() { p } else { f64::NAN },
        extrapolated: (monotone && p.is_finite() && p > 0.0).then(|| m3 + d2 / (r.powf(p) - 1.0)),
    })
}

/// Run `converge`.
pub fn run(args: &ConvergeArgs) -> Result<(), CliError> {
    let scene = load_scene(&args.scene)?;
    check_outputs(&scene)?;
    if args.levels < 2 || args.realizations == 0 || args.ratio.is_nan() || args.ratio <= 1.0 {
        return Err(CliError::BadInput(
            "--levels must be at least 2, --realizations at least 1 and --ratio above 1".into(),
        ));
    }
    if args.threads == 0 || args.jobs == 0 {
        return Err(CliError::BadInput(
            "--threads and --jobs: must be at least 1".into(),
        ));
    }
    let coarsest = args.coarsest_mm.unwrap_or(scene.mesh.element_size_mm);
    let sizes = level_sizes(coarsest, args.ratio, args.levels);
    // Every level's scene first: a rejected size is an error before anything runs.
    let base = scene.to_value();
    let mut planned: Vec<(usize, f64, u64, Scene)> = Vec::new();
    for (level, &h) in sizes.iter().enumerate() {
        for k in 0..args.realizations {
            let realization = scene.realization + k;
            let mut v = base.clone();
            v["mesh"]["element_size_mm"] = h.into();
            v["realization"] = realization.into();
            let s = Scene::from_value(&v).map_err(|e| {
                CliError::BadInput(format!(
                    "level {level} (mesh.element_size_mm = {h:.4}): {e}"
                ))
            })?;
            planned.push((level, h, realization, s));
        }
    }
    init_logging(false);
    let failed = |e: std::io::Error| CliError::Failed(format!("{}: {e}", args.out.display()));
    fs::create_dir_all(&args.out).map_err(failed)?;
    let build = build_id()?;
    let build = build.as_str();
    let dirs: Vec<PathBuf> = planned
        .iter()
        .map(|(_, h, r, _)| args.out.join(format!("h{h:.4}_r{r}")))
        .collect();
    let write_error = Mutex::new(None::<String>);
    // Finest level first: the longest runs start first and the shortest fill the gaps.
    let n = planned.len();
    let mut rows = run_parallel(n, args.jobs, args.threads, |i| {
        let i = n - 1 - i;
        let (level, h_mm, realization, s) = &planned[i];
        let row = |summary, note| ConvergeRow {
            level: *level,
            h_mm: *h_mm,
            realization: *realization,
            summary,
            note,
        };
        if args.tables_only {
            return match summary_in(&dirs[i], s) {
                Some(previous) => row(Some(previous), String::new()),
                None => row(None, "not run".into()),
            };
        }
        if args.resume
            && let Some(previous) = previous_run(&dirs[i], s, build)
        {
            tracing::info!(h_mm, realization, "reused");
            return row(Some(previous), String::new());
        }
        tracing::info!(h_mm, realization, "convergence run");
        match run_and_write(s, &dirs[i], build, &write_error) {
            Ok(summary) => row(Some(summary), String::new()),
            Err(e) => row(None, e),
        }
    })
    .map_err(CliError::Failed)?;
    rows.reverse();
    if let Some(e) = write_error.into_inner().unwrap() {
        return Err(CliError::Failed(e));
    }
    fs::write(args.out.join("converge.csv"), converge_csv(&rows)).map_err(failed)?;
    let md = converge_markdown(&rows, &sizes, args.ratio);
    fs::write(args.out.join("converge.md"), &md).map_err(failed)?;
    fs::write(args.out.join("converge.svg"), converge_svg(&rows, &sizes)).map_err(failed)?;
    print!("{md}");
    Ok(())
}

/// `converge.csv`: one line per run.
pub fn converge_csv(rows: &[ConvergeRow]) -> String {
    let mut out = String::from("level,h_mm,realization,stopped_because");
    for (name, _, _) in QUANTITIES {
        let _ = write!(out, ",{}", name.replace([' ', '-'], "_"));
    }
    out.push_str(",steps,element_steps,wall_s,max_balance_error,note\n");
    for r in rows {
        let _ = write!(out, "{},{},{}", r.level, r.h_mm, r.realization);
        match &r.summary {
            Some(s) => {
                let _ = write!(out, ",{}", s.stopped_because.as_str());
                for (_, _, get) in QUANTITIES {
                    let _ = write!(out, ",{}", get(s));
                }
                let _ = writeln!(
                    out,
                    ",{},{},{},{},",
                    s.steps,
                    element_steps(s),
                    s.wall_s,
                    s.max_balance_error
                );
            }
            None => {
                out.push_str(",failed");
                out.push_str(&",".repeat(QUANTITIES.len() + 4));
                let _ = writeln!(out, ",{}", r.note.replace([',', '\n'], ";"));
            }
        }
    }
    out
}

/// Values of quantity `q` per level (coarsest first), one per realization in realization order
/// (NaN for a failed run).
fn by_level(rows: &[ConvergeRow], levels: usize, q: usize) -> Vec<Vec<f64>> {
    let mut out = vec![Vec::new(); levels];
    for r in rows {
        let v = r.summary.as_ref().map_or(f64::NAN, QUANTITIES[q].2);
        out[r.level].push(v);
    }
    out
}

/// `converge.md`: per quantity, a table of the levels and the convergence verdict.
pub fn converge_markdown(rows: &[ConvergeRow], sizes: &[f64], ratio: f64) -> String {
    let mut out = String::new();
    let runs = rows.len();
    let ok = rows.iter().filter(|r| r.summary.is_some()).count();
    let _ = writeln!(
        out,
        "# Mesh convergence\n\n{} levels (h = {} mm, ratio {ratio}), {runs} runs, {ok} finished.\n",
        sizes.len(),
        sizes
            .iter()
            .map(|h| format!("{h:.3}"))
            .collect::<Vec<_>>()
            .join(", "),
    );
    let mut stops = std::collections::BTreeMap::<String, usize>::new();
    for r in rows {
        let key = r.summary.as_ref().map_or("failed".to_string(), |s| {
            s.stopped_because.as_str().to_string()
        });
        *stops.entry(key).or_default() += 1;
    }
    let _ = writeln!(
        out,
        "Stops: {}.\n",
        stops
            .iter()
            .map(|(k, n)| format!("{k} {n}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    // Cost per level.
    let _ = writeln!(
        out,
        "| h mm | runs | mean steps | mean M element-steps | mean wall s |\n|---|---|---|---|---|"
    );
    for (level, h) in sizes.iter().enumerate() {
        let done: Vec<&Summary> = rows
            .iter()
            .filter(|r| r.level == level)
            .filter_map(|r| r.summary.as_ref())
            .collect();
        let mean = |f: &dyn Fn(&Summary) -> f64| {
            done.iter().map(|s| f(s)).sum::<f64>() / done.len().max(1) as f64
        };
        let _ = writeln!(
            out,
            "| {h:.3} | {} | {:.0} | {:.0} | {:.1} |",
            done.len(),
            mean(&|s| s.steps as f64),
            mean(&|s| 1e-6 * element_steps(s)),
            mean(&|s| s.wall_s),
        );
    }
    out.push('\n');
    for (q, (name, unit, _)) in QUANTITIES.iter().enumerate() {
        let values = by_level(rows, sizes.len(), q);
        if !values.iter().flatten().any(|v| v.is_finite()) {
            // Not defined for this test (E, CI and CD of a Brazilian disc).
            continue;
        }
        let stats: Vec<Stat> = values.iter().map(|v| stat(v)).collect();
        let unit = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        let _ = writeln!(
            out,
            "## {name}\n\n| h mm | n | mean ± 95 % CI{unit} | sd | mean vs finest | realizations vs finest: rms, max | mean change from previous | realizations' changes: rms, max |\n|---|---|---|---|---|---|---|---|"
        );
        let finest_values = values.last().cloned().unwrap_or_default();
        let finest = stats.last().map_or(f64::NAN, |s| s.mean);
        for (level, (h, st)) in sizes.iter().zip(&stats).enumerate() {
            let (change, spread) = if level == 0 {
                ("".to_string(), "".to_string())
            } else {
                let prev = &stats[level - 1];
                (
                    pct((st.mean - prev.mean) / prev.mean),
                    paired_spread(&values[level], &values[level - 1]),
                )
            };
            let _ = writeln!(
                out,
                "| {h:.3} | {} | {} ± {} | {} | {} | {} | {change} | {spread} |",
                st.n,
                num(st.mean),
                num(st.ci),
                num(st.sd),
                pct((st.mean - finest) / finest),
                paired_spread(&values[level], &finest_values),
            );
        }
        let means: Vec<f64> = stats.iter().map(|s| s.mean).collect();
        match observed_order(&means, ratio) {
            Some(Order {
                p,
                extrapolated: Some(x),
            }) => {
                let _ = writeln!(
                    out,
                    "\nThe means converge monotonically over the three finest levels: observed order p = {p:.2}, extrapolated to h → 0: {} (finest level {} from it).\n",
                    num(x),
                    pct((finest - x) / x)
                );
            }
            Some(Order { p, .. }) => {
                let _ = writeln!(
                    out,
                    "\nThe means do not converge monotonically over the three finest levels (the changes {}): no extrapolation{}.\n",
                    if means.len() >= 3
                        && (means[means.len() - 1] - means[means.len() - 2])
                            * (means[means.len() - 2] - means[means.len() - 3])
                            < 0.0
                    {
                        "change sign"
                    } else {
                        "do not shrink"
                    },
                    if p.is_finite() {
                        format!(" (|ratio of changes| gives p = {p:.2})")
                    } else {
                        String::new()
                    }
                );
            }
            None => out.push('\n'),
        }
    }
    out
}

/// The rms and largest relative difference of `a` from `b`, paired by realization (pairs with a
/// failed run or a zero left out), as "rms %, max %".
fn paired_spread(a: &[f64], b: &[f64]) -> String {
    let own: Vec<f64> = a
        .iter()
        .zip(b)
        .map(|(a, b)| (a - b) / b)
        .filter(|c| c.is_finite())
        .collect();
    if own.is_empty() {
        return "–".into();
    }
    let rms = (own.iter().map(|c| c * c).sum::<f64>() / own.len() as f64).sqrt();
    let max = own.iter().fold(0.0f64, |m, c| m.max(c.abs()));
    format!("{:.1} %, {:.1} %", 100.0 * rms, 100.0 * max)
}

fn num(x: f64) -> String {
    if !x.is_finite() {
        "–".into()
    } else if x.abs() >= 100.0 {
        format!("{x:.1}")
    } else if x.abs() >= 1.0 {
        format!("{x:.2}")
    } else {
        format!("{x:.3}")
    }
}

fn pct(x: f64) -> String {
    if x.is_finite() {
        format!("{:+.1} %", 100.0 * x)
    } else {
        "–".into()
    }
}

/// `converge.svg`: peak stress against element size, every realization (thin lines, by
/// realization) and the mean with its 95 % interval (thick).
pub fn converge_svg(rows: &[ConvergeRow], sizes: &[f64]) -> String {
    let values = by_level(rows, sizes.len(), 0);
    let stats: Vec<Stat> = values.iter().map(|v| stat(v)).collect();
    let all: Vec<f64> = values
        .iter()
        .flatten()
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    let (mut lo, mut hi) = all
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    if hi <= lo {
        (lo, hi) = (lo - 1.0, lo + 1.0);
    }
    let pad_v = 0.08 * (hi - lo);
    let (lo, hi) = (lo - pad_v, hi + pad_v);
    let (w, h, pad) = (420.0, 300.0, 60.0);
    let hmax = sizes.iter().copied().fold(0.0, f64::max) * 1.05;
    let px = |hmm: f64| pad + hmm / hmax * w;
    let py = |v: f64| pad + (hi - v) / (hi - lo) * h;
    let mut out = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" font-family=\"sans-serif\" font-size=\"11\">\n<rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>\n<rect x=\"{pad}\" y=\"{pad}\" width=\"{w}\" height=\"{h}\" fill=\"none\" stroke=\"#555555\"/>\n<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">peak stress (MPa) against element size h (mm): realizations (grey), mean ± 95 % CI (black)</text>\n",
        w + 2.0 * pad,
        h + 2.0 * pad,
        pad + 0.5 * w,
        pad - 12.0
    );
    for (v, y) in [(lo, pad + h), (hi, pad + 10.0)] {
        let _ = writeln!(
            out,
            "<text x=\"{}\" y=\"{y:.1}\" text-anchor=\"end\">{v:.0}</text>",
            pad - 4.0
        );
    }
    for &s in sizes {
        let _ = writeln!(
            out,
            "<text x=\"{:.1}\" y=\"{}\" text-anchor=\"middle\">{s:.3}</text>",
            px(s),
            pad + h + 14.0
        );
    }
    let n_real = values.iter().map(Vec::len).max().unwrap_or(0);
    for k in 0..n_real {
        let pts: Vec<String> = sizes
            .iter()
            .zip(&values)
            .filter_map(|(&s, v)| v.get(k).filter(|x| x.is_finite()).map(|&x| (s, x)))
            .map(|(s, x)| format!("{:.1},{:.1}", px(s), py(x)))
            .collect();
        let _ = writeln!(
            out,
            "<polyline points=\"{}\" fill=\"none\" stroke=\"#aaaaaa\" stroke-width=\"1\"/>",
            pts.join(" ")
        );
    }
    let mean_pts: Vec<String> = sizes
        .iter()
        .zip(&stats)
        .filter(|(_, st)| st.mean.is_finite())
        .map(|(&s, st)| format!("{:.1},{:.1}", px(s), py(st.mean)))
        .collect();
    let _ = writeln!(
        out,
        "<polyline points=\"{}\" fill=\"none\" stroke=\"#111111\" stroke-width=\"2.5\"/>",
        mean_pts.join(" ")
    );
    for (&s, st) in sizes.iter().zip(&stats) {
        if st.ci.is_finite() {
            let _ = writeln!(
                out,
                "<line x1=\"{x:.1}\" x2=\"{x:.1}\" y1=\"{:.1}\" y2=\"{:.1}\" stroke=\"#111111\" stroke-width=\"1.5\"/>",
                py(st.mean - st.ci),
                py(st.mean + st.ci),
                x = px(s)
            );
        }
    }
    out.push_str("</svg>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_shrink_by_the_ratio() {
        let s = level_sizes(0.8125, 1.25, 4);
        for (a, b) in s.iter().zip([0.8125, 0.65, 0.52, 0.416]) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
    }

    #[test]
    fn statistics_skip_failed_runs() {
        let s = stat(&[1.0, 2.0, 3.0, f64::NAN]);
        assert_eq!(s.n, 3);
        assert_eq!(s.mean, 2.0);
        assert!((s.sd - 1.0).abs() < 1e-12);
        // t_{0.975, 2} = 4.303.
        assert!((s.ci - 4.303 / 3f64.sqrt()).abs() < 1e-3);
        assert!(stat(&[]).mean.is_nan());
    }

    #[test]
    fn a_power_law_sequence_gives_back_its_order_and_limit() {
        // m(h) = 200 + 30 h², h = 1, 0.8, 0.64, 0.512: p = 2, limit 200.
        let m: Vec<f64> = level_sizes(1.0, 1.25, 4)
            .iter()
            .map(|h| 200.0 + 30.0 * h * h)
            .collect();
        let o = observed_order(&m, 1.25).unwrap();
        assert!((o.p - 2.0).abs() < 1e-9, "{}", o.p);
        assert!((o.extrapolated.unwrap() - 200.0).abs() < 1e-9);
        // Changes of alternating sign: an order but no extrapolation.
        let o = observed_order(&[200.0, 210.0, 205.0], 1.25).unwrap();
        assert!(o.extrapolated.is_none());
        // Growing changes: none either.
        assert!(
            observed_order(&[200.0, 201.0, 205.0], 1.25)
                .unwrap()
                .extrapolated
                .is_none()
        );
        assert!(observed_order(&[1.0, 2.0], 1.25).is_none());
    }
}
