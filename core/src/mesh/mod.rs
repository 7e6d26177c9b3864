//! Conforming constrained-Delaunay meshing of grain structures and mesh quality statistics (docs/physics.md §2).
//!
//! [`mesh_scene`] runs the whole pipeline of one realization: Poisson seeds → clipped Voronoi →
//! Neper regularization (edge deletion, then sharp-corner removal at the scene's
//! `mesh.min_angle_deg`) → phases → conforming mesh → FDEM topology, and reports what it made
//! ([`MeshReport`], written as `mesh.json`).

pub mod mesher;
pub mod quality;

use std::collections::{BTreeMap, HashMap};
use std::time::Instant;

use serde::Serialize;

use crate::grains::{
    self, Domain, GrainStructure, RegularizationReport, assign_phases, clipped_voronoi,
    grain_count, poisson_seeds, regularization, seeds::realization_rng,
};
use crate::scene::{GrainModel, Scene, SceneError};
use crate::topology::{FdemMesh, Triangulation};

pub use mesher::{ConformingMesh, MeshError, mesh_grains};
pub use quality::{AngleStats, angle_stats, min_angles_deg, triangle_angles_deg};

/// Millimetres to metres.
const MM: f64 = 1e-3;
/// Sweeps of sharp-corner removal after Neper's edge deletion.
const CORNER_SWEEPS: u32 = 4;

/// The grains of a realization and their minerals.
#[derive(Debug, Clone, PartialEq)]
pub struct GrainSet {
    /// Which model made them.
    pub model: GrainModel,
    /// The grain polygons (mm). In the conventional model: one cell, the specimen outline.
    pub structure: GrainStructure,
    /// Phase (index into the scene's `phases`) of each grain; empty in the conventional model,
    /// whose minerals are per triangle (`Triangulation::triangle_phase`).
    pub phase: Vec<u16>,
}

/// Everything one realization's meshing produced.
#[derive(Debug, Clone)]
pub struct MeshedSpecimen {
    /// The FDEM mesh (metres): duplicated nodes, triangles, cohesive elements.
    pub mesh: FdemMesh,
    /// The conforming triangulation with shared vertices it was built from (metres).
    pub triangulation: Triangulation,
    /// Grain polygons and minerals.
    pub grains: GrainSet,
    /// Statistics (`mesh.json`).
    pub report: MeshReport,
    /// Wall time of each pipeline stage (kept out of the report, which is deterministic).
    pub timings: StageTimings,
}

/// Wall time of each stage of [`mesh_scene`], seconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct StageTimings {
    /// Poisson seeds and clipped Voronoi cells.
    pub voronoi_s: f64,
    /// Neper regularization.
    pub regularization_s: f64,
    /// Phase assignment (per grain, or per triangle in the conventional model).
    pub phases_s: f64,
    /// Constrained Delaunay triangulation, refinement, smoothing and grain flood fill.
    pub mesh_s: f64,
    /// Statistics of the report.
    pub report_s: f64,
    /// FDEM topology (duplicated nodes, cohesive elements).
    pub topology_s: f64,
}

/// Mesh statistics of one realization, serialised as `mesh.json` (docs/design.md). Lengths in mm.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct MeshReport {
    /// Number of grains (0 in the conventional model).
    pub grains: usize,
    /// Number of triangles.
    pub triangles: usize,
    /// Number of cohesive elements (interior edges).
    pub cohesive_elements: usize,
    /// Number of FDEM nodes (three per triangle).
    pub nodes: usize,
    /// Number of shared mesh vertices.
    pub vertices: usize,
    /// Smallest triangle angle, degrees.
    pub min_angle_deg: f64,
    /// 5th percentile of the per-triangle smallest angle, degrees.
    pub p05_angle_deg: f64,
    /// Percentage of triangles with an angle under 20°.
    pub under_20_percent: f64,
    /// Full distribution of the per-triangle smallest angle.
    pub angles: AngleStats,
    /// Smallest angle among triangles farther than h from every sharp grain corner, degrees.
    pub min_angle_away_from_sharp_corners_deg: f64,
    /// Sharpest grain corner, degrees.
    pub min_corner_deg: f64,
    /// Grain corners sharper than the scene's `mesh.min_angle_deg`.
    pub sharp_corners: usize,
    /// Shortest element edge, mm.
    pub min_edge_mm: f64,
    /// Shortest triangle altitude, mm (sets the stable time step, docs/physics.md §6).
    pub min_altitude_mm: f64,
    /// Shortest grain edge, mm.
    pub min_grain_edge_mm: f64,
    /// |Σ grain areas − outline area| / outline area (tiling check, docs/physics.md §1).
    pub grain_area_error: f64,
    /// |Σ triangle areas − mesh outline area| / mesh outline area.
    pub mesh_area_error: f64,
    /// 1 − (mesh area / true specimen area): the polygonised rim's deficit (0 for rectangles).
    pub rim_area_deficit: f64,
    /// Achieved area fraction of every phase, by name.
    pub phase_fractions: BTreeMap<String, f64>,
    /// Target area fraction of every phase, by name.
    pub phase_targets: BTreeMap<String, f64>,
    /// Element size h the mesh aimed at, mm.
    pub element_size_mm: f64,
    /// Whether spade's refinement finished within its vertex budget.
    pub refinement_complete: bool,
    /// Neper regularization before/after.
    pub regularization: RegularizationReport,
    /// Wall time of the whole pipeline, s (the only field that differs between identical runs).
    pub wall_s: f64,
}

impl MeshReport {
    /// The report as pretty JSON text (`mesh.json`).
    pub fn to_json_pretty(&self) -> String {
        serde_json::to_string_pretty(self).expect("a report always serialises")
    }
}

/// Grains, phases and a conforming FDEM mesh for one realization of `scene`.
///
/// Deterministic: the same (scene, seed, realization) gives the same mesh and report (except
/// `wall_s`). Errors name the scene field at fault (the scene is validated first).
pub fn mesh_scene(scene: &Scene) -> Result<MeshedSpecimen, SceneError> {
    let t0 = Instant::now();
    scene.validate()?;
    let h = scene.mesh.element_size_mm;
    let domain = Domain::of_specimen(&scene.specimen, h);
    let mut rng = realization_rng(scene.seed, scene.realization);
    let targets: Vec<f64> = scene.phases.iter().map(|p| p.area_fraction).collect();
    let mut timings = StageTimings::default();
    let mut lap = Instant::now();
    let mut stage = |slot: &mut f64| {
        let now = Instant::now();
        *slot += (now - lap).as_secs_f64();
        lap = now;
    };

    let (structure, reg) = match scene.grains.model {
        GrainModel::Voronoi => {
            let n = grain_count(domain.area_mm2(), scene.grains.mean_size_mm);
            let seeds = poisson_seeds(&domain, n, &mut rng);
            let mut gs = clipped_voronoi(&domain, &seeds);
            stage(&mut timings.voronoi_s);
            let r = &scene.grains.regularization;
            let rep = if r.enabled {
                let sel = regularization::small_edge_length(domain.area_mm2(), n, r.rsel);
                let mut rep = grains::regularize(&mut gs, sel, r.max_loops);
                rep.corners = Some(regularization::remove_sharp_corners(
                    &mut gs,
                    scene.mesh.min_angle_deg,
                    sel,
                    CORNER_SWEEPS,
                ));
                // Corner moves may lengthen a kept short edge: count again, after them.
                rep.short_edges_kept = regularization::count_short_edges(&gs, sel);
                rep.min_edge_after_mm = gs.min_edge_mm();
                rep.min_edge_ratio_after = rep.min_edge_after_mm / gs.mean_edge_mm();
                rep
            } else {
                let (min, mean) = (gs.min_edge_mm(), gs.mean_edge_mm());
                RegularizationReport {
                    min_edge_before_mm: min,
                    min_edge_after_mm: min,
                    min_edge_ratio_before: min / mean,
                    min_edge_ratio_after: min / mean,
                    ..Default::default()
                }
            };
            stage(&mut timings.regularization_s);
            (gs, rep)
        }
        GrainModel::None => {
            let centre = match domain {
                Domain::Rectangle {
                    width_mm,
                    height_mm,
                } => [0.5 * width_mm, 0.5 * height_mm],
                Domain::Disc { .. } => [0.0, 0.0],
            };
            let gs = clipped_voronoi(&domain, &[centre]);
            stage(&mut timings.voronoi_s);
            (gs, RegularizationReport::default())
        }
    };
    let grain_phase = match scene.grains.model {
        GrainModel::Voronoi => {
            let areas: Vec<f64> = (0..structure.n_grains())
                .map(|g| structure.cell_area(g))
                .collect();
            assign_phases(&areas, &targets, &mut rng).phase
        }
        GrainModel::None => Vec::new(),
    };

    stage(&mut timings.phases_s);
    let cm = mesh_grains(&structure, h, scene.mesh.min_angle_deg)
        .map_err(|e| SceneError::new("mesh", e.to_string()))?;
    stage(&mut timings.mesh_s);
    let triangle_phase: Vec<u16> = match scene.grains.model {
        GrainModel::Voronoi => cm
            .triangle_grain
            .iter()
            .map(|&g| grain_phase[g as usize])
            .collect(),
        GrainModel::None => {
            let areas: Vec<f64> = cm
                .triangles
                .iter()
                .map(|t| tri_area(t.map(|v| cm.points[v as usize])))
                .collect();
            assign_phases(&areas, &targets, &mut rng).phase
        }
    };
    let triangle_grain = match scene.grains.model {
        GrainModel::Voronoi => cm.triangle_grain.clone(),
        GrainModel::None => vec![0; cm.triangles.len()],
    };

    stage(&mut timings.phases_s);
    let triangulation = Triangulation {
        points: cm.points.iter().map(|p| [p[0] * MM, p[1] * MM]).collect(),
        triangles: cm.triangles.clone(),
        triangle_grain,
        triangle_phase,
    };
    let mesh = FdemMesh::from_triangulation(&triangulation);
    stage(&mut timings.topology_s);
    let mut report = build_report(scene, &structure, &cm, &triangulation.triangle_phase, &mesh);
    stage(&mut timings.report_s);
    report.regularization = reg;
    if scene.grains.model == GrainModel::None {
        // No grains: the one "cell" is the specimen outline, whose corners are reported.
        report.grains = 0;
    }
    report.wall_s = t0.elapsed().as_secs_f64();
    Ok(MeshedSpecimen {
        mesh,
        triangulation,
        grains: GrainSet {
            model: scene.grains.model,
            structure,
            phase: grain_phase,
        },
        report,
        timings,
    })
}

fn centroid([a, b, c]: [[f64; 2]; 3]) -> [f64; 2] {
    [(a[0] + b[0] + c[0]) / 3.0, (a[1] + b[1] + c[1]) / 3.0]
}

fn tri_area([a, b, c]: [[f64; 2]; 3]) -> f64 {
    0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]))
}

/// Area of the outline of a set of counter-clockwise loops: ½ Σ over edges used once of a × b.
fn outline_area<'a>(loops: impl Iterator<Item = &'a [u32]>, points: &[[f64; 2]]) -> f64 {
    let mut directed: Vec<(u32, u32)> = Vec::new();
    for l in loops {
        for k in 0..l.len() {
            directed.push((l[k], l[(k + 1) % l.len()]));
        }
    }
    let mut keys: Vec<(u32, u32)> = directed
        .iter()
        .map(|&(a, b)| (a.min(b), a.max(b)))
        .collect();
    keys.sort_unstable();
    let once = |a: u32, b: u32| {
        let k = (a.min(b), a.max(b));
        let i = keys.partition_point(|x| *x < k);
        keys.get(i + 1) != Some(&k)
    };
    let mut s = 0.0;
    for &(a, b) in &directed {
        if once(a, b) {
            let (p, q) = (points[a as usize], points[b as usize]);
            s += p[0] * q[1] - q[0] * p[1];
        }
    }
    0.5 * s
}

fn build_report(
    scene: &Scene,
    gs: &GrainStructure,
    cm: &ConformingMesh,
    triangle_phase: &[u16],
    mesh: &FdemMesh,
) -> MeshReport {
    let min_angles = min_angles_deg(&cm.points, &cm.triangles);
    let stats = angle_stats(&min_angles);
    let (min_edge, min_alt) = quality::min_edge_and_altitude(&cm.points, &cm.triangles);

    let target = scene.mesh.min_angle_deg;
    let corners = gs.corner_angles_deg();
    let min_corner = corners.iter().map(|c| c.2).fold(f64::INFINITY, f64::min);
    let mut sharp_vertex = vec![false; gs.vertices.len()];
    let mut sharp = 0;
    for &(_, v, a) in &corners {
        if a < target {
            sharp += 1;
            sharp_vertex[v as usize] = true;
        }
    }
    // "Next to a sharp corner": the triangle's centroid lies within one element size h of it.
    let h = scene.mesh.element_size_mm;
    // Sharp corners bucketed on a grid of cell h: a centroid checks its 3 × 3 cells.
    let cell = |p: [f64; 2]| ((p[0] / h).floor() as i64, (p[1] / h).floor() as i64);
    let mut grid: HashMap<(i64, i64), Vec<[f64; 2]>> = HashMap::new();
    for v in (0..gs.vertices.len()).filter(|&v| sharp_vertex[v]) {
        grid.entry(cell(gs.vertices[v]))
            .or_default()
            .push(gs.vertices[v]);
    }
    let near_sharp = |c: [f64; 2]| {
        let (i, j) = cell(c);
        (-1..=1).any(|di| {
            (-1..=1).any(|dj| {
                grid.get(&(i + di, j + dj))
                    .is_some_and(|ps| ps.iter().any(|&p| grains::dist(p, c) <= h))
            })
        })
    };
    let mut min_away = f64::INFINITY;
    for (t, &a) in cm.triangles.iter().zip(&min_angles) {
        if a < min_away && !near_sharp(centroid(t.map(|v| cm.points[v as usize]))) {
            min_away = a;
        }
    }

    let grain_total = gs.total_area_mm2();
    let outline = outline_area(gs.cells.iter().map(|c| c.as_slice()), &gs.vertices);
    let tri_areas: Vec<f64> = cm
        .triangles
        .iter()
        .map(|t| tri_area(t.map(|v| cm.points[v as usize])))
        .collect();
    let mesh_total: f64 = tri_areas.iter().sum();
    // The mesh outline from its free-surface edges (counter-clockwise in their triangles).
    let mesh_outline = 0.5
        * mesh
            .boundary_edges
            .iter()
            .map(|&(t, k)| {
                let tr = cm.triangles[t as usize];
                let (p, q) = (
                    cm.points[tr[k as usize] as usize],
                    cm.points[tr[(k as usize + 1) % 3] as usize],
                );
                p[0] * q[1] - q[0] * p[1]
            })
            .sum::<f64>();

    let mut phase_area = vec![0.0; scene.phases.len()];
    for (t, &p) in triangle_phase.iter().enumerate() {
        phase_area[p as usize] += tri_areas[t];
    }
    let phase_fractions = scene
        .phases
        .iter()
        .zip(&phase_area)
        .map(|(p, a)| (p.name.clone(), a / mesh_total))
        .collect();
    let phase_targets = scene
        .phases
        .iter()
        .map(|p| (p.name.clone(), p.area_fraction))
        .collect();

    MeshReport {
        grains: gs.n_grains(),
        triangles: cm.triangles.len(),
        cohesive_elements: mesh.n_cohesive(),
        nodes: mesh.n_nodes(),
        vertices: cm.points.len(),
        min_angle_deg: stats.min_deg,
        p05_angle_deg: stats.p05_deg,
        under_20_percent: stats.under_20_percent,
        angles: stats,
        min_angle_away_from_sharp_corners_deg: min_away,
        min_corner_deg: min_corner,
        sharp_corners: sharp,
        min_edge_mm: min_edge,
        min_altitude_mm: min_alt,
        min_grain_edge_mm: gs.min_edge_mm(),
        grain_area_error: (grain_total - outline).abs() / outline,
        mesh_area_error: (mesh_total - mesh_outline).abs() / mesh_outline,
        rim_area_deficit: 1.0 - mesh_total / gs.domain.area_mm2(),
        phase_fractions,
        phase_targets,
        element_size_mm: scene.mesh.element_size_mm,
        refinement_complete: cm.refinement_complete,
        regularization: RegularizationReport::default(),
        wall_s: 0.0,
    }
}
