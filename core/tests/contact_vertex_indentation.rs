//! A needle poked into a surface vertex, into the corner of a triangle that touches the free
//! surface only at that vertex, is resisted: such fan triangles are candidates too, so the
//! potential is complete at surface vertices.
//!
//! ```text
//!                 ╲╲  needle (separate body), tip 2 mm deep along the wedge bisector
//!   ─────────┬─────●───────   top surface, vertex (0.2, 0.2)
//!            │    ╱│
//!            │  ╱ M│          M = lower-right triangle of the cell: it owns no free edge
//!            │╱    │
//! ```

mod common;

use common::blocks;
use grainfrac_core::contact::{ContactParams, ContactSystem, NodalState};
use grainfrac_core::topology::{FdemMesh, Triangulation};

#[test]
fn needle_into_a_vertex_only_triangle_is_resisted() {
    let mut tri = blocks(&[(0.0, 0.0, 0.4, 0.2, 4, 2)]);
    let n_body = tri.triangles.len();
    // The needle: tip inside M's 45° corner at the vertex, pointing along its bisector (247.5°).
    let bis = 247.5f64.to_radians();
    let depth = 0.002;
    let tip = [0.2 + depth * bis.cos(), 0.2 + depth * bis.sin()];
    let back = |da: f64| {
        let a = bis + std::f64::consts::PI + da.to_radians();
        [tip[0] + 0.05 * a.cos(), tip[1] + 0.05 * a.sin()]
    };
    let base = tri.points.len() as u32;
    tri.points.extend([tip, back(-3.0), back(3.0)]);
    let mut needle = [base, base + 1, base + 2];
    let needle_tri = Triangulation {
        points: tri.points.clone(),
        triangles: vec![needle],
        triangle_grain: vec![0],
        triangle_phase: vec![0],
    };
    if FdemMesh::from_triangulation(&needle_tri).triangle_area(0) < 0.0 {
        needle.swap(1, 2);
    }
    tri.triangles.push(needle);
    tri.triangle_grain.push(1);
    tri.triangle_phase.push(0);
    let mesh = FdemMesh::from_triangulation(&tri);
    // M: the body triangle with a corner at (0.2, 0.2) and no free edge.
    let at_vertex = |t: usize| {
        FdemMesh::tri_nodes(t)
            .iter()
            .any(|&n| mesh.node_x[n] == 0.2 && mesh.node_y[n] == 0.2)
    };
    let m = (0..n_body)
        .find(|&t| at_vertex(t) && !mesh.boundary_edges.iter().any(|e| e.0 as usize == t))
        .expect("a vertex-only triangle at the vertex");
    let params = ContactParams {
        penalty_pa: 1e9,
        tangential_ratio: 0.1,
        friction: 0.0,
        skin_m: 1e-3,
    };
    let mut cs = ContactSystem::new(&mesh, params);
    assert!(cs.candidates().contains(&(m as u32)));
    let n = mesh.n_nodes();
    let (mut fx, mut fy) = (vec![0.0; n], vec![0.0; n]);
    let v = vec![0.0; n];
    let st = cs.compute(
        NodalState::new(&mesh.node_x, &mesh.node_y, &v, &v, &mut fx, &mut fy),
        1e-6,
        &mut [],
    );
    // The needle crosses the surface at the vertex, so it grazes every fan triangle there, but
    // the deep part of the overlap is in M: the pair (M, needle) must carry most of the force.
    assert!(st.touching >= 1);
    let corners = |t: usize| FdemMesh::tri_nodes(t).map(|i| [mesh.node_x[i], mesh.node_y[i]]);
    let pm = grainfrac_core::contact::narrow::triangle_pair(&corners(m), &corners(n_body), 1e9);
    let f_m = [
        pm.fb.iter().map(|f| f[0]).sum::<f64>(),
        pm.fb.iter().map(|f| f[1]).sum::<f64>(),
    ];
    let needle_nodes = 3 * n_body..3 * n_body + 3;
    let f_needle = [
        needle_nodes.clone().map(|i| fx[i]).sum::<f64>(),
        needle_nodes.clone().map(|i| fy[i]).sum::<f64>(),
    ];
    let f_body = [
        (0..3 * n_body).map(|i| fx[i]).sum::<f64>(),
        (0..3 * n_body).map(|i| fy[i]).sum::<f64>(),
    ];
    let push_out = -(f_needle[0] * bis.cos() + f_needle[1] * bis.sin());
    eprintln!("needle force {f_needle:?} N/m (outward {push_out:.4e}), body {f_body:?}");
    assert!(push_out > 0.0, "the needle is not pushed out: {f_needle:?}");
    let mag = f_needle[0].hypot(f_needle[1]);
    assert!(
        push_out > 0.9 * mag,
        "force not along the needle: {f_needle:?}"
    );
    let share = (f_m[0] * f_needle[0] + f_m[1] * f_needle[1]) / (mag * mag);
    eprintln!("share of the pair (M, needle): {share:.3}");
    assert!(share > 0.9, "M carries only {share} of the needle's force");
    assert!((f_needle[0] + f_body[0]).abs() < 1e-9 * mag);
    assert!((f_needle[1] + f_body[1]).abs() < 1e-9 * mag);
}
