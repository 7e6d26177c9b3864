//! Solver throughput: element-steps per second ((triangles + cohesive) × steps / s) on a
//! ~20,000-triangle granite Voronoi mesh, on 1 and 2 threads, intact and heavily fractured, with
//! the time split by stage. `cargo bench -p grainfrac-core --bench solver`.
//!
//! Mesh: `scenes/ucs-granite.json` (25 × 50 mm, four minerals, 2 mm grains) meshed by the
//! project's mesher with 0.5 mm elements. Intact: elastic loading between two rigid platens
//! (contact stage running for the platens). Fractured: the same specimen with joints 50 times
//! weaker (fracture energies 2500 times), shattered by an expansion velocity field until ≥ 30 % of the joints are broken, then
//! measured with contact between all fragment faces active (and the platens). Rates are per wall second and per CPU second of this process (the build
//! machine is shared; the CPU rate is what one core delivers).

use std::time::{Duration, Instant};

use grainfrac_core::Scene;
use grainfrac_core::mesh::mesh_scene;
use grainfrac_core::solver::{Hook, Loads, Platen, Solver, StageTimers};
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
        let t = s.time_s();
        let f = if t >= self.ramp {
            1.0
        } else {
            0.5 * (1.0 - (std::f64::consts::PI * t / self.ramp).cos())
        };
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
        }
    })
}

fn pct(d: Duration, total: Duration) -> f64 {
    100.0 * d.as_secs_f64() / total.as_secs_f64()
}

fn main() {
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "load average at start: {} (2 cores)",
        load.split_whitespace().next().unwrap_or("?")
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
        "{:<10} {:>7} {:>7} {:>7} {:>11} {:>15} {:>8} | {:>8} {:>9} {:>7} {:>6} {:>9} {:>8}",
        "case",
        "threads",
        "broken",
        "pairs",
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
            "{:<10} {:>7} {:>6.1}% {:>7} {:>11.1} {:>15.1} {:>8.3} | {:>7.1}% {:>8.1}% {:>6.1}% {:>5.1}% {:>8.1}% {:>7.1}%",
            r.case,
            r.threads,
            100.0 * r.broken_fraction,
            r.pairs,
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
