//! FDEM topology (docs/physics.md §2): every triangle owns its three nodes, and every interior edge
//! of the conforming triangulation becomes one 4-node cohesive element.
//!
//! Storage is structure-of-arrays, ready for the solver's hot loops. Lengths are metres.
//!
//! Node numbering is implicit: triangle `t` owns nodes `3t`, `3t+1`, `3t+2`, in counter-clockwise
//! order. A cohesive element between triangles A and B on the shared edge P–Q stores
//! `[A's copy of P, A's copy of Q, B's copy of P, B's copy of Q]`, with P→Q counter-clockwise
//! in A. Its tangent is therefore e = (Q − P)/|Q − P| and its normal n = (e_y, −e_x) points out
//! of A into B, so the opening is o = (x_B − x_A)·n and the slip s = (x_B − x_A)·e.

use serde::{Deserialize, Serialize};

/// What a cohesive element joins (docs/physics.md §1.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[repr(u8)]
pub enum BoundaryKind {
    /// Both triangles in the same grain (same mineral): an intragranular crack when it breaks.
    Intraphase = 0,
    /// Different grains of the same mineral.
    Homophase = 1,
    /// Different minerals.
    Interphase = 2,
}

impl BoundaryKind {
    /// All kinds, in their numeric order (the HDF5 `/cohesive/kind` codes).
    pub const ALL: [BoundaryKind; 3] = [
        BoundaryKind::Intraphase,
        BoundaryKind::Homophase,
        BoundaryKind::Interphase,
    ];

    /// The kind of the edge between two triangles with these grains and phases.
    ///
    /// Different minerals are always interphase, whatever the grains (this also covers the
    /// conventional model, where all triangles share grain 0); the same mineral is intraphase
    /// inside one grain and homophase across a grain boundary.
    pub fn between(grain_a: u32, phase_a: u16, grain_b: u32, phase_b: u16) -> BoundaryKind {
        if phase_a != phase_b {
            BoundaryKind::Interphase
        } else if grain_a == grain_b {
            BoundaryKind::Intraphase
        } else {
            BoundaryKind::Homophase
        }
    }

    /// Lowercase name used in JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            BoundaryKind::Intraphase => "intraphase",
            BoundaryKind::Homophase => "homophase",
            BoundaryKind::Interphase => "interphase",
        }
    }
}

/// A conforming triangulation with shared vertices, as the mesher produces it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Triangulation {
    /// Vertex positions, m.
    pub points: Vec<[f64; 2]>,
    /// Vertex indices of each triangle, counter-clockwise.
    pub triangles: Vec<[u32; 3]>,
    /// Grain of each triangle (all 0 in the conventional model).
    pub triangle_grain: Vec<u32>,
    /// Mineral phase (index into the scene's `phases`) of each triangle.
    pub triangle_phase: Vec<u16>,
}

/// The FDEM mesh: duplicated nodes, triangles and cohesive elements, structure-of-arrays.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FdemMesh {
    /// Initial x of every node, m (node `3t + k` is corner `k` of triangle `t`).
    pub node_x: Vec<f64>,
    /// Initial y of every node, m.
    pub node_y: Vec<f64>,
    /// Grain of each triangle.
    pub tri_grain: Vec<u32>,
    /// Phase of each triangle.
    pub tri_phase: Vec<u16>,
    /// Nodes of each cohesive element: `[A.P, A.Q, B.P, B.Q]` (see the module docs).
    pub coh_nodes: Vec<[u32; 4]>,
    /// The two triangles `[A, B]` of each cohesive element.
    pub coh_tris: Vec<[u32; 2]>,
    /// Grains `[grain(A), grain(B)]` of each cohesive element.
    pub coh_grains: Vec<[u32; 2]>,
    /// Kind of each cohesive element.
    pub coh_kind: Vec<BoundaryKind>,
    /// Free-surface edges: `(triangle, local edge k)` for the edge from corner k to k+1 (mod 3).
    pub boundary_edges: Vec<(u32, u8)>,
}

impl FdemMesh {
    /// Number of triangles.
    pub fn n_triangles(&self) -> usize {
        self.tri_grain.len()
    }

    /// Number of nodes (three per triangle).
    pub fn n_nodes(&self) -> usize {
        self.node_x.len()
    }

    /// Number of cohesive elements.
    pub fn n_cohesive(&self) -> usize {
        self.coh_nodes.len()
    }

    /// The three node indices of triangle `t`.
    #[inline]
    pub fn tri_nodes(t: usize) -> [usize; 3] {
        [3 * t, 3 * t + 1, 3 * t + 2]
    }

    /// Signed area of triangle `t` in its initial configuration, m² (positive: counter-clockwise).
    pub fn triangle_area(&self, t: usize) -> f64 {
        let [a, b, c] = Self::tri_nodes(t);
        0.5 * ((self.node_x[b] - self.node_x[a]) * (self.node_y[c] - self.node_y[a])
            - (self.node_x[c] - self.node_x[a]) * (self.node_y[b] - self.node_y[a]))
    }

    /// Initial length of cohesive element `c`, m.
    pub fn cohesive_length(&self, c: usize) -> f64 {
        let [p, q, _, _] = self.coh_nodes[c];
        let (p, q) = (p as usize, q as usize);
        (self.node_x[q] - self.node_x[p]).hypot(self.node_y[q] - self.node_y[p])
    }

    /// Build the FDEM topology from a conforming triangulation.
    ///
    /// Cohesive elements are created in the order of (A, A's local edge), with A < B the two
    /// triangles, so they follow the triangles through memory, and the result depends only on
    /// the triangulation, never on hashing or threads. Panics if an edge is shared by more than
    /// two triangles (a non-manifold triangulation is a mesher bug).
    pub fn from_triangulation(tri: &Triangulation) -> FdemMesh {
        let nt = tri.triangles.len();
        assert_eq!(tri.triangle_grain.len(), nt, "one grain per triangle");
        assert_eq!(tri.triangle_phase.len(), nt, "one phase per triangle");
        let mut mesh = FdemMesh {
            node_x: Vec::with_capacity(3 * nt),
            node_y: Vec::with_capacity(3 * nt),
            tri_grain: tri.triangle_grain.clone(),
            tri_phase: tri.triangle_phase.clone(),
            ..FdemMesh::default()
        };
        for t in &tri.triangles {
            for &v in t {
                let [x, y] = tri.points[v as usize];
                mesh.node_x.push(x);
                mesh.node_y.push(y);
            }
        }
        // (low vertex, high vertex, triangle, local edge)
        let mut edges: Vec<(u32, u32, u32, u8)> = Vec::with_capacity(3 * nt);
        for (t, v) in tri.triangles.iter().enumerate() {
            for k in 0..3u8 {
                let (a, b) = (v[k as usize], v[(k as usize + 1) % 3]);
                edges.push((a.min(b), a.max(b), t as u32, k));
            }
        }
        edges.sort_unstable();
        let mut joints: Vec<(u32, u8, u32, u8)> = Vec::with_capacity(edges.len() / 2);
        let mut i = 0;
        while i < edges.len() {
            let (lo, hi, ta, ka) = edges[i];
            if i + 1 < edges.len() && edges[i + 1].0 == lo && edges[i + 1].1 == hi {
                assert!(
                    i + 2 >= edges.len() || edges[i + 2].0 != lo || edges[i + 2].1 != hi,
                    "edge {lo}-{hi} is shared by more than two triangles"
                );
                let (_, _, tb, kb) = edges[i + 1];
                joints.push((ta, ka, tb, kb));
                i += 2;
            } else {
                mesh.boundary_edges.push((ta, ka));
                i += 1;
            }
        }
        // By (A, A's edge): unique per joint, and A < B.
        joints.sort_unstable();
        for (ta, ka, tb, kb) in joints {
            mesh.push_cohesive(ta, ka, tb, kb);
        }
        mesh.boundary_edges.sort_unstable();
        mesh
    }

    /// Join edge `ka` of triangle `ta` (P→Q counter-clockwise in A) to edge `kb` of `tb`.
    fn push_cohesive(&mut self, ta: u32, ka: u8, tb: u32, kb: u8) {
        let a_p = 3 * ta + ka as u32;
        let a_q = 3 * ta + (ka as u32 + 1) % 3;
        // In B the same edge runs Q→P: its corner kb is Q and kb+1 is P.
        let b_q = 3 * tb + kb as u32;
        let b_p = 3 * tb + (kb as u32 + 1) % 3;
        self.coh_nodes.push([a_p, a_q, b_p, b_q]);
        self.coh_tris.push([ta, tb]);
        let (ga, gb) = (self.tri_grain[ta as usize], self.tri_grain[tb as usize]);
        let (pa, pb) = (self.tri_phase[ta as usize], self.tri_phase[tb as usize]);
        self.coh_grains.push([ga, gb]);
        self.coh_kind.push(BoundaryKind::between(ga, pa, gb, pb));
    }
}

/// A structured rectangle of `nx × ny` cells, each split into two triangles, in metres: a
/// small, exactly known mesh for solver tests. Every triangle is grain 0, phase 0.
pub fn structured_rectangle(width_m: f64, height_m: f64, nx: usize, ny: usize) -> Triangulation {
    let mut tri = Triangulation::default();
    for j in 0..=ny {
        for i in 0..=nx {
            tri.points.push([
                width_m * i as f64 / nx as f64,
                height_m * j as f64 / ny as f64,
            ]);
        }
    }
    let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    for j in 0..ny {
        for i in 0..nx {
            // Alternate the diagonal so the mesh has no preferred direction.
            if (i + j) % 2 == 0 {
                tri.triangles
                    .push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                tri.triangles
                    .push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            } else {
                tri.triangles.push([id(i, j), id(i + 1, j), id(i, j + 1)]);
                tri.triangles
                    .push([id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
    }
    tri.triangle_grain = vec![0; tri.triangles.len()];
    tri.triangle_phase = vec![0; tri.triangles.len()];
    tri
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn structured_rectangle_topology_counts() {
        let (nx, ny) = (4, 3);
        let mesh = FdemMesh::from_triangulation(&structured_rectangle(2.0, 1.5, nx, ny));
        assert_eq!(mesh.n_triangles(), 2 * nx * ny);
        assert_eq!(mesh.n_nodes(), 6 * nx * ny);
        // Interior edges: horizontal (nx)(ny-1) + vertical (nx-1)(ny) + diagonals nx·ny.
        assert_eq!(mesh.n_cohesive(), nx * (ny - 1) + (nx - 1) * ny + nx * ny);
        assert_eq!(mesh.boundary_edges.len(), 2 * (nx + ny));
        let area: f64 = (0..mesh.n_triangles()).map(|t| mesh.triangle_area(t)).sum();
        assert!((area - 3.0).abs() < 1e-12);
        assert!((0..mesh.n_triangles()).all(|t| mesh.triangle_area(t) > 0.0));
    }

    #[test]
    fn cohesive_node_pairs_coincide_and_normal_points_into_b() {
        let mesh = FdemMesh::from_triangulation(&structured_rectangle(1.0, 1.0, 3, 3));
        for (c, n) in mesh.coh_nodes.iter().enumerate() {
            let [ap, aq, bp, bq] = n.map(|i| i as usize);
            assert_eq!(
                (mesh.node_x[ap], mesh.node_y[ap]),
                (mesh.node_x[bp], mesh.node_y[bp])
            );
            assert_eq!(
                (mesh.node_x[aq], mesh.node_y[aq]),
                (mesh.node_x[bq], mesh.node_y[bq])
            );
            // n = (e_y, -e_x) must point from A's centroid towards B's centroid.
            let (ex, ey) = (
                mesh.node_x[aq] - mesh.node_x[ap],
                mesh.node_y[aq] - mesh.node_y[ap],
            );
            let [ta, tb] = mesh.coh_tris[c].map(|t| t as usize);
            let centroid = |t: usize| {
                let [i, j, k] = FdemMesh::tri_nodes(t);
                (
                    (mesh.node_x[i] + mesh.node_x[j] + mesh.node_x[k]) / 3.0,
                    (mesh.node_y[i] + mesh.node_y[j] + mesh.node_y[k]) / 3.0,
                )
            };
            let (ca, cb) = (centroid(ta), centroid(tb));
            assert!((cb.0 - ca.0) * ey + (cb.1 - ca.1) * (-ex) > 0.0);
        }
    }

    #[test]
    fn kinds_follow_grains_and_phases() {
        assert_eq!(BoundaryKind::between(1, 0, 1, 0), BoundaryKind::Intraphase);
        assert_eq!(BoundaryKind::between(1, 0, 2, 0), BoundaryKind::Homophase);
        assert_eq!(BoundaryKind::between(1, 0, 2, 1), BoundaryKind::Interphase);
        assert_eq!(BoundaryKind::between(0, 0, 0, 1), BoundaryKind::Interphase);
    }
}
