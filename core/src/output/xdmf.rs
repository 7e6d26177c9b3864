//! `result.xdmf`: an XDMF 3 description of the snapshots in `result.h5`, so ParaView (and
//! meshio's `TimeSeriesReader`) open the run as a time series (docs/design.md §6).
//!
//! The domain holds two temporal collections, `cohesive` then `triangles`. Each step of a
//! collection is a uniform grid with the collection's name, so the block names stay the same
//! over time (ParaView's ExtractBlock and MergeBlocks keep working when the time changes):
//! - `triangles`: topology `/mesh/triangles`, geometry `/mesh/nodes` (initial positions; apply
//!   ParaView's "Warp By Vector" with `displacement`), node attribute `displacement` (n×2, m),
//!   cell attributes `stress` (`Tensor`: the full symmetric 3×3 Cauchy stress, Pa, plane
//!   strain, from `/snapshots/NNNN/stress_tensor`), `grain` and `phase`;
//! - `cohesive`: the joints as quadrilaterals `/cohesive/xdmf_quad` (perimeter order A.P, A.Q,
//!   B.Q, B.P), cell attributes `boundary_kind` (0 intraphase, 1 homophase, 2 interphase),
//!   `damage` and `broken_mode` (0 intact, 1 I, 2 II, 3 mixed).
//!
//! The stress is a 9-component `Tensor`, not a `Tensor6`: ParaView 5.11's readers disagree on
//! the order of a `Tensor6` (its XDMF 2 reader expands xx xy xz yy yz zz, its XDMF 3 readers
//! label the six columns xx yy zz xy yz xz), while all three read the full tensor alike.
//!
//! XDMF has no unit field: each grid carries `<Information Name="units:ATTRIBUTE" Value=…/>`
//! elements, and every dataset of `result.h5` has a `units` attribute. meshio's
//! `TimeSeriesReader` reads the last temporal collection of a domain, hence `triangles` last.

use std::fmt::Write;

use crate::labtest::{RunResult, Snapshot};
use crate::scene::Scene;
use crate::topology::FdemMesh;

/// The order of the nine components of [`stress_tensor`]: the 3×3 tensor row by row.
pub const TENSOR_COMPONENTS: [&str; 9] = ["xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz"];

/// The plane-strain Cauchy stress of every triangle of `snapshot` as a full symmetric 3×3
/// tensor per triangle ([`TENSOR_COMPONENTS`], Pa), flattened.
///
/// The in-plane components are the snapshot's. σzz is the out-of-plane stress that plane
/// strain (F₃₃ = 1) leaves in the solver's St Venant–Kirchhoff law: S₃₃ = λ tr E, so
/// σzz = λ (E₁₁ + E₂₂) / J, with F of each triangle from its initial and displaced corners and λ
/// from its phase in `scene`. σyz = σxz = 0.
pub fn stress_tensor(mesh: &FdemMesh, snapshot: &Snapshot, scene: &Scene) -> Vec<f64> {
    let lambda: Vec<f64> = scene
        .phases
        .iter()
        .map(|p| {
            let (e, nu) = (p.youngs_modulus_gpa * 1e9, p.poisson_ratio);
            e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
        })
        .collect();
    let mut out = Vec::with_capacity(9 * snapshot.stress.len());
    for (t, &[sxx, syy, sxy]) in snapshot.stress.iter().enumerate() {
        let [a, b, c] = FdemMesh::tri_nodes(t);
        let (xa, ya) = (mesh.node_x[a], mesh.node_y[a]);
        // Edge matrices of the initial (D) and current (d) triangle: F = d D⁻¹.
        let dm = [
            mesh.node_x[b] - xa,
            mesh.node_x[c] - xa,
            mesh.node_y[b] - ya,
            mesh.node_y[c] - ya,
        ];
        let cur = |i: usize| {
            (
                mesh.node_x[i] + snapshot.ux[i],
                mesh.node_y[i] + snapshot.uy[i],
            )
        };
        let ((pa, qa), (pb, qb), (pc, qc)) = (cur(a), cur(b), cur(c));
        let ds = [pb - pa, pc - pa, qb - qa, qc - qa];
        let det = dm[0] * dm[3] - dm[1] * dm[2];
        let inv = [dm[3] / det, -dm[1] / det, -dm[2] / det, dm[0] / det];
        let f = [
            ds[0] * inv[0] + ds[1] * inv[2],
            ds[0] * inv[1] + ds[1] * inv[3],
            ds[2] * inv[0] + ds[3] * inv[2],
            ds[2] * inv[1] + ds[3] * inv[3],
        ];
        let j = f[0] * f[3] - f[1] * f[2];
        let tr_e = 0.5 * (f.iter().map(|v| v * v).sum::<f64>() - 2.0);
        let lam = lambda
            .get(mesh.tri_phase[t] as usize)
            .copied()
            .unwrap_or(0.0);
        let szz = lam * tr_e / j;
        out.extend_from_slice(&[sxx, sxy, 0.0, sxy, syy, 0.0, 0.0, 0.0, szz]);
    }
    out
}

/// The XDMF text for `result`, pointing at the HDF5 file `h5_name` (relative to the XDMF file).
pub fn result_xdmf(result: &RunResult, h5_name: &str) -> String {
    let mesh = &result.specimen.mesh;
    let (n, e, c) = (mesh.n_nodes(), mesh.n_triangles(), mesh.n_cohesive());
    let item = |dims: &str, ty: &str, prec: u8, path: &str| {
        format!(
            "<DataItem Dimensions=\"{dims}\" NumberType=\"{ty}\" Precision=\"{prec}\" Format=\"HDF\">{h5_name}:{path}</DataItem>"
        )
    };
    let attribute = |name: &str, ty: &str, center: &str, data: String| {
        format!(
            "<Attribute Name=\"{name}\" AttributeType=\"{ty}\" Center=\"{center}\">{data}</Attribute>\n"
        )
    };
    let units = |pairs: &[(&str, &str)]| -> String {
        pairs
            .iter()
            .map(|(a, u)| format!("<Information Name=\"units:{a}\" Value=\"{u}\"/>\n"))
            .collect()
    };
    let geometry = format!(
        "<Geometry GeometryType=\"XY\">{}</Geometry>\n",
        item(&format!("{n} 2"), "Float", 8, "/mesh/nodes")
    );

    let mut out = String::new();
    out.push_str("<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n<Domain>\n");
    if c > 0 {
        out.push_str(
            "<Grid Name=\"cohesive\" GridType=\"Collection\" CollectionType=\"Temporal\">\n",
        );
        for (k, s) in result.snapshots.iter().enumerate() {
            let snap = format!("/snapshots/{k:04}");
            let _ = write!(
                out,
                "<Grid Name=\"cohesive\" GridType=\"Uniform\">\n<Time Value=\"{:e}\"/>\n<Topology TopologyType=\"Quadrilateral\" NumberOfElements=\"{c}\">{}</Topology>\n{geometry}",
                s.time_s,
                item(&format!("{c} 4"), "UInt", 4, "/cohesive/xdmf_quad"),
            );
            out.push_str(&units(&[
                ("boundary_kind", "1"),
                ("damage", "1"),
                ("broken_mode", "1"),
            ]));
            out.push_str(&attribute(
                "boundary_kind",
                "Scalar",
                "Cell",
                item(&format!("{c}"), "UChar", 1, "/cohesive/kind"),
            ));
            out.push_str(&attribute(
                "damage",
                "Scalar",
                "Cell",
                item(&format!("{c}"), "Float", 8, &format!("{snap}/damage")),
            ));
            out.push_str(&attribute(
                "broken_mode",
                "Scalar",
                "Cell",
                item(&format!("{c}"), "UChar", 1, &format!("{snap}/broken_mode")),
            ));
            out.push_str("</Grid>\n");
        }
        out.push_str("</Grid>\n");
    }
    out.push_str("<Grid Name=\"triangles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n");
    for (k, s) in result.snapshots.iter().enumerate() {
        let snap = format!("/snapshots/{k:04}");
        let _ = write!(
            out,
            "<Grid Name=\"triangles\" GridType=\"Uniform\">\n<Time Value=\"{:e}\"/>\n<Topology TopologyType=\"Triangle\" NumberOfElements=\"{e}\">{}</Topology>\n{geometry}",
            s.time_s,
            item(&format!("{e} 3"), "UInt", 4, "/mesh/triangles"),
        );
        out.push_str(&units(&[
            ("displacement", "m"),
            ("stress", "Pa"),
            ("grain", "1"),
            ("phase", "1"),
        ]));
        out.push_str(&attribute(
            "displacement",
            "Vector",
            "Node",
            item(
                &format!("{n} 2"),
                "Float",
                8,
                &format!("{snap}/displacement"),
            ),
        ));
        out.push_str(&attribute(
            "stress",
            "Tensor",
            "Cell",
            item(
                &format!("{e} 9"),
                "Float",
                8,
                &format!("{snap}/stress_tensor"),
            ),
        ));
        out.push_str(&attribute(
            "grain",
            "Scalar",
            "Cell",
            item(&format!("{e}"), "UInt", 4, "/mesh/triangle_grain"),
        ));
        out.push_str(&attribute(
            "phase",
            "Scalar",
            "Cell",
            item(&format!("{e}"), "UInt", 2, "/mesh/triangle_phase"),
        ));
        out.push_str("</Grid>\n");
    }
    out.push_str("</Grid>\n</Domain>\n</Xdmf>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One right triangle of phase 0 with corners (0,0), (1,0), (0,1) m.
    fn one_triangle() -> FdemMesh {
        FdemMesh {
            node_x: vec![0.0, 1.0, 0.0],
            node_y: vec![0.0, 0.0, 1.0],
            tri_grain: vec![0],
            tri_phase: vec![0],
            ..FdemMesh::default()
        }
    }

    fn scene() -> Scene {
        let text = include_str!("../../../scenes/tiny-ucs.json");
        Scene::from_json_str(text).expect("tiny-ucs.json is a valid scene")
    }

    fn snapshot(mesh: &FdemMesh, map: impl Fn(f64, f64) -> (f64, f64)) -> Snapshot {
        let (ux, uy) = mesh
            .node_x
            .iter()
            .zip(&mesh.node_y)
            .map(|(&x, &y)| {
                let (p, q) = map(x, y);
                (p - x, q - y)
            })
            .unzip();
        Snapshot {
            time_s: 0.0,
            ux,
            uy,
            stress: vec![[1.0, 2.0, 3.0]],
            damage: vec![],
            broken_mode: vec![],
        }
    }

    #[test]
    fn in_plane_components_are_the_snapshots_and_a_rigid_rotation_has_no_out_of_plane_stress() {
        let mesh = one_triangle();
        let (s, c) = 0.7f64.sin_cos();
        let t = stress_tensor(
            &mesh,
            &snapshot(&mesh, |x, y| (c * x - s * y + 3.0, s * x + c * y)),
            &scene(),
        );
        assert_eq!(t.len(), 9);
        assert_eq!(&t[..8], &[1.0, 3.0, 0.0, 3.0, 2.0, 0.0, 0.0, 0.0]);
        assert!(t[8].abs() < 1e-3, "σzz of a rotation: {}", t[8]);
    }

    #[test]
    fn a_biaxial_stretch_gives_lambda_tr_e_over_j() {
        let mesh = one_triangle();
        let scene = scene();
        let (a, b) = (1.002, 0.995);
        let t = stress_tensor(&mesh, &snapshot(&mesh, |x, y| (a * x, b * y)), &scene);
        let p = &scene.phases[0];
        let (e, nu) = (p.youngs_modulus_gpa * 1e9, p.poisson_ratio);
        let lambda = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
        let want = lambda * 0.5 * (a * a - 1.0 + b * b - 1.0) / (a * b);
        assert!(
            (t[8] - want).abs() < 1e-9 * want.abs(),
            "{} vs {want}",
            t[8]
        );
    }
}
