#![cfg(feature = "hdf5")]
//! `result.xdmf` + `result.h5` of a real run read by readers outside this project: Python's
//! h5py and meshio (`tests/python/check_result_files.py`): the layout of docs/design.md §6, a `units` attribute
//! on every dataset, the stress as a plane-strain 3×3 `Tensor`, grain, phase and boundary kind as
//! cell data, and block names that stay the same at every time step.
//!
//! Skipped (with a message naming what to install) when no Python 3 with meshio and h5py is
//! found, unless `GRAINFRAC_REQUIRE_ALL=1`. `GRAINFRAC_PYTHON` picks the interpreter.

mod support;

use std::path::Path;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_grainfrac-worker");
const TINY: &str = include_str!("../../scenes/tiny-ucs.json");

#[test]
fn meshio_and_h5py_read_the_xdmf_and_hdf5_of_a_tiny_run() {
    let test = "meshio_and_h5py_read_the_xdmf_and_hdf5_of_a_tiny_run";
    let Some(python) = support::needs(test, support::python_with(&["meshio", "h5py", "numpy"]))
    else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let mut scene: serde_json::Value = serde_json::from_str(TINY).unwrap();
    scene["output"] = serde_json::json!({"hdf5": true, "snapshots": 4});
    let path = dir.path().join("tiny.json");
    std::fs::write(&path, scene.to_string()).unwrap();
    let out = dir.path().join("out");
    let o = Command::new(BIN)
        .arg("run")
        .arg(&path)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    let script =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/python/check_result_files.py");
    let o = Command::new(&python)
        .arg(&script)
        .arg(&out)
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    eprintln!(
        "{} {}:\n{stdout}{stderr}",
        python.display(),
        script.display()
    );
    assert!(
        o.status.success(),
        "the Python readers disagree:\n{stdout}{stderr}"
    );
    assert!(stdout.contains("all checks passed"), "{stdout}");
}
