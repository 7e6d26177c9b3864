//! Property test: random seeds, shapes, grain counts (10–5,000) and densities keep every mesh
//! invariant (see `common::check_invariants`).

mod common;

use common::{BRAZILIAN, UCS, check_invariants, scene_with};
use grainfrac_core::mesh::mesh_scene;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

fn seed_from_env() -> RngSeed {
    RngSeed::Fixed(
        std::env::var("PROPTEST_RNG_SEED")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(20_261_212),
    )
}

proptest! {
    // Few, large cases: the whole suite must stay well under a minute on two cores. A fixed
    // generator seed keeps CI reproducible; set PROPTEST_RNG_SEED to explore other cases.
    #![proptest_config(ProptestConfig {
        cases: 16,
        max_shrink_iters: 8,
        rng_seed: seed_from_env(),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]
    #[test]
    fn random_specimens_keep_every_invariant(
        seed in any::<u64>(),
        realization in 0u64..1000,
        disc in any::<bool>(),
        log_grains in (10f64).ln()..(5000f64).ln(),
        // d/h of 2.3 is about 16 triangles per grain, 4.6 about 64, 10 about 300.
        d_over_h in prop_oneof![2.3f64..4.6, 1.2f64..10.0],
        min_angle in 20.0f64..26.0,
        regularize in prop::bool::weighted(0.8),
    ) {
        let area: f64 = if disc { std::f64::consts::PI * 400.0 } else { 1250.0 };
        // At most about 300,000 triangles per case (3 (d/h)² per grain).
        let n = log_grains.exp().min(100_000.0 / (d_over_h * d_over_h)).max(10.0);
        let d = (4.0 * area / (std::f64::consts::PI * n)).sqrt();
        let h = d / d_over_h;
        let s = scene_with(if disc { BRAZILIAN } else { UCS }, |v| {
            v["seed"] = seed.into();
            v["realization"] = realization.into();
            v["grains"]["mean_size_mm"] = d.into();
            v["grains"]["regularization"]["enabled"] = regularize.into();
            v["mesh"]["element_size_mm"] = h.into();
            v["mesh"]["min_angle_deg"] = min_angle.into();
        });
        let m = mesh_scene(&s).unwrap();
        prop_assert!(m.report.refinement_complete);
        check_invariants(&s, &m);
    }
}
