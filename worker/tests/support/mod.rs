//! Shared by the worker's integration tests: what to do when a test needs a program that is not
//! installed.
//!
//! A test that needs an external program asks [`needs`]: on a machine without it the test
//! prints why it is skipped (stderr) and returns early; with `GRAINFRAC_REQUIRE_ALL=1` (CI) a
//! missing program fails the test instead.

#![allow(dead_code)]

use std::path::PathBuf;
use std::process::Command;

#[path = "../../../tests/src/needs.rs"]
mod needs;
#[allow(unused_imports)]
pub use needs::needs;

/// `program` if `program ARGS` starts and exits 0, else what to install.
pub fn program(program: &str, args: &[&str], install: &str) -> Result<PathBuf, String> {
    match Command::new(program).args(args).output() {
        Ok(o) if o.status.success() => Ok(PathBuf::from(program)),
        Ok(o) => Err(format!(
            "`{program} {}` failed ({}): install {install}",
            args.join(" "),
            o.status
        )),
        Err(e) => Err(format!("{program} not found ({e}): install {install}")),
    }
}

/// A Python 3 that imports all of `modules`: `GRAINFRAC_PYTHON` if set, else the first of
/// `python3` on `PATH` and Debian's `/usr/bin/python3` that does.
pub fn python_with(modules: &[&str]) -> Result<PathBuf, String> {
    let install = "Debian: apt-get install -y python3 python3-meshio python3-h5py, \
                   or point GRAINFRAC_PYTHON at a Python with them (pip install meshio h5py)";
    let candidates: Vec<String> = match std::env::var("GRAINFRAC_PYTHON") {
        Ok(p) => vec![p],
        Err(_) => vec!["python3".into(), "/usr/bin/python3".into()],
    };
    let import = format!("import {}", modules.join(", "));
    let mut why = Vec::new();
    for p in &candidates {
        match Command::new(p).args(["-c", &import]).output() {
            Ok(o) if o.status.success() => return Ok(PathBuf::from(p)),
            Ok(o) => {
                let err = String::from_utf8_lossy(&o.stderr);
                why.push(format!("{p}: {}", err.trim().lines().last().unwrap_or("")));
            }
            Err(e) => why.push(format!("{p}: {e}")),
        }
    }
    Err(format!(
        "no Python 3 with {} ({}): {install}",
        modules.join(" and "),
        why.join("; ")
    ))
}

/// Runs this crate's `grainfrac-worker` binary with `args`: (exit code, stdout, stderr).
pub fn worker<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_grainfrac-worker"))
        .args(args)
        .output()
        .expect("run grainfrac-worker");
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}
