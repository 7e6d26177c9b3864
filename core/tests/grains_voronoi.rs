//! Seeds, clipped Voronoi cells, regularization and phases (docs/physics.md §1).

use std::collections::HashMap;

use grainfrac_core::grains::{
    Domain, GrainStructure, assign_phases, boundary, clipped_voronoi, grain_count, poisson_seeds,
    regularization::{count_short_edges, remove_sharp_corners, small_edge_length},
    regularize,
    seeds::realization_rng,
};

const RECT: Domain = Domain::Rectangle {
    width_mm: 25.0,
    height_mm: 50.0,
};
const DISC: Domain = Domain::Disc {
    radius_mm: 20.0,
    facet_mm: 0.5,
};

fn structure(domain: &Domain, n: usize, seed: u64, realization: u64) -> GrainStructure {
    let mut rng = realization_rng(seed, realization);
    let seeds = poisson_seeds(domain, n, &mut rng);
    clipped_voronoi(domain, &seeds)
}

/// Every edge lies in one or two cells; an edge in one cell lies on the domain boundary.
fn assert_planar_graph(gs: &GrainStructure) {
    let mut uses: HashMap<(u32, u32), u32> = HashMap::new();
    for c in &gs.cells {
        for k in 0..c.len() {
            let (a, b) = (c[k], c[(k + 1) % c.len()]);
            assert_ne!(a, b, "repeated vertex in a cell");
            *uses.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    for (&(a, b), &n) in &uses {
        assert!(n == 1 || n == 2, "edge {a}-{b} used {n} times");
        if n == 1 {
            let (fa, fb) = (
                gs.vertex_boundary[a as usize],
                gs.vertex_boundary[b as usize],
            );
            assert!(
                fa & fb != 0,
                "edge {a}-{b} in one cell is not on the boundary"
            );
        }
    }
    for (v, &f) in gs.vertex_boundary.iter().enumerate() {
        let mut p = gs.vertices[v];
        let again = gs.domain.classify(&mut p, 1e-12 * gs.domain.scale_mm());
        assert_eq!(again & f, f, "vertex {v} flagged {f} is off its boundary");
    }
}

#[test]
fn grain_count_follows_mean_grain_area() {
    // N = round(A / (π d²/4)): 1250 mm² / π ≈ 397.9.
    assert_eq!(grain_count(1250.0, 2.0), 398);
    assert_eq!(grain_count(1.0, 100.0), 1);
}

#[test]
fn seeds_are_deterministic_per_realization_and_inside() {
    let a = poisson_seeds(&DISC, 500, &mut realization_rng(7, 3));
    let b = poisson_seeds(&DISC, 500, &mut realization_rng(7, 3));
    let c = poisson_seeds(&DISC, 500, &mut realization_rng(7, 4));
    assert_eq!(a, b);
    assert_ne!(a, c);
    assert!(a.iter().all(|p| p[0].hypot(p[1]) < 20.0));
    // Uniform: about half the seeds fall inside radius R/√2.
    let inner = a
        .iter()
        .filter(|p| p[0].hypot(p[1]) < 20.0 / 2f64.sqrt())
        .count();
    assert!((200..300).contains(&inner), "{inner}");
}

#[test]
fn rectangle_cells_tile_exactly_and_are_convex() {
    let gs = structure(&RECT, 400, 1, 0);
    assert_eq!(gs.n_grains(), 400);
    assert_planar_graph(&gs);
    let total = gs.total_area_mm2();
    assert!((total - 1250.0).abs() <= 1e-9 * 1250.0, "{total}");
    for (g, _, angle) in gs.corner_angles_deg() {
        assert!(angle < 180.0 + 1e-6, "grain {g} is not convex ({angle}°)");
    }
    let corners = gs
        .vertex_boundary
        .iter()
        .filter(|&&f| boundary::is_corner(f))
        .count();
    assert_eq!(corners, 4);
}

#[test]
fn disc_cells_have_a_true_circular_rim() {
    let gs = structure(&DISC, 400, 2, 0);
    assert_planar_graph(&gs);
    let mut rim_polygon = 0.0;
    for c in &gs.cells {
        for k in 0..c.len() {
            let (a, b) = (c[k] as usize, c[(k + 1) % c.len()] as usize);
            let (fa, fb) = (gs.vertex_boundary[a], gs.vertex_boundary[b]);
            if fa & fb & boundary::RIM != 0 {
                let (p, q) = (gs.vertices[a], gs.vertices[b]);
                assert!((p[0].hypot(p[1]) - 20.0).abs() < 1e-12);
                assert!(
                    (p[0] - q[0]).hypot(p[1] - q[1]) <= 0.5 + 1e-9,
                    "facet longer than h"
                );
                rim_polygon += 0.5 * (p[0] * q[1] - q[0] * p[1]);
            }
        }
    }
    let total = gs.total_area_mm2();
    assert!((total - rim_polygon).abs() <= 1e-9 * total);
    // Facets of h = 0.5 on R = 20 lose (h/R)²/12·… : well under 1e-4 of the circle.
    let circle = std::f64::consts::PI * 400.0;
    assert!(
        total < circle && total > circle * (1.0 - 1e-4),
        "{total} vs {circle}"
    );
}

#[test]
fn single_grain_is_the_whole_domain() {
    let gs = clipped_voronoi(&DISC, &[[1.0, 2.0]]);
    assert_eq!(gs.n_grains(), 1);
    assert!(gs.cells[0].len() >= 250);
    let gs = clipped_voronoi(&RECT, &[[1.0, 2.0]]);
    assert_eq!(gs.cells[0].len(), 4);
}

#[test]
fn regularization_removes_short_edges_and_keeps_the_boundary() {
    for domain in [RECT, DISC] {
        let n = 400;
        let mut gs = structure(&domain, n, 11, 0);
        let area = gs.total_area_mm2();
        let sel = small_edge_length(domain.area_mm2(), n, 1.0);
        let before = gs.min_edge_mm();
        assert!(
            before < sel,
            "a Poisson–Voronoi of 400 cells has edges under sel"
        );
        let rep = regularize(&mut gs, sel, 2);
        assert_planar_graph(&gs);
        assert!(rep.deleted_edges > 0);
        assert_eq!(rep.min_edge_before_mm, before);
        assert!(rep.min_edge_after_mm > before);
        let short = gs
            .edges()
            .iter()
            .filter(|&&(a, b)| {
                let (p, q) = (gs.vertices[a as usize], gs.vertices[b as usize]);
                (p[0] - q[0]).hypot(p[1] - q[1]) < sel
            })
            .count() as u32;
        assert_eq!(short, rep.short_edges_kept);
        if short > 0 {
            let refused = rep.refused_small_cell
                + rep.refused_corners
                + rep.refused_boundary
                + rep.refused_fold;
            assert!(refused >= short, "kept edges must be refusals");
        }
        // Area is preserved up to the moved vertices: tiling still holds exactly.
        let after = gs.total_area_mm2();
        if let Domain::Rectangle { .. } = domain {
            assert!((after - 1250.0).abs() <= 1e-9 * 1250.0);
        }
        assert!((after - area).abs() < 1e-3 * area);
        let corners = gs
            .vertex_boundary
            .iter()
            .enumerate()
            .filter(|&(_, &f)| boundary::is_corner(f))
            .map(|(v, _)| gs.vertices[v])
            .collect::<Vec<_>>();
        if let Domain::Rectangle { .. } = domain {
            assert_eq!(corners.len(), 4);
            for c in corners {
                assert!([0.0, 25.0].contains(&c[0]) && [0.0, 50.0].contains(&c[1]));
            }
        }
    }
}

#[test]
fn phases_match_targets_within_one_grain() {
    let gs = structure(&RECT, 400, 5, 0);
    let areas: Vec<f64> = (0..gs.n_grains()).map(|g| gs.cell_area(g)).collect();
    let targets = [0.3, 0.35, 0.28, 0.07];
    let a = assign_phases(&areas, &targets, &mut realization_rng(5, 0));
    let max = areas.iter().cloned().fold(0.0, f64::max);
    let mean = 1250.0 / 400.0;
    for (k, f) in targets.iter().enumerate() {
        let err = (a.achieved[k] - f).abs() * 1250.0;
        assert!(err <= max, "phase {k}: {} vs {f}", a.achieved[k]);
        assert!(err <= mean, "phase {k} misses by more than a mean grain");
    }
    let b = assign_phases(&areas, &targets, &mut realization_rng(5, 1));
    assert_ne!(a.phase, b.phase, "the assignment is randomised by the seed");
    // Every phase gets grains, and not just the biggest ones.
    for k in 0..4u16 {
        assert!(a.phase.contains(&k));
    }
}

#[test]
fn sharp_corner_removal_blunts_corners_without_new_short_edges() {
    for domain in [RECT, DISC] {
        let n = 1000;
        let mut gs = structure(&domain, n, 21, 0);
        let sel = small_edge_length(domain.area_mm2(), n, 1.0);
        regularize(&mut gs, sel, 2);
        let short_before = count_short_edges(&gs, sel);
        let area = gs.total_area_mm2();
        let rep = remove_sharp_corners(&mut gs, 25.0, sel, 4);
        assert_planar_graph(&gs);
        assert!(
            rep.sharp_before > 0,
            "1000 Poisson–Voronoi grains have corners under 25°"
        );
        assert!(
            rep.sharp_after * 4 <= rep.sharp_before,
            "{} → {}",
            rep.sharp_before,
            rep.sharp_after
        );
        assert!(rep.min_corner_after_deg > rep.min_corner_before_deg);
        let corners = gs.corner_angles_deg();
        assert_eq!(
            corners.iter().filter(|c| c.2 < 25.0).count() as u32,
            rep.sharp_after
        );
        assert!(
            count_short_edges(&gs, sel) <= short_before,
            "no new edge under sel"
        );
        // Vertices slide along the boundary: the tiling of the rectangle stays exact.
        if let Domain::Rectangle { .. } = domain {
            assert!((gs.total_area_mm2() - 1250.0).abs() <= 1e-9 * 1250.0);
        } else {
            assert!((gs.total_area_mm2() - area).abs() < 1e-3 * area);
        }
    }
}
