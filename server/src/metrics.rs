//! In-process counters exported on `/metrics` next to the queue gauges read from the database.

use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

/// Counters since start-up.
#[derive(Debug)]
pub struct Metrics {
    /// Results stored.
    pub results: AtomicU64,
    /// Leases granted.
    pub claims: AtomicU64,
    /// Leases that ran out (requeued or failed by the reaper).
    pub lease_expiries: AtomicU64,
    /// Results stored per second over the last minute: (second, count) ring.
    recent: Mutex<[(i64, u64); 60]>,
}

impl Default for Metrics {
    fn default() -> Self {
        Metrics {
            results: AtomicU64::new(0),
            claims: AtomicU64::new(0),
            lease_expiries: AtomicU64::new(0),
            recent: Mutex::new([(0, 0); 60]),
        }
    }
}

impl Metrics {
    /// Count one stored result at `now_ms`.
    pub fn result_stored(&self, now_ms: i64) {
        self.results.fetch_add(1, Ordering::Relaxed);
        let sec = now_ms.div_euclid(1000);
        let mut ring = self.recent.lock().expect("metrics lock");
        let slot = &mut ring[sec.rem_euclid(60) as usize];
        if slot.0 != sec {
            *slot = (sec, 0);
        }
        slot.1 += 1;
    }

    /// Count expired leases.
    pub fn lease_expired(&self, n: u64) {
        self.lease_expiries.fetch_add(n, Ordering::Relaxed);
    }

    /// Mean results per second over the 60 s before `now_ms` (the current second excluded).
    pub fn results_per_second(&self, now_ms: i64) -> f64 {
        let sec = now_ms.div_euclid(1000);
        let ring = self.recent.lock().expect("metrics lock");
        let n: u64 = ring
            .iter()
            .filter(|(s, _)| *s < sec && *s >= sec - 60)
            .map(|(_, c)| c)
            .sum();
        n as f64 / 60.0
    }
}
