//! Result files of one realization (docs/design.md): `summary.json`, `curve.csv`, `specimen.svg`,
//! `cracks.svg` (stress and crack kinds over the loading, [`cracks`]), and with the `hdf5`
//! feature `result.h5` + `result.xdmf` (ParaView).
//!
//! [`write_results`] writes them all into a directory; each writer is also usable alone. Text
//! outputs are pure functions of the result, so the same realization gives the same bytes
//! (except the wall-clock fields of the summary).

pub mod cracks;
#[cfg(feature = "hdf5")]
pub mod hdf5;
pub mod svg;
pub mod xdmf;

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use crate::labtest::{RunResult, measure_spec};
use crate::scene::Scene;
use crate::summary::Summary;
use svg::{SvgScene, svg_cracks};

/// `summary.json` text (pretty-printed, newline-terminated).
pub fn summary_json(summary: &Summary) -> String {
    serde_json::to_string_pretty(summary).expect("a summary always serialises") + "\n"
}

/// `specimen.svg`: grains by mineral on the final deformed positions (true scale), cracks
/// coloured by boundary kind and dashed by failure mode.
pub fn specimen_svg(result: &RunResult, scene: &Scene) -> String {
    let names: Vec<String> = scene.phases.iter().map(|p| p.name.clone()).collect();
    let s = &result.summary;
    let title = format!(
        "{} seed {} realization {}: peak {:.1} MPa, {} cracks, {}",
        s.test, s.seed, s.realization, s.peak_stress_mpa, s.cracks.total, s.stopped_because
    );
    SvgScene::new(&result.specimen, &names)
        .with_displacement(&result.final_ux, &result.final_uy, 1.0)
        .with_cracks(&svg_cracks(&result.broken))
        .with_title(title)
        .render()
}

/// `cracks.svg`: axial stress and the fractions of broken joints by kind against axial strain
/// (see [`cracks`]), with the summary's crack initiation and damage stresses marked. Those are
/// measured on the deviator in `biaxial`, so the confinement is added back to place them on the
/// curve's σ₁.
pub fn crack_kinds_svg(result: &RunResult, scene: &Scene) -> String {
    let s = &result.summary;
    let offset = measure_spec(scene).stress_offset_mpa;
    let title = format!(
        "{} seed {} realization {}: stress and crack kinds over the loading",
        s.test, s.seed, s.realization
    );
    let markers = cracks::StressMarkers {
        crack_initiation_mpa: s.crack_initiation_mpa.map(|v| v + offset),
        crack_damage_mpa: s.crack_damage_mpa.map(|v| v + offset),
    };
    cracks::cracks_svg(&result.curve, &title, markers)
}

/// Write `summary.json`, `curve.csv`, `specimen.svg`, `cracks.svg` and, when the scene asks for
/// HDF5 output (and the feature is on), `result.h5` + `result.xdmf` into `dir` (created).
/// Returns the paths, in that order.
pub fn write_results(dir: &Path, result: &RunResult, scene: &Scene) -> io::Result<Vec<PathBuf>> {
    fs::create_dir_all(dir)?;
    let mut written = Vec::new();
    let mut put = |name: &str, text: String| -> io::Result<()> {
        let p = dir.join(name);
        fs::write(&p, text)?;
        written.push(p);
        Ok(())
    };
    put("summary.json", summary_json(&result.summary))?;
    put("curve.csv", result.curve.to_csv())?;
    put("specimen.svg", specimen_svg(result, scene))?;
    put("cracks.svg", crack_kinds_svg(result, scene))?;
    if scene.output.hdf5 {
        write_hdf5_pair(dir, result, scene, &mut written)?;
    }
    Ok(written)
}

#[cfg(feature = "hdf5")]
fn write_hdf5_pair(
    dir: &Path,
    result: &RunResult,
    scene: &Scene,
    written: &mut Vec<PathBuf>,
) -> io::Result<()> {
    let h5 = dir.join("result.h5");
    hdf5::write_result_h5(&h5, result, scene).map_err(io::Error::other)?;
    written.push(h5);
    let x = dir.join("result.xdmf");
    fs::write(&x, xdmf::result_xdmf(result, "result.h5"))?;
    written.push(x);
    Ok(())
}

#[cfg(not(feature = "hdf5"))]
fn write_hdf5_pair(
    _dir: &Path,
    _result: &RunResult,
    _scene: &Scene,
    _written: &mut Vec<PathBuf>,
) -> io::Result<()> {
    Err(io::Error::other(
        "output.hdf5 is on but this build of grainfrac-core has no HDF5 support (feature `hdf5`)",
    ))
}
