//! Cracks as Kranz (1983) classifies them: connected sets of broken joints, each of one of four
//! microcrack types (docs/physics.md §4.7).
//!
//! **Cracks.** Two broken joints belong to the same crack when they share a vertex of the mesh
//! (an end point of their edges in the conforming triangulation, before the nodes were
//! duplicated). Connection is topological only: pieces that touch or slide on each other through
//! contact after breaking do not join their cracks, and a crack is the same however far its faces
//! have moved.
//!
//! **Boundary points.** A vertex is a boundary point of the grains around it when it lies on a
//! grain boundary (an end of a joint between two grains) or on the specimen's free surface.
//!
//! **Types.** Let the crack's *grain-interior* joints be those with one grain on both sides.
//! - *grain-boundary*: no grain-interior joint, every joint is on a grain boundary;
//! - *transgranular*: grain-interior joints in two or more grains: it crosses at least one
//!   boundary into another grain's interior;
//! - *intergranular*: grain-interior joints in one grain only, touching boundary points at two or
//!   more distinct vertices: it runs across the grain from boundary to boundary;
//! - *intragranular*: grain-interior joints in one grain only, touching at most one boundary
//!   point, and no grain-boundary joint: it starts or ends inside the grain. A grain-boundary
//!   crack with a dead-end branch into one grain (one boundary point) stays *grain-boundary*.
//!
//! In the conventional model (`grains.model = "none"`) the whole specimen is one grain and every
//! crack is intragranular or intergranular (surface to surface).

use super::curve::Curve;
use super::measure::Measurements;
use crate::solver::{BrokenJoint, count_joints};
use crate::summary::{CrackState, CrackStates, KranzCount, KranzCounts};
use crate::topology::FdemMesh;

/// One of Kranz's four microcrack types (`as u8`: the code in `result.h5`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum KranzType {
    /// Along grain boundaries only.
    GrainBoundary = 0,
    /// Inside one grain, reaching at most one boundary point.
    Intragranular = 1,
    /// Inside one grain, from boundary to boundary.
    Intergranular = 2,
    /// Through the interiors of two or more grains.
    Transgranular = 3,
}

impl KranzType {
    /// All four, in the order of the summary.
    pub const ALL: [KranzType; 4] = [
        KranzType::GrainBoundary,
        KranzType::Intragranular,
        KranzType::Intergranular,
        KranzType::Transgranular,
    ];

    /// The snake_case name used in summaries and CSV columns.
    pub fn as_str(self) -> &'static str {
        match self {
            KranzType::GrainBoundary => "grain_boundary",
            KranzType::Intragranular => "intragranular",
            KranzType::Intergranular => "intergranular",
            KranzType::Transgranular => "transgranular",
        }
    }
}

/// One crack: its joints (cohesive element indices, ascending), type and length.
#[derive(Debug, Clone, PartialEq)]
pub struct Crack {
    /// Its broken joints, ascending.
    pub joints: Vec<u32>,
    /// Its type.
    pub kind: KranzType,
    /// Total initial length of its joints, m.
    pub length_m: f64,
}

/// What the classification needs of a mesh, computed once per run: mesh vertex of every joint
/// end and which vertices are boundary points.
#[derive(Debug, Clone)]
pub struct CrackGeometry {
    /// `[vertex of P, vertex of Q]` of each cohesive element.
    joint_vertices: Vec<[u32; 2]>,
    /// Whether each vertex is a boundary point.
    boundary_point: Vec<bool>,
    /// Grain on both sides of each joint, or `None` for a grain-boundary joint.
    interior_grain: Vec<Option<u32>>,
    /// Initial length of each joint, m.
    length_m: Vec<f64>,
}

impl CrackGeometry {
    /// The geometry of `mesh`: mesh vertices are recovered from the duplicated nodes, which are
    /// bitwise copies of their vertex's position.
    pub fn of(mesh: &FdemMesh) -> CrackGeometry {
        let n = mesh.n_nodes();
        let mut order: Vec<u32> = (0..n as u32).collect();
        let key = |i: u32| {
            (
                mesh.node_x[i as usize].to_bits(),
                mesh.node_y[i as usize].to_bits(),
            )
        };
        order.sort_unstable_by_key(|&i| (key(i), i));
        let mut vertex = vec![0u32; n];
        let mut next = 0u32;
        for (k, &i) in order.iter().enumerate() {
            if k > 0 && key(order[k - 1]) != key(i) {
                next += 1;
            }
            vertex[i as usize] = next;
        }
        let n_vertices = if n == 0 { 0 } else { next as usize + 1 };
        let mut boundary_point = vec![false; n_vertices];
        let joint_vertices: Vec<[u32; 2]> = mesh
            .coh_nodes
            .iter()
            .map(|c| [vertex[c[0] as usize], vertex[c[1] as usize]])
            .collect();
        let interior_grain: Vec<Option<u32>> = mesh
            .coh_grains
            .iter()
            .map(|&[a, b]| (a == b).then_some(a))
            .collect();
        for (v, g) in joint_vertices.iter().zip(&interior_grain) {
            if g.is_none() {
                boundary_point[v[0] as usize] = true;
                boundary_point[v[1] as usize] = true;
            }
        }
        for &(t, k) in &mesh.boundary_edges {
            let (t, k) = (t as usize, k as usize);
            boundary_point[vertex[3 * t + k] as usize] = true;
            boundary_point[vertex[3 * t + (k + 1) % 3] as usize] = true;
        }
        let length_m = (0..mesh.n_cohesive())
            .map(|c| mesh.cohesive_length(c))
            .collect();
        CrackGeometry {
            joint_vertices,
            boundary_point,
            interior_grain,
            length_m,
        }
    }

    /// The cracks formed by the broken joints `joints` (cohesive indices, any order, no
    /// repeats), ordered by their smallest joint.
    pub fn cracks(&self, joints: impl IntoIterator<Item = u32>) -> Vec<Crack> {
        let mut joints: Vec<u32> = joints.into_iter().collect();
        joints.sort_unstable();
        // Union-find over the joints, through the vertices they touch.
        let mut parent: Vec<usize> = (0..joints.len()).collect();
        fn root(parent: &mut [usize], mut i: usize) -> usize {
            while parent[i] != i {
                parent[i] = parent[parent[i]];
                i = parent[i];
            }
            i
        }
        let mut ends: Vec<(u32, usize)> = joints
            .iter()
            .enumerate()
            .flat_map(|(k, &c)| self.joint_vertices[c as usize].map(|v| (v, k)))
            .collect();
        ends.sort_unstable();
        for w in ends.windows(2) {
            if w[0].0 == w[1].0 {
                let (a, b) = (root(&mut parent, w[0].1), root(&mut parent, w[1].1));
                if a != b {
                    parent[a.max(b)] = a.min(b);
                }
            }
        }
        let mut members: Vec<Vec<u32>> = vec![Vec::new(); joints.len()];
        for (k, &c) in joints.iter().enumerate() {
            let r = root(&mut parent, k);
            members[r].push(c);
        }
        members
            .into_iter()
            .filter(|m| !m.is_empty())
            .map(|m| self.classify(m))
            .collect()
    }

    /// The type and length of one connected set of joints.
    fn classify(&self, joints: Vec<u32>) -> Crack {
        let mut grains: Vec<u32> = Vec::new();
        let mut touched: Vec<u32> = Vec::new();
        let mut on_boundary = false;
        let mut length_m = 0.0;
        for &c in &joints {
            let c = c as usize;
            length_m += self.length_m[c];
            match self.interior_grain[c] {
                None => on_boundary = true,
                Some(g) => {
                    grains.push(g);
                    for v in self.joint_vertices[c] {
                        if self.boundary_point[v as usize] {
                            touched.push(v);
                        }
                    }
                }
            }
        }
        grains.sort_unstable();
        grains.dedup();
        touched.sort_unstable();
        touched.dedup();
        let kind = match grains.len() {
            0 => KranzType::GrainBoundary,
            1 if touched.len() >= 2 => KranzType::Intergranular,
            1 if on_boundary => KranzType::GrainBoundary,
            1 => KranzType::Intragranular,
            _ => KranzType::Transgranular,
        };
        Crack {
            joints,
            kind,
            length_m,
        }
    }

    /// Crack counts and lengths by type of the joints in `broken` that broke at or before
    /// `time_s`.
    pub fn counts_at(&self, broken: &[BrokenJoint], time_s: f64) -> KranzCounts {
        let cracks = self.cracks(
            broken
                .iter()
                .filter(|b| b.time_s <= time_s)
                .map(|b| b.cohesive),
        );
        counts(&cracks)
    }
}

/// Counts and total lengths (mm) of `cracks` by type.
pub fn counts(cracks: &[Crack]) -> KranzCounts {
    let mut out = KranzCounts::default();
    for c in cracks {
        let slot: &mut KranzCount = match c.kind {
            KranzType::GrainBoundary => &mut out.grain_boundary,
            KranzType::Intragranular => &mut out.intragranular,
            KranzType::Intergranular => &mut out.intergranular,
            KranzType::Transgranular => &mut out.transgranular,
        };
        slot.cracks += 1;
        slot.length_mm += c.length_m * 1e3;
    }
    out
}

/// The cracks at CI, CD, the peak and the stop of a measured curve (docs/physics.md §8.7): the
/// joints in `broken` that broke at or before each state's sample, by kind and mode and as Kranz
/// cracks. `stress` is the measured stress of each sample (deviator for biaxial).
pub fn crack_states(
    geometry: &CrackGeometry,
    curve: &Curve,
    stress: impl Fn(usize) -> f64,
    m: &Measurements,
    broken: &[BrokenJoint],
) -> CrackStates {
    let pts = &curve.points;
    let at = |i: usize| {
        let p = &pts[i];
        let upto = broken.iter().filter(|b| b.time_s <= p.time_s);
        CrackState {
            time_s: p.time_s,
            axial_strain: p.axial_strain,
            stress_mpa: stress(i),
            joints: count_joints(upto, |b| b.mode),
            kranz: geometry.counts_at(broken, p.time_s),
        }
    };
    if pts.is_empty() {
        return CrackStates::default();
    }
    CrackStates {
        crack_initiation: m.crack_initiation_index.map(at),
        crack_damage: m.crack_damage_index.map(at),
        peak: Some(at(m.peak_index)),
        stop: Some(at(pts.len() - 1)),
    }
}

/// Deciles (0 %, 10 %, …, 100 %) of the mode mixity of `broken`, by the nearest-rank rule on the
/// sorted values; `None` when nothing broke.
pub fn mixity_deciles(broken: &[BrokenJoint]) -> Option<Vec<f64>> {
    if broken.is_empty() {
        return None;
    }
    let mut beta: Vec<f64> = broken.iter().map(|b| b.mixity).collect();
    beta.sort_by(f64::total_cmp);
    let n = beta.len();
    Some(
        (0..=10)
            .map(|d| beta[((d * (n - 1)) as f64 / 10.0).round() as usize])
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::topology::{FdemMesh, Triangulation};

    /// A 4 × 4-cell square of 1 mm cells, two triangles per cell split along the rising
    /// diagonal; `grain(cx, cy)` gives each cell's grain (both its triangles).
    fn square(grain: impl Fn(usize, usize) -> u32) -> FdemMesh {
        let n = 4;
        let mut tri = Triangulation::default();
        for j in 0..=n {
            for i in 0..=n {
                tri.points.push([i as f64 * 1e-3, j as f64 * 1e-3]);
            }
        }
        let v = |i: usize, j: usize| (j * (n + 1) + i) as u32;
        for cy in 0..n {
            for cx in 0..n {
                let g = grain(cx, cy);
                tri.triangles
                    .push([v(cx, cy), v(cx + 1, cy), v(cx + 1, cy + 1)]);
                tri.triangles
                    .push([v(cx, cy), v(cx + 1, cy + 1), v(cx, cy + 1)]);
                tri.triangle_grain.extend([g, g]);
                tri.triangle_phase.extend([0, 0]);
            }
        }
        FdemMesh::from_triangulation(&tri)
    }

    /// The joint on the mesh edge between vertices (i0, j0) and (i1, j1) of the 5 × 5 grid.
    fn joint(mesh: &FdemMesh, a: (usize, usize), b: (usize, usize)) -> u32 {
        let at = |p: (usize, usize)| [p.0 as f64 * 1e-3, p.1 as f64 * 1e-3];
        let (pa, pb) = (at(a), at(b));
        (0..mesh.n_cohesive())
            .find(|&c| {
                let [p, q, _, _] = mesh.coh_nodes[c].map(|n| n as usize);
                let pp = [mesh.node_x[p], mesh.node_y[p]];
                let qq = [mesh.node_x[q], mesh.node_y[q]];
                (pp == pa && qq == pb) || (pp == pb && qq == pa)
            })
            .unwrap_or_else(|| panic!("no joint {a:?}-{b:?}")) as u32
    }

    /// Left half (cx < 2) grain 0, right half grain 1: one vertical boundary at x = 2 mm.
    fn two_grains() -> FdemMesh {
        square(|cx, _| u32::from(cx >= 2))
    }

    fn kinds(mesh: &FdemMesh, joints: &[u32]) -> Vec<KranzType> {
        CrackGeometry::of(mesh)
            .cracks(joints.iter().copied())
            .iter()
            .map(|c| c.kind)
            .collect()
    }

    #[test]
    fn joints_along_the_boundary_are_one_grain_boundary_crack() {
        let m = two_grains();
        let js = [
            joint(&m, (2, 1), (2, 2)),
            joint(&m, (2, 2), (2, 3)),
            joint(&m, (2, 0), (2, 1)),
        ];
        let cracks = CrackGeometry::of(&m).cracks(js);
        assert_eq!(cracks.len(), 1);
        assert_eq!(cracks[0].kind, KranzType::GrainBoundary);
        assert!((cracks[0].length_m - 3e-3).abs() < 1e-15);
    }

    #[test]
    fn a_crack_inside_a_grain_that_reaches_no_boundary_is_intragranular() {
        let m = two_grains();
        // Vertex (1, 2) to (1, 3) in grain 0: (1, 2) is interior, (1, 3) too (x = 1, y = 3 < 4).
        let js = [joint(&m, (1, 1), (1, 2)), joint(&m, (1, 2), (1, 3))];
        assert_eq!(kinds(&m, &js), vec![KranzType::Intragranular]);
        // Touching the free surface at one end only: still intragranular.
        let js = [joint(&m, (1, 2), (1, 3)), joint(&m, (1, 3), (1, 4))];
        assert_eq!(kinds(&m, &js), vec![KranzType::Intragranular]);
    }

    #[test]
    fn a_crack_across_one_grain_from_boundary_to_boundary_is_intergranular() {
        let m = two_grains();
        // From the free surface at x = 0 to the grain boundary at x = 2, along y = 2.
        let js = [joint(&m, (0, 2), (1, 2)), joint(&m, (1, 2), (2, 2))];
        assert_eq!(kinds(&m, &js), vec![KranzType::Intergranular]);
    }

    #[test]
    fn a_crack_through_two_grains_is_transgranular() {
        let m = two_grains();
        let js = [
            joint(&m, (1, 2), (2, 2)),
            joint(&m, (2, 2), (3, 2)),
            joint(&m, (3, 2), (3, 3)),
        ];
        assert_eq!(kinds(&m, &js), vec![KranzType::Transgranular]);
    }

    #[test]
    fn a_boundary_crack_with_a_dead_end_branch_stays_grain_boundary() {
        let m = two_grains();
        let js = [
            joint(&m, (2, 1), (2, 2)),
            joint(&m, (2, 2), (2, 3)),
            joint(&m, (2, 2), (1, 2)),
        ];
        assert_eq!(kinds(&m, &js), vec![KranzType::GrainBoundary]);
    }

    #[test]
    fn separate_sets_are_separate_cracks_and_counts_add_up() {
        let m = two_grains();
        let g = CrackGeometry::of(&m);
        let js = [
            joint(&m, (2, 0), (2, 1)),
            joint(&m, (1, 2), (1, 3)),
            joint(&m, (3, 2), (3, 3)),
        ];
        let cracks = g.cracks(js);
        assert_eq!(cracks.len(), 3);
        let c = counts(&cracks);
        assert_eq!(c.grain_boundary.cracks, 1);
        assert_eq!(c.intragranular.cracks, 2);
        assert_eq!(c.intergranular.cracks + c.transgranular.cracks, 0);
        assert!((c.intragranular.length_mm - 2.0).abs() < 1e-12);
        // Diagonal joints are √2 mm.
        let d = g.cracks([joint(&m, (1, 1), (2, 2))]);
        assert!((d[0].length_m - 2f64.sqrt() * 1e-3).abs() < 1e-15);
    }

    #[test]
    fn the_one_grain_model_has_only_grain_interior_types() {
        let m = square(|_, _| 0);
        let g = CrackGeometry::of(&m);
        let across = [
            joint(&m, (0, 2), (1, 2)),
            joint(&m, (1, 2), (2, 2)),
            joint(&m, (2, 2), (3, 2)),
            joint(&m, (3, 2), (4, 2)),
        ];
        assert_eq!(kinds(&m, &across), vec![KranzType::Intergranular]);
        let inside = [joint(&m, (1, 1), (2, 2))];
        assert_eq!(
            g.cracks(inside).iter().map(|c| c.kind).collect::<Vec<_>>(),
            vec![KranzType::Intragranular]
        );
    }
}
