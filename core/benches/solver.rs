//! Solver throughput: element-steps per second ((triangles + cohesive) × steps / s) on a
//! ~20,000-triangle mesh, on 1 and 2 threads, intact and heavily fractured, with the time split
//! by stage. `cargo bench -p grainfrac-core --bench solver`.
//!
//! Mesh: a structured 100 × 100-cell rectangle (20,000 triangles, 29,800 joints), granite-like
//! constants. Intact: a column under a ramped top velocity. Fractured: weak joints and an
//! expanding velocity field, run until ≥ 30 % of the joints are broken. No contact model yet.
//! Rates are element-steps per wall second and per CPU second of this process (the build machine
//! is shared; the CPU rate is what one core delivers).

use std::time::{Duration, Instant};

use grainfrac_core::solver::setups::nodes_where;
use grainfrac_core::solver::{
    Axis, CohesiveLaw, Materials, PhaseMaterial, Solver, SolverParams, StageTimers, VelocityBc,
    VelocityRamp,
};
use grainfrac_core::topology::{FdemMesh, structured_rectangle};

const SIDE: f64 = 0.05;
const CELLS: usize = 100;
const RUNS: usize = 5;
const STEPS: u64 = 200;

fn materials(ft: f64, g: f64) -> Materials {
    Materials::single(
        PhaseMaterial {
            density_kg_m3: 2650.0,
            youngs_modulus_pa: 69e9,
            poisson_ratio: 0.26,
        },
        CohesiveLaw {
            tensile_strength_pa: ft,
            cohesion_pa: 3.0 * ft,
            tan_friction: 0.6,
            fracture_energy_i_j_m2: g,
            fracture_energy_ii_j_m2: 10.0 * g,
        },
    )
}

fn intact(mesh: &FdemMesh) -> Solver {
    let mut s = Solver::new(mesh, &materials(10e6, 30.0), SolverParams::default()).unwrap();
    s.add_velocity_bc(VelocityBc::new(
        nodes_where(mesh, |_, y| y < 1e-9),
        Axis::Y,
        0.0,
    ));
    let top = s.add_velocity_bc(VelocityBc::new(
        nodes_where(mesh, |_, y| y > SIDE - 1e-9),
        Axis::Y,
        0.0,
    ));
    s.add_hook(VelocityRamp {
        bc: top,
        target_m_s: -0.05,
        ramp_s: 1e-5,
    });
    s.run(50).unwrap();
    s
}

fn fractured(mesh: &FdemMesh) -> Solver {
    let mut s = Solver::new(mesh, &materials(1e6, 0.05), SolverParams::default()).unwrap();
    {
        let (vx, vy) = s.velocities_mut();
        for i in 0..mesh.n_nodes() {
            vx[i] = 400.0 * (mesh.node_x[i] - SIDE / 2.0);
            vy[i] = 400.0 * (mesh.node_y[i] - SIDE / 2.0);
        }
    }
    while (s.broken_joints().len() as f64) < 0.3 * mesh.n_cohesive() as f64 {
        s.run(50).unwrap();
        assert!(s.steps() < 50_000, "the fractured state never came");
    }
    s
}

/// CPU seconds this process has used (user + system, /proc/self/stat, 10 ms ticks): the machine
/// this runs on is shared, so wall-clock rates understate what a core delivers.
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
        }
    })
}

fn pct(d: Duration, total: Duration) -> f64 {
    100.0 * d.as_secs_f64() / total.as_secs_f64()
}

fn main() {
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "load average at start: {}",
        load.split_whitespace().next().unwrap_or("?")
    );
    let mesh = FdemMesh::from_triangulation(&structured_rectangle(SIDE, SIDE, CELLS, CELLS));
    println!(
        "mesh: structured {CELLS}×{CELLS} cells, {} triangles, {} cohesive elements, {} nodes; \
         {RUNS} runs of {STEPS} steps, median",
        mesh.n_triangles(),
        mesh.n_cohesive(),
        mesh.n_nodes()
    );
    let mut rows = Vec::new();
    for threads in [1, 2] {
        rows.push(measure("intact", threads, intact, &mesh));
        rows.push(measure("fractured", threads, fractured, &mesh));
    }
    println!(
        "{:<10} {:>7} {:>8} {:>13} {:>15} {:>9} | {:>8} {:>9} {:>7} {:>6} {:>9} {:>8}",
        "case",
        "threads",
        "broken",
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
            "{:<10} {:>7} {:>7.1}% {:>13.1} {:>15.1} {:>9.3} | {:>7.1}% {:>8.1}% {:>6.1}% {:>5.1}% {:>8.1}% {:>7.1}%",
            r.case,
            r.threads,
            100.0 * r.broken_fraction,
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
