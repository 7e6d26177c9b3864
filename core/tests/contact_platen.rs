//! A block resting on a platen under gravity: the platen's reaction equals the weight, and the
//! block sinks by d = σℓ/p_n (docs/physics.md §5, §8).
//!
//! ```text
//!        ┌──┬──┬──┬──┐
//!        │╱ │ ╲│╱ │ ╲│   elastic block, ρ g ↓
//!        └──┴──┴──┴──┘
//!   ▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒  rigid platen, normal ↑, reaction F = −W
//! ```

mod common;

use common::{Model, blocks};
use grainfrac_core::contact::{ContactParams, ContactSystem, Platen};

const P_N: f64 = 1e9;

#[test]
fn block_on_platen_reaction_equals_weight() {
    let (w, h, nx, ny) = (0.4, 0.2, 4, 2);
    let mut m = Model::new(&blocks(&[(0.0, 0.0, w, h, nx, ny)]), 2000.0, 1e8, 0.25, 1e9);
    m.gravity = [0.0, -10.0];
    m.damping = 2000.0;
    let params = ContactParams {
        penalty_pa: P_N,
        tangential_ratio: 0.1,
        friction: 0.5,
        skin_m: 1e-3,
    };
    let mut cs = ContactSystem::new(&m.mesh, params);
    let mut platens = [Platen::new([0.0, 1.0], [0.0, 0.0], 0.5)];
    for _ in 0..5000 {
        m.step(&mut cs, &mut platens, 2e-5);
    }
    let weight = m.total_mass() * 10.0;
    let f = platens[0].force;
    let err = (f[1] + weight).abs() / weight;
    eprintln!("reaction {f:?} N/m, weight {weight} N/m, error {err:.2e}");
    assert!(err < 1e-3, "reaction error {err}");
    assert!(f[0].abs() < 1e-6 * weight, "tangential reaction {}", f[0]);
    // Mean sinking of the bottom nodes: d = σℓ/p_n with σ = W/w, ℓ = w/nx.
    // (Nodes of the bottom free edges: the force is p_n × their mean penetration.)
    let mut bottom = Vec::new();
    for &(t, k) in &m.mesh.boundary_edges {
        let (a, b) = (
            3 * t as usize + k as usize,
            3 * t as usize + (k as usize + 1) % 3,
        );
        if m.mesh.node_y[a] == 0.0 && m.mesh.node_y[b] == 0.0 {
            bottom.extend([a, b]);
        }
    }
    assert_eq!(bottom.len(), 2 * nx);
    let sink = -bottom.iter().map(|&i| m.y[i]).sum::<f64>() / bottom.len() as f64;
    let exact = weight / w * (w / nx as f64) / P_N;
    let err = (sink - exact).abs() / exact;
    eprintln!("sinking {sink:.4e} m, σℓ/p_n = {exact:.4e} m, error {err:.2e}");
    assert!(err < 0.02, "sinking error {err}");
}
