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
/// selection (O(n) each) instead of a full sort. Reorders `values`.
pub fn percentiles_select(values: &mut [f64], ps: &[f64]) -> Vec<Option<f64>> {
    let n = values.len();
    ps.iter()
        .map(|&p| {
            if n == 0 {
                return None;
            }
            let h = (n - 1) as f64 * p;
            let lo = h.floor() as usize;
            let (_, &mut a, right) = values.select_nth_unstable_by(lo, f64::total_cmp);
            let b = right.iter().copied().fold(f64::INFINITY, f64::min);
            let b = if b.is_finite() { b } else { a };
            Some(a + (h - lo as f64) * (b - a))
        })
        .collect()
}

/// ln Γ(x) for x > 0 (Lanczos, g = 7, n = 9).
fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Continued fraction of the incomplete beta function (modified Lentz, Numerical Recipes §6.4).
fn beta_cf(a: f64, b: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let clamp = |v: f64| if v.abs() < TINY { TINY } else { v };
    let mut c = 1.0;
    let mut d = 1.0 / clamp(1.0 - (a + b) * x / (a + 1.0));
    let mut h = d;
    for m in 1..300 {
        let m = m as f64;
        let even = m * (b - m) * x / ((a + 2.0 * m - 1.0) * (a + 2.0 * m));
        let odd = -(a + m) * (a + b + m) * x / ((a + 2.0 * m) * (a + 2.0 * m + 1.0));
        let mut last = 0.0;
        for coef in [even, odd] {
            d = 1.0 / clamp(1.0 + coef * d);
            c = clamp(1.0 + coef / c);
            last = d * c;
            h *= last;
        }
        if (last - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}

/// Regularized incomplete beta I_x(a, b).
fn inc_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    if x < (a + 1.0) / (a + b + 2.0) {
        ln_front.exp() * beta_cf(a, b, x) / a
    } else {
        1.0 - ln_front.exp() * beta_cf(b, a, 1.0 - x) / b
    }
}

/// CDF of Student's t with `df` degrees of freedom.
pub fn student_t_cdf(t: f64, df: f64) -> f64 {
    let x = df / (df + t * t);
    let tail = 0.5 * inc_beta(df / 2.0, 0.5, x);
    if t >= 0.0 { 1.0 - tail } else { tail }
}

/// Quantile of Student's t (`p` in (0.5, 1)), by bisection on the CDF.
pub fn student_t_quantile(p: f64, df: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    while student_t_cdf(hi, df) < p {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if student_t_cdf(mid, df) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-12 * hi.max(1.0) {
            break;
        }
    }
    0.5 * (lo + hi)
}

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

/// Maximum-likelihood Weibull fit. The shape solves
/// g(k) = Σxᵏ ln x / Σxᵏ − 1/k − mean(ln x) = 0 (g is increasing), by Newton's method started
/// from Menon's moment estimate and safeguarded by bisection; then λ = (Σxᵏ / n)^(1/k).
/// Values are divided by their maximum first so xᵏ cannot overflow. `None` with fewer than two
/// values, any value ≤ 0 or non-finite, or all values equal.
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
    // g(k) and g'(k).
    let g = |k: f64| {
        let (mut s0, mut s1, mut s2) = (0.0, 0.0, 0.0);
        for &l in &ln {
            let w = (k * l).exp();
            s0 += w;
            s1 += w * l;
            s2 += w * l * l;
        }
        let v = s1 / s0 - 1.0 / k - mean_ln;
        let dv = (s2 * s0 - s1 * s1) / (s0 * s0) + 1.0 / (k * k);
        (v, dv)
    };
    // Newton from the moment estimate k₀ = π / (σ_ln √6); every evaluation also narrows a
    // bracket [lo, hi] around the root, and a step leaving it becomes a bisection (or a
    // doubling while no upper bound is known).
    let mut k = std::f64::consts::PI / (6.0 * var_ln).sqrt();
    let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
    for _ in 0..200 {
        let (v, dv) = g(k);
        if v < 0.0 {
            lo = k;
        } else {
            hi = k;
        }
        let mut next = k - v / dv;
        if !(next > lo && next < hi) {
            next = if hi.is_finite() {
                0.5 * (lo + hi)
            } else {
                2.0 * k
            };
        }
        if (next - k).abs() <= 1e-12 * k {
            k = next;
            break;
        }
        k = next;
    }
    let s0: f64 = ln.iter().map(|&l| (k * l).exp()).sum();
    Some(WeibullFit {
        modulus: k,
        scale: xmax * (s0 / n).powf(1.0 / k),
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
    /// 95 % confidence interval of the mean `[low, high]` (Student t).
    pub ci95: Option<[f64; 2]>,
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
        min: some.then_some(sums.min),
        p05: q[0],
        median: q[1],
        p95: q[2],
        max: some.then_some(sums.max),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_quantiles_match_tables() {
        // Two-sided 95 % critical values from standard tables.
        for (df, t) in [
            (1.0, 12.706),
            (2.0, 4.303),
            (5.0, 2.571),
            (10.0, 2.228),
            (30.0, 2.042),
        ] {
            let q = student_t_quantile(0.975, df);
            assert!((q - t).abs() < 1e-3, "df {df}: {q} vs {t}");
        }
        assert!((student_t_cdf(0.0, 7.0) - 0.5).abs() < 1e-12);
    }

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
        assert_eq!(
            percentiles_select(&mut [7.0], &[0.05, 0.95]),
            vec![Some(7.0), Some(7.0)]
        );
        assert_eq!(percentiles_select(&mut [], &[0.5]), vec![None]);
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
