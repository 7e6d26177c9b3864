//! Determinism and scale: the same input gives bit-identical forces, and the search handles
//! ~40 k candidate triangles (docs/physics.md §7.9).
//!
//! ```text
//!   ┌─┬─┬─┬─┬─┬─┬─┐   a block whose joints are all broken and whose pieces are jostled:
//!   │╲│╱┆╲│╱┆╲│╱┆ │   every triangle is a candidate, neighbours overlap a little
//!   └─┴─┴─┴─┴─┴─┴─┘
//! ```

mod common;

use common::Rng;
use grainfrac_core::contact::{ContactParams, ContactStep, ContactSystem, NodalState, Platen};
use grainfrac_core::topology::{FdemMesh, structured_rectangle};
use std::time::Instant;

fn params(h: f64) -> ContactParams {
    ContactParams {
        penalty_pa: 1e10,
        tangential_ratio: 0.1,
        friction: 0.6,
        skin_m: 0.1 * h,
    }
}

/// A `nx × ny` block of side h cells with every joint broken and nodes jostled by ±`amp`·h,
/// pressed between two platens.
fn shattered(
    nx: usize,
    ny: usize,
    amp: f64,
    seed: u64,
) -> (FdemMesh, ContactSystem, Vec<f64>, Vec<f64>) {
    let h = 0.01;
    let mesh =
        FdemMesh::from_triangulation(&structured_rectangle(nx as f64 * h, ny as f64 * h, nx, ny));
    let mut cs = ContactSystem::new(&mesh, params(h));
    for c in 0..mesh.n_cohesive() {
        cs.activate_broken(&mesh, c);
    }
    let mut rng = Rng(seed);
    let x = mesh
        .node_x
        .iter()
        .map(|v| v + rng.uniform(-amp, amp) * h)
        .collect();
    let y = mesh
        .node_y
        .iter()
        .map(|v| v + rng.uniform(-amp, amp) * h)
        .collect();
    (mesh, cs, x, y)
}

fn platens(top: f64) -> [Platen; 2] {
    [
        Platen::new([0.0, 1.0], [0.0, 1e-4], 0.5),
        Platen::new([0.0, -1.0], [0.0, top - 1e-4], 0.5),
    ]
}

fn run(seed: u64) -> (Vec<f64>, Vec<f64>, Vec<ContactStep>, [Platen; 2]) {
    let (mesh, mut cs, x, y) = shattered(20, 10, 0.05, seed);
    let n = mesh.n_nodes();
    let mut rng = Rng(seed + 1);
    let vx: Vec<f64> = (0..n).map(|_| rng.uniform(-100.0, 100.0)).collect();
    let vy: Vec<f64> = (0..n).map(|_| rng.uniform(-100.0, 100.0)).collect();
    let mut pl = platens(0.1);
    let (mut fx, mut fy) = (vec![0.0; n], vec![0.0; n]);
    let mut steps = Vec::new();
    // Several steps so the stored slips matter.
    for _ in 0..5 {
        fx.iter_mut().chain(fy.iter_mut()).for_each(|f| *f = 0.0);
        steps.push(cs.compute(
            NodalState::new(&x, &y, &vx, &vy, &mut fx, &mut fy),
            1e-5,
            &mut pl,
        ));
    }
    (fx, fy, steps, pl)
}

#[test]
fn same_input_gives_bit_identical_forces() {
    let (fx1, fy1, s1, p1) = run(3);
    let (fx2, fy2, s2, p2) = run(3);
    assert!(s1[4].touching > 100, "too few contacts: {:?}", s1[4]);
    assert!(s1[4].friction_dissipated_j > 0.0);
    let bits = |v: &[f64]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&fx1), bits(&fx2));
    assert_eq!(bits(&fy1), bits(&fy2));
    assert_eq!(s1, s2);
    assert_eq!(p1, p2);
    // A different jostle gives different forces (the comparison can fail).
    let (fx3, _, _, _) = run(4);
    assert_ne!(bits(&fx1), bits(&fx3));
}

#[test]
fn thread_count_does_not_change_a_bit() {
    let in_pool = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            // Big enough for several parallel chunks.
            let (mesh, mut cs, x, y) = shattered(60, 40, 0.05, 5);
            let n = mesh.n_nodes();
            let mut rng = Rng(9);
            let v: Vec<f64> = (0..n).map(|_| rng.uniform(-100.0, 100.0)).collect();
            let (mut fx, mut fy) = (vec![0.0; n], vec![0.0; n]);
            let mut pl = platens(0.4);
            let mut steps = Vec::new();
            for _ in 0..3 {
                steps.push(cs.compute(
                    NodalState::new(&x, &y, &v, &v, &mut fx, &mut fy),
                    1e-5,
                    &mut pl,
                ));
            }
            let bits: Vec<u64> = fx.iter().chain(&fy).map(|f| f.to_bits()).collect();
            (bits, steps)
        })
    };
    let (b1, s1) = in_pool(1);
    let (b3, s3) = in_pool(3);
    assert!(s1[0].pairs > 8192, "only {} pairs: one chunk", s1[0].pairs);
    assert_eq!(b1, b3);
    assert_eq!(s1, s3);
}

#[test]
fn forty_thousand_candidates_search_matches_brute_force_and_is_timed() {
    let (mesh, mut cs, x, y) = shattered(200, 100, 0.02, 11);
    assert_eq!(cs.candidates().len(), 40_000);
    let n = mesh.n_nodes();
    let v = vec![0.0; n];
    let (mut fx, mut fy) = (vec![0.0; n], vec![0.0; n]);
    let mut pl = platens(1.0);
    let t0 = Instant::now();
    let first = cs.compute(
        NodalState::new(&x, &y, &v, &v, &mut fx, &mut fy),
        1e-7,
        &mut pl,
    );
    let t_search = t0.elapsed();
    assert!(first.searched);
    let reps = 20;
    let t1 = Instant::now();
    let mut last = first;
    for _ in 0..reps {
        last = cs.compute(
            NodalState::new(&x, &y, &v, &v, &mut fx, &mut fy),
            1e-7,
            &mut pl,
        );
    }
    let t_step = t1.elapsed() / reps;
    assert!(!last.searched);
    let t2 = Instant::now();
    let brute = cs.brute_force_pairs(&x, &y);
    let t_brute = t2.elapsed();
    eprintln!(
        "40 000 candidates: {} pairs ({} touching); first compute (with search) {:?}, \
         compute without search {:?}/step, brute force {:?}",
        last.pairs, last.touching, t_search, t_step, t_brute
    );
    assert_eq!(cs.pairs(), &brute[..]);
    assert!(last.touching > 10_000);
}
