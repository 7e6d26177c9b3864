//! Voronoi cells of the seeds, clipped to the domain (docs/physics.md §1), as one planar graph.
//!
//! The Delaunay triangulation (spade) gives each seed its natural neighbours; the cell is the
//! domain cut by the bisector half-planes of those neighbours. A rectangle is clipped as a
//! polygon; a disc is clipped against the true circle and every rim arc is polygonised with
//! facets of about the element size, their vertices on the circle. Cells are computed one by
//! one, then their vertices are welded (tolerance 1e-9 of the domain size) so that cells that
//! touch share vertex indices exactly.

use std::collections::HashMap;
use std::f64::consts::TAU;

use spade::{DelaunayTriangulation, Point2, Triangulation};

use super::{Domain, GrainStructure};

/// The Voronoi tessellation of `seeds` (mm) clipped to `domain`. Duplicate seeds are dropped.
pub fn clipped_voronoi(domain: &Domain, seeds: &[[f64; 2]]) -> GrainStructure {
    let tol = 1e-9 * domain.scale_mm();
    let pts: Vec<Point2<f64>> = seeds.iter().map(|p| Point2::new(p[0], p[1])).collect();
    let dt: DelaunayTriangulation<Point2<f64>> =
        DelaunayTriangulation::bulk_load_stable(pts).expect("seeds are finite");
    let seeds: Vec<[f64; 2]> = dt
        .vertices()
        .map(|v| [v.position().x, v.position().y])
        .collect();

    let mut welder = Welder::new(tol);
    let mut cells = Vec::with_capacity(seeds.len());
    let mut poly = Vec::with_capacity(16);
    let mut scratch = Vec::with_capacity(16);
    for v in dt.vertices() {
        let s = [v.position().x, v.position().y];
        poly.clear();
        match *domain {
            Domain::Rectangle {
                width_mm,
                height_mm,
            } => poly.extend_from_slice(&[
                [0.0, 0.0],
                [width_mm, 0.0],
                [width_mm, height_mm],
                [0.0, height_mm],
            ]),
            Domain::Disc { radius_mm, .. } => {
                let r = 1.5 * radius_mm;
                poly.extend_from_slice(&[[-r, -r], [r, -r], [r, r], [-r, r]]);
            }
        }
        for e in v.out_edges() {
            let n = e.to().position();
            clip_half_plane(&poly, s, [n.x, n.y], &mut scratch);
            std::mem::swap(&mut poly, &mut scratch);
        }
        if let Domain::Disc {
            radius_mm,
            facet_mm,
        } = *domain
        {
            clip_circle(&poly, radius_mm, facet_mm, &mut scratch);
            std::mem::swap(&mut poly, &mut scratch);
        }
        let mut cell: Vec<u32> = Vec::with_capacity(poly.len());
        for p in &poly {
            let mut p = *p;
            let flags = domain.classify(&mut p, tol);
            let id = welder.weld(p, flags);
            if cell.last() != Some(&id) {
                cell.push(id);
            }
        }
        while cell.len() > 1 && cell.first() == cell.last() {
            cell.pop();
        }
        cells.push(cell);
    }
    GrainStructure {
        domain: *domain,
        vertices: welder.points,
        vertex_boundary: welder.flags,
        cells,
        seeds,
    }
}

/// Keep the part of convex polygon `poly` closer to seed `s` than to neighbour `n`.
fn clip_half_plane(poly: &[[f64; 2]], s: [f64; 2], n: [f64; 2], out: &mut Vec<[f64; 2]>) {
    out.clear();
    let m = [0.5 * (s[0] + n[0]), 0.5 * (s[1] + n[1])];
    let d = [n[0] - s[0], n[1] - s[1]];
    let side = |p: [f64; 2]| (p[0] - m[0]) * d[0] + (p[1] - m[1]) * d[1];
    let k = poly.len();
    for i in 0..k {
        let (p, q) = (poly[i], poly[(i + 1) % k]);
        let (fp, fq) = (side(p), side(q));
        if fp <= 0.0 {
            out.push(p);
        }
        if (fp < 0.0 && fq > 0.0) || (fp > 0.0 && fq < 0.0) {
            let t = fp / (fp - fq);
            out.push([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
        }
    }
}

/// Intersect convex polygon `poly` with the disc of radius `r` at the origin, polygonising every
/// rim arc with equal facets of at most about `facet` (vertices on the circle).
fn clip_circle(poly: &[[f64; 2]], r: f64, facet: f64, out: &mut Vec<[f64; 2]>) {
    // Items: (point, kind) with kind 0 = polygon vertex, 1 = exit, 2 = entry.
    let mut items: Vec<([f64; 2], u8)> = Vec::with_capacity(poly.len() + 4);
    let r2 = r * r;
    let on_circle = |p: [f64; 2]| {
        let l = p[0].hypot(p[1]);
        [r * p[0] / l, r * p[1] / l]
    };
    let k = poly.len();
    for i in 0..k {
        let (p, q) = (poly[i], poly[(i + 1) % k]);
        let ip = p[0] * p[0] + p[1] * p[1] < r2;
        let iq = q[0] * q[0] + q[1] * q[1] < r2;
        if ip {
            items.push((p, 0));
        }
        let d = [q[0] - p[0], q[1] - p[1]];
        let a = d[0] * d[0] + d[1] * d[1];
        let b = p[0] * d[0] + p[1] * d[1];
        let c = p[0] * p[0] + p[1] * p[1] - r2;
        let disc = b * b - a * c;
        if a == 0.0 || disc <= 0.0 {
            continue;
        }
        let sq = disc.sqrt();
        let (t1, t2) = ((-b - sq) / a, (-b + sq) / a);
        let at = |t: f64| on_circle([p[0] + t * d[0], p[1] + t * d[1]]);
        match (ip, iq) {
            (true, false) => items.push((at(t2.clamp(0.0, 1.0)), 1)),
            (false, true) => items.push((at(t1.clamp(0.0, 1.0)), 2)),
            (false, false) if t1 > 0.0 && t2 < 1.0 => {
                items.push((at(t1), 2));
                items.push((at(t2), 1));
            }
            _ => {}
        }
    }
    out.clear();
    if items.is_empty() {
        // The polygon holds the whole disc (a single grain): the full polygonised circle.
        let n = ((TAU * r / facet).ceil() as usize).max(8);
        out.extend((0..n).map(|i| {
            let th = TAU * i as f64 / n as f64;
            [r * th.cos(), r * th.sin()]
        }));
        return;
    }
    let m = items.len();
    for i in 0..m {
        let (p, kind) = items[i];
        out.push(p);
        if kind == 1 {
            // Walk the rim counter-clockwise to the next entry.
            let (q, _) = items[(i + 1) % m];
            let th0 = p[1].atan2(p[0]);
            let mut dth = q[1].atan2(q[0]) - th0;
            if dth <= 0.0 {
                dth += TAU;
            }
            let n = ((dth * r / facet).ceil() as usize).max(1);
            for j in 1..n {
                let th = th0 + dth * j as f64 / n as f64;
                out.push([r * th.cos(), r * th.sin()]);
            }
        }
    }
}

/// Merges points closer than a tolerance into one vertex, in first-come order.
struct Welder {
    tol: f64,
    cell: f64,
    grid: HashMap<(i64, i64), Vec<u32>>,
    points: Vec<[f64; 2]>,
    flags: Vec<u8>,
}

impl Welder {
    fn new(tol: f64) -> Self {
        Welder {
            tol,
            cell: 4.0 * tol,
            grid: HashMap::new(),
            points: Vec::new(),
            flags: Vec::new(),
        }
    }

    fn key(&self, p: [f64; 2]) -> (i64, i64) {
        (
            (p[0] / self.cell).floor() as i64,
            (p[1] / self.cell).floor() as i64,
        )
    }

    fn weld(&mut self, p: [f64; 2], flags: u8) -> u32 {
        let (kx, ky) = self.key(p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                if let Some(ids) = self.grid.get(&(kx + dx, ky + dy)) {
                    for &id in ids {
                        let q = self.points[id as usize];
                        if (q[0] - p[0]).abs() <= self.tol && (q[1] - p[1]).abs() <= self.tol {
                            self.flags[id as usize] |= flags;
                            return id;
                        }
                    }
                }
            }
        }
        let id = self.points.len() as u32;
        self.points.push(p);
        self.flags.push(flags);
        self.grid.entry((kx, ky)).or_default().push(id);
        id
    }
}
