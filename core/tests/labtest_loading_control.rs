//! The adaptive loading control of docs/physics.md §6.6 (issue 16) on a small granite UCS
//! specimen: the platen speed read back from the curve, against a constant-speed run.

mod labtest_support;

use grainfrac_core::labtest::{Curve, RunResult};
use labtest_support::*;
use serde_json::json;

/// Platen speed over nominal between consecutive samples, –: the grips move at their prescribed
/// velocity, so dε/dt = 2v/L exactly.
fn speed_factors(curve: &Curve, length_m: f64, nominal_m_s: f64) -> Vec<f64> {
    curve
        .points
        .windows(2)
        .map(|w| {
            let de = w[1].axial_strain - w[0].axial_strain;
            let dt = w[1].time_s - w[0].time_s;
            de / dt * length_m / (2.0 * nominal_m_s)
        })
        .collect()
}

fn peak_index(r: &RunResult) -> usize {
    r.curve.peak_index().unwrap()
}

#[test]
fn adaptive_control_without_speedup_is_the_constant_run_bit_for_bit() {
    let constant = run(&small_granite("ucs"));
    let mut v = small_granite("ucs");
    v["loading"]["control"] = json!({"kind": "adaptive", "max_speedup": 1.0});
    let adaptive = run(&v);
    assert_eq!(adaptive.curve, constant.curve);
    assert_eq!(adaptive.summary.steps, constant.summary.steps);
    // The constant default is not echoed; an adaptive control is, with its defaults.
    assert!(constant.summary.scene["loading"].get("control").is_none());
    assert_eq!(
        adaptive.summary.scene["loading"]["control"]["settle_transits"],
        3.0
    );
}

#[test]
fn adaptive_control_is_fast_while_elastic_smooth_and_slows_into_the_peak() {
    let base = small_granite("ucs");
    let (length_m, nominal) = (12e-3, 0.25);
    let constant = run(&base);
    let mut v = base.clone();
    v["loading"]["control"] = json!({"kind": "adaptive"});
    let adaptive = run(&v);
    let (c, a) = (&constant.summary, &adaptive.summary);
    eprintln!(
        "constant: peak {:.2} MPa, {} steps, K/W before peak {:.4}; adaptive: peak {:.2} MPa, {} steps, K/W {:.4}",
        c.peak_stress_mpa,
        c.steps,
        c.max_kinetic_ratio_before_peak,
        a.peak_stress_mpa,
        a.steps,
        a.max_kinetic_ratio_before_peak
    );
    assert_eq!(a.stopped_because, "post_peak_drop");
    assert!(a.steps < c.steps, "{} vs {} steps", a.steps, c.steps);

    let g = speed_factors(&adaptive.curve, length_m, nominal);
    let fastest = g.iter().copied().fold(0.0, f64::max);
    assert!(
        fastest > 3.5,
        "the elastic phase runs at up to k = 4: {fastest}"
    );
    // Slowing before the peak: this brittle specimen breaks its first joint at the peak, but its
    // joints soften from well below it, and the platens are within 5 % of the nominal speed at
    // the peak (1.002 × when this test was written), slower at every sample on the way there.
    let at_peak = peak_index(&adaptive);
    let pts = &adaptive.curve.points;
    eprintln!("speed at the peak: {:.3} × nominal", g[at_peak - 1]);
    assert!(
        g[at_peak - 1] < 1.05,
        "speed at the peak {} × nominal",
        g[at_peak - 1]
    );
    let fast_until = g.iter().position(|&x| x == fastest).unwrap();
    assert!(
        g[fast_until..at_peak]
            .windows(2)
            .all(|w| w[1] <= w[0] + 1e-9)
    );
    assert!(
        (a.peak_stress_mpa / c.peak_stress_mpa - 1.0).abs() < 0.05,
        "peak {} against {} MPa",
        a.peak_stress_mpa,
        c.peak_stress_mpa
    );
    // Smooth: the speed changes by at most a few % of nominal from one sample to the next.
    let jump = g
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(0.0, f64::max);
    assert!(jump < 0.05, "largest change between samples {jump}");
    // Quasi-static where it matters: from half the peak to the peak, little kinetic energy.
    let half = pts
        .iter()
        .position(|p| p.axial_stress_mpa > 0.5 * a.peak_stress_mpa)
        .unwrap();
    let k_ratio = pts[half..=at_peak]
        .iter()
        .map(|p| p.kinetic_j / p.external_j)
        .fold(0.0, f64::max);
    assert!(k_ratio < 0.02, "kinetic / external {k_ratio}");
}
