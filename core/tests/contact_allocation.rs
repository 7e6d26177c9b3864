//! compute() allocates nothing once warmed up, searches included: every buffer it owns keeps its
//! capacity (the crate forbids `unsafe`, so no counting allocator; rayon's own scheduling is not
//! covered).
//!
//! ```text
//!   5 warm-up steps ──► 200 steps (some re-searching) ──► buffer capacities unchanged
//! ```

mod common;

use common::Rng;
use grainfrac_core::contact::{ContactParams, ContactSystem, NodalState, Platen};
use grainfrac_core::topology::{FdemMesh, structured_rectangle};
#[test]
fn compute_is_allocation_free_after_warm_up() {
    let h = 0.01;
    let mesh = FdemMesh::from_triangulation(&structured_rectangle(0.6, 0.4, 60, 40));
    let params = ContactParams {
        penalty_pa: 1e10,
        tangential_ratio: 0.1,
        friction: 0.6,
        skin_m: 0.02 * h,
    };
    let mut cs = ContactSystem::new(&mesh, params);
    for c in 0..mesh.n_cohesive() {
        cs.activate_broken(&mesh, c);
    }
    let n = mesh.n_nodes();
    let mut rng = Rng(1);
    let mut x: Vec<f64> = mesh
        .node_x
        .iter()
        .map(|v| v + rng.uniform(-0.03, 0.03) * h)
        .collect();
    let y: Vec<f64> = mesh
        .node_y
        .iter()
        .map(|v| v + rng.uniform(-0.03, 0.03) * h)
        .collect();
    let v: Vec<f64> = (0..n).map(|_| rng.uniform(-1.0, 1.0)).collect();
    let (mut fx, mut fy) = (vec![0.0; n], vec![0.0; n]);
    let mut platens = [
        Platen::new([0.0, 1.0], [0.0, 1e-4], 0.5),
        Platen::new([0.0, -1.0], [0.0, 0.4 - 1e-4], 0.5),
    ];
    for _ in 0..5 {
        cs.compute(
            NodalState::new(&x, &y, &v, &v, &mut fx, &mut fy),
            1e-6,
            &mut platens,
        );
    }
    let before = cs.buffer_capacity();
    let mut searches = 0;
    for s in 0..200 {
        // Drift the right half slowly so the list goes stale now and then.
        for i in n / 2..n {
            x[i] += 1e-3 * h * (s % 3) as f64;
        }
        let st = cs.compute(
            NodalState::new(&x, &y, &v, &v, &mut fx, &mut fy),
            1e-6,
            &mut platens,
        );
        searches += st.searched as usize;
    }
    assert!(
        searches >= 2,
        "only {searches} searches: the test must re-search"
    );
    assert_eq!(
        cs.buffer_capacity(),
        before,
        "a buffer grew during 200 warm steps"
    );
}
