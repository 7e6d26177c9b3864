//! Patch test (docs/physics.md §7.1): a uniform deformation of any mesh gives the exact uniform stress
//! in every triangle, zero force at every vertex and no joint damage.
//!
//! ```text
//!   y ^      every node copy moved to x = F·X
//!     |   +----+----+----+----+        irregular mesh: interior vertices jittered by
//!     |   | \  |  / | \  |  / |        up to 20 % of a cell; joints on every edge
//!     |   +----*----+----*----+
//!     |   | /  | \  | /  | \  |        check: σ(t) = SVK σ(F) for all t,
//!     |   +----+----+----+----+               Σ f over copies of each vertex = 0
//!     +-------------------------> x
//! ```

use grainfrac_core::solver::analytical::svk_cauchy_stress;
use grainfrac_core::solver::setups::jittered_rectangle;
use grainfrac_core::solver::{CohesiveLaw, Materials, PhaseMaterial, Solver, SolverParams};
use grainfrac_core::topology::FdemMesh;

const E: f64 = 70e9;
const NU: f64 = 0.25;

fn solver(mesh: &FdemMesh) -> Solver {
    let phase = PhaseMaterial {
        density_kg_m3: 2700.0,
        youngs_modulus_pa: E,
        poisson_ratio: NU,
    };
    let joint = CohesiveLaw {
        tensile_strength_pa: 5e6,
        cohesion_pa: 20e6,
        tan_friction: 0.6,
        fracture_energy_i_j_m2: 10.0,
        fracture_energy_ii_j_m2: 100.0,
    };
    Solver::new(
        mesh,
        &Materials::single(phase, joint),
        SolverParams::default(),
    )
    .unwrap()
}

fn check_uniform_deformation(f: [f64; 4]) {
    let tri = jittered_rectangle(0.02, 0.015, 6, 5, 0.2, 7);
    let mesh = FdemMesh::from_triangulation(&tri);
    let mut s = solver(&mesh);
    {
        let (x, y) = s.positions_mut();
        for i in 0..x.len() {
            let (x0, y0) = (mesh.node_x[i], mesh.node_y[i]);
            x[i] = f[0] * x0 + f[1] * y0;
            y[i] = f[2] * x0 + f[3] * y0;
        }
    }
    s.evaluate_forces();
    let expected = svk_cauchy_stress(f, E, NU);
    let scale = expected.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let mut worst = 0.0f64;
    for t in 0..mesh.n_triangles() {
        let got = s.triangle_stress(t);
        for k in 0..3 {
            worst = worst.max((got[k] - expected[k]).abs() / scale);
        }
    }
    assert!(worst < 1e-9, "stress error {worst:e} of {scale:e} Pa");
    assert!((0..mesh.n_cohesive()).all(|c| s.damage(c) == 0.0));
    // Sum the forces over all copies of each vertex of the triangulation.
    let (fx, fy) = s.forces();
    let mut sum = vec![(0.0f64, 0.0f64, 0.0f64); tri.points.len()];
    for (t, v) in tri.triangles.iter().enumerate() {
        for k in 0..3 {
            let n = 3 * t + k;
            let e = &mut sum[v[k] as usize];
            e.0 += fx[n];
            e.1 += fy[n];
            e.2 = e.2.max(fx[n].hypot(fy[n]));
        }
    }
    let (nx, ny) = (6, 5);
    for j in 1..ny {
        for i in 1..nx {
            let (sx, sy, m) = sum[j * (nx + 1) + i];
            assert!(
                sx.hypot(sy) < 1e-9 * m,
                "vertex ({i},{j}) out of balance: {sx:e}, {sy:e} vs {m:e} N"
            );
        }
    }
}

#[test]
fn patch_test_uniform_stretch_and_shear() {
    check_uniform_deformation([1.001, 0.0004, -0.0002, 0.9985]);
}

#[test]
fn patch_test_large_rotation_is_objective() {
    // F = R(40°)·U: the stress is the rotated stress of U, exactly.
    let (c, s) = (40f64.to_radians().cos(), 40f64.to_radians().sin());
    let u = [1.0008, 0.0003, 0.0003, 0.9991];
    let f = [
        c * u[0] - s * u[2],
        c * u[1] - s * u[3],
        s * u[0] + c * u[2],
        s * u[1] + c * u[3],
    ];
    check_uniform_deformation(f);
}
