//! Neper's 2D regularization (Quey, Dawson & Barbe 2011; docs/physics.md §1): delete edges shorter
//! than `sel`, shortest first, merging their two vertices into the midpoint.
//!
//! A merged vertex on the domain boundary stays on it (the midpoint is projected onto the side
//! or rim), a domain corner stays put. A deletion is refused when it would leave a cell with
//! fewer than 3 vertices, join two domain corners, pinch the domain (both ends on the boundary
//! but the edge through the interior), or fold a cell over itself. Up to `max_loops` loops, or
//! until a loop deletes nothing.
//!
//! [`remove_sharp_corners`] follows (docs/physics.md §2 suggests it): it blunts grain corners sharper
//! than the mesh's target angle by moving their vertices, since no mesh beats the sharpest
//! corner of its input.

use serde::Serialize;

use super::{GrainStructure, boundary, dist};

/// What regularization did (all lengths mm).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct RegularizationReport {
    /// Whether it ran.
    pub enabled: bool,
    /// Small-edge length sel = 0.125 · rsel · √(A/N), mm.
    pub sel_mm: f64,
    /// Loops run.
    pub loops: u32,
    /// Edges deleted in all loops.
    pub deleted_edges: u32,
    /// Shortest edge before, mm.
    pub min_edge_before_mm: f64,
    /// Shortest edge after, mm.
    pub min_edge_after_mm: f64,
    /// Shortest over mean edge before.
    pub min_edge_ratio_before: f64,
    /// Shortest over mean edge after.
    pub min_edge_ratio_after: f64,
    /// Edges shorter than sel left at the end (all kept by the refusal rules).
    pub short_edges_kept: u32,
    /// Deletions refused because a cell would keep fewer than 3 vertices.
    pub refused_small_cell: u32,
    /// Deletions refused because both ends are domain corners.
    pub refused_corners: u32,
    /// Deletions refused because both ends lie on the boundary but the edge crosses the interior.
    pub refused_boundary: u32,
    /// Deletions refused because a cell would fold over itself.
    pub refused_fold: u32,
    /// Sharp-corner removal that followed (when it ran).
    pub corners: Option<CornerReport>,
}

/// sel = 0.125 · rsel · √(A/N) (Neper's default small-edge length), mm.
pub fn small_edge_length(area_mm2: f64, n_grains: usize, rsel: f64) -> f64 {
    0.125 * rsel * (area_mm2 / n_grains.max(1) as f64).sqrt()
}

/// Regularize `gs` in place with small-edge length `sel_mm` and at most `max_loops` loops.
pub fn regularize(gs: &mut GrainStructure, sel_mm: f64, max_loops: u32) -> RegularizationReport {
    let mean_before = gs.mean_edge_mm();
    let min_before = gs.min_edge_mm();
    let mut rep = RegularizationReport {
        enabled: true,
        sel_mm,
        min_edge_before_mm: min_before,
        min_edge_ratio_before: min_before / mean_before,
        ..Default::default()
    };
    let nv = gs.vertices.len();
    let mut alive = vec![true; nv];
    let mut vcells: Vec<Vec<u32>> = vec![Vec::new(); nv];
    for (g, c) in gs.cells.iter().enumerate() {
        for &v in c {
            vcells[v as usize].push(g as u32);
        }
    }
    for _ in 0..max_loops {
        rep.loops += 1;
        // Reset per-loop refusal counts: the final loop's counts describe the edges kept.
        rep.refused_small_cell = 0;
        rep.refused_corners = 0;
        rep.refused_boundary = 0;
        rep.refused_fold = 0;
        let mut cand: Vec<(f64, u32, u32)> = gs
            .edges()
            .into_iter()
            .map(|(a, b)| (dist(gs.vertices[a as usize], gs.vertices[b as usize]), a, b))
            .filter(|e| e.0 < edge_limit(gs, sel_mm, e.1, e.2))
            .collect();
        cand.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2)));
        let mut deleted = 0;
        for (_, a, b) in cand {
            if !alive[a as usize] || !alive[b as usize] {
                continue;
            }
            if dist(gs.vertices[a as usize], gs.vertices[b as usize])
                >= edge_limit(gs, sel_mm, a, b)
            {
                continue;
            }
            match try_merge(gs, &mut vcells, a, b) {
                Ok(()) => {
                    alive[b as usize] = false;
                    deleted += 1;
                }
                Err(Refusal::SmallCell) => rep.refused_small_cell += 1,
                Err(Refusal::Corners) => rep.refused_corners += 1,
                Err(Refusal::Boundary) => rep.refused_boundary += 1,
                Err(Refusal::Fold) => rep.refused_fold += 1,
                Err(Refusal::NotAnEdge) => {}
            }
        }
        rep.deleted_edges += deleted;
        if deleted == 0 {
            break;
        }
    }
    compact(gs, &alive);
    let min_after = gs.min_edge_mm();
    rep.min_edge_after_mm = min_after;
    rep.min_edge_ratio_after = min_after / gs.mean_edge_mm();
    rep.short_edges_kept = count_short_edges(gs, sel_mm);
    rep
}

/// Number of grain edges shorter than their deletion limit ([`edge_limit`]).
pub fn count_short_edges(gs: &GrainStructure, sel_mm: f64) -> u32 {
    gs.edges()
        .iter()
        .filter(|&&(a, b)| {
            dist(gs.vertices[a as usize], gs.vertices[b as usize]) < edge_limit(gs, sel_mm, a, b)
        })
        .count() as u32
}

/// The length under which edge a–b is deleted: sel, except for a facet of the disc rim, which
/// is our polygonisation of the circle rather than a tessellation edge and goes only when
/// shorter than half the facet length too (else coarse grains would turn the rim into a
/// coarse polygon). Both ends on the rim marks a facet: an interior chord between two rim
/// vertices is never deleted anyway (see the boundary refusal).
pub fn edge_limit(gs: &GrainStructure, sel_mm: f64, a: u32, b: u32) -> f64 {
    match gs.domain {
        super::Domain::Disc { facet_mm, .. }
            if gs.vertex_boundary[a as usize] & gs.vertex_boundary[b as usize] & boundary::RIM
                != 0 =>
        {
            sel_mm.min(0.5 * facet_mm)
        }
        _ => sel_mm,
    }
}

enum Refusal {
    SmallCell,
    Corners,
    Boundary,
    Fold,
    NotAnEdge,
}

/// Merge vertex `b` into `a` (at the midpoint, projected), or say why not.
fn try_merge(
    gs: &mut GrainStructure,
    vcells: &mut [Vec<u32>],
    a: u32,
    b: u32,
) -> Result<(), Refusal> {
    let (fa, fb) = (
        gs.vertex_boundary[a as usize],
        gs.vertex_boundary[b as usize],
    );
    // Cells holding the edge a–b.
    let shared: Vec<u32> = vcells[a as usize]
        .iter()
        .copied()
        .filter(|g| vcells[b as usize].contains(g))
        .filter(|&g| adjacent_in(&gs.cells[g as usize], a, b))
        .collect();
    if shared.is_empty() {
        return Err(Refusal::NotAnEdge);
    }
    // A cell holding both ends but not the edge would be pinched into two loops.
    if vcells[a as usize]
        .iter()
        .any(|g| vcells[b as usize].contains(g) && !shared.contains(g))
    {
        return Err(Refusal::Fold);
    }
    if boundary::is_corner(fa) && boundary::is_corner(fb) {
        return Err(Refusal::Corners);
    }
    if fa != 0 && fb != 0 && (shared.len() != 1 || fa & fb == 0) {
        return Err(Refusal::Boundary);
    }
    if shared.iter().any(|&g| gs.cells[g as usize].len() <= 3) {
        return Err(Refusal::SmallCell);
    }
    let (pa, pb) = (gs.vertices[a as usize], gs.vertices[b as usize]);
    let mid = [0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1])];
    let new = if boundary::is_corner(fa) {
        pa
    } else if boundary::is_corner(fb) {
        pb
    } else {
        gs.domain.project(mid, fa | fb)
    };
    // Tentatively rebuild every cell touching a or b, check none folds, then commit.
    let mut touched: Vec<u32> = vcells[a as usize].clone();
    for &g in &vcells[b as usize] {
        if !touched.contains(&g) {
            touched.push(g);
        }
    }
    touched.sort_unstable();
    let mut rebuilt: Vec<(u32, Vec<u32>)> = Vec::with_capacity(touched.len());
    for &g in &touched {
        let mut c: Vec<u32> = Vec::with_capacity(gs.cells[g as usize].len());
        for &v in &gs.cells[g as usize] {
            let v = if v == b { a } else { v };
            if c.last() != Some(&v) {
                c.push(v);
            }
        }
        while c.len() > 1 && c.first() == c.last() {
            c.pop();
        }
        if !valid_after_move(gs, &c, a, new) {
            return Err(Refusal::Fold);
        }
        rebuilt.push((g, c));
    }
    for (g, c) in rebuilt {
        gs.cells[g as usize] = c;
    }
    gs.vertices[a as usize] = new;
    gs.vertex_boundary[a as usize] = fa | fb;
    let moved = std::mem::take(&mut vcells[b as usize]);
    for g in moved {
        if !vcells[a as usize].contains(&g) {
            vcells[a as usize].push(g);
        }
    }
    Ok(())
}

fn adjacent_in(cell: &[u32], a: u32, b: u32) -> bool {
    let n = cell.len();
    (0..n).any(|k| {
        let (p, q) = (cell[k], cell[(k + 1) % n]);
        (p == a && q == b) || (p == b && q == a)
    })
}

/// Cell `c` with vertex `a` at `new`: positive area, and its two edges at `a` cross no other edge.
fn valid_after_move(gs: &GrainStructure, c: &[u32], a: u32, new: [f64; 2]) -> bool {
    let pos = |v: u32| if v == a { new } else { gs.vertices[v as usize] };
    if c.len() < 3 {
        return false;
    }
    let area = super::polygon_area(c.iter().map(|&v| pos(v)));
    if area <= 0.0 {
        return false;
    }
    let n = c.len();
    let Some(k) = c.iter().position(|&v| v == a) else {
        return true;
    };
    let prev = c[(k + n - 1) % n];
    let next = c[(k + 1) % n];
    for (p, q) in [(prev, a), (a, next)] {
        for i in 0..n {
            let (u, w) = (c[i], c[(i + 1) % n]);
            if u == p || u == q || w == p || w == q {
                continue;
            }
            if segments_cross(pos(p), pos(q), pos(u), pos(w)) {
                return false;
            }
        }
    }
    true
}

fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    robust::orient2d(
        robust::Coord { x: a[0], y: a[1] },
        robust::Coord { x: b[0], y: b[1] },
        robust::Coord { x: c[0], y: c[1] },
    )
}

fn segments_cross(p: [f64; 2], q: [f64; 2], u: [f64; 2], w: [f64; 2]) -> bool {
    let (d1, d2) = (orient(p, q, u), orient(p, q, w));
    let (d3, d4) = (orient(u, w, p), orient(u, w, q));
    (d1 * d2 <= 0.0) && (d3 * d4 <= 0.0)
}

/// Drop dead vertices and renumber.
fn compact(gs: &mut GrainStructure, alive: &[bool]) {
    let mut map = vec![u32::MAX; alive.len()];
    let mut vertices = Vec::new();
    let mut flags = Vec::new();
    for (i, &ok) in alive.iter().enumerate() {
        if ok {
            map[i] = vertices.len() as u32;
            vertices.push(gs.vertices[i]);
            flags.push(gs.vertex_boundary[i]);
        }
    }
    for c in &mut gs.cells {
        for v in c.iter_mut() {
            *v = map[*v as usize];
            debug_assert!(*v != u32::MAX);
        }
    }
    gs.vertices = vertices;
    gs.vertex_boundary = flags;
}

/// What sharp-corner removal did (angles in degrees).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct CornerReport {
    /// The corner angle aimed for (the scene's mesh minimum angle), degrees.
    pub target_deg: f64,
    /// Sharpest grain corner before, degrees.
    pub min_corner_before_deg: f64,
    /// Sharpest grain corner after, degrees.
    pub min_corner_after_deg: f64,
    /// Corners under the target before.
    pub sharp_before: u32,
    /// Corners under the target after.
    pub sharp_after: u32,
    /// Vertex moves accepted.
    pub moves: u32,
}

/// Blunt grain corners sharper than `target_deg` by moving their vertex (docs/physics.md §2: no mesh
/// beats the sharpest grain corner). A vertex with a sharp corner moves by a small pattern
/// search (steps of a quarter of its shortest edge, halved when nothing helps; sliding along
/// the side or rim when it lies on the boundary; domain corners stay put) that raises the
/// smallest corner angle around it (at it and its neighbours) without folding a cell.
/// No move makes an edge shorter than its deletion limit ([`edge_limit`]), nor shortens one
/// that already is. `sweeps` passes over all vertices.
pub fn remove_sharp_corners(
    gs: &mut GrainStructure,
    target_deg: f64,
    sel_mm: f64,
    sweeps: u32,
) -> CornerReport {
    let corners = gs.corner_angles_deg();
    let mut rep = CornerReport {
        target_deg,
        min_corner_before_deg: corners.iter().map(|c| c.2).fold(f64::INFINITY, f64::min),
        sharp_before: corners.iter().filter(|c| c.2 < target_deg).count() as u32,
        ..Default::default()
    };
    let nv = gs.vertices.len();
    let mut vcells: Vec<Vec<u32>> = vec![Vec::new(); nv];
    for (g, c) in gs.cells.iter().enumerate() {
        for &v in c {
            vcells[v as usize].push(g as u32);
        }
    }
    let mut neighbours: Vec<Vec<u32>> = vec![Vec::new(); nv];
    for (a, b) in gs.edges() {
        neighbours[a as usize].push(b);
        neighbours[b as usize].push(a);
    }
    for _ in 0..sweeps {
        let mut moved = 0;
        // Only vertices at, or next to, a sharp corner can gain (see `local_min_corner`).
        let mut candidate = vec![false; nv];
        for (g, v, angle) in gs.corner_angles_deg() {
            if angle < target_deg {
                let c = &gs.cells[g as usize];
                let k = c.iter().position(|&u| u == v).expect("corner of its cell");
                let n = c.len();
                for u in [c[(k + n - 1) % n], v, c[(k + 1) % n]] {
                    candidate[u as usize] = true;
                }
            }
        }
        for v in (0..nv).filter(|&v| candidate[v]) {
            let flags = gs.vertex_boundary[v];
            if boundary::is_corner(flags) {
                continue;
            }
            let before = local_min_corner(gs, &vcells[v], v as u32, gs.vertices[v]);
            if before >= target_deg {
                continue;
            }
            // Pattern search: try steps in 8 directions (2 along the side or rim), keep the
            // best that raises the local minimum without folding, halve the step otherwise.
            let mut step = 0.25
                * neighbours[v]
                    .iter()
                    .map(|&u| dist(gs.vertices[u as usize], gs.vertices[v]))
                    .fold(f64::INFINITY, f64::min);
            let mut best = before;
            for _ in 0..12 {
                let p = gs.vertices[v];
                let dirs: Vec<[f64; 2]> = if flags == 0 {
                    (0..8)
                        .map(|k| {
                            let a = std::f64::consts::FRAC_PI_4 * k as f64;
                            [a.cos(), a.sin()]
                        })
                        .collect()
                } else if flags & (boundary::LEFT | boundary::RIGHT) != 0 {
                    vec![[0.0, 1.0], [0.0, -1.0]]
                } else if flags & (boundary::BOTTOM | boundary::TOP) != 0 {
                    vec![[1.0, 0.0], [-1.0, 0.0]]
                } else {
                    let r = p[0].hypot(p[1]);
                    vec![[-p[1] / r, p[0] / r], [p[1] / r, -p[0] / r]]
                };
                let mut pick: Option<([f64; 2], f64)> = None;
                for d in dirs {
                    let cand = gs
                        .domain
                        .project([p[0] + step * d[0], p[1] + step * d[1]], flags);
                    let q = local_min_corner(gs, &vcells[v], v as u32, cand);
                    if q > pick.map_or(best, |x| x.1)
                        && neighbours[v].iter().all(|&u| {
                            // Never create an edge under sel, nor shorten one already under it.
                            let q = gs.vertices[u as usize];
                            let new = dist(q, cand);
                            new >= edge_limit(gs, sel_mm, u, v as u32) || new >= dist(q, p)
                        })
                        && vcells[v]
                            .iter()
                            .all(|&g| valid_after_move(gs, &gs.cells[g as usize], v as u32, cand))
                    {
                        pick = Some((cand, q));
                    }
                }
                match pick {
                    Some((cand, q)) => {
                        gs.vertices[v] = cand;
                        best = q;
                        moved += 1;
                        if best >= target_deg + 2.0 {
                            break;
                        }
                    }
                    None => step *= 0.5,
                }
            }
        }
        rep.moves += moved;
        if moved == 0 {
            break;
        }
    }
    let corners = gs.corner_angles_deg();
    rep.min_corner_after_deg = corners.iter().map(|c| c.2).fold(f64::INFINITY, f64::min);
    rep.sharp_after = corners.iter().filter(|c| c.2 < target_deg).count() as u32;
    rep
}

/// Smallest corner angle at `v` (placed at `at`) and at its two neighbours, over `cells`.
fn local_min_corner(gs: &GrainStructure, cells: &[u32], v: u32, at: [f64; 2]) -> f64 {
    let pos = |u: u32| if u == v { at } else { gs.vertices[u as usize] };
    let mut worst = f64::INFINITY;
    for &g in cells {
        let c = &gs.cells[g as usize];
        let n = c.len();
        let Some(k) = c.iter().position(|&u| u == v) else {
            continue;
        };
        for j in [k + n - 1, k, k + 1] {
            let (a, b, d) = (c[(j + n - 1) % n], c[j % n], c[(j + 1) % n]);
            worst = worst.min(super::interior_angle_deg(pos(a), pos(b), pos(d)));
        }
    }
    worst
}
