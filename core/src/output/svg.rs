//! Specimen pictures (`specimen.svg`): grains coloured by mineral, boundaries and cracks.
//!
//! [`SvgScene`] is a small builder: start from a meshed specimen and the scene's phase names,
//! optionally deform it with nodal displacements and overlay cracks (colour = boundary kind,
//! dash = failure mode), then [`SvgScene::render`] gives the SVG text. The output is a pure
//! function of its inputs (fixed number formatting), so the same realization gives the same bytes.
//!
//! Colours follow granite in thin section under plane light: quartz near-white, K-feldspar
//! pink, plagioclase cream, biotite dark brown.

use std::fmt::Write;

use crate::mesh::MeshedSpecimen;
use crate::scene::GrainModel;
use crate::solver::{BrokenJoint, FailureMode};
use crate::topology::BoundaryKind;

/// How a cohesive element broke (docs/physics.md §4.6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum CrackMode {
    /// Opening (tensile).
    ModeI,
    /// Sliding (shear).
    ModeII,
    /// Both past their peaks.
    Mixed,
}

impl CrackMode {
    fn dash(self) -> &'static str {
        match self {
            CrackMode::ModeI => "",
            CrackMode::ModeII => " stroke-dasharray=\"4 2\"",
            CrackMode::Mixed => " stroke-dasharray=\"1 1.5\"",
        }
    }

    fn label(self) -> &'static str {
        match self {
            CrackMode::ModeI => "mode I",
            CrackMode::ModeII => "mode II",
            CrackMode::Mixed => "mixed",
        }
    }
}

/// One broken cohesive element to draw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SvgCrack {
    /// Index of the cohesive element in the FDEM mesh.
    pub cohesive: u32,
    /// How it broke.
    pub mode: CrackMode,
}

/// The crack overlay of a run's broken joints, for [`SvgScene::with_cracks`].
pub fn svg_cracks(broken: &[BrokenJoint]) -> Vec<SvgCrack> {
    broken
        .iter()
        .map(|b| SvgCrack {
            cohesive: b.cohesive,
            mode: match b.mode {
                FailureMode::ModeI => CrackMode::ModeI,
                FailureMode::ModeII => CrackMode::ModeII,
                FailureMode::Mixed => CrackMode::Mixed,
            },
        })
        .collect()
}

/// Fill colour of a mineral, by name (case-insensitive); unknown names take a palette colour.
pub fn mineral_colour(name: &str, index: usize) -> &'static str {
    let n = name.to_ascii_lowercase();
    if n.contains("quartz") {
        "#eeeeea"
    } else if n.contains("k-feldspar")
        || n.contains("orthoclase")
        || n.contains("microcline")
        || n.contains("alkali")
    {
        "#e9a99a"
    } else if n.contains("plagioclase") || n.contains("albite") || n.contains("feldspar") {
        "#efe2bf"
    } else if n.contains("biotite") {
        "#3b2616"
    } else if n.contains("muscovite") {
        "#c9c7b8"
    } else if n.contains("hornblende") || n.contains("amphibole") {
        "#2f3a25"
    } else {
        const PALETTE: [&str; 6] = [
            "#8fa9c9", "#b5c98f", "#c98fb5", "#8fc9bd", "#c9b08f", "#9f8fc9",
        ];
        PALETTE[index % PALETTE.len()]
    }
}

/// Stroke colour of a crack on a boundary of this kind.
pub fn crack_colour(kind: BoundaryKind) -> &'static str {
    match kind {
        BoundaryKind::Intraphase => "#d62728",
        BoundaryKind::Homophase => "#1f77b4",
        BoundaryKind::Interphase => "#2ca02c",
    }
}

/// A specimen picture being assembled.
#[derive(Debug, Clone)]
pub struct SvgScene<'a> {
    specimen: &'a MeshedSpecimen,
    phase_names: Vec<String>,
    displacement: Option<(&'a [f64], &'a [f64], f64)>,
    cracks: Vec<SvgCrack>,
    width_px: f64,
    title: Option<String>,
    element_edges: bool,
}

impl<'a> SvgScene<'a> {
    /// The undeformed specimen, its grains filled by mineral (names in scene `phases` order).
    pub fn new(specimen: &'a MeshedSpecimen, phase_names: &[String]) -> Self {
        SvgScene {
            specimen,
            phase_names: phase_names.to_vec(),
            displacement: None,
            cracks: Vec::new(),
            width_px: 480.0,
            title: None,
            element_edges: false,
        }
    }

    /// Draw on deformed positions: node displacements `ux`, `uy` (m, one per FDEM node),
    /// magnified by `scale` (1 = true size).
    pub fn with_displacement(mut self, ux: &'a [f64], uy: &'a [f64], scale: f64) -> Self {
        assert_eq!(
            ux.len(),
            self.specimen.mesh.n_nodes(),
            "one displacement per node"
        );
        assert_eq!(
            uy.len(),
            self.specimen.mesh.n_nodes(),
            "one displacement per node"
        );
        self.displacement = Some((ux, uy, scale));
        self
    }

    /// Overlay broken cohesive elements, coloured by boundary kind and dashed by mode.
    pub fn with_cracks(mut self, cracks: &[SvgCrack]) -> Self {
        self.cracks.extend_from_slice(cracks);
        self
    }

    /// Width of the specimen drawing in pixels (default 480; the legend is added to the right).
    pub fn with_width_px(mut self, width_px: f64) -> Self {
        self.width_px = width_px;
        self
    }

    /// Also draw every element edge (a hairline), to inspect the mesh.
    pub fn with_element_edges(mut self, on: bool) -> Self {
        self.element_edges = on;
        self
    }

    /// A title line above the drawing.
    pub fn with_title(mut self, title: impl Into<String>) -> Self {
        self.title = Some(title.into());
        self
    }

    /// The SVG document.
    pub fn render(&self) -> String {
        let mesh = &self.specimen.mesh;
        let gs = &self.specimen.grains.structure;
        // Bounds of the undeformed mesh, m.
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for i in 0..mesh.n_nodes() {
            x0 = x0.min(mesh.node_x[i]);
            x1 = x1.max(mesh.node_x[i]);
            y0 = y0.min(mesh.node_y[i]);
            y1 = y1.max(mesh.node_y[i]);
        }
        let pad = 0.03 * (x1 - x0).max(y1 - y0);
        let (x0, y0, x1, y1) = (x0 - pad, y0 - pad, x1 + pad, y1 + pad);
        let s = self.width_px / (x1 - x0);
        let top = if self.title.is_some() { 24.0 } else { 0.0 };
        let draw_h = (y1 - y0) * s;
        let legend_w = 170.0;
        let n_legend = self.phase_names.len() + if self.cracks.is_empty() { 0 } else { 8 };
        let total_h = (draw_h + top).max(top + 30.0 + 20.0 * n_legend as f64);
        let total_w = self.width_px + legend_w;
        let px = |x: f64, y: f64| -> (f64, f64) { ((x - x0) * s, top + (y1 - y) * s) };
        let node = |i: usize| -> (f64, f64) {
            match self.displacement {
                Some((ux, uy, k)) => px(mesh.node_x[i] + k * ux[i], mesh.node_y[i] + k * uy[i]),
                None => px(mesh.node_x[i], mesh.node_y[i]),
            }
        };

        let mut out = String::new();
        let _ = writeln!(
            out,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{:.0}\" height=\"{:.0}\" viewBox=\"0 0 {:.0} {:.0}\">",
            total_w, total_h, total_w, total_h
        );
        out.push_str("<rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>\n");
        if let Some(t) = &self.title {
            let _ = writeln!(
                out,
                "<text x=\"8\" y=\"17\" font-family=\"sans-serif\" font-size=\"14\">{}</text>",
                escape(t)
            );
        }
        let colours: Vec<&str> = self
            .phase_names
            .iter()
            .enumerate()
            .map(|(i, n)| mineral_colour(n, i))
            .collect();
        let colour = |p: usize| colours.get(p).copied().unwrap_or("#999999");

        let polygons =
            self.displacement.is_none() && self.specimen.grains.model == GrainModel::Voronoi;
        if polygons {
            // Undeformed grains: one polygon each, grouped by mineral.
            for p in 0..self.phase_names.len() {
                let mut d = String::new();
                for (g, cell) in gs.cells.iter().enumerate() {
                    if self.specimen.grains.phase[g] as usize != p {
                        continue;
                    }
                    for (k, &v) in cell.iter().enumerate() {
                        let q = gs.vertices[v as usize];
                        let (x, y) = px(q[0] * 1e-3, q[1] * 1e-3);
                        let _ = write!(d, "{}{:.2} {:.2}", if k == 0 { "M" } else { "L" }, x, y);
                    }
                    d.push('Z');
                }
                if !d.is_empty() {
                    let _ = writeln!(out, "<path fill=\"{}\" d=\"{}\"/>", colour(p), d);
                }
            }
        } else {
            // Triangles, grouped by mineral; a hairline of the fill colour hides the seams.
            for p in 0..self.phase_names.len() {
                let mut d = String::new();
                for t in 0..mesh.n_triangles() {
                    if mesh.tri_phase[t] as usize != p {
                        continue;
                    }
                    for (k, i) in [3 * t, 3 * t + 1, 3 * t + 2].into_iter().enumerate() {
                        let (x, y) = node(i);
                        let _ = write!(d, "{}{:.2} {:.2}", if k == 0 { "M" } else { "L" }, x, y);
                    }
                    d.push('Z');
                }
                if !d.is_empty() {
                    let c = colour(p);
                    let _ = writeln!(
                        out,
                        "<path fill=\"{c}\" stroke=\"{c}\" stroke-width=\"0.3\" stroke-linejoin=\"round\" d=\"{d}\"/>"
                    );
                }
            }
        }

        if self.element_edges {
            let mut d = String::new();
            for c in 0..mesh.n_cohesive() {
                let [p, q, _, _] = mesh.coh_nodes[c].map(|i| i as usize);
                let (a, b) = (node(p), node(q));
                let _ = write!(d, "M{:.2} {:.2}L{:.2} {:.2}", a.0, a.1, b.0, b.1);
            }
            let _ = writeln!(
                out,
                "<path fill=\"none\" stroke=\"#8a8580\" stroke-width=\"0.25\" d=\"{d}\"/>"
            );
        }
        // Grain boundaries: every cohesive element between two grains.
        let mut d = String::new();
        for c in 0..mesh.n_cohesive() {
            let [ga, gb] = mesh.coh_grains[c];
            if ga == gb {
                continue;
            }
            let [p, q, _, _] = mesh.coh_nodes[c].map(|i| i as usize);
            let (a, b) = (node(p), node(q));
            let _ = write!(d, "M{:.2} {:.2}L{:.2} {:.2}", a.0, a.1, b.0, b.1);
        }
        if !d.is_empty() {
            let _ = writeln!(
                out,
                "<path fill=\"none\" stroke=\"#5a5550\" stroke-width=\"0.6\" stroke-linecap=\"round\" d=\"{d}\"/>"
            );
        }
        // Specimen outline: the free surface.
        let mut d = String::new();
        for &(t, k) in &mesh.boundary_edges {
            let (t, k) = (t as usize, k as usize);
            let (a, b) = (node(3 * t + k), node(3 * t + (k + 1) % 3));
            let _ = write!(d, "M{:.2} {:.2}L{:.2} {:.2}", a.0, a.1, b.0, b.1);
        }
        let _ = writeln!(
            out,
            "<path fill=\"none\" stroke=\"#111111\" stroke-width=\"1\" stroke-linecap=\"round\" d=\"{d}\"/>"
        );

        // Cracks, one path per (kind, mode), drawn on side A of each element.
        let mut cracks = self.cracks.clone();
        cracks.sort_by_key(|c| (mesh.coh_kind[c.cohesive as usize], c.mode, c.cohesive));
        let mut i = 0;
        while i < cracks.len() {
            let kind = mesh.coh_kind[cracks[i].cohesive as usize];
            let mode = cracks[i].mode;
            let mut d = String::new();
            while i < cracks.len()
                && mesh.coh_kind[cracks[i].cohesive as usize] == kind
                && cracks[i].mode == mode
            {
                let [p, q, _, _] = mesh.coh_nodes[cracks[i].cohesive as usize].map(|n| n as usize);
                let (a, b) = (node(p), node(q));
                let _ = write!(d, "M{:.2} {:.2}L{:.2} {:.2}", a.0, a.1, b.0, b.1);
                i += 1;
            }
            let _ = writeln!(
                out,
                "<path fill=\"none\" stroke=\"{}\" stroke-width=\"1.6\" stroke-linecap=\"round\"{} d=\"{d}\"/>",
                crack_colour(kind),
                mode.dash()
            );
        }

        // Legend.
        let lx = self.width_px + 12.0;
        let mut ly = top + 16.0;
        let _ = writeln!(
            out,
            "<g font-family=\"sans-serif\" font-size=\"12\" fill=\"#111111\">"
        );
        let fractions = &self.specimen.report.phase_fractions;
        for (p, name) in self.phase_names.iter().enumerate() {
            let _ = writeln!(
                out,
                "<rect x=\"{lx:.0}\" y=\"{:.0}\" width=\"14\" height=\"14\" fill=\"{}\" stroke=\"#5a5550\" stroke-width=\"0.6\"/>",
                ly - 11.0,
                colour(p)
            );
            let pct = fractions.get(name).map(|f| format!(" {:.1} %", 100.0 * f));
            let _ = writeln!(
                out,
                "<text x=\"{:.0}\" y=\"{ly:.0}\">{}{}</text>",
                lx + 20.0,
                escape(name),
                pct.unwrap_or_default()
            );
            ly += 20.0;
        }
        if !self.cracks.is_empty() {
            ly += 8.0;
            for kind in BoundaryKind::ALL {
                let _ = writeln!(
                    out,
                    "<line x1=\"{lx:.0}\" y1=\"{:.0}\" x2=\"{:.0}\" y2=\"{:.0}\" stroke=\"{}\" stroke-width=\"2\"/><text x=\"{:.0}\" y=\"{ly:.0}\">{}</text>",
                    ly - 4.0,
                    lx + 14.0,
                    ly - 4.0,
                    crack_colour(kind),
                    lx + 20.0,
                    kind.as_str()
                );
                ly += 20.0;
            }
            for mode in [CrackMode::ModeI, CrackMode::ModeII, CrackMode::Mixed] {
                let _ = writeln!(
                    out,
                    "<line x1=\"{lx:.0}\" y1=\"{:.0}\" x2=\"{:.0}\" y2=\"{:.0}\" stroke=\"#111111\" stroke-width=\"1.6\"{}/><text x=\"{:.0}\" y=\"{ly:.0}\">{}</text>",
                    ly - 4.0,
                    lx + 14.0,
                    ly - 4.0,
                    mode.dash(),
                    lx + 20.0,
                    mode.label()
                );
                ly += 20.0;
            }
        }
        out.push_str("</g>\n</svg>\n");
        out
    }
}

pub(crate) fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}
