//! Descriptive statistics of a sample: moments from SQL sums, order statistics, Student-t
//! confidence intervals and the two-parameter Weibull maximum-likelihood fit.

/// Sums that SQL aggregates per point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sums {
    /// Sample size.
    pub n: u64,
    /// Σx.
    pub sum: f64,
    /// Σx².
    pub sum_sq: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

impl Sums {
    /// The sums of a slice (for tests and in-memory use).
    pub fn of(xs: &[f64]) -> Sums {
        Sums {
            n: xs.len() as u64,
            sum: xs.iter().sum(),
            sum_sq: xs.iter().map(|x| x * x).sum(),
            min: xs.iter().copied().fold(f64::INFINITY, f64::min),
            max: xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        }
    }

    /// Arithmetic mean.
    pub fn mean(&self) -> f64 {
        self.sum / self.n as f64
    }

    /// Sample standard deviation (n − 1 in the denominator); `None` below two values.
    pub fn sd(&self) -> Option<f64> {
        if self.n < 2 {
            return None;
        }
        let n = self.n as f64;
        let var = (self.sum_sq - self.sum * self.sum / n) / (n - 1.0);
        Some(var.max(0.0).sqrt())
    }
}

/// Percentile `p` in [0, 1] of sorted values by linear interpolation between order statistics
/// (Hyndman & Fan type 7, numpy's default).
pub fn percentile_sorted(sorted: &[f64], p: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let h = (sorted.len() - 1) as f64 * p;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    Some(sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo]))
}

/// Percentiles `ps` of unsorted values by the same rule as [`percentile_sorted`], using
/// selection instead of a full sort. Reorders `values`. The percentiles are taken in ascending
/// order, each selection only over the values above the previous one's rank, so three
/// percentiles cost about two passes of selection rather than three.
pub fn percentiles_select(values: &mut [f64], ps: &[f64]) -> Vec<Option<f64>> {
    let n = values.len();
    let mut out = vec![None; ps.len()];
    if n == 0 {
        return out;
    }
    // Select on integer keys ordered as f64::total_cmp orders the values (cheaper to compare);
    // the key map is its own inverse.
    let key = |x: f64| {
        let b = x.to_bits() as i64;
        b ^ (((b >> 63) as u64) >> 1) as i64
    };
    let value = |k: i64| f64::from_bits((k ^ (((k >> 63) as u64) >> 1) as i64) as u64);
    let mut keys: Vec<i64> = values.iter().map(|&x| key(x)).collect();
    let mut order: Vec<usize> = (0..ps.len()).collect();
    order.sort_by(|&a, &b| ps[a].total_cmp(&ps[b]));
    // keys[..start] are in place below every key of keys[start..]; `last` is the rank and value
    // of the previous selection.
    let mut start = 0;
    let mut last: Option<(usize, f64)> = None;
    for i in order {
        let h = (n - 1) as f64 * ps[i];
        let lo = h.floor() as usize;
        let a = match last {
            Some((rank, v)) if rank == lo => v,
            _ => {
                let (_, &mut a, _) = keys[start..].select_nth_unstable(lo - start);
                start = lo + 1;
                value(a)
            }
        };
        last = Some((lo, a));
        let b = keys[lo + 1..]
            .iter()
            .map(|&k| value(k))
            .fold(f64::INFINITY, f64::min);
        let b = if b.is_finite() { b } else { a };
        out[i] = Some(a + (h - lo as f64) * (b - a));
    }
    for (v, k) in values.iter_mut().zip(keys) {
        *v = value(k);
    }
    out
}

pub use grainfrac_core::stats::{student_t_cdf, student_t_quantile};

/// t_{0.975, df}, memoised: a sweep's points mostly share one sample size, and each quantile
/// costs a bisection over the incomplete beta function.
fn t975(df: u64) -> f64 {
    static CACHE: std::sync::OnceLock<std::sync::Mutex<std::collections::HashMap<u64, f64>>> =
        std::sync::OnceLock::new();
    let cache = CACHE.get_or_init(Default::default);
    if let Some(&t) = cache.lock().expect("t cache").get(&df) {
        return t;
    }
    let t = student_t_quantile(0.975, df as f64);
    cache.lock().expect("t cache").insert(df, t);
    t
}

/// Two-sided 95 % confidence interval of the mean, `mean ± t_{0.975, n−1} · sd / √n`.
pub fn mean_ci95(sums: &Sums) -> Option<(f64, f64)> {
    let sd = sums.sd()?;
    let n = sums.n as f64;
    let half = t975(sums.n - 1) * sd / n.sqrt();
    Some((sums.mean() - half, sums.mean() + half))
}

/// A two-parameter Weibull fit: P(X ≤ x) = 1 − exp(−(x/scale)^modulus).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WeibullFit {
    /// Shape k (the Weibull modulus m).
    pub modulus: f64,
    /// Scale λ, in the unit of the data.
    pub scale: f64,
}

/// e^y for y ≤ 0 (the Weibull fit's (x/xmax)ᵏ), within a few units in the last place of
/// `f64::exp`, in straight-line arithmetic that vectorises (libm's exp is a call per value and
/// was most of the fit's time). y = n·ln 2 + r with |r| ≤ ln 2 / 2; e^r by its Taylor series
/// to degree 13 (truncation below 4e-18 relative); 2ⁿ from the exponent bits. Below −708 the
/// value (under 3e-308) is returned as 0, which changes no sum that also holds a 1.
#[inline]
fn exp_nonpositive(y: f64) -> f64 {
    const LN2_HI: f64 = 6.931_471_803_691_238e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    const INV_LN2: f64 = std::f64::consts::LOG2_E;
    // 1.5·2⁵²: adding it rounds to an integer, kept in the low mantissa bits.
    const ROUND: f64 = 6_755_399_441_055_744.0;
    let y = y.clamp(-708.0, 0.0);
    let t = y * INV_LN2 + ROUND;
    let n = t - ROUND;
    let r = (y - n * LN2_HI) - n * LN2_LO;
    let mut p = 1.0 / 6_227_020_800.0; // 1/13!
    for c in [
        1.0 / 479_001_600.0,
        1.0 / 39_916_800.0,
        1.0 / 3_628_800.0,
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0,
    ] {
        p = p * r + c;
    }
    let n = (t.to_bits() as i64).wrapping_sub(ROUND.to_bits() as i64);
    let scale = f64::from_bits(((n + 1023) as u64) << 52);
    let e = p * scale;
    if y <= -708.0 { 0.0 } else { e }
}

/// Maximum-likelihood Weibull fit. The shape solves
/// g(k) = Σxᵏ ln x / Σxᵏ − 1/k − mean(ln x) = 0 (g is increasing), by Halley's method (Newton
/// with the second derivative: cubic convergence, so two or three passes over the data from a
/// good start) started from Menon's moment estimate and safeguarded by bisection; then
/// λ = (Σxᵏ / n)^(1/k). Values are divided by their maximum first so xᵏ cannot overflow.
/// `None` with fewer than two values, any value ≤ 0 or non-finite, or all values equal.
pub fn weibull_mle(xs: &[f64]) -> Option<WeibullFit> {
    if xs.len() < 2 || xs.iter().any(|&x| !(x > 0.0 && x.is_finite())) {
        return None;
    }
    let xmax = xs.iter().copied().fold(0.0, f64::max);
    let ln: Vec<f64> = xs.iter().map(|&x| (x / xmax).ln()).collect();
    let n = xs.len() as f64;
    let mean_ln = ln.iter().sum::<f64>() / n;
    let var_ln = ln.iter().map(|l| (l - mean_ln).powi(2)).sum::<f64>() / (n - 1.0);
    if var_ln <= 1e-300 {
        return None;
    }
    // One pass: Σw, Σw·l, Σw·l², Σw·l³ with w = exp(k·l). The exponentials go into `w` first,
    // a loop the compiler vectorises (see [`exp_nonpositive`]); the sums follow in order.
    let mut w = vec![0.0; ln.len()];
    let sums = |k: f64, w: &mut [f64]| {
        for (w, &l) in w.iter_mut().zip(&ln) {
            *w = exp_nonpositive(k * l);
        }
        let (mut s0, mut s1, mut s2, mut s3) = (0.0, 0.0, 0.0, 0.0);
        for (&w, &l) in w.iter().zip(&ln) {
            let wl = w * l;
            s0 += w;
            s1 += wl;
            s2 += wl * l;
            s3 += wl * l * l;
        }
        (s0, s1, s2, s3)
    };
    // Halley from the moment estimate k₀ = π / (σ_ln √6); every evaluation also narrows a
    // bracket [lo, hi] around the root, and a step leaving it becomes a bisection (or a
    // doubling while no upper bound is known).
    let mut k = std::f64::consts::PI / (6.0 * var_ln).sqrt();
    let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
    let mut s0_at_k = f64::NAN;
    for _ in 0..200 {
        let (s0, s1, s2, s3) = sums(k, &mut w);
        let (a, b, c) = (s1 / s0, s2 / s0, s3 / s0);
        let v = a - 1.0 / k - mean_ln;
        let dv = b - a * a + 1.0 / (k * k);
        let d2v = c - 3.0 * a * b + 2.0 * a * a * a - 2.0 / (k * k * k);
        if v < 0.0 {
            lo = k;
        } else {
            hi = k;
        }
        let halley = dv - 0.5 * v * d2v / dv;
        let step = if halley > 0.0 { v / halley } else { v / dv };
        let mut next = k - step;
        if !(next > lo && next < hi) {
            next = if hi.is_finite() {
                0.5 * (lo + hi)
            } else {
                2.0 * k
            };
        }
        // Halley's error after a step is of the order of the step cubed (relative to k, with
        // a coefficient of order one), so a step below 1e-6·k lands within ~1e-18·k of the root
        // and needs no further pass; a bisection step is not trusted that way.
        let halley_step = next == k - step;
        if (next - k).abs() <= 1e-12 * k || (halley_step && step.abs() <= 1e-6 * k) {
            // Σxᵏ at the final k from this pass: Σw·e^{δl} = Σ w(1 + δl + (δl)²/2 + (δl)³/6)
            // + O((δl)⁴), with |δl| ≲ 1e-6·k·|ln(x/xmax)|, far below f64 resolution.
            let d = next - k;
            s0_at_k = s0 + d * (s1 + d * (0.5 * s2 + d * s3 / 6.0));
            k = next;
            break;
        }
        k = next;
    }
    if !s0_at_k.is_finite() {
        s0_at_k = ln.iter().map(|&l| exp_nonpositive(k * l)).sum();
    }
    Some(WeibullFit {
        modulus: k,
        scale: xmax * (s0_at_k / n).powf(1.0 / k),
    })
}

/// Everything reported about one scalar at one point.
#[derive(Debug, Clone, PartialEq, serde::Serialize, utoipa::ToSchema)]
pub struct Describe {
    /// Sample size.
    pub n: u64,
    /// Mean.
    pub mean: Option<f64>,
    /// Sample standard deviation.
    pub sd: Option<f64>,
    /// 95 % confidence interval of the mean `[low, high]` (Student t; null below n = 2).
    pub ci95: Option<[f64; 2]>,
    /// Whether `ci95` is meaningful: n ≥ 5 (`MIN_N_CI95`). Below that the interval is still
    /// given (from n = 2 on) but is mostly the t quantile; show it with its n, marked.
    pub ci95_meaningful: bool,
    /// Smallest value.
    pub min: Option<f64>,
    /// 5th percentile.
    pub p05: Option<f64>,
    /// Median.
    pub median: Option<f64>,
    /// 95th percentile.
    pub p95: Option<f64>,
    /// Largest value.
    pub max: Option<f64>,
}

/// Describe a sample from its SQL sums and its values (in any order; reordered).
pub fn describe(sums: &Sums, values: &mut [f64]) -> Describe {
    let some = sums.n > 0;
    let q = percentiles_select(values, &[0.05, 0.5, 0.95]);
    Describe {
        n: sums.n,
        mean: some.then(|| sums.mean()),
        sd: sums.sd(),
        ci95: mean_ci95(sums).map(|(a, b)| [a, b]),
        ci95_meaningful: sums.n >= super::MIN_N_CI95,
        min: some.then_some(sums.min),
        p05: q[0],
        median: q[1],
        p95: q[2],
        max: some.then_some(sums.max),
    }
}

/// The moments of a scalar known only by its running sums (no value list, so no quantiles):
/// the per-realization statistics at a crack state.
#[derive(Debug, Clone, PartialEq, serde::Serialize, utoipa::ToSchema)]
pub struct Moments {
    /// Sample size: the realizations that count for this value.
    pub n: u64,
    /// Mean (null at n = 0).
    pub mean: Option<f64>,
    /// Sample standard deviation (null below n = 2).
    pub sd: Option<f64>,
    /// 95 % confidence interval of the mean `[low, high]` (Student t; null below n = 2).
    pub ci95: Option<[f64; 2]>,
    /// Whether `ci95` is meaningful: n ≥ 5 (`MIN_N_CI95`).
    pub ci95_meaningful: bool,
}

/// The moments of a sample from its count, sum and sum of squares.
pub fn moments(n: u64, sum: f64, sum_sq: f64) -> Moments {
    let sums = Sums {
        n,
        sum,
        sum_sq,
        min: f64::NAN,
        max: f64::NAN,
    };
    Moments {
        n,
        mean: (n > 0).then(|| sums.mean()),
        sd: sums.sd(),
        ci95: mean_ci95(&sums).map(|(a, b)| [a, b]),
        ci95_meaningful: n >= super::MIN_N_CI95,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_interpolate() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(percentile_sorted(&v, 0.5), Some(3.0));
        assert!((percentile_sorted(&v, 0.05).unwrap() - 1.2).abs() < 1e-12);
        assert!((percentile_sorted(&v, 0.95).unwrap() - 4.8).abs() < 1e-12);
    }

    #[test]
    fn selection_percentiles_equal_sorted_ones() {
        let mut rng = 12345u64;
        let mut v: Vec<f64> = (0..101)
            .map(|_| {
                rng = rng
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (rng >> 11) as f64 / (1u64 << 53) as f64
            })
            .collect();
        let mut sorted = v.clone();
        sorted.sort_by(f64::total_cmp);
        let ps = [0.0, 0.05, 0.3, 0.5, 0.95, 1.0];
        let got = percentiles_select(&mut v, &ps);
        for (p, g) in ps.iter().zip(got) {
            assert_eq!(g, percentile_sorted(&sorted, *p), "p = {p}");
        }
        // In any order, repeated, on values already partly ordered by the selections above.
        let ps = [0.95, 0.05, 0.5, 0.5, 1.0, 0.0, 0.3, 0.051];
        let got = percentiles_select(&mut v, &ps);
        for (p, g) in ps.iter().zip(got) {
            assert_eq!(g, percentile_sorted(&sorted, *p), "p = {p}");
        }
        assert_eq!(
            percentiles_select(&mut [7.0], &[0.05, 0.95]),
            vec![Some(7.0), Some(7.0)]
        );
        assert_eq!(percentiles_select(&mut [], &[0.5]), vec![None]);
    }

    /// The fit before Halley's method: Newton's, evaluating Σxᵏ again at the end.
    fn weibull_newton(xs: &[f64]) -> (f64, f64) {
        let xmax = xs.iter().copied().fold(0.0, f64::max);
        let ln: Vec<f64> = xs.iter().map(|&x| (x / xmax).ln()).collect();
        let n = xs.len() as f64;
        let mean_ln = ln.iter().sum::<f64>() / n;
        let var_ln = ln.iter().map(|l| (l - mean_ln).powi(2)).sum::<f64>() / (n - 1.0);
        let mut k = std::f64::consts::PI / (6.0 * var_ln).sqrt();
        for _ in 0..200 {
            let (mut s0, mut s1, mut s2) = (0.0, 0.0, 0.0);
            for &l in &ln {
                let w = (k * l).exp();
                s0 += w;
                s1 += w * l;
                s2 += w * l * l;
            }
            let v = s1 / s0 - 1.0 / k - mean_ln;
            let dv = (s2 * s0 - s1 * s1) / (s0 * s0) + 1.0 / (k * k);
            let next = k - v / dv;
            let done = (next - k).abs() <= 1e-13 * k;
            k = next;
            if done {
                break;
            }
        }
        let s0: f64 = ln.iter().map(|&l| (k * l).exp()).sum();
        (k, xmax * (s0 / n).powf(1.0 / k))
    }

    #[test]
    fn the_vectorised_exp_matches_libm() {
        let mut worst = 0.0f64;
        let mut y = 0.0;
        while y > -708.0 {
            let (a, b) = (exp_nonpositive(y), y.exp());
            worst = worst.max(((a - b) / b).abs());
            y -= 0.000_731_3;
        }
        for y in [0.0, -1e-300, -0.5 * std::f64::consts::LN_2, -707.9] {
            let (a, b) = (exp_nonpositive(y), y.exp());
            worst = worst.max(((a - b) / b).abs());
        }
        assert!(worst < 1e-15, "worst relative error {worst:e}");
        assert_eq!(exp_nonpositive(-800.0), 0.0);
        assert_eq!(exp_nonpositive(0.0), 1.0);
    }

    /// The fit agrees with the reference Newton fit to 1e-10 in modulus and scale.
    fn agrees(xs: &[f64]) {
        let fit = weibull_mle(xs).unwrap();
        let (m, scale) = weibull_newton(xs);
        assert!((fit.modulus - m).abs() <= 1e-10 * m, "{fit:?} vs {m}");
        assert!(
            (fit.scale - scale).abs() <= 1e-10 * scale,
            "{fit:?} vs {scale}"
        );
    }

    #[test]
    fn weibull_equals_the_newton_fit() {
        let mut rng = 987654321u64;
        let mut uniform = || {
            rng = rng
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((rng >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        for (k, n) in [(1.5, 3), (3.0, 12), (8.0, 1000), (25.0, 200), (60.0, 50)] {
            let xs: Vec<f64> = (0..n)
                .map(|_| 180.0 * (-(1.0 - uniform()).ln()).powf(1.0 / k))
                .collect();
            agrees(&xs);
        }
        // Uniform, not Weibull (the benchmark's sample).
        let xs: Vec<f64> = (0..1000).map(|_| 150.0 + 100.0 * uniform()).collect();
        agrees(&xs);
    }

    #[test]
    fn weibull_recovers_its_parameters_from_a_large_sample() {
        // Inverse-CDF quantiles of Weibull(k = 8, λ = 200) at (i − 0.5)/n.
        let n = 4000;
        let xs: Vec<f64> = (0..n)
            .map(|i| {
                let u = (i as f64 + 0.5) / n as f64;
                200.0 * (-(1.0 - u).ln()).powf(1.0 / 8.0)
            })
            .collect();
        let fit = weibull_mle(&xs).unwrap();
        assert!((fit.modulus - 8.0).abs() < 0.1, "{fit:?}");
        assert!((fit.scale - 200.0).abs() < 0.5, "{fit:?}");
        assert!(weibull_mle(&[3.0, 3.0, 3.0]).is_none());
        assert!(weibull_mle(&[3.0, -1.0]).is_none());
    }
}
