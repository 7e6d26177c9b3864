//! Small meshes and node selections for lab tests and the verification problems.

use crate::topology::{FdemMesh, Triangulation, structured_rectangle};

/// Every node (all copies) whose initial position satisfies `keep(x, y)`, in index order.
pub fn nodes_where(mesh: &FdemMesh, keep: impl Fn(f64, f64) -> bool) -> Vec<u32> {
    (0..mesh.n_nodes())
        .filter(|&i| keep(mesh.node_x[i], mesh.node_y[i]))
        .map(|i| i as u32)
        .collect()
}

/// Free edges `(P, Q)` (counter-clockwise in their triangle) whose two ends satisfy `keep`.
pub fn boundary_edges_where(mesh: &FdemMesh, keep: impl Fn(f64, f64) -> bool) -> Vec<(u32, u32)> {
    mesh.boundary_edges
        .iter()
        .map(|&(t, k)| (3 * t + k as u32, 3 * t + (k as u32 + 1) % 3))
        .filter(|&(p, q)| {
            let at = |n: u32| (mesh.node_x[n as usize], mesh.node_y[n as usize]);
            let ((px, py), (qx, qy)) = (at(p), at(q));
            keep(px, py) && keep(qx, qy)
        })
        .collect()
}

/// A structured `nx × ny` rectangle (see [`structured_rectangle`]) whose triangles take their
/// phase from the cell row: `phase_of_row(j)`, with one grain per phase.
pub fn layered_rectangle(
    width_m: f64,
    height_m: f64,
    nx: usize,
    ny: usize,
    phase_of_row: impl Fn(usize) -> u16,
) -> FdemMesh {
    let mut tri = structured_rectangle(width_m, height_m, nx, ny);
    for (t, tr) in tri.triangles.iter().enumerate() {
        let yc: f64 = tr.iter().map(|&v| tri.points[v as usize][1]).sum::<f64>() / 3.0;
        let row = ((yc / height_m * ny as f64).floor() as usize).min(ny - 1);
        tri.triangle_phase[t] = phase_of_row(row);
        tri.triangle_grain[t] = tri.triangle_phase[t] as u32;
    }
    FdemMesh::from_triangulation(&tri)
}

/// A structured rectangle whose interior vertices are moved by up to `fraction` of a cell, with
/// a fixed pseudo-random pattern from `seed`: an irregular mesh of known extent.
pub fn jittered_rectangle(
    width_m: f64,
    height_m: f64,
    nx: usize,
    ny: usize,
    fraction: f64,
    seed: u64,
) -> Triangulation {
    let mut tri = structured_rectangle(width_m, height_m, nx, ny);
    let (dx, dy) = (width_m / nx as f64, height_m / ny as f64);
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut next = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    for j in 1..ny {
        for i in 1..nx {
            let p = &mut tri.points[j * (nx + 1) + i];
            p[0] += fraction * dx * next();
            p[1] += fraction * dy * next();
        }
    }
    tri
}
