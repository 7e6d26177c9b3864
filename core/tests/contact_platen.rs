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

#[test]
fn a_loosened_joint_at_the_surface_exposes_its_faces_to_the_platen() {
    //   platen ↓ (normal −y) at y = 0.2
    //   ┌───●───┐   ● a top vertex; M owns a copy of it but no top edge: only its joints
    //   │ ╲ M ╱ │     hold that copy up to the surface
    //   A copy of ● sunk 10 µm into the platen is pushed back only once a joint at ● has let go
    //   (issue 15: it sank unresisted while the joint slid, and met the platen at the break).
    let tri = blocks(&[(0.0, 0.0, 0.4, 0.2, 4, 2)]);
    let mesh = grainfrac_core::topology::FdemMesh::from_triangulation(&tri);
    let at = |n: usize| mesh.node_x[n] == 0.2 && mesh.node_y[n] == 0.2;
    let on_top_edge = |t: usize| {
        mesh.boundary_edges.iter().any(|&(e, k)| {
            let (a, b) = (
                3 * e as usize + k as usize,
                3 * e as usize + (k as usize + 1) % 3,
            );
            e as usize == t && (at(a) || at(b))
        })
    };
    let copy = (0..mesh.n_nodes())
        .find(|&n| at(n) && !on_top_edge(n / 3))
        .expect("a triangle touching the top only at the vertex");
    let joint = (0..mesh.n_cohesive())
        .find(|&c| {
            let [ap, aq, bp, bq] = mesh.coh_nodes[c];
            [ap, aq, bp, bq].contains(&(copy as u32))
        })
        .unwrap();
    let params = ContactParams {
        penalty_pa: P_N,
        tangential_ratio: 0.1,
        friction: 0.0,
        skin_m: 1e-3,
    };
    let mut cs = ContactSystem::new(&mesh, params);
    let n = mesh.n_nodes();
    let (x, mut y) = (mesh.node_x.clone(), mesh.node_y.clone());
    y[copy] += 1e-5;
    let v = vec![0.0; n];
    let push = |cs: &mut ContactSystem| {
        let mut platens = [Platen::new([0.0, -1.0], [0.0, 0.2], 0.0)];
        let (mut fx, mut fy) = (vec![0.0; n], vec![0.0; n]);
        let nodes = grainfrac_core::contact::NodalState::new(&x, &y, &v, &v, &mut fx, &mut fy);
        cs.compute(nodes, 1e-7, &mut platens);
        fy[copy]
    };
    assert_eq!(
        push(&mut cs),
        0.0,
        "held by its joints: not a platen edge yet"
    );
    cs.activate_softened(&mesh, joint);
    // Only the tip of the face (a 10⁻⁴ fraction of it) is in: p_n·½δ·(δ/ℓ) = 0.5 N/m.
    let f = push(&mut cs);
    assert!(f < -0.4, "the platen pushes the sunk copy back down: {f}");
}
