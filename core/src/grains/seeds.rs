//! Poisson seeds (docs/physics.md §1): N independent uniform points in the domain.
//!
//! The generator is `ChaCha8Rng` seeded with the scene seed, on the stream of the realization
//! index, so every (seed, realization) pair is a fixed, portable grain structure.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::Domain;

/// The portable generator of a realization: ChaCha8 seeded with `seed` on stream `realization`.
pub fn realization_rng(seed: u64, realization: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(realization);
    rng
}

/// `n` uniform random points strictly inside `domain`, mm (a binomial point process: the
/// Poisson process conditioned on its count). Disc points come from rejection in the square.
pub fn poisson_seeds(domain: &Domain, n: usize, rng: &mut ChaCha8Rng) -> Vec<[f64; 2]> {
    let mut out = Vec::with_capacity(n);
    match *domain {
        Domain::Rectangle {
            width_mm,
            height_mm,
        } => {
            while out.len() < n {
                let p = [
                    rng.random::<f64>() * width_mm,
                    rng.random::<f64>() * height_mm,
                ];
                if p[0] > 0.0 && p[1] > 0.0 {
                    out.push(p);
                }
            }
        }
        Domain::Disc { radius_mm, .. } => {
            while out.len() < n {
                let p = [
                    (2.0 * rng.random::<f64>() - 1.0) * radius_mm,
                    (2.0 * rng.random::<f64>() - 1.0) * radius_mm,
                ];
                if p[0] * p[0] + p[1] * p[1] < radius_mm * radius_mm {
                    out.push(p);
                }
            }
        }
    }
    out
}
