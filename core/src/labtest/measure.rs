//! What a rock mechanics lab reports, computed from the recorded curve (docs/physics.md §8; ISRM
//! suggested methods for uniaxial compression, Fairhurst & Hudson 1999).
//!
//! Definitions used here (all stresses in the test's own sign, see [`super::curve`]):
//! - **Peak** σ_peak: the largest sampled stress of the (interval-averaged) curve; for `biaxial`
//!   the largest deviator q = σ₁ − σ₃. **Strain at peak**: the axial strain of that sample.
//! - **Tangent slope at 50 % of peak** (ISRM): the least-squares slope of stress against axial
//!   strain over the pre-peak samples with 40–60 % of the peak stress (widened to 25–75 %, then to
//!   the two samples bracketing 50 %, when too few samples fall in the window). In plane strain
//!   this slope is M = E/(1−ν²).
//! - **Lateral ratio** ν' (ISRM: tangent, at 50 % of peak): −dε_lateral/dε_axial (geometric
//!   strains) fitted over the same samples; in plane strain ν' = ν/(1−ν).
//! - **Uniaxial-stress equivalents** (what a lab compares with): ν = ν'/(1+ν'), E = M(1−ν²).
//!   The apparent joint compliance of the model is part of the model's E and is not removed.
//! - **Crack initiation** CI, as a lab measures it (Martin & Chandler 1994), from the *crack
//!   volumetric strain* ε_cv = ε_v − σ(1 − ν')/M, the volumetric strain less its elastic part
//!   (plane strain: dε_v = (1 − ν') dσ/M with the measured M and ν'): the stress at the first
//!   sample after ε_cv's pre-peak maximum at which it has fallen below that maximum by more than
//!   [`CVS_DEPARTURE_FRACTION`] of the elastic volumetric strain at the peak, σ_peak(1 − ν')/M.
//!   The maximum alone would not do: ε_cv is stationary where the stress-strain slope equals the
//!   fitted M, i.e. near 50 % of the peak, for any concave curve. The maximum is sought from the
//!   first sample of the tangent window on, so that the loading ramp's transient (strain before
//!   the load arrives) is not taken for a plateau; this method therefore cannot place CI below
//!   that window (about 40 % of the peak). The peak stress when ε_cv never departs before the
//!   peak; null for tests without E, ν and a volumetric strain.
//! - **CI, second estimate**: the lateral-strain response of Nicksiar & Martin (2012): the stress
//!   at which the lateral strain falls furthest below the straight line from the first sample to
//!   the lateral strain at CD (at the peak when there is no CD).
//! - **CI by count**: the stress at the first sample, up to the peak, at which the broken joints
//!   reach 1 % of the final count (at least one joint); the peak stress if that happens only after
//!   the peak; null when nothing broke. Every test has it.
//! - **Crack damage** CD: the stress at the global maximum of the volumetric strain (compression
//!   positive), i.e. where the specimen starts to dilate; null when the maximum is the last sample
//!   (the volumetric strain never reversed) or for tests without a lateral measurement.

use super::curve::Curve;

/// Fraction of the final broken-joint count that marks crack initiation by count.
pub const CRACK_INITIATION_FRACTION: f64 = 0.01;

/// How far below its maximum the crack volumetric strain must fall to mark crack initiation, as
/// a fraction of the elastic volumetric strain at the peak (1 %: well above the sampling noise of
/// ε_cv on the granite scenes, 0.1–0.3 %, well below the departure that cracking causes).
pub const CVS_DEPARTURE_FRACTION: f64 = 0.01;

/// How to read a curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasureSpec {
    /// Subtracted from the axial stress before anything is measured (σ₃ of a biaxial test), MPa.
    pub stress_offset_mpa: f64,
    /// Whether E and ν are measured at all (not for the Brazilian disc).
    pub elastic_constants: bool,
    /// Whether the crack damage (volumetric strain reversal) is measured (compression tests).
    pub crack_damage: bool,
    /// Plane strain: convert (M, ν') to the uniaxial-stress equivalents (E, ν).
    pub plane_strain: bool,
    /// The load compresses the specimen (axial strain positive = shortening); false: tension.
    pub compression: bool,
}

/// The lab numbers of one curve.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Measurements {
    /// Index of the peak sample.
    pub peak_index: usize,
    /// Peak stress (deviator for biaxial), MPa.
    pub peak_stress_mpa: f64,
    /// Axial strain at the peak, –.
    pub strain_at_peak: f64,
    /// Measured tangent slope at 50 % of peak (M in plane strain), MPa.
    pub tangent_slope_mpa: f64,
    /// Measured lateral ratio ν' at 50 % of peak, –.
    pub lateral_ratio: f64,
    /// Young's modulus, uniaxial-stress equivalent, GPa (0 when not measured).
    pub youngs_modulus_gpa: f64,
    /// Poisson's ratio, uniaxial-stress equivalent, – (0 when not measured).
    pub poisson_ratio: f64,
    /// Crack initiation stress from the crack volumetric strain, MPa, and its sample.
    pub crack_initiation_mpa: Option<f64>,
    /// Sample of `crack_initiation_mpa`.
    pub crack_initiation_index: Option<usize>,
    /// Crack initiation stress from the lateral-strain response, MPa.
    pub crack_initiation_lsr_mpa: Option<f64>,
    /// Crack initiation stress by count (1 % of the final broken joints), MPa.
    pub crack_initiation_count_mpa: Option<f64>,
    /// Crack damage stress, MPa.
    pub crack_damage_mpa: Option<f64>,
    /// Sample of `crack_damage_mpa`.
    pub crack_damage_index: Option<usize>,
}

/// Least-squares slope of y against x (None with fewer than two distinct x).
pub fn ls_slope(x: &[f64], y: &[f64]) -> Option<f64> {
    let n = x.len() as f64;
    if x.len() < 2 {
        return None;
    }
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
    }
    if sxx > 0.0 { Some(sxy / sxx) } else { None }
}

/// Samples (indices) of the pre-peak curve used for the 50 % tangent.
fn tangent_window(stress: &[f64], peak_index: usize, peak: f64) -> Vec<usize> {
    for (lo, hi) in [(0.4, 0.6), (0.25, 0.75)] {
        let w: Vec<usize> = (0..=peak_index)
            .filter(|&i| stress[i] >= lo * peak && stress[i] <= hi * peak)
            .collect();
        if w.len() >= 3 {
            return w;
        }
    }
    // The two samples bracketing 50 % of the peak (the last crossing before the peak).
    let half = 0.5 * peak;
    match (1..=peak_index)
        .rev()
        .find(|&i| stress[i] >= half && stress[i - 1] < half)
    {
        Some(i) => vec![i - 1, i],
        None => Vec::new(),
    }
}

/// Measure a curve (the broken-joint count of its last sample is the final count).
pub fn measure(curve: &Curve, spec: MeasureSpec) -> Measurements {
    let pts = &curve.points;
    let mut m = Measurements::default();
    if pts.is_empty() {
        return m;
    }
    let stress: Vec<f64> = pts
        .iter()
        .map(|p| p.axial_stress_mpa - spec.stress_offset_mpa)
        .collect();
    let mut peak_index = 0;
    for (i, &s) in stress.iter().enumerate() {
        if s > stress[peak_index] {
            peak_index = i;
        }
    }
    let peak = stress[peak_index];
    m.peak_index = peak_index;
    m.peak_stress_mpa = peak;
    m.strain_at_peak = pts[peak_index].axial_strain;

    // First sample of the tangent window: where the crack volumetric strain's plateau is sought.
    let mut window_start = 0;
    if spec.elastic_constants && peak > 0.0 {
        let w = tangent_window(&stress, peak_index, peak);
        window_start = w.first().copied().unwrap_or(0);
        let ea: Vec<f64> = w.iter().map(|&i| pts[i].axial_strain).collect();
        let s: Vec<f64> = w.iter().map(|&i| stress[i]).collect();
        let el: Vec<f64> = w.iter().map(|&i| pts[i].lateral_strain).collect();
        if let (Some(slope), Some(lat)) = (ls_slope(&ea, &s), ls_slope(&ea, &el)) {
            m.tangent_slope_mpa = slope;
            // Axial strain is "along the load"; the lateral strain is geometric. In compression
            // the sides bulge out (lat > 0 as ε_axial grows), in tension they draw in.
            let sign = if spec.compression { 1.0 } else { -1.0 };
            m.lateral_ratio = sign * lat;
            let (e, nu) = if spec.plane_strain {
                let nu = m.lateral_ratio / (1.0 + m.lateral_ratio);
                (slope * (1.0 - nu * nu), nu)
            } else {
                (slope, m.lateral_ratio)
            };
            m.youngs_modulus_gpa = e * 1e-3;
            m.poisson_ratio = nu;
        }
    }

    let final_broken = pts.last().map_or(0, |p| p.broken_total);
    if final_broken > 0 {
        let threshold = ((CRACK_INITIATION_FRACTION * final_broken as f64).ceil() as u64).max(1);
        m.crack_initiation_count_mpa = Some(
            (0..=peak_index)
                .find(|&i| pts[i].broken_total >= threshold)
                .map_or(peak, |i| stress[i]),
        );
    }

    if spec.crack_damage {
        let mut j = 0;
        for (i, p) in pts.iter().enumerate() {
            if p.volumetric_strain > pts[j].volumetric_strain {
                j = i;
            }
        }
        if j + 1 < pts.len() && j > 0 {
            m.crack_damage_mpa = Some(stress[j]);
            m.crack_damage_index = Some(j);
        }
        if spec.elastic_constants && m.tangent_slope_mpa > 0.0 && peak > 0.0 {
            let i = cvs_departure(curve, &stress, (window_start, peak_index), &m);
            m.crack_initiation_index = Some(i);
            m.crack_initiation_mpa = Some(stress[i]);
            let reference = m.crack_damage_index.unwrap_or(peak_index).min(peak_index);
            m.crack_initiation_lsr_mpa = lateral_strain_response(curve, &stress, reference);
        }
    }
    m
}

/// The sample of crack initiation by the crack volumetric strain (see the module docs): its
/// maximum is sought from `from` (the tangent window's first sample) to the peak, then the first
/// sample after it that falls below it by the tolerance; the peak sample when none does.
fn cvs_departure(
    curve: &Curve,
    stress: &[f64],
    (from, peak_index): (usize, usize),
    m: &Measurements,
) -> usize {
    let pts = &curve.points;
    let per_mpa = (1.0 - m.lateral_ratio) / m.tangent_slope_mpa;
    // Offsets (the confinement stage of biaxial) do not matter: only differences of ε_cv do.
    let cvs = |i: usize| pts[i].volumetric_strain - stress[i] * per_mpa;
    let tolerance = CVS_DEPARTURE_FRACTION * m.peak_stress_mpa * per_mpa.abs();
    let mut top = from;
    for i in from..=peak_index {
        if cvs(i) > cvs(top) {
            top = i;
        }
    }
    (top..=peak_index)
        .find(|&i| cvs(i) < cvs(top) - tolerance)
        .unwrap_or(peak_index)
}

/// Crack initiation by the lateral-strain response (Nicksiar & Martin 2012) over samples
/// `0..=reference`: the stress where the lateral strain is furthest below the chord from the first
/// sample to the reference sample, as a function of stress. `None` for a degenerate chord.
fn lateral_strain_response(curve: &Curve, stress: &[f64], reference: usize) -> Option<f64> {
    let pts = &curve.points;
    let (s0, l0) = (stress[0], pts[0].lateral_strain);
    let (s1, l1) = (stress[reference], pts[reference].lateral_strain);
    if reference < 2 || s1 <= s0 {
        return None;
    }
    let slope = (l1 - l0) / (s1 - s0);
    // Lateral extension grows faster than the chord once cracks open: the chord lies above the
    // curve's early, linear part; the largest gap is where the curve's slope reaches the chord's.
    let gap = |i: usize| l0 + slope * (stress[i] - s0) - pts[i].lateral_strain;
    let mut best = 0;
    for i in 0..=reference {
        if gap(i) > gap(best) {
            best = i;
        }
    }
    (best > 0).then(|| stress[best])
}

#[cfg(test)]
mod tests {
    use super::super::curve::CurvePoint;
    use super::*;

    /// A compression test that measures everything, in plane strain or not.
    fn compression(plane_strain: bool) -> MeasureSpec {
        MeasureSpec {
            stress_offset_mpa: 0.0,
            elastic_constants: true,
            crack_damage: true,
            plane_strain,
            compression: true,
        }
    }

    /// A plane-strain elastic-brittle compression curve with slope M and lateral ratio ν'.
    fn synthetic(m_mpa: f64, nu_prime: f64, peak_strain: f64) -> Curve {
        let mut c = Curve::default();
        for i in 0..=200 {
            let e = peak_strain * i as f64 / 150.0;
            let s = if i <= 150 {
                m_mpa * e
            } else {
                m_mpa * peak_strain * (1.0 - 0.01 * (i - 150) as f64)
            };
            let lat = nu_prime * e;
            c.points.push(CurvePoint {
                time_s: i as f64,
                axial_strain: e,
                lateral_strain: lat,
                volumetric_strain: e
                    - lat
                    - if i > 120 {
                        0.02 * (e - peak_strain * 0.8).powi(2) / peak_strain * 1e3
                    } else {
                        0.0
                    },
                axial_stress_mpa: s,
                broken_total: if i < 100 { 0 } else { (i - 99) as u64 },
                ..CurvePoint::default()
            });
        }
        c
    }

    #[test]
    fn plane_strain_constants_become_uniaxial_equivalents() {
        let (e, nu) = (69e3, 0.26);
        let m_mpa = e / (1.0 - nu * nu);
        let nu_p = nu / (1.0 - nu);
        let c = synthetic(m_mpa, nu_p, 0.003);
        let spec = compression(true);
        let r = measure(&c, spec);
        assert_eq!(r.peak_index, 150);
        assert!((r.peak_stress_mpa - m_mpa * 0.003).abs() < 1e-9);
        assert!((r.strain_at_peak - 0.003).abs() < 1e-15);
        assert!((r.youngs_modulus_gpa - 69.0).abs() < 1e-6, "{r:?}");
        assert!((r.poisson_ratio - 0.26).abs() < 1e-9, "{r:?}");
        // 101 broken at the end → threshold 2, first reached at sample 101.
        let ci = r.crack_initiation_count_mpa.unwrap();
        assert!((ci - c.points[101].axial_stress_mpa).abs() < 1e-9);
        let cd = r.crack_damage_mpa.unwrap();
        assert!(cd > ci && cd <= r.peak_stress_mpa, "CD {cd} CI {ci}");
    }

    #[test]
    fn no_cracks_no_reversal_give_nulls() {
        let mut c = synthetic(70e3, 0.3, 0.002);
        for p in &mut c.points {
            p.broken_total = 0;
            p.volumetric_strain = p.axial_strain;
        }
        let spec = compression(false);
        let r = measure(&c, spec);
        assert_eq!(r.crack_initiation_count_mpa, None);
        assert_eq!(r.crack_damage_mpa, None);
        assert!((r.youngs_modulus_gpa - 70.0).abs() < 1e-6);
        assert!((r.poisson_ratio - 0.3).abs() < 1e-9);
    }

    #[test]
    fn stress_offset_measures_the_deviator() {
        let mut c = synthetic(70e3, 0.3, 0.002);
        for p in &mut c.points {
            p.axial_stress_mpa += 10.0;
        }
        let spec = MeasureSpec {
            stress_offset_mpa: 10.0,
            elastic_constants: false,
            crack_damage: false,
            plane_strain: true,
            compression: true,
        };
        let r = measure(&c, spec);
        assert!((r.peak_stress_mpa - 140.0).abs() < 1e-9);
        assert_eq!(r.youngs_modulus_gpa, 0.0);
    }

    /// Compression at slope M and lateral ratio ν' up to `ci` MPa, then extra lateral extension
    /// b·(σ − ci)² (cracks opening), up to the peak `p` in 2,000 samples, then a drop.
    fn cracking(m: f64, nu_p: f64, p: f64, ci: f64, b: f64) -> Curve {
        let mut c = Curve::default();
        let n = 2000;
        for i in 0..=n + 20 {
            let s = if i <= n {
                p * i as f64 / n as f64
            } else {
                p * (1.0 - 0.02 * (i - n) as f64)
            };
            let extra = if i <= n {
                b * (s - ci).max(0.0).powi(2)
            } else {
                b * (p - ci).powi(2) + 1e-4 * (i - n) as f64
            };
            let axial = if i <= n {
                s / m
            } else {
                p / m + 1e-5 * (i - n) as f64
            };
            let lateral = nu_p * s / m + extra;
            c.points.push(CurvePoint {
                time_s: i as f64,
                axial_strain: axial,
                lateral_strain: lateral,
                volumetric_strain: axial - lateral,
                axial_stress_mpa: s,
                ..CurvePoint::default()
            });
        }
        c
    }

    #[test]
    fn crack_initiation_is_the_departure_of_the_crack_volumetric_strain() {
        let (m, nu_p, p, ci) = (70e3, 0.35, 200.0, 140.0);
        // CD (dε_v/dσ = 0) at σ = ci + (1 − ν')/(2bM) = 180 MPa.
        let b = (1.0 - nu_p) / (2.0 * m * 40.0);
        let c = cracking(m, nu_p, p, ci, b);
        let spec = compression(false);
        let r = measure(&c, spec);
        let ds = p / 2000.0;
        assert!((r.tangent_slope_mpa - m).abs() < 1e-6 * m, "{r:?}");
        assert!((r.crack_damage_mpa.unwrap() - 180.0).abs() <= ds, "{r:?}");
        // b·(σ − ci)² = 1 % of p(1 − ν')/M.
        let tol = CVS_DEPARTURE_FRACTION * p * (1.0 - nu_p) / m;
        let expected = ci + (tol / b).sqrt();
        let got = r.crack_initiation_mpa.unwrap();
        assert!((got - expected).abs() <= ds, "CVS CI {got} vs {expected}");
        assert_eq!(r.crack_initiation_index, Some((got / ds).round() as usize));
        // LSR: the gap c·σ − ν'σ/M − b(σ − ci)² to the chord to CD peaks where its slope is 0.
        let cd = 180.0;
        let chord = (nu_p * cd / m + b * (cd - ci) * (cd - ci)) / cd;
        let expected = ci + (chord - nu_p / m) / (2.0 * b);
        let got = r.crack_initiation_lsr_mpa.unwrap();
        assert!(
            (got - expected).abs() <= 2.0 * ds,
            "LSR CI {got} vs {expected}"
        );
        assert!(got < cd && got > ci);
    }

    #[test]
    fn crack_volumetric_strain_that_never_departs_gives_the_peak() {
        let c = cracking(70e3, 0.35, 200.0, 250.0, 1e-7);
        let spec = compression(false);
        let r = measure(&c, spec);
        assert_eq!(r.crack_initiation_mpa, Some(r.peak_stress_mpa));
        // The same after a loading-ramp transient in which the load rises to 10 MPa before the
        // specimen strains: ε_cv first falls, which is no crack initiation.
        let mut t = Curve::default();
        for i in 0..100 {
            t.points.push(CurvePoint {
                time_s: i as f64,
                axial_stress_mpa: 10.0 * i as f64 / 100.0,
                ..CurvePoint::default()
            });
        }
        for p in &c.points {
            t.points.push(CurvePoint {
                time_s: p.time_s + 100.0,
                axial_stress_mpa: p.axial_stress_mpa + 10.0,
                ..*p
            });
        }
        let r = measure(&t, spec);
        assert_eq!(r.crack_initiation_mpa, Some(r.peak_stress_mpa), "{r:?}");
    }

    #[test]
    fn least_squares_slope() {
        assert_eq!(ls_slope(&[0.0, 1.0, 2.0], &[1.0, 3.0, 5.0]), Some(2.0));
        assert_eq!(ls_slope(&[1.0, 1.0], &[1.0, 3.0]), None);
        assert_eq!(ls_slope(&[1.0], &[1.0]), None);
    }
}
