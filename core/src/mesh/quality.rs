//! Mesh quality statistics: triangle angles, edge lengths, altitudes (docs/physics.md §2, §6).

use serde::Serialize;

/// The three interior angles of triangle `a b c`, degrees.
pub fn triangle_angles_deg(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> [f64; 3] {
    let ang = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        let u = [q[0] - p[0], q[1] - p[1]];
        let v = [r[0] - p[0], r[1] - p[1]];
        (u[0] * v[1] - u[1] * v[0])
            .abs()
            .atan2(u[0] * v[0] + u[1] * v[1])
            .to_degrees()
    };
    [ang(a, b, c), ang(b, c, a), ang(c, a, b)]
}

/// sin² of the smallest angle of triangle `a b c`, without trigonometry: the smallest angle
/// lies between the two longer edges, so sin θ_min = 2·area / (l_mid · l_max). Monotone in
/// θ_min (which is at most 60°), so it ranks triangles like the angle does.
#[inline]
pub fn sin2_min_angle(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let bc = [c[0] - b[0], c[1] - b[1]];
    let ca = [a[0] - c[0], a[1] - c[1]];
    let cross = ab[0] * (c[1] - a[1]) - ab[1] * (c[0] - a[0]);
    let (l0, l1, l2) = (
        ab[0] * ab[0] + ab[1] * ab[1],
        bc[0] * bc[0] + bc[1] * bc[1],
        ca[0] * ca[0] + ca[1] * ca[1],
    );
    // Product of the two largest squared lengths = (product of all) / smallest.
    let min = l0.min(l1).min(l2);
    let prod = if min == l0 {
        l1 * l2
    } else if min == l1 {
        l0 * l2
    } else {
        l0 * l1
    };
    if prod == 0.0 {
        0.0
    } else {
        cross * cross / prod
    }
}

/// The smallest angle of each triangle, degrees.
pub fn min_angles_deg(points: &[[f64; 2]], triangles: &[[u32; 3]]) -> Vec<f64> {
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| points[v as usize]);
            sin2_min_angle(a, b, c).min(1.0).sqrt().asin().to_degrees()
        })
        .collect()
}

/// Distribution of the per-triangle minimum angle.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct AngleStats {
    /// Smallest angle in the mesh, degrees.
    pub min_deg: f64,
    /// 5th percentile of the per-triangle minimum angle, degrees.
    pub p05_deg: f64,
    /// Median of the per-triangle minimum angle, degrees.
    pub median_deg: f64,
    /// Percentage of triangles whose smallest angle is under 20°.
    pub under_20_percent: f64,
    /// Counts of per-triangle minimum angles in 5° bins: `[0,5)`, `[5,10)`, …, `[55,60]`.
    pub histogram_5deg: Vec<u64>,
}

/// Statistics of per-triangle minimum angles (degrees).
pub fn angle_stats(min_angles: &[f64]) -> AngleStats {
    if min_angles.is_empty() {
        return AngleStats::default();
    }
    let mut s = min_angles.to_vec();
    let n = s.len();
    let mut q = |f: f64| {
        let k = ((f * (n - 1) as f64).round() as usize).min(n - 1);
        *s.select_nth_unstable_by(k, f64::total_cmp).1
    };
    let (p05, median) = (q(0.05), q(0.5));
    let mut hist = vec![0u64; 12];
    for &a in min_angles {
        hist[((a / 5.0) as usize).min(11)] += 1;
    }
    AngleStats {
        min_deg: min_angles.iter().copied().fold(f64::INFINITY, f64::min),
        p05_deg: p05,
        median_deg: median,
        under_20_percent: 100.0 * min_angles.iter().filter(|&&a| a < 20.0).count() as f64
            / n as f64,
        histogram_5deg: hist,
    }
}

/// Shortest edge and shortest altitude of a triangulation (same unit as the points).
pub fn min_edge_and_altitude(points: &[[f64; 2]], triangles: &[[u32; 3]]) -> (f64, f64) {
    let mut min_edge = f64::INFINITY;
    let mut min_alt = f64::INFINITY;
    for t in triangles {
        let [a, b, c] = t.map(|v| points[v as usize]);
        let area2 = ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])).abs();
        for (p, q) in [(a, b), (b, c), (c, a)] {
            let l = ((q[0] - p[0]) * (q[0] - p[0]) + (q[1] - p[1]) * (q[1] - p[1])).sqrt();
            min_edge = min_edge.min(l);
            min_alt = min_alt.min(area2 / l);
        }
    }
    (min_edge, min_alt)
}
