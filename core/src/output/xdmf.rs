//! `result.xdmf`: an XDMF 2 description of the snapshots in `result.h5`, so ParaView opens the
//! run as a time series (SPEC.md "HDF5").
//!
//! Two grids per snapshot, in a spatial collection inside a temporal one:
//! - `triangles`: topology `/mesh/triangles`, geometry `/mesh/nodes` (initial positions; apply
//!   ParaView's "Warp By Vector" with `displacement`), node attribute `displacement` (n×2), cell
//!   attribute `stress` (σxx σyy σxy, Pa);
//! - `cohesive`: the joints as quadrilaterals `/cohesive/xdmf_quad` (perimeter order A.P, A.Q,
//!   B.Q, B.P), cell attributes `damage` and `broken_mode`.

use std::fmt::Write;

use crate::labtest::RunResult;

/// The XDMF text for `result`, pointing at the HDF5 file `h5_name` (relative to the XDMF file).
pub fn result_xdmf(result: &RunResult, h5_name: &str) -> String {
    let mesh = &result.specimen.mesh;
    let (n, e, c) = (mesh.n_nodes(), mesh.n_triangles(), mesh.n_cohesive());
    let mut out = String::new();
    out.push_str("<?xml version=\"1.0\" ?>\n<Xdmf Version=\"2.0\">\n<Domain>\n");
    out.push_str("<Grid Name=\"run\" GridType=\"Collection\" CollectionType=\"Temporal\">\n");
    let item = |dims: &str, ty: &str, prec: u8, path: &str| {
        format!(
            "<DataItem Dimensions=\"{dims}\" NumberType=\"{ty}\" Precision=\"{prec}\" Format=\"HDF\">{h5_name}:{path}</DataItem>"
        )
    };
    for (k, s) in result.snapshots.iter().enumerate() {
        let snap = format!("/snapshots/{k:04}");
        let _ = writeln!(
            out,
            "<Grid Name=\"step{k:04}\" GridType=\"Collection\" CollectionType=\"Spatial\">\n<Time Value=\"{:e}\"/>",
            s.time_s
        );
        let _ = writeln!(
            out,
            "<Grid Name=\"triangles\" GridType=\"Uniform\">\n<Topology TopologyType=\"Triangle\" NumberOfElements=\"{e}\">{}</Topology>\n<Geometry GeometryType=\"XY\">{}</Geometry>",
            item(&format!("{e} 3"), "UInt", 4, "/mesh/triangles"),
            item(&format!("{n} 2"), "Float", 8, "/mesh/nodes"),
        );
        let _ = writeln!(
            out,
            "<Attribute Name=\"displacement\" AttributeType=\"Vector\" Center=\"Node\">{}</Attribute>",
            item(
                &format!("{n} 2"),
                "Float",
                8,
                &format!("{snap}/displacement")
            )
        );
        let _ = writeln!(
            out,
            "<Attribute Name=\"stress\" AttributeType=\"Vector\" Center=\"Cell\">{}</Attribute>\n</Grid>",
            item(&format!("{e} 3"), "Float", 8, &format!("{snap}/stress"))
        );
        if c > 0 {
            let _ = writeln!(
                out,
                "<Grid Name=\"cohesive\" GridType=\"Uniform\">\n<Topology TopologyType=\"Quadrilateral\" NumberOfElements=\"{c}\">{}</Topology>\n<Geometry GeometryType=\"XY\">{}</Geometry>",
                item(&format!("{c} 4"), "UInt", 4, "/cohesive/xdmf_quad"),
                item(&format!("{n} 2"), "Float", 8, "/mesh/nodes"),
            );
            let _ = writeln!(
                out,
                "<Attribute Name=\"damage\" AttributeType=\"Scalar\" Center=\"Cell\">{}</Attribute>",
                item(&format!("{c}"), "Float", 8, &format!("{snap}/damage"))
            );
            let _ = writeln!(
                out,
                "<Attribute Name=\"broken_mode\" AttributeType=\"Scalar\" Center=\"Cell\">{}</Attribute>\n</Grid>",
                item(&format!("{c}"), "UChar", 1, &format!("{snap}/broken_mode"))
            );
        }
        out.push_str("</Grid>\n");
    }
    out.push_str("</Grid>\n</Domain>\n</Xdmf>\n");
    out
}
