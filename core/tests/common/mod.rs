//! Shared test helpers: scene builders and the mesh invariant checker (grain and mesh tests), and a
//! tiny explicit model with a portable generator (contact tests).
#![allow(dead_code)]

use std::collections::{BTreeMap, HashMap};

use grainfrac_core::grains::regularization::edge_limit;
use grainfrac_core::mesh::{MeshedSpecimen, triangle_angles_deg};
use grainfrac_core::scene::{GrainModel, Specimen};
use grainfrac_core::{BoundaryKind, Scene};

/// The UCS granite example scene.
pub const UCS: &str = include_str!("../../../scenes/ucs-granite.json");
/// The Brazilian granite example scene.
pub const BRAZILIAN: &str = include_str!("../../../scenes/brazilian-granite.json");

/// A scene from `base` JSON text with edits applied to its JSON value.
pub fn scene_with(base: &str, edit: impl FnOnce(&mut serde_json::Value)) -> Scene {
    let mut v: serde_json::Value = serde_json::from_str(base).unwrap();
    edit(&mut v);
    Scene::from_value(&v).unwrap()
}

fn polygon_area(p: &[[f64; 2]]) -> f64 {
    let n = p.len();
    0.5 * (0..n)
        .map(|i| p[i][0] * p[(i + 1) % n][1] - p[(i + 1) % n][0] * p[i][1])
        .sum::<f64>()
}

fn point_in_polygon(p: [f64; 2], poly: &[[f64; 2]]) -> bool {
    let mut inside = false;
    let n = poly.len();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                inside = !inside;
            }
        }
    }
    inside
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Check every invariant of a meshed specimen against its scene; panics naming the first
/// violation. Returns the per-triangle smallest angles (degrees) for further checks.
pub fn check_invariants(scene: &Scene, m: &MeshedSpecimen) -> Vec<f64> {
    let gs = &m.grains.structure;
    let tri = &m.triangulation;
    let h = scene.mesh.element_size_mm;
    let pts: Vec<[f64; 2]> = tri
        .points
        .iter()
        .map(|p| [p[0] * 1e3, p[1] * 1e3])
        .collect();
    let cell_poly = |g: usize| -> Vec<[f64; 2]> {
        gs.cells[g]
            .iter()
            .map(|&v| gs.vertices[v as usize])
            .collect()
    };

    // Tiling: grain areas sum to the domain (rectangle exactly, disc against its rim polygon).
    let grain_sum: f64 = (0..gs.n_grains())
        .map(|g| polygon_area(&cell_poly(g)))
        .sum();
    for g in 0..gs.n_grains() {
        assert!(gs.cells[g].len() >= 3, "grain {g} has < 3 vertices");
        assert!(
            polygon_area(&cell_poly(g)) > 0.0,
            "grain {g} is not counter-clockwise"
        );
    }
    let tri_area = |t: &[u32; 3]| {
        let [a, b, c] = t.map(|v| pts[v as usize]);
        0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]))
    };
    let mesh_sum: f64 = tri.triangles.iter().map(tri_area).sum();
    for (t, tr) in tri.triangles.iter().enumerate() {
        assert!(tri_area(tr) > 0.0, "triangle {t} is not counter-clockwise");
    }
    match scene.specimen {
        Specimen::Rectangle {
            width_mm,
            height_mm,
        } => {
            let a = width_mm * height_mm;
            assert!(
                (grain_sum - a).abs() <= 1e-9 * a,
                "grains {grain_sum} vs {a}"
            );
            assert!(
                (mesh_sum - a).abs() <= 1e-9 * a,
                "triangles {mesh_sum} vs {a}"
            );
        }
        Specimen::Disc { diameter_mm } => {
            let r = diameter_mm / 2.0;
            // The rim polygon: every grain-graph edge used by one cell only.
            let mut uses: HashMap<(u32, u32), u32> = HashMap::new();
            for c in &gs.cells {
                for k in 0..c.len() {
                    let (a, b) = (c[k], c[(k + 1) % c.len()]);
                    *uses.entry((a.min(b), a.max(b))).or_default() += 1;
                }
            }
            let mut rim_area = 0.0;
            let mut longest_facet: f64 = 0.0;
            for c in &gs.cells {
                for k in 0..c.len() {
                    let (a, b) = (c[k], c[(k + 1) % c.len()]);
                    if uses[&(a.min(b), a.max(b))] == 1 {
                        let (p, q) = (gs.vertices[a as usize], gs.vertices[b as usize]);
                        rim_area += 0.5 * (p[0] * q[1] - q[0] * p[1]);
                        longest_facet = longest_facet.max(dist(p, q));
                        for v in [p, q] {
                            assert!(
                                (v[0].hypot(v[1]) - r).abs() <= 1e-12 * r,
                                "rim vertex {v:?} is off the circle"
                            );
                        }
                    }
                }
            }
            assert!(
                (grain_sum - rim_area).abs() <= 1e-9 * rim_area,
                "grains {grain_sum} vs rim polygon {rim_area}"
            );
            // Facets of about h: at most 2h after regularization merges, so a true circle.
            assert!(
                longest_facet <= 2.0 * h + 1e-9,
                "rim facet {longest_facet} > 2h"
            );
            let circle = std::f64::consts::PI * r * r;
            assert!(mesh_sum >= rim_area * (1.0 - 1e-12) && mesh_sum <= circle);
            // Every mesh vertex on the free surface lies on the circle.
            for &(t, k) in &m.mesh.boundary_edges {
                let v = tri.triangles[t as usize][k as usize];
                let p = pts[v as usize];
                assert!(
                    (p[0].hypot(p[1]) - r).abs() <= 1e-9 * r,
                    "rim node off circle"
                );
            }
        }
    }

    // Every interior edge is exactly one cohesive element; its node copies coincide.
    let mut edge_uses: HashMap<(u32, u32), u32> = HashMap::new();
    for t in &tri.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *edge_uses.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    assert!(edge_uses.values().all(|&u| u <= 2), "non-manifold edge");
    let interior = edge_uses.values().filter(|&&u| u == 2).count();
    assert_eq!(
        m.mesh.n_cohesive(),
        interior,
        "one cohesive element per interior edge"
    );
    let mesh = &m.mesh;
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
        let [ta, tb] = mesh.coh_tris[c].map(|t| t as usize);
        let kind = BoundaryKind::between(
            mesh.tri_grain[ta],
            mesh.tri_phase[ta],
            mesh.tri_grain[tb],
            mesh.tri_phase[tb],
        );
        assert_eq!(mesh.coh_kind[c], kind, "cohesive {c} kind");
        assert_eq!(mesh.coh_grains[c], [mesh.tri_grain[ta], mesh.tri_grain[tb]]);
    }

    match m.grains.model {
        GrainModel::Voronoi => {
            // Phases: every triangle carries its grain's mineral.
            for t in 0..mesh.n_triangles() {
                assert_eq!(
                    mesh.tri_phase[t], m.grains.phase[mesh.tri_grain[t] as usize],
                    "triangle {t} mineral differs from its grain's"
                );
            }
            // Every grain boundary is covered by element edges: per pair of grains, the
            // cohesive elements between them have the length of their shared grain edges.
            let mut cells_of: HashMap<(u32, u32), Vec<u32>> = HashMap::new();
            for (g, c) in gs.cells.iter().enumerate() {
                for k in 0..c.len() {
                    let (a, b) = (c[k], c[(k + 1) % c.len()]);
                    cells_of
                        .entry((a.min(b), a.max(b)))
                        .or_default()
                        .push(g as u32);
                }
            }
            let mut want: BTreeMap<(u32, u32), f64> = BTreeMap::new();
            for (&(a, b), gsv) in &cells_of {
                assert!(gsv.len() <= 2, "grain edge in more than two grains");
                if let [g1, g2] = gsv[..] {
                    *want.entry((g1.min(g2), g1.max(g2))).or_default() +=
                        dist(gs.vertices[a as usize], gs.vertices[b as usize]);
                }
            }
            let mut got: BTreeMap<(u32, u32), f64> = BTreeMap::new();
            for (c, g) in mesh.coh_grains.iter().enumerate() {
                if g[0] != g[1] {
                    *got.entry((g[0].min(g[1]), g[0].max(g[1]))).or_default() +=
                        mesh.cohesive_length(c) * 1e3;
                }
            }
            assert_eq!(
                want.keys().collect::<Vec<_>>(),
                got.keys().collect::<Vec<_>>(),
                "grain adjacency of the mesh differs from the grains'"
            );
            for (k, w) in &want {
                assert!(
                    (got[k] - w).abs() <= 1e-9 * w.max(1e-3),
                    "boundary {k:?}: {} vs {w}",
                    got[k]
                );
            }
            // No triangle straddles two grains: its centroid lies in its grain (rim triangles of a
            // disc may bulge past their chord by the facet sagitta, so they are exempt).
            let on_rim = |v: u32| {
                matches!(scene.specimen, Specimen::Disc { diameter_mm }
                if (pts[v as usize][0].hypot(pts[v as usize][1]) - diameter_mm / 2.0).abs() < 1e-9 * diameter_mm)
            };
            for (t, tr) in tri.triangles.iter().enumerate() {
                if tr.iter().any(|&v| on_rim(v)) {
                    continue;
                }
                let [a, b, c] = tr.map(|v| pts[v as usize]);
                let cen = [(a[0] + b[0] + c[0]) / 3.0, (a[1] + b[1] + c[1]) / 3.0];
                let g = tri.triangle_grain[t] as usize;
                assert!(
                    point_in_polygon(cen, &cell_poly(g)),
                    "triangle {t} outside grain {g}"
                );
            }
            // Regularization: every edge under sel is one the refusal rules kept (and counted).
            let reg = &m.report.regularization;
            if reg.enabled {
                // Under sel (rim facets: under min(sel, h/2), see `edge_limit`).
                let short = cells_of
                    .keys()
                    .filter(|&&(a, b)| {
                        dist(gs.vertices[a as usize], gs.vertices[b as usize])
                            < edge_limit(gs, reg.sel_mm, a, b)
                    })
                    .count();
                assert_eq!(
                    short as u32, reg.short_edges_kept,
                    "short edges left uncounted"
                );
            }
            // Phase fractions within one grain's area of the target.
            let total: f64 = grain_sum;
            let max_grain = (0..gs.n_grains())
                .map(|g| polygon_area(&cell_poly(g)))
                .fold(0.0, f64::max);
            for p in &scene.phases {
                let got = m.report.phase_fractions[&p.name];
                assert!(
                    (got - p.area_fraction).abs() * total <= max_grain,
                    "phase {}: {got} vs {}",
                    p.name,
                    p.area_fraction
                );
            }
        }
        GrainModel::None => {
            assert!(mesh.tri_grain.iter().all(|&g| g == 0));
            assert!(mesh.coh_kind.iter().all(|&k| k != BoundaryKind::Homophase));
            let max_tri = tri.triangles.iter().map(tri_area).fold(0.0, f64::max);
            for p in &scene.phases {
                let got = m.report.phase_fractions[&p.name];
                assert!(
                    (got - p.area_fraction).abs() * mesh_sum <= max_tri,
                    "phase {}",
                    p.name
                );
            }
        }
    }

    // Angles: the scene's minimum everywhere except next to (within h of) a grain corner that
    // is sharper or not much blunter (1.5×): spade does not split the segments of an input
    // angle near its apex, so a corner close to the limit leaves triangles a little under it.
    let target = scene.mesh.min_angle_deg;
    let sharp: Vec<[f64; 2]> = gs
        .corner_angles_deg()
        .into_iter()
        .filter(|c| c.2 < 1.5 * target)
        .map(|c| gs.vertices[c.1 as usize])
        .chain(short_edge_midpoints(scene, m))
        .collect();
    let mut mins = Vec::with_capacity(tri.triangles.len());
    for tr in &tri.triangles {
        let [a, b, c] = tr.map(|v| pts[v as usize]);
        let ang = triangle_angles_deg(a, b, c);
        let min = ang[0].min(ang[1]).min(ang[2]);
        mins.push(min);
        // Spade stops just short of the limit in a few places: allow 1.5° of slack.
        if min < target - 1.5 {
            let cen = [(a[0] + b[0] + c[0]) / 3.0, (a[1] + b[1] + c[1]) / 3.0];
            assert!(
                sharp.iter().any(|&s| dist(s, cen) <= h),
                "triangle with a {min:.2}° angle at {cen:?} is not next to a sharp corner or short edge"
            );
        }
    }
    let mut sorted = mins.clone();
    sorted.sort_by(f64::total_cmp);
    let p05 = sorted[((0.05 * (sorted.len() - 1) as f64).round()) as usize];
    // At the default target (25°) and above the 5th percentile reaches 30°; a lower target
    // refines less, and the percentile keeps 5° above it. Below d/h = 2 (under about 12
    // triangles per grain) the grain shapes set the distribution: the target is the floor.
    let coarse = m.grains.model == GrainModel::Voronoi && scene.grains.mean_size_mm < 2.0 * h;
    let p05_floor = if coarse {
        target
    } else if target >= 25.0 {
        30.0
    } else {
        target + 5.0
    };
    assert!(p05 >= p05_floor, "5th-percentile angle {p05} < {p05_floor}");
    assert_eq!(m.report.triangles, tri.triangles.len());
    assert_eq!(m.report.cohesive_elements, mesh.n_cohesive());
    mins
}

/// Midpoints of grain edges shorter than Neper's sel (those regularization kept, or all of them
/// when it is off): tiny features that no mesher can surround with good triangles.
fn short_edge_midpoints(scene: &Scene, m: &MeshedSpecimen) -> Vec<[f64; 2]> {
    let gs = &m.grains.structure;
    if gs.n_grains() <= 1 {
        return Vec::new();
    }
    let sel = 0.125
        * scene.grains.regularization.rsel
        * (scene.specimen.area_mm2() / gs.n_grains() as f64).sqrt();
    gs.edges()
        .into_iter()
        .map(|(a, b)| (gs.vertices[a as usize], gs.vertices[b as usize]))
        .filter(|&(p, q)| dist(p, q) < sel)
        .map(|(p, q)| [0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])])
        .collect()
}

// ---- Contact test helpers ----
// Test-only helpers for the contact tests: a tiny explicit FDEM-like model (St Venant–Kirchhoff
// constant-strain triangles, joints as stiff zero-length node springs, symplectic Euler) and a
// portable random generator. Not part of the library: the real solver lives in `solver`.

use grainfrac_core::contact::{ContactStep, ContactSystem, NodalState, Platen};
use grainfrac_core::topology::{FdemMesh, Triangulation, structured_rectangle};

/// SplitMix64: a small portable generator, so seeded loops give the same cases everywhere.
pub struct Rng(pub u64);

impl Rng {
    /// Next raw 64-bit value.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// Several structured rectangles `(x0, y0, w, h, nx, ny)` in one triangulation (separate
/// bodies: no shared vertices between them).
pub fn blocks(specs: &[(f64, f64, f64, f64, usize, usize)]) -> Triangulation {
    let mut out = Triangulation::default();
    for &(x0, y0, w, h, nx, ny) in specs {
        let b = structured_rectangle(w, h, nx, ny);
        let base = out.points.len() as u32;
        out.points
            .extend(b.points.iter().map(|p| [p[0] + x0, p[1] + y0]));
        out.triangles
            .extend(b.triangles.iter().map(|t| t.map(|v| v + base)));
        out.triangle_grain.extend(&b.triangle_grain);
        out.triangle_phase.extend(&b.triangle_phase);
    }
    out
}

/// A small explicit model: elastic triangles, joint node springs, gravity, mass damping.
pub struct Model {
    pub mesh: FdemMesh,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
    pub fx: Vec<f64>,
    pub fy: Vec<f64>,
    pub mass: Vec<f64>,
    /// Plane-strain Lamé constants, Pa.
    pub lambda: f64,
    pub mu: f64,
    /// Joint node-spring stiffness, N/m per m.
    pub tie_k: f64,
    /// Gravity, m/s².
    pub gravity: [f64; 2],
    /// Mass-proportional damping, 1/s.
    pub damping: f64,
    /// Nodes held in place (velocity kept zero).
    pub fixed: Vec<bool>,
    dm_inv: Vec<[f64; 4]>,
    area0: Vec<f64>,
}

impl Model {
    /// The model of `tri` with density `rho` (kg/m³), Young's modulus `e` (Pa), Poisson `nu`
    /// and joint springs `tie_k`.
    pub fn new(tri: &Triangulation, rho: f64, e: f64, nu: f64, tie_k: f64) -> Self {
        let mesh = FdemMesh::from_triangulation(tri);
        let nn = mesh.n_nodes();
        let mut mass = vec![0.0; nn];
        let mut dm_inv = Vec::new();
        let mut area0 = Vec::new();
        for t in 0..mesh.n_triangles() {
            let a = mesh.triangle_area(t);
            let [i, j, k] = FdemMesh::tri_nodes(t);
            for n in [i, j, k] {
                mass[n] = rho * a / 3.0;
            }
            let (a11, a12) = (
                mesh.node_x[j] - mesh.node_x[i],
                mesh.node_x[k] - mesh.node_x[i],
            );
            let (a21, a22) = (
                mesh.node_y[j] - mesh.node_y[i],
                mesh.node_y[k] - mesh.node_y[i],
            );
            let det = a11 * a22 - a12 * a21;
            dm_inv.push([a22 / det, -a12 / det, -a21 / det, a11 / det]);
            area0.push(a);
        }
        Model {
            x: mesh.node_x.clone(),
            y: mesh.node_y.clone(),
            vx: vec![0.0; nn],
            vy: vec![0.0; nn],
            fx: vec![0.0; nn],
            fy: vec![0.0; nn],
            mass,
            lambda: e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)),
            mu: e / (2.0 * (1.0 + nu)),
            tie_k,
            gravity: [0.0, 0.0],
            damping: 0.0,
            fixed: vec![false; nn],
            dm_inv,
            area0,
            mesh,
        }
    }

    /// Zero the forces, add elastic, joint-spring and gravity forces; return the elastic energy
    /// (strain + joint springs), J per m.
    pub fn internal_forces(&mut self) -> f64 {
        self.fx.iter_mut().for_each(|f| *f = 0.0);
        self.fy.iter_mut().for_each(|f| *f = 0.0);
        let mut energy = 0.0;
        let (lam, mu) = (self.lambda, self.mu);
        for t in 0..self.mesh.n_triangles() {
            let [i, j, k] = FdemMesh::tri_nodes(t);
            let d = self.dm_inv[t];
            let (s11, s12) = (self.x[j] - self.x[i], self.x[k] - self.x[i]);
            let (s21, s22) = (self.y[j] - self.y[i], self.y[k] - self.y[i]);
            // F = Ds · Dm⁻¹
            let f = [
                s11 * d[0] + s12 * d[2],
                s11 * d[1] + s12 * d[3],
                s21 * d[0] + s22 * d[2],
                s21 * d[1] + s22 * d[3],
            ];
            // Green–Lagrange E = ½(FᵀF − I)
            let e11 = 0.5 * (f[0] * f[0] + f[2] * f[2] - 1.0);
            let e22 = 0.5 * (f[1] * f[1] + f[3] * f[3] - 1.0);
            let e12 = 0.5 * (f[0] * f[1] + f[2] * f[3]);
            let tr = e11 + e22;
            let (p11, p22, p12) = (
                lam * tr + 2.0 * mu * e11,
                lam * tr + 2.0 * mu * e22,
                2.0 * mu * e12,
            );
            let a0 = self.area0[t];
            energy += a0 * (0.5 * lam * tr * tr + mu * (e11 * e11 + e22 * e22 + 2.0 * e12 * e12));
            // P = F S; H = −A0 P Dm⁻ᵀ gives the forces on nodes j, k.
            let p = [
                f[0] * p11 + f[1] * p12,
                f[0] * p12 + f[1] * p22,
                f[2] * p11 + f[3] * p12,
                f[2] * p12 + f[3] * p22,
            ];
            let h = [
                -a0 * (p[0] * d[0] + p[1] * d[1]),
                -a0 * (p[0] * d[2] + p[1] * d[3]),
                -a0 * (p[2] * d[0] + p[3] * d[1]),
                -a0 * (p[2] * d[2] + p[3] * d[3]),
            ];
            self.fx[j] += h[0];
            self.fy[j] += h[2];
            self.fx[k] += h[1];
            self.fy[k] += h[3];
            self.fx[i] -= h[0] + h[1];
            self.fy[i] -= h[2] + h[3];
        }
        for c in 0..self.mesh.n_cohesive() {
            let [ap, aq, bp, bq] = self.mesh.coh_nodes[c].map(|n| n as usize);
            for (u, v) in [(ap, bp), (aq, bq)] {
                let (dx, dy) = (self.x[v] - self.x[u], self.y[v] - self.y[u]);
                energy += 0.5 * self.tie_k * (dx * dx + dy * dy);
                self.fx[u] += self.tie_k * dx;
                self.fy[u] += self.tie_k * dy;
                self.fx[v] -= self.tie_k * dx;
                self.fy[v] -= self.tie_k * dy;
            }
        }
        for n in 0..self.x.len() {
            self.fx[n] += self.mass[n] * self.gravity[0];
            self.fy[n] += self.mass[n] * self.gravity[1];
        }
        energy
    }

    /// One symplectic-Euler step (v += f/m·dt, x += v·dt). Returns the contact step and the
    /// energy at the start position x_n: kinetic energy of the synchronised velocity
    /// ½(v_{n−½} + v_{n+½}) + elastic + contact (gravity not included).
    pub fn step(
        &mut self,
        contact: &mut ContactSystem,
        platens: &mut [Platen],
        dt: f64,
    ) -> (ContactStep, f64) {
        let elastic = self.internal_forces();
        let cs = contact.compute(
            NodalState::new(
                &self.x,
                &self.y,
                &self.vx,
                &self.vy,
                &mut self.fx,
                &mut self.fy,
            ),
            dt,
            platens,
        );
        let mut kinetic = 0.0;
        let keep = 1.0 / (1.0 + self.damping * dt);
        for n in 0..self.x.len() {
            if self.fixed[n] {
                continue;
            }
            let (ux, uy) = (self.vx[n], self.vy[n]);
            let wx = (ux + self.fx[n] / self.mass[n] * dt) * keep;
            let wy = (uy + self.fy[n] / self.mass[n] * dt) * keep;
            kinetic += 0.5 * self.mass[n] * (0.25 * (ux + wx).powi(2) + 0.25 * (uy + wy).powi(2));
            self.vx[n] = wx;
            self.vy[n] = wy;
            self.x[n] += wx * dt;
            self.y[n] += wy * dt;
        }
        (cs, kinetic + elastic + cs.contact_energy_j)
    }

    /// Total mass, kg per m.
    pub fn total_mass(&self) -> f64 {
        self.mass.iter().sum()
    }

    /// Mass-weighted mean position and velocity of the nodes `range` (m, m/s).
    pub fn mean(&self, range: std::ops::Range<usize>) -> ([f64; 2], [f64; 2]) {
        let (mut m, mut p, mut v) = (0.0, [0.0; 2], [0.0; 2]);
        for n in range {
            m += self.mass[n];
            p[0] += self.mass[n] * self.x[n];
            p[1] += self.mass[n] * self.y[n];
            v[0] += self.mass[n] * self.vx[n];
            v[1] += self.mass[n] * self.vy[n];
        }
        ([p[0] / m, p[1] / m], [v[0] / m, v[1] / m])
    }
}
