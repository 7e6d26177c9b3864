//! Grain structures: Poisson seeds, clipped Voronoi cells, Neper regularization, mineral phases (docs/physics.md §1).
//!
//! Everything here works in millimetres, the scene's unit; the mesher converts to metres.
//! The grain structure is one planar graph: cells that touch share vertex indices exactly, so a
//! mesher that keeps every cell edge as a constraint produces a conforming mesh.

pub mod phases;
pub mod regularization;
pub mod seeds;
pub mod voronoi;

use crate::scene::Specimen;

pub use phases::{PhaseAssignment, assign_phases};
pub use regularization::{RegularizationReport, regularize};
pub use seeds::poisson_seeds;
pub use voronoi::clipped_voronoi;

/// The specimen outline in mm: a rectangle with its lower-left corner at the origin, or a disc
/// centred at the origin whose rim is polygonised with facets of about `facet_mm`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Domain {
    /// Axis-aligned rectangle `[0, width] × [0, height]`, mm.
    Rectangle {
        /// Width along x, mm.
        width_mm: f64,
        /// Height along y, mm.
        height_mm: f64,
    },
    /// Disc centred at the origin, mm.
    Disc {
        /// Radius, mm.
        radius_mm: f64,
        /// Target rim facet length (the element size h), mm.
        facet_mm: f64,
    },
}

/// Boundary flag bits of a vertex ([`GrainStructure::vertex_boundary`]).
pub mod boundary {
    /// On the rectangle's left side, x = 0.
    pub const LEFT: u8 = 1;
    /// On the rectangle's right side, x = width.
    pub const RIGHT: u8 = 2;
    /// On the rectangle's bottom side, y = 0.
    pub const BOTTOM: u8 = 4;
    /// On the rectangle's top side, y = height.
    pub const TOP: u8 = 8;
    /// On the disc's rim, |x| = radius.
    pub const RIM: u8 = 16;

    /// Whether the flags mark a domain corner (two rectangle sides at once).
    pub fn is_corner(flags: u8) -> bool {
        (flags & (LEFT | RIGHT | BOTTOM | TOP)).count_ones() >= 2
    }
}

impl Domain {
    /// The domain of a scene's specimen, with rim facets of `facet_mm` for a disc.
    pub fn of_specimen(specimen: &Specimen, facet_mm: f64) -> Domain {
        match *specimen {
            Specimen::Rectangle {
                width_mm,
                height_mm,
            } => Domain::Rectangle {
                width_mm,
                height_mm,
            },
            Specimen::Disc { diameter_mm } => Domain::Disc {
                radius_mm: diameter_mm / 2.0,
                facet_mm,
            },
        }
    }

    /// Exact area, mm² (the true circle for a disc).
    pub fn area_mm2(&self) -> f64 {
        match *self {
            Domain::Rectangle {
                width_mm,
                height_mm,
            } => width_mm * height_mm,
            Domain::Disc { radius_mm, .. } => std::f64::consts::PI * radius_mm * radius_mm,
        }
    }

    /// A length scale of the domain (its largest extent), mm; tolerances are relative to it.
    pub fn scale_mm(&self) -> f64 {
        match *self {
            Domain::Rectangle {
                width_mm,
                height_mm,
            } => width_mm.max(height_mm),
            Domain::Disc { radius_mm, .. } => 2.0 * radius_mm,
        }
    }

    /// Whether `p` lies inside the domain (closed).
    pub fn contains(&self, p: [f64; 2]) -> bool {
        match *self {
            Domain::Rectangle {
                width_mm,
                height_mm,
            } => p[0] >= 0.0 && p[0] <= width_mm && p[1] >= 0.0 && p[1] <= height_mm,
            Domain::Disc { radius_mm, .. } => p[0] * p[0] + p[1] * p[1] <= radius_mm * radius_mm,
        }
    }

    /// Boundary flags of a point, snapping it exactly onto the sides it lies within `tol` of.
    pub fn classify(&self, p: &mut [f64; 2], tol: f64) -> u8 {
        let mut flags = 0;
        match *self {
            Domain::Rectangle {
                width_mm,
                height_mm,
            } => {
                for (axis, (lo_bit, hi_bit), extent) in [
                    (0, (boundary::LEFT, boundary::RIGHT), width_mm),
                    (1, (boundary::BOTTOM, boundary::TOP), height_mm),
                ] {
                    if p[axis].abs() <= tol {
                        p[axis] = 0.0;
                        flags |= lo_bit;
                    } else if (p[axis] - extent).abs() <= tol {
                        p[axis] = extent;
                        flags |= hi_bit;
                    }
                }
            }
            Domain::Disc { radius_mm, .. } => {
                let r = p[0].hypot(p[1]);
                if (r - radius_mm).abs() <= tol {
                    *p = self.project(*p, boundary::RIM);
                    flags |= boundary::RIM;
                }
            }
        }
        flags
    }

    /// Project `p` onto the boundary parts named by `flags` (a corner projects onto itself).
    pub fn project(&self, mut p: [f64; 2], flags: u8) -> [f64; 2] {
        match *self {
            Domain::Rectangle {
                width_mm,
                height_mm,
            } => {
                if flags & boundary::LEFT != 0 {
                    p[0] = 0.0;
                }
                if flags & boundary::RIGHT != 0 {
                    p[0] = width_mm;
                }
                if flags & boundary::BOTTOM != 0 {
                    p[1] = 0.0;
                }
                if flags & boundary::TOP != 0 {
                    p[1] = height_mm;
                }
                p
            }
            Domain::Disc { radius_mm, .. } => {
                if flags & boundary::RIM != 0 {
                    let r = p[0].hypot(p[1]);
                    if r > 0.0 {
                        let (c, s) = (p[0] / r, p[1] / r);
                        return [radius_mm * c, radius_mm * s];
                    }
                }
                p
            }
        }
    }
}

/// A tessellation of the domain into grains, as one planar graph (mm).
#[derive(Debug, Clone, PartialEq)]
pub struct GrainStructure {
    /// The domain it tiles.
    pub domain: Domain,
    /// Vertex positions, mm.
    pub vertices: Vec<[f64; 2]>,
    /// Boundary flags of each vertex (see [`boundary`]); 0 for interior vertices.
    pub vertex_boundary: Vec<u8>,
    /// Each grain's outline: vertex indices, counter-clockwise, no repeats.
    pub cells: Vec<Vec<u32>>,
    /// The Voronoi seed of each grain, mm.
    pub seeds: Vec<[f64; 2]>,
}

impl GrainStructure {
    /// Number of grains.
    pub fn n_grains(&self) -> usize {
        self.cells.len()
    }

    /// Signed area of grain `g`, mm² (positive: counter-clockwise).
    pub fn cell_area(&self, g: usize) -> f64 {
        polygon_area(self.cells[g].iter().map(|&v| self.vertices[v as usize]))
    }

    /// The unique undirected edges `(lo, hi)` of the graph, sorted.
    pub fn edges(&self) -> Vec<(u32, u32)> {
        let mut e: Vec<(u32, u32)> = Vec::new();
        for c in &self.cells {
            for k in 0..c.len() {
                let (a, b) = (c[k], c[(k + 1) % c.len()]);
                e.push((a.min(b), a.max(b)));
            }
        }
        e.sort_unstable();
        e.dedup();
        e
    }

    /// Length of the shortest edge, mm.
    pub fn min_edge_mm(&self) -> f64 {
        self.edges()
            .iter()
            .map(|&(a, b)| dist(self.vertices[a as usize], self.vertices[b as usize]))
            .fold(f64::INFINITY, f64::min)
    }

    /// Mean edge length, mm.
    pub fn mean_edge_mm(&self) -> f64 {
        let e = self.edges();
        let sum: f64 = e
            .iter()
            .map(|&(a, b)| dist(self.vertices[a as usize], self.vertices[b as usize]))
            .sum();
        sum / e.len().max(1) as f64
    }

    /// Interior angle of every grain corner, degrees, as `(grain, vertex, angle)`.
    pub fn corner_angles_deg(&self) -> Vec<(u32, u32, f64)> {
        let mut out = Vec::new();
        for (g, c) in self.cells.iter().enumerate() {
            let n = c.len();
            for k in 0..n {
                let p = self.vertices[c[(k + n - 1) % n] as usize];
                let v = self.vertices[c[k] as usize];
                let q = self.vertices[c[(k + 1) % n] as usize];
                out.push((g as u32, c[k], interior_angle_deg(p, v, q)));
            }
        }
        out
    }

    /// The area of the polygon bounding the whole graph, mm² (the domain up to rim facets).
    pub fn total_area_mm2(&self) -> f64 {
        (0..self.n_grains()).map(|g| self.cell_area(g)).sum()
    }
}

/// Interior angle at `v` of a counter-clockwise polygon `… p, v, q …`, degrees in (0, 360).
pub fn interior_angle_deg(p: [f64; 2], v: [f64; 2], q: [f64; 2]) -> f64 {
    let a = [p[0] - v[0], p[1] - v[1]];
    let b = [q[0] - v[0], q[1] - v[1]];
    // Angle from b (towards the next vertex) counter-clockwise to a (towards the previous one).
    let cross = b[0] * a[1] - b[1] * a[0];
    let dot = a[0] * b[0] + a[1] * b[1];
    let ang = cross.atan2(dot).to_degrees();
    if ang < 0.0 { ang + 360.0 } else { ang }
}

/// Shoelace area of a closed polygon, positive when counter-clockwise.
pub fn polygon_area(points: impl IntoIterator<Item = [f64; 2]>) -> f64 {
    let pts: Vec<[f64; 2]> = points.into_iter().collect();
    let n = pts.len();
    let mut s = 0.0;
    for i in 0..n {
        let (a, b) = (pts[i], pts[(i + 1) % n]);
        s += a[0] * b[1] - b[0] * a[1];
    }
    0.5 * s
}

/// Euclidean distance.
#[inline]
pub fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Number of grains N = round(A / a_mean), a_mean = π d²/4 (docs/physics.md §1), at least 1.
pub fn grain_count(domain_area_mm2: f64, mean_size_mm: f64) -> usize {
    let a_mean = std::f64::consts::PI * mean_size_mm * mean_size_mm / 4.0;
    ((domain_area_mm2 / a_mean).round() as usize).max(1)
}
