//! `result.h5` in the layout of docs/design.md §6, `grainfrac_layout = 1` (docs/design.md §6):
//!
//! ```text
//! /                      attributes grainfrac_layout (u32 = 1), scene (JSON), core_version,
//!                        summary (JSON)
//! /mesh/nodes            n×2 f64, m, initial positions
//! /mesh/triangles        e×3 u32 node indices
//! /mesh/triangle_grain   e u32
//! /mesh/triangle_phase   e u16
//! /cohesive/nodes        c×4 u32 [A.P, A.Q, B.P, B.Q]
//! /cohesive/kind         c u8 (0 intraphase, 1 homophase, 2 interphase)
//! /cohesive/xdmf_quad    c×4 u32 [A.P, A.Q, B.Q, B.P] (perimeter order, for XDMF)
//! /curve/<column>        one f64 dataset per curve.csv column
//! /snapshots/NNNN/       attribute time_s; displacement n×2 f64 (m), stress e×3 f64
//!                        (σxx σyy σxy, Pa), stress_tensor e×9 f64 (the symmetric 3×3 Cauchy
//!                        stress row by row, Pa, plane strain: see [`super::xdmf::stress_tensor`]),
//!                        damage c f64,
//!                        broken_mode c u8 (0 intact, 1 I, 2 II, 3 mixed)
//! /cracks/               cohesive u32, kind u8, mode u8 (by dissipated energy, 1 I, 2 II,
//!                        3 mixed), ygeo_mode u8 (Y-Geo's label), mixity f64 (β), dissipated_i_j
//!                        and dissipated_ii_j f64 (J per metre of thickness), crack u32 (index of
//!                        its connected crack at the stop), crack_type u8 (its Kranz type: 0
//!                        grain-boundary, 1 intragranular, 2 intergranular, 3 transgranular),
//!                        time_s f64, x f64, y f64 (initial midpoint of the joint, m), in the order
//!                        they broke
//! ```
//!
//! Every dataset has a string attribute `units` (`m`, `Pa`, `MPa`, `s`, `N`, `J`, or `1` for
//! dimensionless numbers, indices and codes); the stress datasets also have `components` (their
//! column order, e.g. `xx xy xz yx yy yz zx zy zz`). `stress_tensor` and the `units` attributes were added
//! to layout 1 without renumbering it: nothing a layout-1 reader finds has moved or changed.

use std::path::Path;

use h5::types::VarLenUnicode;
use hdf5_metno as h5;
use ndarray::ArrayView2;

use super::xdmf::{TENSOR_COMPONENTS, stress_tensor};
use crate::labtest::crack_types::CrackGeometry;
use crate::labtest::{CURVE_COLUMNS, RunResult};
use crate::scene::Scene;
use crate::summary::CORE_VERSION;

/// The layout version written as the root attribute `grainfrac_layout`.
pub const LAYOUT_VERSION: u32 = 1;

fn put_1d<T: h5::H5Type>(
    g: &h5::Group,
    name: &str,
    units: &str,
    data: &[T],
) -> h5::Result<h5::Dataset> {
    let d = g.new_dataset_builder().with_data(data).create(name)?;
    put_str_attr(&d, "units", units)?;
    Ok(d)
}

fn put_2d<T: h5::H5Type + Copy>(
    g: &h5::Group,
    name: &str,
    units: &str,
    cols: usize,
    flat: &[T],
) -> h5::Result<h5::Dataset> {
    let view = ArrayView2::from_shape((flat.len() / cols, cols), flat)
        .map_err(|e| h5::Error::from(e.to_string().as_str()))?;
    let d = g.new_dataset_builder().with_data(view).create(name)?;
    put_str_attr(&d, "units", units)?;
    Ok(d)
}

/// The unit of a curve.csv column, from its name's suffix.
fn curve_units(column: &str) -> &'static str {
    match column.rsplit('_').next() {
        Some("s") => "s",
        Some("mpa") => "MPa",
        Some("n") => "N",
        Some("j") => "J",
        _ => "1",
    }
}

fn put_str_attr(loc: &h5::Location, name: &str, value: &str) -> h5::Result<()> {
    let v: VarLenUnicode = value
        .parse()
        .map_err(|_| h5::Error::from("string attribute with a NUL byte"))?;
    loc.new_attr::<VarLenUnicode>()
        .create(name)?
        .write_scalar(&v)?;
    Ok(())
}

/// Write `result.h5` for `result` at `path` (overwriting).
pub fn write_result_h5(path: &Path, result: &RunResult, scene: &Scene) -> h5::Result<()> {
    let file = h5::File::create(path)?;
    file.new_attr::<u32>()
        .create("grainfrac_layout")?
        .write_scalar(&LAYOUT_VERSION)?;
    put_str_attr(&file, "scene", &scene.to_value().to_string())?;
    put_str_attr(&file, "core_version", CORE_VERSION)?;
    put_str_attr(
        &file,
        "summary",
        &serde_json::to_string(&result.summary).expect("a summary serialises"),
    )?;

    let mesh = &result.specimen.mesh;
    let g = file.create_group("mesh")?;
    let nodes: Vec<f64> = mesh
        .node_x
        .iter()
        .zip(&mesh.node_y)
        .flat_map(|(x, y)| [*x, *y])
        .collect();
    put_2d(&g, "nodes", "m", 2, &nodes)?;
    let tris: Vec<u32> = (0..3 * mesh.n_triangles() as u32).collect();
    put_2d(&g, "triangles", "1", 3, &tris)?;
    put_1d(&g, "triangle_grain", "1", &mesh.tri_grain)?;
    put_1d(&g, "triangle_phase", "1", &mesh.tri_phase)?;

    let g = file.create_group("cohesive")?;
    let cn: Vec<u32> = mesh.coh_nodes.iter().flatten().copied().collect();
    put_2d(&g, "nodes", "1", 4, &cn)?;
    let quad: Vec<u32> = mesh
        .coh_nodes
        .iter()
        .flat_map(|&[ap, aq, bp, bq]| [ap, aq, bq, bp])
        .collect();
    put_2d(&g, "xdmf_quad", "1", 4, &quad)?;
    let kind: Vec<u8> = mesh.coh_kind.iter().map(|k| *k as u8).collect();
    put_1d(&g, "kind", "1", &kind)?;

    let g = file.create_group("curve")?;
    for (k, name) in CURVE_COLUMNS.iter().enumerate() {
        let col: Vec<f64> = result.curve.points.iter().map(|p| p.values()[k]).collect();
        put_1d(&g, name, curve_units(name), &col)?;
    }

    let snaps = file.create_group("snapshots")?;
    for (k, s) in result.snapshots.iter().enumerate() {
        let g = snaps.create_group(&format!("{k:04}"))?;
        g.new_attr::<f64>()
            .create("time_s")?
            .write_scalar(&s.time_s)?;
        let d: Vec<f64> = s.ux.iter().zip(&s.uy).flat_map(|(x, y)| [*x, *y]).collect();
        put_2d(&g, "displacement", "m", 2, &d)?;
        let st: Vec<f64> = s.stress.iter().flatten().copied().collect();
        let d = put_2d(&g, "stress", "Pa", 3, &st)?;
        put_str_attr(&d, "components", "xx yy xy")?;
        let t = stress_tensor(mesh, s, scene);
        let d = put_2d(&g, "stress_tensor", "Pa", 9, &t)?;
        put_str_attr(&d, "components", &TENSOR_COMPONENTS.join(" "))?;
        put_1d(&g, "damage", "1", &s.damage)?;
        put_1d(&g, "broken_mode", "1", &s.broken_mode)?;
    }

    let g = file.create_group("cracks")?;
    let b = &result.broken;
    put_1d(
        &g,
        "cohesive",
        "1",
        &b.iter().map(|j| j.cohesive).collect::<Vec<u32>>(),
    )?;
    put_1d(
        &g,
        "kind",
        "1",
        &b.iter().map(|j| j.kind as u8).collect::<Vec<u8>>(),
    )?;
    put_1d(
        &g,
        "mode",
        "1",
        &b.iter().map(|j| j.mode as u8).collect::<Vec<u8>>(),
    )?;
    put_1d(
        &g,
        "ygeo_mode",
        "1",
        &b.iter().map(|j| j.ygeo_mode as u8).collect::<Vec<u8>>(),
    )?;
    put_1d(
        &g,
        "mixity",
        "1",
        &b.iter().map(|j| j.mixity).collect::<Vec<f64>>(),
    )?;
    for (k, name) in ["dissipated_i_j", "dissipated_ii_j"]
        .into_iter()
        .enumerate()
    {
        put_1d(
            &g,
            name,
            "J",
            &b.iter().map(|j| j.dissipated_j[k]).collect::<Vec<f64>>(),
        )?;
    }
    let cracks = CrackGeometry::of(mesh).cracks(b.iter().map(|j| j.cohesive));
    let mut crack_of = std::collections::HashMap::new();
    for (i, c) in cracks.iter().enumerate() {
        for &j in &c.joints {
            crack_of.insert(j, (i as u32, c.kind as u8));
        }
    }
    let of = |j: &crate::solver::BrokenJoint| crack_of[&j.cohesive];
    put_1d(
        &g,
        "crack",
        "1",
        &b.iter().map(|j| of(j).0).collect::<Vec<u32>>(),
    )?;
    put_1d(
        &g,
        "crack_type",
        "1",
        &b.iter().map(|j| of(j).1).collect::<Vec<u8>>(),
    )?;
    put_1d(
        &g,
        "time_s",
        "s",
        &b.iter().map(|j| j.time_s).collect::<Vec<f64>>(),
    )?;
    let mid = |j: &crate::solver::BrokenJoint, v: &[f64]| {
        let [p, q, _, _] = mesh.coh_nodes[j.cohesive as usize];
        0.5 * (v[p as usize] + v[q as usize])
    };
    put_1d(
        &g,
        "x",
        "m",
        &b.iter().map(|j| mid(j, &mesh.node_x)).collect::<Vec<f64>>(),
    )?;
    put_1d(
        &g,
        "y",
        "m",
        &b.iter().map(|j| mid(j, &mesh.node_y)).collect::<Vec<f64>>(),
    )?;
    file.close()?;
    Ok(())
}
