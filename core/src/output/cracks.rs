//! `cracks.svg`: how the cracks of one realization grew over the loading.
//!
//! Two stacked panels share one x axis, the axial strain in %:
//! - top: the axial stress (MPa, as recorded in `curve.csv`) against the axial strain, the peak
//!   marked, and vertical markers where the pre-peak curve first reaches the crack initiation
//!   (CI) and crack damage (CD) stresses when they are known;
//! - bottom: the fractions of the broken joints so far by boundary kind (intraphase, homophase,
//!   interphase) as a stacked area from 0 to 1, from the first crack on, with the final counts by
//!   kind in the legend. The kind colours are those of the cracks in `specimen.svg`
//!   ([`crack_colour`]), so the two pictures read together. Over the bands, a black line is the
//!   crack rate: broken joints per unit axial strain ([`crack_rate`], between plotted samples),
//!   scaled to the panel's height, its largest value in the legend.
//!
//! [`cracks_svg`] is a pure function of its inputs with fixed number formatting: the same curve
//! gives the same bytes. [`kind_fractions`], [`kind_fractions_when_stress_reaches`] and
//! [`final_kind_fractions`] give the same fractions as numbers, for reports.

use std::fmt::Write;

use super::svg::{crack_colour, escape};
use crate::labtest::{Curve, CurvePoint};
use crate::topology::BoundaryKind;

/// The crack rate is drawn over about this many strain intervals.
pub const RATE_INTERVALS: usize = 80;

/// At most this many curve samples are drawn (plus the peak, the first crack and the last
/// sample, which are always kept).
pub const MAX_PLOTTED_POINTS: usize = 600;

/// Stresses marked on the top panel of [`cracks_svg`], in MPa on the curve's stress axis
/// (`axial_stress_mpa` of the curve: for `biaxial` that is σ₁, so add the confinement to the
/// summary's deviatoric CI and CD). `None` draws no marker.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StressMarkers {
    /// Crack initiation stress, MPa.
    pub crack_initiation_mpa: Option<f64>,
    /// Crack damage stress, MPa.
    pub crack_damage_mpa: Option<f64>,
}

/// Fractions of the broken joints of one sample by kind, in [`BoundaryKind::ALL`] order
/// (intraphase, homophase, interphase); they sum to 1. `None` before the first crack.
pub fn kind_fractions(point: &CurvePoint) -> Option<[f64; 3]> {
    let n = [
        point.broken_intraphase,
        point.broken_homophase,
        point.broken_interphase,
    ];
    let total: u64 = n.iter().sum();
    if total == 0 {
        return None;
    }
    let t = total as f64;
    Some(n.map(|k| k as f64 / t))
}

/// Fractions by kind (intraphase, homophase, interphase) of the cracks present at the first
/// sample, at or before the peak, whose axial stress reaches `fraction_of_peak` × the peak
/// axial stress (e.g. 0.5 for "at half the peak"; 1.0 gives the peak sample). The stress is the
/// curve's `axial_stress_mpa` as recorded (σ₁ for `biaxial`). `None` for an empty curve, a peak
/// that is not positive, or no crack yet at that sample.
pub fn kind_fractions_when_stress_reaches(
    curve: &Curve,
    fraction_of_peak: f64,
) -> Option<[f64; 3]> {
    let peak = curve.peak_index()?;
    let pts = &curve.points;
    let peak_mpa = pts[peak].axial_stress_mpa;
    if !peak_mpa.is_finite() || peak_mpa <= 0.0 || !fraction_of_peak.is_finite() {
        return None;
    }
    let level = fraction_of_peak * peak_mpa;
    let i = (0..=peak).find(|&i| pts[i].axial_stress_mpa >= level)?;
    kind_fractions(&pts[i])
}

/// Fractions by kind (intraphase, homophase, interphase) of all the cracks at the end of the
/// curve. `None` for an empty curve or one without cracks.
pub fn final_kind_fractions(curve: &Curve) -> Option<[f64; 3]> {
    kind_fractions(curve.points.last()?)
}

/// Indices of the samples to draw: every k-th finite sample so that at most
/// [`MAX_PLOTTED_POINTS`] remain, plus the peak, the first cracked sample and the last sample.
fn plotted_indices(curve: &Curve) -> Vec<usize> {
    let pts = &curve.points;
    let finite: Vec<usize> = (0..pts.len())
        .filter(|&i| pts[i].axial_strain.is_finite() && pts[i].axial_stress_mpa.is_finite())
        .collect();
    if finite.is_empty() {
        return finite;
    }
    let stride = finite.len().div_ceil(MAX_PLOTTED_POINTS).max(1);
    let mut keep: Vec<usize> = finite.iter().copied().step_by(stride).collect();
    keep.push(*finite.last().expect("not empty"));
    if let Some(p) = curve.peak_index()
        && finite.binary_search(&p).is_ok()
    {
        keep.push(p);
    }
    if let Some(&c) = finite.iter().find(|&&i| kind_fractions(&pts[i]).is_some()) {
        keep.push(c);
    }
    keep.sort_unstable();
    keep.dedup();
    keep
}

/// A "nice" tick step (1, 2 or 5 × 10ᵏ) giving about `n` intervals over `span`.
fn tick_step(span: f64, n: f64) -> f64 {
    let raw = (span / n).max(1e-300);
    let mag = 10f64.powf(raw.log10().floor());
    let r = raw / mag;
    let m = if r <= 1.0 {
        1.0
    } else if r <= 2.0 {
        2.0
    } else if r <= 5.0 {
        5.0
    } else {
        10.0
    };
    m * mag
}

/// Ticks from `lo` to `hi` (inclusive, with a little slack) every `step`.
fn ticks(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let k0 = (lo / step).ceil() as i64;
    let k1 = (hi / step + 1e-9).floor() as i64;
    (k0..=k1).map(|k| k as f64 * step).collect()
}

/// Decimals needed to print multiples of `step`.
fn decimals(step: f64) -> usize {
    (-step.log10().floor()).max(0.0) as usize
}

/// Format a tick value with `d` decimals, never "-0".
fn tick_label(v: f64, d: usize) -> String {
    let s = format!("{v:.d$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// Axis range `[lo, hi]` covering `values` and 0, never empty.
fn range(values: impl Iterator<Item = f64>, pad_top: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (0.0f64, 0.0f64);
    for v in values {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if hi - lo <= 0.0 {
        hi = lo + 1.0;
    }
    (lo, hi + pad_top * (hi - lo))
}

// Layout, px.
const LEFT: f64 = 72.0;
const PLOT_W: f64 = 520.0;
const LEGEND_W: f64 = 240.0;
const TOP: f64 = 40.0;
const STRESS_H: f64 = 250.0;
const GAP: f64 = 24.0;
const FRACTION_H: f64 = 190.0;
const BOTTOM: f64 = 52.0;

/// `cracks.svg` text for one curve: axial stress (top) and the stacked fractions of the broken
/// joints by kind (bottom) against the axial strain (%). `title` is drawn above the panels
/// (escaped for XML). An empty curve gives empty panels saying "no samples"; a curve without
/// cracks says "no cracks" in the bottom panel. See the [module docs](self).
pub fn cracks_svg(curve: &Curve, title: &str, markers: StressMarkers) -> String {
    let pts = &curve.points;
    let idx = plotted_indices(curve);
    let strain_pct = |i: usize| 100.0 * pts[i].axial_strain;
    let stress = |i: usize| pts[i].axial_stress_mpa;

    let (x_lo, x_hi) = range(idx.iter().map(|&i| strain_pct(i)), 0.0);
    let (s_lo, s_hi) = range(idx.iter().map(|&i| stress(i)), 0.08);
    let x_step = tick_step(x_hi - x_lo, 6.0);
    let s_step = tick_step(s_hi - s_lo, 5.0);

    let stress_top = TOP;
    let frac_top = TOP + STRESS_H + GAP;
    let plot_bottom = frac_top + FRACTION_H;
    let width = LEFT + PLOT_W + LEGEND_W;
    let height = plot_bottom + BOTTOM;
    let px = |x: f64| LEFT + (x - x_lo) / (x_hi - x_lo) * PLOT_W;
    let py_stress = |s: f64| stress_top + (s_hi - s) / (s_hi - s_lo) * STRESS_H;
    let py_frac = |f: f64| frac_top + (1.0 - f) * FRACTION_H;

    let mut out = String::new();
    let _ = writeln!(
        out,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width:.0}\" height=\"{height:.0}\" viewBox=\"0 0 {width:.0} {height:.0}\" font-family=\"sans-serif\" font-size=\"12\">"
    );
    out.push_str("<rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>\n");
    let _ = writeln!(
        out,
        "<text x=\"8\" y=\"20\" font-size=\"14\">{}</text>",
        escape(title)
    );

    // Grid, ticks and tick labels. The x tick labels sit under the bottom panel only.
    let xd = decimals(x_step);
    let sd = decimals(s_step);
    out.push_str("<g stroke=\"#dddddd\" stroke-width=\"0.6\">\n");
    for x in ticks(x_lo, x_hi, x_step) {
        let _ = writeln!(
            out,
            "<line x1=\"{0:.2}\" y1=\"{stress_top:.2}\" x2=\"{0:.2}\" y2=\"{1:.2}\"/><line x1=\"{0:.2}\" y1=\"{frac_top:.2}\" x2=\"{0:.2}\" y2=\"{plot_bottom:.2}\"/>",
            px(x),
            stress_top + STRESS_H
        );
    }
    for s in ticks(s_lo, s_hi, s_step) {
        let _ = writeln!(
            out,
            "<line x1=\"{LEFT:.2}\" y1=\"{0:.2}\" x2=\"{1:.2}\" y2=\"{0:.2}\"/>",
            py_stress(s),
            LEFT + PLOT_W
        );
    }
    out.push_str("</g>\n<g fill=\"#111111\">\n");
    for x in ticks(x_lo, x_hi, x_step) {
        let _ = writeln!(
            out,
            "<text x=\"{:.2}\" y=\"{:.2}\" text-anchor=\"middle\">{}</text>",
            px(x),
            plot_bottom + 16.0,
            tick_label(x, xd)
        );
    }
    for s in ticks(s_lo, s_hi, s_step) {
        let _ = writeln!(
            out,
            "<text x=\"{:.2}\" y=\"{:.2}\" text-anchor=\"end\">{}</text>",
            LEFT - 6.0,
            py_stress(s) + 4.0,
            tick_label(s, sd)
        );
    }
    for f in [0.0, 0.25, 0.5, 0.75, 1.0] {
        let _ = writeln!(
            out,
            "<text x=\"{:.2}\" y=\"{:.2}\" text-anchor=\"end\">{}</text>",
            LEFT - 6.0,
            py_frac(f) + 4.0,
            tick_label(f, 2)
        );
    }
    // Axis labels.
    let _ = writeln!(
        out,
        "<text x=\"{:.2}\" y=\"{:.2}\" text-anchor=\"middle\">axial strain (%)</text>",
        LEFT + 0.5 * PLOT_W,
        plot_bottom + 38.0
    );
    for (text, mid) in [
        ("axial stress (MPa)", stress_top + 0.5 * STRESS_H),
        ("fraction of broken joints", frac_top + 0.5 * FRACTION_H),
    ] {
        let _ = writeln!(
            out,
            "<text transform=\"translate(18 {mid:.2}) rotate(-90)\" text-anchor=\"middle\">{text}</text>"
        );
    }
    out.push_str("</g>\n");

    // Bottom panel: stacked fractions from the first crack on.
    let cracked_samples: Vec<(usize, [f64; 3])> = idx
        .iter()
        .filter_map(|&i| kind_fractions(&pts[i]).map(|f| (i, f)))
        .collect();
    let cracked: Vec<(f64, [f64; 3])> = cracked_samples
        .iter()
        .map(|&(i, f)| (px(strain_pct(i)), f))
        .collect();
    if cracked.is_empty() {
        let _ = writeln!(
            out,
            "<text x=\"{:.2}\" y=\"{:.2}\" text-anchor=\"middle\" fill=\"#555555\" font-size=\"14\">{}</text>",
            LEFT + 0.5 * PLOT_W,
            frac_top + 0.5 * FRACTION_H,
            if pts.is_empty() {
                "no samples"
            } else {
                "no cracks"
            }
        );
    } else {
        // Band k lies between the sums of the fractions of the kinds before it and up to it.
        for (k, kind) in BoundaryKind::ALL.iter().enumerate() {
            let lower = |f: &[f64; 3]| f[..k].iter().sum::<f64>();
            let upper = |f: &[f64; 3]| {
                if k == 2 {
                    1.0
                } else {
                    f[..=k].iter().sum::<f64>()
                }
            };
            let mut d = String::new();
            for (j, (x, f)) in cracked.iter().enumerate() {
                let _ = write!(
                    d,
                    "{}{x:.2} {:.2}",
                    if j == 0 { "M" } else { "L" },
                    py_frac(upper(f))
                );
            }
            for (x, f) in cracked.iter().rev() {
                let _ = write!(d, "L{x:.2} {:.2}", py_frac(lower(f)));
            }
            d.push('Z');
            let _ = writeln!(
                out,
                "<path fill=\"{}\" fill-opacity=\"0.8\" stroke=\"none\" d=\"{d}\"/>",
                crack_colour(*kind)
            );
        }
    }

    // Top panel: the stress curve and its peak.
    if pts.is_empty() {
        let _ = writeln!(
            out,
            "<text x=\"{:.2}\" y=\"{:.2}\" text-anchor=\"middle\" fill=\"#555555\" font-size=\"14\">no samples</text>",
            LEFT + 0.5 * PLOT_W,
            stress_top + 0.5 * STRESS_H
        );
    } else {
        let mut d = String::new();
        for (j, &i) in idx.iter().enumerate() {
            let _ = write!(
                d,
                "{}{:.2} {:.2}",
                if j == 0 { "M" } else { "L" },
                px(strain_pct(i)),
                py_stress(stress(i))
            );
        }
        let _ = writeln!(
            out,
            "<path fill=\"none\" stroke=\"#111111\" stroke-width=\"1.4\" stroke-linejoin=\"round\" d=\"{d}\"/>"
        );
    }
    let peak = curve
        .peak_index()
        .filter(|&p| idx.binary_search(&p).is_ok());
    if let Some(p) = peak {
        let (x, y) = (px(strain_pct(p)), py_stress(stress(p)));
        let anchor = if x > LEFT + 0.75 * PLOT_W {
            "end"
        } else {
            "start"
        };
        let dx = if anchor == "end" { -8.0 } else { 8.0 };
        let _ = writeln!(
            out,
            "<circle cx=\"{x:.2}\" cy=\"{y:.2}\" r=\"3.5\" fill=\"#111111\"/><text x=\"{:.2}\" y=\"{:.2}\" text-anchor=\"{anchor}\">peak {:.1} MPa at {:.3} %</text>",
            x + dx,
            y - 6.0,
            stress(p),
            strain_pct(p)
        );
    }

    // CI and CD: where the pre-peak curve first reaches them, dashed through both panels. Their
    // lines are often a few pixels apart, so the labels form a small key (a sample of each
    // dash, the stress) low in the stress panel beside the lines, where a rising pre-peak
    // curve is not.
    let mut marked: Vec<(&str, f64, f64, &str)> = Vec::new();
    for (name, value, dash) in [
        ("CI", markers.crack_initiation_mpa, "6 3"),
        ("CD", markers.crack_damage_mpa, "2 2"),
    ] {
        let (Some(v), Some(p)) = (value, peak) else {
            continue;
        };
        if !v.is_finite() {
            continue;
        }
        let Some(i) = (0..=p)
            .filter(|&i| idx.binary_search(&i).is_ok())
            .find(|&i| stress(i) >= v)
        else {
            continue;
        };
        let x = px(strain_pct(i));
        let _ = writeln!(
            out,
            "<g stroke=\"#555555\" stroke-width=\"1\" stroke-dasharray=\"{dash}\"><line x1=\"{x:.2}\" y1=\"{stress_top:.2}\" x2=\"{x:.2}\" y2=\"{:.2}\"/><line x1=\"{x:.2}\" y1=\"{frac_top:.2}\" x2=\"{x:.2}\" y2=\"{plot_bottom:.2}\"/></g>",
            stress_top + STRESS_H
        );
        marked.push((name, v, x, dash));
    }
    if let (Some(x_min), Some(x_max)) = (
        marked.iter().map(|m| m.2).reduce(f64::min),
        marked.iter().map(|m| m.2).reduce(f64::max),
    ) {
        // Key to the left of the leftmost line when there is room, else right of the rightmost.
        let key_x = if x_min - LEFT > 130.0 {
            x_min - 116.0
        } else {
            x_max + 8.0
        };
        for (row, (name, v, _, dash)) in marked.iter().rev().enumerate() {
            let y = stress_top + STRESS_H - 10.0 - 16.0 * row as f64;
            let _ = writeln!(
                out,
                "<line x1=\"{key_x:.2}\" y1=\"{0:.2}\" x2=\"{1:.2}\" y2=\"{0:.2}\" stroke=\"#555555\" stroke-dasharray=\"{dash}\"/><text x=\"{2:.2}\" y=\"{y:.2}\" fill=\"#555555\">{name} {v:.1} MPa</text>",
                y - 4.0,
                key_x + 18.0,
                key_x + 24.0
            );
        }
    }

    // The crack rate over the bands, scaled so that its maximum fills the panel; over about
    // [`RATE_INTERVALS`] intervals of the plotted samples, so that single breaks do not spike.
    let stride = idx.len().div_ceil(RATE_INTERVALS).max(1);
    let mut coarse: Vec<usize> = idx.iter().copied().step_by(stride).collect();
    if let Some(&last) = idx.last()
        && coarse.last() != Some(&last)
    {
        coarse.push(last);
    }
    let rate = crack_rate(curve, &coarse);
    let rate_max = rate.iter().map(|r| r.1).fold(0.0, f64::max);
    if rate_max > 0.0 {
        let mut d = String::new();
        for (j, &(i, r)) in rate.iter().enumerate() {
            let _ = write!(
                d,
                "{}{:.2} {:.2}",
                if j == 0 { "M" } else { "L" },
                px(strain_pct(i)),
                py_frac(r / rate_max)
            );
        }
        let _ = writeln!(
            out,
            "<path fill=\"none\" stroke=\"#111111\" stroke-width=\"1\" stroke-linejoin=\"round\" d=\"{d}\"/>"
        );
    }

    // Panel frames.
    for (top, h) in [(stress_top, STRESS_H), (frac_top, FRACTION_H)] {
        let _ = writeln!(
            out,
            "<rect x=\"{LEFT:.2}\" y=\"{top:.2}\" width=\"{PLOT_W:.2}\" height=\"{h:.2}\" fill=\"none\" stroke=\"#555555\"/>"
        );
    }

    // Legend: the kinds with their final counts.
    let lx = LEFT + PLOT_W + 16.0;
    let mut ly = frac_top + 14.0;
    out.push_str("<g fill=\"#111111\">\n");
    let last = pts.last();
    let counts = last.map_or([0; 3], |p| {
        [p.broken_intraphase, p.broken_homophase, p.broken_interphase]
    });
    let total: u64 = counts.iter().sum();
    let _ = writeln!(
        out,
        "<text x=\"{lx:.2}\" y=\"{ly:.2}\">broken joints at the end: {total}</text>"
    );
    ly += 18.0;
    if let Some(&(i, _)) = cracked_samples.first() {
        let _ = writeln!(
            out,
            "<text x=\"{lx:.2}\" y=\"{ly:.2}\" fill=\"#555555\">first at {:.3} %, {:.1} MPa</text>",
            strain_pct(i),
            stress(i)
        );
        ly += 18.0;
    }
    ly += 4.0;
    // Listed top to bottom in the order the bands are stacked (interphase on top).
    for k in (0..3).rev() {
        let kind = BoundaryKind::ALL[k];
        let pct = if total > 0 {
            format!(" ({:.1} %)", 100.0 * counts[k] as f64 / total as f64)
        } else {
            String::new()
        };
        let _ = writeln!(
            out,
            "<rect x=\"{lx:.2}\" y=\"{:.2}\" width=\"14\" height=\"14\" fill=\"{}\" fill-opacity=\"0.8\"/><text x=\"{:.2}\" y=\"{ly:.2}\">{} {}{pct}</text>",
            ly - 11.0,
            crack_colour(kind),
            lx + 20.0,
            kind.as_str(),
            counts[k]
        );
        ly += 20.0;
    }
    if rate_max > 0.0 {
        let _ = writeln!(
            out,
            "<line x1=\"{lx:.2}\" y1=\"{0:.2}\" x2=\"{1:.2}\" y2=\"{0:.2}\" stroke=\"#111111\"/><text x=\"{2:.2}\" y=\"{ly:.2}\">crack rate (max {3:.0}/0.01 %)</text>",
            ly - 4.0,
            lx + 14.0,
            lx + 20.0,
            rate_max * 1e-4
        );
    }
    out.push_str("</g>\n</svg>\n");
    out
}

/// The crack rate between consecutive samples of `idx` (indices into the curve, ascending):
/// broken joints gained per unit axial strain, at the later sample of each pair; pairs whose
/// strain did not grow are skipped.
pub fn crack_rate(curve: &Curve, idx: &[usize]) -> Vec<(usize, f64)> {
    let pts = &curve.points;
    idx.windows(2)
        .filter_map(|w| {
            let (a, b) = (&pts[w[0]], &pts[w[1]]);
            let de = b.axial_strain - a.axial_strain;
            (de > 0.0).then(|| {
                let dn = b.broken_total.saturating_sub(a.broken_total) as f64;
                (w[1], dn / de)
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A synthetic curve: stress rises linearly to 100 MPa at sample 60 then falls; cracks start
    /// at sample 20 (interphase first), intraphase cracks join from sample 40.
    fn synthetic(n: usize) -> Curve {
        let mut c = Curve::default();
        for i in 0..n {
            let stress = if i <= 60 {
                100.0 * i as f64 / 60.0
            } else {
                100.0 - (i - 60) as f64
            };
            let inter = i.saturating_sub(19) as u64; // 1 at sample 20
            let homo = (i.saturating_sub(29) / 2) as u64;
            let intra = (3 * i.saturating_sub(39)) as u64;
            c.points.push(CurvePoint {
                time_s: i as f64 * 1e-6,
                axial_strain: 2e-5 * i as f64,
                axial_stress_mpa: stress,
                broken_intraphase: intra,
                broken_homophase: homo,
                broken_interphase: inter,
                broken_total: intra + homo + inter,
                ..CurvePoint::default()
            });
        }
        c
    }

    fn markers() -> StressMarkers {
        StressMarkers {
            crack_initiation_mpa: Some(40.0),
            crack_damage_mpa: Some(90.0),
        }
    }

    #[test]
    fn crack_rate_is_joints_per_unit_strain() {
        let c = synthetic(80);
        let idx: Vec<usize> = (0..80).collect();
        let rate = crack_rate(&c, &idx);
        assert_eq!(rate.len(), 79);
        // Samples 20→21: one interphase joint per 2e-5 strain before intraphase ones join.
        let de = |i: usize| c.points[i + 1].axial_strain - c.points[i].axial_strain;
        assert_eq!(rate[20], (21, 1.0 / de(20)));
        assert_eq!(rate[5].1, 0.0);
        // 50→51: 1 interphase + 3 intraphase (+ 0 or 1 homophase) per 2e-5.
        let n = c.points[51].broken_total - c.points[50].broken_total;
        assert_eq!(rate[50], (51, n as f64 / de(50)));
        assert!((rate[50].1 * 2e-5 - n as f64).abs() < 1e-9);
        let svg = cracks_svg(&c, "t", markers());
        assert!(svg.contains("crack rate (max"), "{svg}");
    }

    #[test]
    fn fractions_are_the_exact_count_ratios() {
        let c = synthetic(80);
        // Sample 20 (stress 33.3 MPa): one interphase crack only.
        assert_eq!(kind_fractions(&c.points[20]), Some([0.0, 0.0, 1.0]));
        assert_eq!(kind_fractions(&c.points[19]), None);
        // 30 % of the peak is reached at sample 18: no crack yet.
        assert_eq!(kind_fractions_when_stress_reaches(&c, 0.3), None);
        // 50 % of the peak at sample 30: 11 interphase, 0 homophase, 0 intraphase.
        assert_eq!(
            kind_fractions_when_stress_reaches(&c, 0.5),
            Some([0.0, 0.0, 1.0])
        );
        // The peak, sample 60: 63 intraphase, 15 homophase, 41 interphase.
        assert_eq!(
            kind_fractions_when_stress_reaches(&c, 1.0),
            Some([63.0 / 119.0, 15.0 / 119.0, 41.0 / 119.0])
        );
        // The end, sample 79: 120 intraphase, 25 homophase, 60 interphase.
        assert_eq!(
            final_kind_fractions(&c),
            Some([120.0 / 205.0, 25.0 / 205.0, 60.0 / 205.0])
        );
        // Above the peak is never reached.
        assert_eq!(kind_fractions_when_stress_reaches(&c, 1.01), None);
        assert_eq!(final_kind_fractions(&Curve::default()), None);
        assert_eq!(
            kind_fractions_when_stress_reaches(&Curve::default(), 0.5),
            None
        );
    }

    #[test]
    fn stacked_fractions_sum_to_one_wherever_there_are_cracks() {
        let c = synthetic(80);
        for (i, p) in c.points.iter().enumerate() {
            match kind_fractions(p) {
                Some(f) => {
                    assert!(i >= 20);
                    assert!(f.iter().all(|x| (0.0..=1.0).contains(x)));
                    assert!(
                        (f.iter().sum::<f64>() - 1.0).abs() < 1e-12,
                        "sample {i}: {f:?}"
                    );
                }
                None => assert!(i < 20),
            }
        }
    }

    fn well_formed(svg: &str) {
        assert!(svg.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\""));
        assert!(svg.ends_with("</svg>\n"));
        assert_eq!(svg.matches("<svg").count(), 1);
        assert_eq!(svg.matches("</svg>").count(), 1);
        assert_eq!(svg.matches("<g").count(), svg.matches("</g>").count());
        assert_eq!(svg.matches("<text").count(), svg.matches("</text>").count());
        assert!(!svg.contains("NaN") && !svg.contains("inf"), "{svg}");
        for label in [
            "axial strain (%)",
            "axial stress (MPa)",
            "fraction of broken joints",
        ] {
            assert!(svg.contains(label), "missing {label}");
        }
        for kind in BoundaryKind::ALL {
            assert!(svg.contains(kind.as_str()), "missing {}", kind.as_str());
            assert!(svg.contains(crack_colour(kind)));
        }
    }

    #[test]
    fn the_picture_has_both_panels_the_markers_and_the_final_counts() {
        let c = synthetic(80);
        let svg = cracks_svg(&c, "ucs seed 1 realization 0 <test> & co", markers());
        well_formed(&svg);
        assert!(svg.contains("ucs seed 1 realization 0 &lt;test&gt; &amp; co"));
        assert!(svg.contains("peak 100.0 MPa at 0.120 %"));
        assert!(svg.contains("CI 40.0 MPa") && svg.contains("CD 90.0 MPa"));
        assert!(svg.contains("intraphase 120 (58.5 %)"));
        assert!(svg.contains("homophase 25 (12.2 %)"));
        assert!(svg.contains("interphase 60 (29.3 %)"));
        assert!(svg.contains("broken joints at the end: 205"));
        assert!(svg.contains("first at 0.040 %, 33.3 MPa"));
        assert!(!svg.contains("no cracks"));
        // One filled band per kind.
        assert_eq!(
            svg.matches("fill-opacity=\"0.8\" stroke=\"none\"").count(),
            3
        );
    }

    #[test]
    fn empty_and_crack_free_curves_still_give_a_picture() {
        let empty = cracks_svg(&Curve::default(), "empty", markers());
        well_formed(&empty);
        assert!(empty.contains("no samples"));
        assert!(!empty.contains("CI "));

        let mut quiet = synthetic(80);
        for p in &mut quiet.points {
            p.broken_intraphase = 0;
            p.broken_homophase = 0;
            p.broken_interphase = 0;
            p.broken_total = 0;
        }
        let svg = cracks_svg(&quiet, "quiet", StressMarkers::default());
        well_formed(&svg);
        assert!(svg.contains("no cracks"));
        assert!(svg.contains("broken joints at the end: 0"));
        assert!(svg.contains("peak 100.0 MPa"));

        let mut one = Curve::default();
        one.points.push(CurvePoint::default());
        well_formed(&cracks_svg(&one, "one", markers()));
        let mut nan = synthetic(10);
        nan.points[3].axial_stress_mpa = f64::NAN;
        well_formed(&cracks_svg(&nan, "nan", markers()));
    }

    #[test]
    fn long_curves_are_downsampled_keeping_the_peak_and_same_input_gives_same_bytes() {
        let mut c = synthetic(5000);
        // An off-stride peak.
        c.points[2345].axial_stress_mpa = 500.0;
        let idx = plotted_indices(&c);
        assert!(idx.len() <= MAX_PLOTTED_POINTS + 3, "{}", idx.len());
        assert!(idx.contains(&2345) && idx.contains(&4999) && idx.contains(&20));
        let a = cracks_svg(&c, "t", markers());
        let b = cracks_svg(&c.clone(), "t", markers());
        assert_eq!(a, b);
        well_formed(&a);
        assert!(a.contains("peak 500.0 MPa"));
        assert!(a.len() < 200_000, "{} bytes", a.len());
    }
}
