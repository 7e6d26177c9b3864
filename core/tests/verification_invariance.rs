//! Invariance (docs/physics.md §7.9): a rigid rotation of the whole problem changes no scalar result
//! beyond round-off, and the same problem gives bit-identical results on 1 and 2 threads.
//!
//! ```text
//!      ↖   ↑   ↗          irregular jointed specimen, free in space, started with the
//!       ┌───────┐          velocity field v = L·(X − X_c) (expansion + shear): joints open,
//!     ← │ ╲ ╱ ╲ │ →        some break, the pieces fly apart and ring (damped)
//!       └───────┘
//!      ↙   ↓   ↘          the same, rotated by θ about the origin: same energies and cracks
//! ```

use grainfrac_core::solver::setups::jittered_rectangle;
use grainfrac_core::solver::{CohesiveLaw, Materials, PhaseMaterial, Solver, SolverParams};
use grainfrac_core::summary::EnergyBudget;
use grainfrac_core::topology::FdemMesh;

fn materials() -> Materials {
    let phase = PhaseMaterial {
        density_kg_m3: 2700.0,
        youngs_modulus_pa: 70e9,
        poisson_ratio: 0.25,
    };
    let joint = CohesiveLaw {
        tensile_strength_pa: 5e6,
        cohesion_pa: 15e6,
        tan_friction: 0.6,
        fracture_energy_i_j_m2: 2.0,
        fracture_energy_ii_j_m2: 20.0,
    };
    Materials::single(phase, joint)
}

/// Run the exploding specimen with the mesh and velocity field rotated by `theta`.
fn explode(nx: usize, ny: usize, theta: f64, dt: Option<f64>, steps: u64) -> Solver {
    let (w, h) = (0.02, 0.015);
    let mut tri = jittered_rectangle(w, h, nx, ny, 0.2, 3);
    let (c, s) = (theta.cos(), theta.sin());
    for p in &mut tri.points {
        let (x, y) = (p[0], p[1]);
        *p = [c * x - s * y, s * x + c * y];
    }
    let mesh = FdemMesh::from_triangulation(&tri);
    let params = SolverParams {
        damping_factor: 0.3,
        energy_interval: 50,
        time_step_override_s: dt,
        ..SolverParams::default()
    };
    let mut sim = Solver::new(&mesh, &materials(), params).unwrap();
    {
        let (vx, vy) = sim.velocities_mut();
        let (xc, yc) = (c * w / 2.0 - s * h / 2.0, s * w / 2.0 + c * h / 2.0);
        for i in 0..mesh.n_nodes() {
            // Body-frame field L = [[a, b], [b', d]] rotated: v = R L Rᵀ (x − x_c).
            let (dx, dy) = (mesh.node_x[i] - xc, mesh.node_y[i] - yc);
            let (bx, by) = (c * dx + s * dy, -s * dx + c * dy);
            let (ux, uy) = (300.0 * bx + 150.0 * by, 80.0 * bx - 200.0 * by);
            vx[i] = c * ux - s * uy;
            vy[i] = s * ux + c * uy;
        }
    }
    sim.run(steps).unwrap();
    sim
}

fn scalars(e: &EnergyBudget) -> [f64; 6] {
    [
        e.external_j,
        e.strain_j,
        e.kinetic_j,
        e.damping_j,
        e.fracture_j,
        e.balance_error,
    ]
}

#[test]
fn rigid_rotation_changes_no_scalar_result() {
    let reference = explode(8, 6, 0.0, None, 0);
    let dt = reference.dt_s();
    let a = explode(8, 6, 0.0, Some(dt), 3000);
    let b = explode(8, 6, 0.7, Some(dt), 3000);
    assert!(!a.broken_joints().is_empty(), "the test must break joints");
    assert_eq!(a.broken_joints().len(), b.broken_joints().len());
    let (ea, eb) = (scalars(&a.energy()), scalars(&b.energy()));
    let scale = a.initial_energy_j();
    for k in 0..5 {
        assert!(
            (ea[k] - eb[k]).abs() < 1e-9 * scale,
            "term {k}: {} vs {}",
            ea[k],
            eb[k]
        );
    }
    assert!(ea[5] < 0.01 && eb[5] < 0.01, "balance {} {}", ea[5], eb[5]);
    eprintln!(
        "broken {}, fracture {:e} J, max term difference {:e} of {scale:e} J",
        a.broken_joints().len(),
        ea[4],
        (0..5).map(|k| (ea[k] - eb[k]).abs()).fold(0.0, f64::max)
    );
    // The time step is a scalar result too.
    let rotated = explode(8, 6, 0.7, None, 0);
    assert!(
        (rotated.dt_s() / dt - 1.0).abs() < 1e-9,
        "{:e} vs {dt:e}",
        rotated.dt_s()
    );
}

#[test]
fn same_problem_is_bit_identical_on_one_and_two_threads() {
    // 24 × 20 cells: several chunks of triangles, joints and nodes.
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| explode(24, 20, 0.3, None, 2000))
    };
    let (one, two) = (run(1), run(2));
    assert!(
        !one.broken_joints().is_empty(),
        "the test must break joints"
    );
    assert_eq!(one.dt_s().to_bits(), two.dt_s().to_bits());
    assert!(
        one.x()
            .iter()
            .zip(two.x())
            .all(|(a, b)| a.to_bits() == b.to_bits())
    );
    assert!(
        one.y()
            .iter()
            .zip(two.y())
            .all(|(a, b)| a.to_bits() == b.to_bits())
    );
    let (ea, eb) = (scalars(&one.energy()), scalars(&two.energy()));
    assert!(ea.iter().zip(&eb).all(|(a, b)| a.to_bits() == b.to_bits()));
    assert_eq!(one.broken_joints(), two.broken_joints());
}
