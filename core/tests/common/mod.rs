//! Shared scene builders and the mesh invariant checker of the grain and mesh tests.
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
