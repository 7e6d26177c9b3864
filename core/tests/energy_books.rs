//! The energy soak's smallest failing cases (issue 15): a 10 × 20 mm granite UCS specimen
//! (`scenes/ucs-granite.json` with only the size, seed and realization changed). Before the fix,
//! seed 7 realization 1 ended with a balance error of 3.3 % and seed 4 realization 1 with 3.0 %:
//! triangles around a vertex whose joints had slid interpenetrated unresisted while intact joints
//! still "held" them, and met contact with that overlap at once when the vertex split. Both
//! must now close their books to 0.5 % at every energy monitor and stop at the post-peak drop.
//!
//! ```text
//!   ┌──────────┐  10 × 20 mm, 2.8 mm grains, h = 0.65 mm,
//!   │ ╲╱╲╱╲╱╲╱ │  contact and friction between pieces on
//!   │ ╱╲╱╲╱╲╱╲ │
//!   └──────────┘
//! ```

mod common;

use common::{UCS, scene_with};
use grainfrac_core::labtest::{RunOptions, run_scene};
use grainfrac_core::summary::StopReason;

fn small(seed: u64, realization: u64) -> grainfrac_core::Scene {
    scene_with(UCS, |v| {
        v["specimen"]["width_mm"] = 10.0.into();
        v["specimen"]["height_mm"] = 20.0.into();
        v["seed"] = seed.into();
        v["realization"] = realization.into();
    })
}

#[test]
fn the_soaks_smallest_failing_ucs_cases_close_their_books() {
    for (seed, realization) in [(7, 1), (4, 1)] {
        let r = run_scene(&small(seed, realization), RunOptions::default()).unwrap();
        let s = &r.summary;
        eprintln!(
            "seed {seed} r {realization}: {:?}, peak {:.1} MPa, largest balance error {:.3} %",
            s.stopped_because,
            s.peak_stress_mpa,
            100.0 * s.max_balance_error
        );
        assert_eq!(s.stopped_because, StopReason::PostPeakDrop);
        let max = s.max_balance_error;
        assert!(max < 0.005, "seed {seed} r {realization}: {max}");
    }
}
