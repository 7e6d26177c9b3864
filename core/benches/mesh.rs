//! Mesh benchmark: the full pipeline (seeds → Voronoi → regularization → phases → mesh →
//! topology) on granite rectangles of 200, 2,000 and 20,000 grains at about 16 and 64
//! triangles per grain, on one core. Prints a table: median wall time, triangles/s, peak
//! memory (VmHWM of a child process that runs the case once), the min-angle distribution, the
//! share of each stage, and what regularization buys (smallest edge and altitude, stable time
//! step Δt_crit ≈ 0.66·h_min·√(ρ/p), p = penalty_factor·E_max, docs/physics.md §6).
//!
//! Run: `cargo bench -p grainfrac-core --bench mesh` (release profile).

use std::process::Command;
use std::time::Instant;

use grainfrac_core::Scene;
use grainfrac_core::mesh::{MeshedSpecimen, mesh_scene};

const GRANITE: &str = include_str!("../../scenes/ucs-granite.json");
const CHILD: &str = "GRAINFRAC_MESH_BENCH_CHILD";

/// A 1:2 granite rectangle of `grains` grains of d = 2 mm with element size d / `d_over_h`.
fn scene(grains: usize, d_over_h: f64, regularize: bool) -> Scene {
    let d = 2.0;
    let area = grains as f64 * std::f64::consts::PI * d * d / 4.0;
    let w = (area / 2.0).sqrt();
    let mut v: serde_json::Value = serde_json::from_str(GRANITE).unwrap();
    v["specimen"]["width_mm"] = w.into();
    v["specimen"]["height_mm"] = (2.0 * w).into();
    v["grains"]["mean_size_mm"] = d.into();
    v["grains"]["regularization"]["enabled"] = regularize.into();
    v["mesh"]["element_size_mm"] = (d / d_over_h).into();
    Scene::from_value(&v).unwrap()
}

/// Stable time step of the penalty joints, s: 0.66 · h_min · √(ρ_min / (penalty · E_max)).
fn dt_crit(s: &Scene, h_min_mm: f64) -> f64 {
    let e_max = s
        .phases
        .iter()
        .map(|p| p.youngs_modulus_gpa * 1e9)
        .fold(0.0, f64::max);
    let rho_min = s
        .phases
        .iter()
        .map(|p| p.density_kg_m3)
        .fold(f64::INFINITY, f64::min);
    0.66 * h_min_mm * 1e-3 * (rho_min / (s.numerics.penalty_factor * e_max)).sqrt()
}

fn vm_hwm_kb() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|n| n.parse().ok())
        .unwrap_or(0)
}

/// Peak resident memory of one run of the case, MiB, measured in a fresh child process.
fn peak_mib(grains: usize, d_over_h: f64) -> f64 {
    let out = Command::new(std::env::current_exe().unwrap())
        .env(CHILD, format!("{grains}:{d_over_h}"))
        .output()
        .expect("child runs");
    let text = String::from_utf8_lossy(&out.stdout);
    let kb: f64 = text.trim().parse().unwrap_or(f64::NAN);
    kb / 1024.0
}

fn run_child(spec: &str) {
    let (g, k) = spec.split_once(':').unwrap();
    let s = scene(g.parse().unwrap(), k.parse().unwrap(), true);
    let m = mesh_scene(&s).unwrap();
    assert!(m.report.triangles > 0);
    println!("{}", vm_hwm_kb());
}

/// CPU time of this thread so far, s (`/proc/thread-self/schedstat`, ns on the CPU): on a
/// shared machine this excludes the time other processes held the core.
fn thread_cpu_s() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| {
            s.split_whitespace()
                .next()
                .and_then(|n| n.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |ns| ns * 1e-9)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Median wall and CPU time of `runs` runs, and the last result.
fn timed(s: &Scene, runs: usize) -> (f64, f64, MeshedSpecimen) {
    let mut wall = Vec::with_capacity(runs);
    let mut cpu = Vec::with_capacity(runs);
    let mut last = None;
    for _ in 0..runs {
        let (t, c) = (Instant::now(), thread_cpu_s());
        let m = mesh_scene(s).unwrap();
        wall.push(t.elapsed().as_secs_f64());
        cpu.push(thread_cpu_s() - c);
        last = Some(m);
    }
    (median(wall), median(cpu), last.unwrap())
}

fn main() {
    if let Ok(spec) = std::env::var(CHILD) {
        run_child(&spec);
        return;
    }
    println!("grainfrac mesh benchmark: full pipeline, one core, median of several runs");
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "load average {} (cpu ms = this thread's time on a core, robust to a shared machine)",
        load.split_whitespace().next().unwrap_or("?")
    );
    println!(
        "{:>7} {:>6} {:>9} {:>5} {:>9} {:>9} {:>10} {:>10} {:>9} {:>6} {:>6} {:>6} {:>7}  stages % (voronoi/reg/phases/mesh/report/topo)",
        "grains",
        "tri/g",
        "triangles",
        "runs",
        "wall ms",
        "cpu ms",
        "tri/s wall",
        "tri/s cpu",
        "peak MiB",
        "min°",
        "p05°",
        "med°",
        "<20° %"
    );
    for &grains in &[200usize, 2_000, 20_000] {
        for &d_over_h in &[2.3f64, 4.6] {
            let s = scene(grains, d_over_h, true);
            let runs = if grains >= 20_000 {
                3
            } else if grains >= 2_000 {
                5
            } else {
                11
            };
            let (wall, cpu, m) = timed(&s, runs);
            let r = &m.report;
            let t = &m.timings;
            let total = t.voronoi_s
                + t.regularization_s
                + t.phases_s
                + t.mesh_s
                + t.report_s
                + t.topology_s;
            let pct = |x: f64| 100.0 * x / total;
            println!(
                "{:>7} {:>6.1} {:>9} {:>5} {:>9.1} {:>9.1} {:>10.3e} {:>10.3e} {:>9.1} {:>6.1} {:>6.1} {:>6.1} {:>7.3}  {:.0}/{:.0}/{:.0}/{:.0}/{:.0}/{:.0}",
                r.grains,
                r.triangles as f64 / r.grains as f64,
                r.triangles,
                runs,
                wall * 1e3,
                cpu * 1e3,
                r.triangles as f64 / wall,
                r.triangles as f64 / cpu,
                peak_mib(grains, d_over_h),
                r.min_angle_deg,
                r.p05_angle_deg,
                r.angles.median_deg,
                r.under_20_percent,
                pct(t.voronoi_s),
                pct(t.regularization_s),
                pct(t.phases_s),
                pct(t.mesh_s),
                pct(t.report_s),
                pct(t.topology_s),
            );
        }
    }

    println!();
    println!(
        "what regularization buys (granite, 64 triangles per grain; Δt_crit = 0.66·h_min·√(ρ_min/(penalty·E_max)), h_min = smallest altitude)"
    );
    println!(
        "{:>7} {:>6} {:>14} {:>14} {:>14} {:>12} {:>9} {:>12}",
        "grains",
        "reg",
        "min grain edge",
        "min mesh edge",
        "min altitude",
        "Δt_crit s",
        "min°",
        "triangles"
    );
    for &grains in &[200usize, 2_000] {
        for regularize in [false, true] {
            let s = scene(grains, 4.6, regularize);
            let m = mesh_scene(&s).unwrap();
            let r = &m.report;
            println!(
                "{:>7} {:>6} {:>11.2e} mm {:>11.2e} mm {:>11.2e} mm {:>12.3e} {:>9.1} {:>12}",
                r.grains,
                if regularize { "on" } else { "off" },
                r.min_grain_edge_mm,
                r.min_edge_mm,
                r.min_altitude_mm,
                dt_crit(&s, r.min_altitude_mm),
                r.min_angle_deg,
                r.triangles
            );
        }
    }
}
