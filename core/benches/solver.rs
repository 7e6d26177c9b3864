//! Solver throughput: element-steps per second ((triangles + cohesive) × steps / s) on a
//! ~20,000-triangle granite Voronoi mesh, on 1 and 2 threads, intact and heavily fractured, with
//! the time split by stage and the contact list's full searches and incremental updates over the
//! measured steps. `cargo bench -p grainfrac-core --bench solver`.
//!
//! Mesh: `scenes/ucs-granite.json` (25 × 50 mm, four minerals, 2 mm grains) meshed by the
//! project's mesher with 0.5 mm elements. Intact: elastic loading between two rigid platens
//! (contact stage running for the platens). Fractured: the same specimen with joints 50 times
//! weaker (fracture energies 2500 times), shattered by an expansion velocity field until ≥ 30 % of the joints are broken, then
//! measured with contact between all fragment faces active (and the platens).
//! `-- --blocks intact|fractured N` prints N blocks' ms per step on one thread instead (see
//! `block_timings`). Rates are per wall second and per CPU second of this process (the build
//! machine is shared; the CPU rate is what one core delivers).

use std::time::{Duration, Instant};

use grainfrac_core::Scene;
use grainfrac_core::mesh::mesh_scene;
use grainfrac_core::solver::{Hook, Loads, Platen, Solver, StageTimers, cosine_ramp};
use grainfrac_core::topology::FdemMesh;

const RUNS: usize = 5;
const STEPS: u64 = 100;

/// The granite scene with 0.5 mm elements, its joint strengths divided by `weaken` and its
/// fracture energies by `weaken`².
fn scene(weaken: f64) -> Scene {
    let mut v: serde_json::Value =
        serde_json::from_str(include_str!("../../scenes/ucs-granite.json")).unwrap();
    v["mesh"]["element_size_mm"] = 0.5.into();
    let mut laws: Vec<&mut serde_json::Value> = Vec::new();
    for p in v["phases"].as_array_mut().unwrap() {
        laws.push(p);
    }
    let scaled = |law: &mut serde_json::Value| {
        for (key, by) in [
            ("tensile_strength_mpa", weaken),
            ("cohesion_mpa", weaken),
            ("fracture_energy_i_j_m2", weaken * weaken),
            ("fracture_energy_ii_j_m2", weaken * weaken),
        ] {
            law[key] = (law[key].as_f64().unwrap() / by).into();
        }
    };
    for law in laws {
        scaled(law);
    }
    for kind in ["homophase", "interphase"] {
        scaled(&mut v["boundaries"][kind]);
    }
    Scene::from_value(&v).unwrap()
}

/// The top platen moves down at `v` m/s after a cosine ramp over `ramp` s.
struct Press {
    v: f64,
    ramp: f64,
}

impl Hook for Press {
    fn apply_loads(&mut self, s: &Solver, loads: &mut Loads) {
        let f = cosine_ramp(s.time_s(), self.ramp);
        loads.platens[1].velocity = [0.0, -self.v * f];
    }
}

fn between_platens(mesh: &FdemMesh, scene: &Scene, v: f64) -> Solver {
    let mut s = Solver::from_scene(mesh, scene).unwrap();
    let ymax = mesh
        .node_y
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    s.add_platen(Platen::new([0.0, 1.0], [0.0, 0.0], 0.1));
    s.add_platen(Platen::new([0.0, -1.0], [0.0, ymax], 0.1));
    s.add_hook(Press { v, ramp: 1e-5 });
    s
}

fn intact(mesh: &FdemMesh) -> Solver {
    let mut s = between_platens(mesh, &scene(1.0), 0.05);
    s.run(50).unwrap();
    s
}

fn fractured(mesh: &FdemMesh) -> Solver {
    let mut s = between_platens(mesh, &scene(50.0), 0.05);
    // Shatter it quickly with a uniform expansion (≈ 300 /s), then keep crushing.
    let (xc, yc) = (0.0125, 0.025);
    {
        let (vx, vy) = s.velocities_mut();
        for i in 0..mesh.n_nodes() {
            vx[i] = 300.0 * (mesh.node_x[i] - xc);
            vy[i] = 300.0 * (mesh.node_y[i] - yc);
        }
    }
    while (s.broken_joints().len() as f64) < 0.3 * mesh.n_cohesive() as f64 {
        s.run(100).unwrap();
        assert!(s.steps() < 20_000, "the fractured state never came");
    }
    s
}

/// CPU seconds this process has used (user + system, /proc/self/stat, 10 ms ticks).
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let fields: Vec<&str> = stat
        .rsplit(')')
        .next()
        .unwrap_or("")
        .split_whitespace()
        .collect();
    let tick = |i: usize| {
        fields
            .get(i)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    // After the command name: state is field 0, utime 11, stime 12.
    (tick(11) + tick(12)) / 100.0
}

struct Row {
    case: &'static str,
    threads: usize,
    median_rate: f64,
    median_cpu_rate: f64,
    timers: StageTimers,
    broken_fraction: f64,
    pairs: usize,
    /// Full broad-phase searches and incremental list updates over the measured steps.
    searches: usize,
    updates: usize,
}

fn measure(
    case: &'static str,
    threads: usize,
    build: fn(&FdemMesh) -> Solver,
    mesh: &FdemMesh,
) -> Row {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut s = build(mesh);
        let mut rates = Vec::new();
        let mut cpu_rates = Vec::new();
        let mut timers = StageTimers::default();
        let counts = |s: &Solver| {
            s.contact_system()
                .map_or((0, 0), |c| (c.searches(), c.updates()))
        };
        let before = counts(&s);
        for _ in 0..RUNS {
            s.reset_timers();
            let (t, cpu) = (Instant::now(), cpu_seconds());
            s.run(STEPS).unwrap();
            let (wall, cpu) = (t.elapsed().as_secs_f64(), cpu_seconds() - cpu);
            let work = s.n_elements() as f64 * STEPS as f64;
            rates.push(work / wall);
            cpu_rates.push(work / cpu.max(0.01));
            timers = *s.timers();
        }
        let after = counts(&s);
        rates.sort_by(f64::total_cmp);
        cpu_rates.sort_by(f64::total_cmp);
        Row {
            case,
            threads,
            median_rate: rates[RUNS / 2],
            median_cpu_rate: cpu_rates[RUNS / 2],
            timers,
            broken_fraction: s.broken_joints().len() as f64 / s.mesh().n_cohesive() as f64,
            pairs: s.last_contact().pairs,
            searches: after.0 - before.0,
            updates: after.1 - before.1,
        }
    })
}

fn pct(d: Duration, total: Duration) -> f64 {
    100.0 * d.as_secs_f64() / total.as_secs_f64()
}

/// Block timings for comparing two builds on this noisy machine: one thread, `blocks` blocks of
/// [`BLOCK`] steps of the `case` state ("intact" or "fractured"), each block's ms per step on
/// one line. Run each build's bench binary a few times, alternating, and compare the mean of
/// each block's minimum: the states evolve the same way in every run, so block k is the same
/// work in all of them, and the minimum drops the runs that another tenant slowed.
fn block_timings(mesh: &FdemMesh, case: &str, blocks: usize) {
    let build = match case {
        "intact" => intact,
        "fractured" => fractured,
        other => panic!("--blocks: the state must be intact or fractured, not {other:?}"),
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    pool.install(|| {
        let mut s = build(mesh);
        let ms: Vec<String> = (0..blocks)
            .map(|_| {
                let t = Instant::now();
                s.run(BLOCK).unwrap();
                format!("{:.3}", 1e3 * t.elapsed().as_secs_f64() / BLOCK as f64)
            })
            .collect();
        println!("{}", ms.join(" "));
    });
}

/// Steps per block of [`block_timings`].
const BLOCK: u64 = 30;

fn main() {
    // `-- --blocks STATE N`: block timings instead of the table.
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--blocks") {
        let meshed = mesh_scene(&scene(1.0)).unwrap();
        let case = args.get(i + 1).map_or("fractured", String::as_str);
        let blocks = args.get(i + 2).and_then(|n| n.parse().ok()).unwrap_or(11);
        block_timings(&meshed.mesh, case, blocks);
        return;
    }
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "load average at start: {} (2 cores); built for {}",
        load.split_whitespace().next().unwrap_or("?"),
        grainfrac_core::cpu::build_level()
    );
    let meshed = mesh_scene(&scene(1.0)).unwrap();
    let mesh = meshed.mesh;
    println!(
        "mesh: granite Voronoi ({} grains), {} triangles, {} cohesive elements, {} nodes, min angle \
         {:.1}°; {RUNS} runs of {STEPS} steps, median",
        meshed.report.grains,
        mesh.n_triangles(),
        mesh.n_cohesive(),
        mesh.n_nodes(),
        meshed.report.min_angle_deg
    );
    let mut rows = Vec::new();
    for threads in [1, 2] {
        rows.push(measure("intact", threads, intact, &mesh));
        rows.push(measure("fractured", threads, fractured, &mesh));
    }
    println!(
        "{:<10} {:>7} {:>7} {:>7} {:>16} {:>11} {:>15} {:>8} | {:>8} {:>9} {:>7} {:>6} {:>9} {:>8}",
        "case",
        "threads",
        "broken",
        "pairs",
        "searches/updates",
        "M/s (wall)",
        "M/core-s (cpu)",
        "ms/step",
        "cohesive",
        "triangles",
        "contact",
        "hooks",
        "integrate",
        "monitors"
    );
    for r in &rows {
        let t = r.timers;
        let total = t.total();
        println!(
            "{:<10} {:>7} {:>6.1}% {:>7} {:>16} {:>11.1} {:>15.1} {:>8.3} | {:>7.1}% {:>8.1}% {:>6.1}% {:>5.1}% {:>8.1}% {:>7.1}%",
            r.case,
            r.threads,
            100.0 * r.broken_fraction,
            r.pairs,
            format!("{}/{}", r.searches, r.updates),
            r.median_rate / 1e6,
            r.median_cpu_rate / 1e6,
            1e3 * total.as_secs_f64() / STEPS as f64,
            pct(t.cohesive, total),
            pct(t.triangles, total),
            pct(t.contact, total),
            pct(t.hooks, total),
            pct(t.integrate, total),
            pct(t.monitors, total),
        );
    }
}
