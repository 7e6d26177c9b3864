//! Exponential backoff with full jitter, for retrying a server that does not answer.
//!
//! Delay n (0-based) is drawn uniformly from [base · 2^n / 2, base · 2^n], capped at `max`:
//! half-jitter keeps a floor (no hot retry loop) while spreading a fleet that lost the server
//! at the same instant, so it does not come back as one synchronized burst.

use std::time::Duration;

/// Retry delays: grows ×2 per failure up to a cap, jittered; [`Backoff::reset`] on success.
#[derive(Debug, Clone)]
pub struct Backoff {
    base: Duration,
    max: Duration,
    failures: u32,
    rng: SplitMix64,
}

impl Backoff {
    /// Delays from `base` doubling up to `max`, jitter seeded from `seed`.
    pub fn new(base: Duration, max: Duration, seed: u64) -> Self {
        Backoff {
            base,
            max: max.max(base),
            failures: 0,
            rng: SplitMix64(seed),
        }
    }

    /// The delay before the next retry (and count one more failure).
    pub fn next_delay(&mut self) -> Duration {
        let exp = self.failures.min(30);
        self.failures = self.failures.saturating_add(1);
        let full = self
            .base
            .saturating_mul(1u32 << exp.min(20))
            .min(self.max)
            .as_secs_f64();
        Duration::from_secs_f64(full * (0.5 + 0.5 * self.rng.unit()))
    }

    /// Failures since the last reset.
    pub fn failures(&self) -> u32 {
        self.failures
    }

    /// Forget the failures (the server answered).
    pub fn reset(&mut self) {
        self.failures = 0;
    }

    /// A jittered copy of `d`: uniform in [d · 0.75, d · 1.25] (poll intervals).
    pub fn jitter(&mut self, d: Duration) -> Duration {
        d.mul_f64(0.75 + 0.5 * self.rng.unit())
    }
}

/// SplitMix64 (Steele, Lea & Flood 2014): enough randomness for jitter, no dependency.
#[derive(Debug, Clone)]
struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delays_double_within_jitter_and_stop_at_the_cap() {
        let base = Duration::from_millis(100);
        let max = Duration::from_secs(2);
        let mut b = Backoff::new(base, max, 7);
        for n in 0..12u32 {
            let full = (0.1 * 2f64.powi(n as i32)).min(2.0);
            let d = b.next_delay().as_secs_f64();
            assert!(
                d >= full * 0.5 - 1e-9 && d <= full + 1e-9,
                "delay {n}: {d} not in [{}, {full}]",
                full * 0.5
            );
        }
        assert_eq!(b.failures(), 12);
        b.reset();
        assert!(b.next_delay() <= base);
    }

    #[test]
    fn jitter_spreads_two_workers_apart() {
        let mut a = Backoff::new(Duration::from_secs(1), Duration::from_secs(60), 1);
        let mut b = Backoff::new(Duration::from_secs(1), Duration::from_secs(60), 2);
        let da: Vec<_> = (0..8).map(|_| a.next_delay()).collect();
        let db: Vec<_> = (0..8).map(|_| b.next_delay()).collect();
        assert_ne!(da, db);
        let j = a.jitter(Duration::from_secs(4)).as_secs_f64();
        assert!((3.0..=5.0).contains(&j), "{j}");
    }
}
