//! Sample designs on the unit hypercube for sweep axes: grid, random, Latin hypercube and
//! scrambled Sobol. Every design is a pure function of its seed (ChaCha8, portable across
//! platforms and rand releases).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Most dimensions the Sobol generator supports (Joe & Kuo direction numbers below).
pub const SOBOL_MAX_DIM: usize = 12;

/// `n` evenly spaced values from `min` to `max` inclusive (`min` alone when `n` is 1).
pub fn linspace(min: f64, max: f64, n: usize) -> Vec<f64> {
    match n {
        0 => vec![],
        1 => vec![min],
        _ => (0..n)
            .map(|i| {
                if i == n - 1 {
                    max
                } else {
                    min + (max - min) * i as f64 / (n - 1) as f64
                }
            })
            .collect(),
    }
}

/// `n` independent uniform points in [0, 1)^dim.
pub fn random(n: usize, dim: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| (0..dim).map(|_| rng.random::<f64>()).collect())
        .collect()
}

/// A Latin hypercube of `n` points in [0, 1)^dim: in every dimension each of the `n` strata
/// `[k/n, (k+1)/n)` holds exactly one point, at a uniform position inside it (McKay,
/// Beckman & Conover 1979).
pub fn latin_hypercube(n: usize, dim: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut points = vec![vec![0.0; dim]; n];
    for d in 0..dim {
        let mut strata: Vec<usize> = (0..n).collect();
        // Fisher–Yates.
        for i in (1..n).rev() {
            let j = rng.random_range(0..=i);
            strata.swap(i, j);
        }
        for (i, p) in points.iter_mut().enumerate() {
            p[d] = (strata[i] as f64 + rng.random::<f64>()) / n as f64;
        }
    }
    points
}

/// Primitive polynomial degree `s`, coefficients `a` and initial direction numbers `m` of
/// dimensions 2..=12, from Joe & Kuo's `new-joe-kuo-6.21201` table (dimension 1 is the van der
/// Corput sequence).
const JOE_KUO: [(u32, u32, &[u32]); SOBOL_MAX_DIM - 1] = [
    (1, 0, &[1]),
    (2, 1, &[1, 3]),
    (3, 1, &[1, 3, 1]),
    (3, 2, &[1, 1, 1]),
    (4, 1, &[1, 1, 3, 3]),
    (4, 4, &[1, 3, 5, 13]),
    (5, 2, &[1, 1, 5, 5, 17]),
    (5, 4, &[1, 1, 5, 5, 5]),
    (5, 7, &[1, 1, 7, 11, 19]),
    (5, 11, &[1, 1, 5, 1, 1]),
    (5, 13, &[1, 1, 1, 3, 11]),
];

const BITS: usize = 32;

/// Direction numbers `v[k]` (left-aligned in 32 bits) of dimension `d` (0-based).
fn directions(d: usize) -> [u32; BITS] {
    let mut v = [0u32; BITS];
    if d == 0 {
        for (k, vk) in v.iter_mut().enumerate() {
            *vk = 1 << (BITS - 1 - k);
        }
        return v;
    }
    let (s, a, m) = JOE_KUO[d - 1];
    let s = s as usize;
    for k in 0..s.min(BITS) {
        v[k] = m[k] << (BITS - 1 - k);
    }
    // Bratley & Fox recurrence: v_k = a_1 v_{k-1} ⊕ ... ⊕ a_{s-1} v_{k-s+1} ⊕ v_{k-s} ⊕ (v_{k-s} >> s).
    for k in s..BITS {
        let mut x = v[k - s] ^ (v[k - s] >> s);
        for j in 1..s {
            if (a >> (s - 1 - j)) & 1 == 1 {
                x ^= v[k - j];
            }
        }
        v[k] = x;
    }
    v
}

/// The first `n` points of the Sobol sequence in [0, 1)^dim (Gray-code order, starting at the
/// origin), scrambled by a random digital shift drawn from `seed` (XOR of every coordinate with
/// one random 32-bit word per dimension), which keeps the (t, m, s)-net structure.
/// `dim` must be at most [`SOBOL_MAX_DIM`].
pub fn sobol(n: usize, dim: usize, seed: u64) -> Vec<Vec<f64>> {
    assert!(
        dim <= SOBOL_MAX_DIM,
        "sobol supports at most {SOBOL_MAX_DIM} dimensions"
    );
    let dirs: Vec<[u32; BITS]> = (0..dim).map(directions).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let shift: Vec<u32> = (0..dim).map(|_| rng.random::<u32>()).collect();
    let mut x = vec![0u32; dim];
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        if i > 0 {
            // Gray code: flip the direction of the lowest zero bit of i - 1.
            let c = (i - 1).trailing_ones() as usize;
            for d in 0..dim {
                x[d] ^= dirs[d][c.min(BITS - 1)];
            }
        }
        out.push(
            (0..dim)
                .map(|d| f64::from(x[d] ^ shift[d]) / 4_294_967_296.0)
                .collect(),
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each of the `b` equal strata of [0, 1) holds exactly `per` of the values.
    fn stratified(values: impl Iterator<Item = f64>, b: usize, per: usize) -> bool {
        let mut counts = vec![0usize; b];
        for v in values {
            assert!((0.0..1.0).contains(&v), "{v} outside [0, 1)");
            counts[(v * b as f64) as usize] += 1;
        }
        counts.iter().all(|&c| c == per)
    }

    #[test]
    fn linspace_includes_both_ends() {
        assert_eq!(linspace(1.0, 3.0, 3), vec![1.0, 2.0, 3.0]);
        assert_eq!(linspace(5.0, 9.0, 1), vec![5.0]);
    }

    #[test]
    fn lhs_has_one_point_per_stratum_in_every_dimension() {
        let pts = latin_hypercube(37, 4, 9);
        for d in 0..4 {
            assert!(stratified(pts.iter().map(|p| p[d]), 37, 1), "dimension {d}");
        }
        assert_eq!(
            pts,
            latin_hypercube(37, 4, 9),
            "deterministic from the seed"
        );
        assert_ne!(pts, latin_hypercube(37, 4, 10));
    }

    #[test]
    fn sobol_direction_numbers_start_as_published() {
        // Dimension 1 is van der Corput (v_k = 2^-(k+1)); dimension 2 starts m = 1, 3.
        let dirs1 = directions(0);
        let dirs2 = directions(1);
        assert_eq!(dirs1[0], 1 << 31);
        assert_eq!(dirs2[0], 1 << 31);
        assert_eq!(dirs2[1], 3 << 30);
    }

    #[test]
    fn sobol_is_a_net_in_every_dimension_and_pair() {
        let n = 256;
        let pts = sobol(n, SOBOL_MAX_DIM, 42);
        for d in 0..SOBOL_MAX_DIM {
            // Every 1-D projection of the first 2^m points is a (0, m, 1)-net.
            assert!(stratified(pts.iter().map(|p| p[d]), n, 1), "dimension {d}");
        }
        // Dimensions 1 and 2 form a (0, m, 2)-net: every 16×16 box holds exactly one point.
        let mut boxes = vec![0; 256];
        for p in &pts {
            boxes[(p[0] * 16.0) as usize * 16 + (p[1] * 16.0) as usize] += 1;
        }
        assert!(boxes.iter().all(|&c| c == 1));
        assert_eq!(pts, sobol(n, SOBOL_MAX_DIM, 42));
        assert_ne!(pts, sobol(n, SOBOL_MAX_DIM, 43));
    }

    #[test]
    fn random_is_deterministic_and_uniformish() {
        let a = random(1000, 2, 5);
        assert_eq!(a, random(1000, 2, 5));
        let mean: f64 = a.iter().map(|p| p[0]).sum::<f64>() / 1000.0;
        assert!((mean - 0.5).abs() < 0.05, "{mean}");
    }
}
