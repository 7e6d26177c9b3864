//! Mineral phases (docs/physics.md §1): one mineral per item (a grain, or a triangle in the
//! conventional model) so that the area fractions match the targets within one item's area.
//!
//! Greedy on area, randomised by the seed: items are taken largest first (ties in a random
//! order), and each goes to a phase drawn at random, weighted by its remaining deficit, among
//! the phases that can take the item without overshooting by more than half of it; when none
//! can, to the phase with the largest deficit. Small items come last and fill the gaps.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

/// The outcome of a phase assignment.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseAssignment {
    /// Phase index of every item.
    pub phase: Vec<u16>,
    /// Achieved area fraction of every phase.
    pub achieved: Vec<f64>,
}

/// Assign one of `targets.len()` phases (target area fractions summing to 1) to every item of
/// the given areas (any unit).
pub fn assign_phases(areas: &[f64], targets: &[f64], rng: &mut ChaCha8Rng) -> PhaseAssignment {
    let n = areas.len();
    let total: f64 = areas.iter().sum();
    let mut order: Vec<usize> = (0..n).collect();
    // Random order first, so that the stable sort breaks ties randomly.
    for i in (1..n).rev() {
        let j = rng.random_range(0..=i);
        order.swap(i, j);
    }
    order.sort_by(|&a, &b| areas[b].total_cmp(&areas[a]));
    let mut deficit: Vec<f64> = targets.iter().map(|f| f * total).collect();
    let mut phase = vec![0u16; n];
    for &i in &order {
        let a = areas[i];
        let weight_sum: f64 = deficit.iter().filter(|&&d| d >= 0.5 * a).sum();
        let chosen = if weight_sum > 0.0 {
            let mut r = rng.random::<f64>() * weight_sum;
            let mut pick = None;
            for (k, &d) in deficit.iter().enumerate() {
                if d >= 0.5 * a {
                    pick = Some(k);
                    if r < d {
                        break;
                    }
                    r -= d;
                }
            }
            pick.expect("some phase has weight")
        } else {
            let mut best = 0;
            for k in 1..deficit.len() {
                if deficit[k] > deficit[best] {
                    best = k;
                }
            }
            best
        };
        phase[i] = chosen as u16;
        deficit[chosen] -= a;
    }
    let mut achieved = vec![0.0; targets.len()];
    for (i, &p) in phase.iter().enumerate() {
        achieved[p as usize] += areas[i];
    }
    for f in &mut achieved {
        *f /= total;
    }
    PhaseAssignment { phase, achieved }
}
