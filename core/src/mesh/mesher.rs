//! Conforming constrained-Delaunay mesh of a grain structure (docs/physics.md §2), with spade.
//!
//! Every grain edge is a constraint, so every grain boundary becomes a chain of element edges
//! and no triangle straddles two grains. Ruppert/Chew refinement (spade's `refine`) brings the
//! triangles to the size h (max area √3/4·h², an equilateral triangle of side h) and the scene's
//! minimum angle, except where an input corner is sharper than that. Each triangle's grain is
//! found by a flood fill that starts on the left of one of the grain's own (counter-clockwise)
//! edges and never crosses a constraint.

use std::collections::HashMap;

use spade::handles::{FixedFaceHandle, FixedVertexHandle, InnerTag};
use spade::{
    AngleLimit, ConstrainedDelaunayTriangulation, Point2, RefinementParameters, Triangulation,
};

use crate::grains::{Domain, GrainStructure, dist};

/// Grain edges are pre-split into pieces of about this many element sizes.
const SPLIT_FACTOR: f64 = 0.7;
/// Calls of spade's refinement (see `mesh_grains`).
const REFINE_PASSES: usize = 2;
/// Passes of quality-guarded Laplacian smoothing after refinement.
const SMOOTHING_PASSES: usize = 3;

/// A conforming triangulation of a grain structure, in mm, with shared vertices.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ConformingMesh {
    /// Vertex positions, mm.
    pub points: Vec<[f64; 2]>,
    /// Triangles, counter-clockwise vertex indices.
    pub triangles: Vec<[u32; 3]>,
    /// Grain of every triangle.
    pub triangle_grain: Vec<u32>,
    /// Whether spade's refinement finished within its vertex budget.
    pub refinement_complete: bool,
}

/// Why a grain structure could not be meshed (a bug or a degenerate input, never user error).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("mesher: {0}")]
pub struct MeshError(pub String);

/// Mesh `gs` with element size `h_mm` and minimum angle `min_angle_deg` (spade refinement).
pub fn mesh_grains(
    gs: &GrainStructure,
    h_mm: f64,
    min_angle_deg: f64,
) -> Result<ConformingMesh, MeshError> {
    // Pre-split every grain edge into equal pieces of at most about h, so that refinement starts
    // from a boundary already at the target spacing (spade's steiner points near an input vertex
    // are protected from further splitting, which leaves skinny triangles at blunt corners).
    let mut verts: Vec<Point2<f64>> = gs
        .vertices
        .iter()
        .map(|p| Point2::new(p[0], p[1]))
        .collect();
    let mut edges: Vec<[usize; 2]> = Vec::with_capacity(2 * gs.vertices.len());
    // Rim facets (edges of one cell only, both ends on the rim) split along the arc, so every
    // rim vertex stays on the circle and the outline stays convex.
    let mut uses: HashMap<(u32, u32), u8> = HashMap::new();
    if let Domain::Disc { .. } = gs.domain {
        for c in &gs.cells {
            for k in 0..c.len() {
                let (a, b) = (c[k], c[(k + 1) % c.len()]);
                *uses.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
    }
    for (a, b) in gs.edges() {
        let (pa, pb) = (gs.vertices[a as usize], gs.vertices[b as usize]);
        let n = ((dist(pa, pb) / (SPLIT_FACTOR * h_mm)).round() as usize).max(1);
        let rim = match gs.domain {
            Domain::Disc { radius_mm, .. } if uses.get(&(a, b)) == Some(&1) => Some(radius_mm),
            _ => None,
        };
        let mut prev = a as usize;
        for k in 1..n {
            let t = k as f64 / n as f64;
            let mut p = [pa[0] + t * (pb[0] - pa[0]), pa[1] + t * (pb[1] - pa[1])];
            if let Some(r) = rim {
                let l = p[0].hypot(p[1]);
                p = [r * p[0] / l, r * p[1] / l];
            }
            verts.push(Point2::new(p[0], p[1]));
            let id = verts.len() - 1;
            edges.push([prev, id]);
            prev = id;
        }
        edges.push([prev, b as usize]);
    }
    let n_input = verts.len();
    let mut conflicts = 0usize;
    let mut cdt: ConstrainedDelaunayTriangulation<Point2<f64>> =
        ConstrainedDelaunayTriangulation::try_bulk_load_cdt(verts, edges, |_| conflicts += 1)
            .map_err(|e| MeshError(format!("cannot triangulate the grain graph: {e:?}")))?;
    if conflicts > 0 || cdt.num_vertices() != n_input {
        return Err(MeshError(format!(
            "the grain graph is not planar ({conflicts} crossing edges, {} duplicate vertices)",
            n_input - cdt.num_vertices()
        )));
    }
    let max_area = 3f64.sqrt() / 4.0 * h_mm * h_mm;
    let expected = (gs.domain.area_mm2() / max_area).ceil() as usize;
    let params = RefinementParameters::<f64>::new()
        // The domain is convex (rectangle, or a polygon inscribed in the circle), so the convex
        // hull is the specimen and no face is outside it. spade's own outer-face test counts
        // constraint crossings and would drop every other grain.
        .exclude_outer_faces(false)
        .with_angle_limit(AngleLimit::from_deg(min_angle_deg))
        .with_max_allowed_area(max_area)
        // Below this, a triangle squeezed into a sharp grain corner is left alone (grading stops).
        .with_min_required_area(max_area * 1e-4)
        .with_max_additional_vertices(20 * expected + 10 * gs.vertices.len() + 1000);
    let mut result = cdt.refine(params.clone());
    debug_assert!(result.excluded_faces.is_empty());
    // spade protects steiner points it put on two segments of one input vertex from further
    // splitting, whatever the angle there; a second pass sees them as input vertices and
    // refines the skinny triangles the first pass left next to blunt corners.
    for _ in 1..REFINE_PASSES {
        // Leave the tiny triangles inside sharp corners alone this time: they only shrink the
        // stable time step.
        let again = cdt.refine(params.clone().with_min_required_area(0.1 * max_area));
        result.refinement_complete &= again.refinement_complete;
    }
    let mut points: Vec<[f64; 2]> = cdt
        .vertices()
        .map(|v| [v.position().x, v.position().y])
        .collect();
    if let Domain::Disc { radius_mm, .. } = gs.domain {
        // Refinement splits rim facets at their midpoints, inside the circle: put them back on it.
        for e in cdt.convex_hull() {
            for v in e.vertices() {
                let i = v.fix().index();
                let p = points[i];
                let r = p[0].hypot(p[1]);
                points[i] = [radius_mm * p[0] / r, radius_mm * p[1] / r];
            }
        }
    }

    // One sequential pass over spade's faces: triangles (inner face i is triangle i − 1) and
    // their neighbours across non-constraint edges, so the flood fill runs on compact arrays.
    let nt = cdt.num_inner_faces();
    let mut triangles = Vec::with_capacity(nt);
    let mut across = Vec::with_capacity(nt);
    for f in cdt.inner_faces() {
        debug_assert_eq!(f.fix().index(), triangles.len() + 1);
        triangles.push(f.vertices().map(|v| v.fix().index() as u32));
        across.push(f.adjacent_edges().map(|e| {
            match (e.is_constraint_edge(), e.rev().face().as_inner()) {
                (false, Some(nb)) => nb.fix().index() as u32 - 1,
                _ => u32::MAX,
            }
        }));
    }
    // Flood fill each grain from the triangle left of its first edge's first sub-segment.
    let mut triangle_grain = vec![u32::MAX; nt];
    let mut stack: Vec<u32> = Vec::new();
    for (g, cell) in gs.cells.iter().enumerate() {
        let start = (0..cell.len())
            .find_map(|k| left_face(&cdt, gs, cell[k], cell[(k + 1) % cell.len()]))
            .ok_or_else(|| MeshError(format!("grain {g} has no face inside it")))?;
        let start = start.index() - 1;
        if triangle_grain[start] != u32::MAX {
            return Err(MeshError(format!(
                "grain {g} overlaps grain {}",
                triangle_grain[start]
            )));
        }
        triangle_grain[start] = g as u32;
        stack.push(start as u32);
        while let Some(t) = stack.pop() {
            for nb in across[t as usize] {
                if nb != u32::MAX && triangle_grain[nb as usize] == u32::MAX {
                    triangle_grain[nb as usize] = g as u32;
                    stack.push(nb);
                }
            }
        }
    }
    if let Some(t) = triangle_grain.iter().position(|&g| g == u32::MAX) {
        return Err(MeshError(format!(
            "triangle {t} at {:?} belongs to no grain",
            points[triangles[t][0] as usize]
        )));
    }

    // How each vertex may move while smoothing: grain corners never; a vertex inside a straight
    // grain edge (two collinear constraints) slides along it; one on the disc rim slides on the
    // circle; all others move freely. Constraint neighbours from one pass over the edges.
    let nv = points.len();
    let mut rails = vec![[u32::MAX; 2]; nv];
    let mut degree = vec![0u8; nv];
    for e in cdt.undirected_edges() {
        if !e.is_constraint_edge() {
            continue;
        }
        let [a, b] = e.vertices().map(|v| v.fix().index());
        for (v, other) in [(a, b), (b, a)] {
            if (degree[v] as usize) < 2 {
                rails[v][degree[v] as usize] = other as u32;
            }
            degree[v] = degree[v].saturating_add(1);
        }
    }
    let rim = match gs.domain {
        Domain::Disc { radius_mm, .. } => Some(radius_mm),
        Domain::Rectangle { .. } => None,
    };
    let mobility: Vec<Mobility> = (0..nv)
        .map(|i| {
            if i < gs.vertices.len() {
                return Mobility::Fixed;
            }
            match degree[i] {
                0 => Mobility::Free,
                2 => {
                    let [a, b] = rails[i];
                    let (p, q, o) = (points[a as usize], points[b as usize], points[i]);
                    let cross = (p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0]);
                    let scale = dist(p, o) * dist(q, o);
                    if let Some(r) = rim.filter(|r| (o[0].hypot(o[1]) - r).abs() < 1e-9 * r) {
                        Mobility::Rim(a, b, r)
                    } else if cross.abs() <= 1e-12 * scale {
                        Mobility::Line(a, b)
                    } else {
                        Mobility::Fixed
                    }
                }
                _ => Mobility::Fixed,
            }
        })
        .collect();
    smooth(&mut points, &triangles, &mobility, SMOOTHING_PASSES);
    let (triangles, triangle_grain) = hilbert_order(&points, &triangles, &triangle_grain);
    Ok(ConformingMesh {
        points,
        triangles,
        triangle_grain,
        refinement_complete: result.refinement_complete,
    })
}

/// Cells per side of the grid on which triangle centroids are ranked along the Hilbert curve.
const HILBERT_SIDE: u32 = 1 << 16;

/// Triangles (and their grains) reordered along a Hilbert curve through their centroids.
///
/// Memory order is what the solver's hot loops walk: a triangle owns nodes 3t..3t+2 and the
/// cohesive elements follow triangle order ([`FdemMesh::from_triangulation`]), so neighbours in
/// space become neighbours in memory and the gathers of the joint and triangle stages hit cache.
/// Spade's refinement order scatters them instead. Ties (equal cells) keep the input order, so the
/// result depends on the mesh only.
///
/// [`FdemMesh::from_triangulation`]: crate::topology::FdemMesh::from_triangulation
fn hilbert_order(
    points: &[[f64; 2]],
    triangles: &[[u32; 3]],
    grains: &[u32],
) -> (Vec<[u32; 3]>, Vec<u32>) {
    let centroid = |t: &[u32; 3]| {
        let p = t.map(|v| points[v as usize]);
        [
            (p[0][0] + p[1][0] + p[2][0]) / 3.0,
            (p[0][1] + p[1][1] + p[2][1]) / 3.0,
        ]
    };
    let cs: Vec<[f64; 2]> = triangles.iter().map(centroid).collect();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for c in &cs {
        for k in 0..2 {
            lo[k] = lo[k].min(c[k]);
            hi[k] = hi[k].max(c[k]);
        }
    }
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(f64::MIN_POSITIVE);
    let cell = |v: f64, k: usize| {
        (((v - lo[k]) / span * HILBERT_SIDE as f64) as u32).min(HILBERT_SIDE - 1)
    };
    let mut order: Vec<(u64, usize)> = cs
        .iter()
        .enumerate()
        .map(|(t, c)| (hilbert_index(cell(c[0], 0), cell(c[1], 1)), t))
        .collect();
    order.sort_unstable();
    order
        .iter()
        .map(|&(_, t)| (triangles[t], grains[t]))
        .unzip()
}

/// Position of cell (x, y) along the Hilbert curve over a [`HILBERT_SIDE`]² grid (the classic
/// rotate-and-reflect walk from the largest quadrant down).
fn hilbert_index(mut x: u32, mut y: u32) -> u64 {
    let mut d = 0u64;
    let mut s = HILBERT_SIDE / 2;
    while s > 0 {
        let rx = u32::from(x & s > 0);
        let ry = u32::from(y & s > 0);
        d += u64::from(s) * u64::from(s) * u64::from((3 * rx) ^ ry);
        if ry == 0 {
            if rx == 1 {
                x = HILBERT_SIDE - 1 - x;
                y = HILBERT_SIDE - 1 - y;
            }
            std::mem::swap(&mut x, &mut y);
        }
        s /= 2;
    }
    d
}

/// The inner face on the left of the first sub-segment of constraint edge a → b.
fn left_face(
    cdt: &ConstrainedDelaunayTriangulation<Point2<f64>>,
    gs: &GrainStructure,
    a: u32,
    b: u32,
) -> Option<FixedFaceHandle<InnerTag>> {
    let (pa, pb) = (gs.vertices[a as usize], gs.vertices[b as usize]);
    let dir = [pb[0] - pa[0], pb[1] - pa[1]];
    let len = dir[0].hypot(dir[1]);
    let va = cdt.vertex(FixedVertexHandle::from_index(a as usize));
    let mut best: Option<(f64, FixedFaceHandle<InnerTag>)> = None;
    for e in va.out_edges() {
        if !e.is_constraint_edge() {
            continue;
        }
        let t = e.to().position();
        let d = [t.x - pa[0], t.y - pa[1]];
        let l = d[0].hypot(d[1]);
        // Cosine between the sub-segment and a → b; the true one is collinear (cos = 1).
        let cos = (d[0] * dir[0] + d[1] * dir[1]) / (l * len);
        if cos > 1.0 - 1e-9
            && let Some(f) = e.face().as_inner()
            && best.is_none_or(|(c, _)| cos > c)
        {
            best = Some((cos, f.fix()));
        }
    }
    best.map(|(_, f)| f)
}

/// sin² 40°: a star whose triangles all have angles of 40° or more is left as it is.
const GOOD_STAR: f64 = 0.413_175_911_166_535;

/// How a vertex may move during smoothing.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Mobility {
    /// A grain corner, or a junction of constraints: never moves.
    Fixed,
    /// On no constraint.
    Free,
    /// Inside a straight grain edge between these two constraint neighbours.
    Line(u32, u32),
    /// On the disc rim of this radius, between these two rim neighbours.
    Rim(u32, u32, f64),
}

/// Quality-guarded Laplacian smoothing: move each free vertex to the mean of its neighbours,
/// and each vertex inside a grain edge to the midpoint of its two neighbours along that edge
/// (on the circle for the rim), when that raises the smallest angle of the triangles around it.
/// Grain edges stay where they are (up to round-off along their line), so the mesh stays
/// conforming to the grains.
fn smooth(points: &mut [[f64; 2]], triangles: &[[u32; 3]], mobility: &[Mobility], passes: usize) {
    let nv = points.len();
    // Vertex → incident triangles, compressed (CSR).
    let mut start = vec![0u32; nv + 1];
    for t in triangles {
        for &v in t {
            start[v as usize + 1] += 1;
        }
    }
    for i in 0..nv {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut incident = vec![0u32; start[nv] as usize];
    for (ti, t) in triangles.iter().enumerate() {
        for &v in t {
            incident[fill[v as usize] as usize] = ti as u32;
            fill[v as usize] += 1;
        }
    }
    let laplacian = |points: &[[f64; 2]], v: usize| -> [f64; 2] {
        // Each neighbour appears in two triangles of an interior star: equal weights.
        let (mut sx, mut sy, mut n) = (0.0, 0.0, 0.0);
        for &t in &incident[start[v] as usize..start[v + 1] as usize] {
            for &u in &triangles[t as usize] {
                if u as usize != v {
                    sx += points[u as usize][0];
                    sy += points[u as usize][1];
                    n += 1.0;
                }
            }
        }
        [sx / n, sy / n]
    };
    // Quality of a star: the smallest sin² of a minimum angle (−∞ if a triangle inverts).
    // `floor`: stop as soon as the star is no better than that (the caller only needs to know).
    let star_quality = |points: &[[f64; 2]], v: usize, at: [f64; 2], floor: f64| -> f64 {
        let mut worst = f64::INFINITY;
        for &t in &incident[start[v] as usize..start[v + 1] as usize] {
            let tri = triangles[t as usize];
            let p = tri.map(|u| {
                if u as usize == v {
                    at
                } else {
                    points[u as usize]
                }
            });
            let area2 = (p[1][0] - p[0][0]) * (p[2][1] - p[0][1])
                - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]);
            if area2 <= 0.0 {
                return f64::NEG_INFINITY;
            }
            worst = worst.min(super::quality::sin2_min_angle(p[0], p[1], p[2]));
            if worst <= floor {
                return worst;
            }
        }
        worst
    };
    // Quality of every triangle, kept up to date as vertices move, so that a star's current
    // quality is a few lookups; a pass only visits vertices whose star changed in the last one.
    let tri_quality = |points: &[[f64; 2]], t: u32| {
        let [a, b, c] = triangles[t as usize].map(|u| points[u as usize]);
        super::quality::sin2_min_angle(a, b, c)
    };
    let mut tq: Vec<f64> = (0..triangles.len() as u32)
        .map(|t| tri_quality(points, t))
        .collect();
    let mut active = vec![true; nv];
    for _ in 0..passes {
        let mut next = vec![false; nv];
        for v in 0..nv {
            if !active[v] || start[v] == start[v + 1] {
                continue;
            }
            let star = &incident[start[v] as usize..start[v + 1] as usize];
            let before = star
                .iter()
                .map(|&t| tq[t as usize])
                .fold(f64::INFINITY, f64::min);
            if before >= GOOD_STAR {
                continue;
            }
            let target = match mobility[v] {
                Mobility::Fixed => continue,
                Mobility::Free => laplacian(points, v),
                Mobility::Line(a, b) => midpoint(points[a as usize], points[b as usize]),
                Mobility::Rim(a, b, r) => {
                    let m = midpoint(points[a as usize], points[b as usize]);
                    let l = m[0].hypot(m[1]);
                    [r * m[0] / l, r * m[1] / l]
                }
            };
            let after = star_quality(points, v, target, before);
            if after > before {
                points[v] = target;
                for &t in star {
                    tq[t as usize] = tri_quality(points, t);
                    for &u in &triangles[t as usize] {
                        next[u as usize] = true;
                    }
                }
            }
        }
        active = next;
    }
}

fn midpoint(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])]
}
