//! Hard cases (issue 3): no NaN, no blow-up, a clear error where the step is too large.
//!
//! ```text
//!   column under a ramped top velocity        free specimen hitting a wall at 10 m/s
//!        ↓ ↓ ↓ ↓                                   ↓ ↓ ↓ ↓  v₀ = −10 m/s everywhere
//!      ┌─────────┐  soft (E/100) or sliver        ┌─────────┐
//!      │  ╲ │ ╱  │  rows, stiff penalty           │  ╲ │ ╱  │  compression wave, rebound,
//!      │────┼────│                                │────┼────│  tension at the wall: spall
//!      └─────────┘                                └─────────┘
//!      ▲ ▲ ▲ ▲ ▲ ▲ fixed                          ▲ ▲ ▲ ▲ ▲ ▲ sticking wall
//! ```

use grainfrac_core::solver::setups::{jittered_rectangle, layered_rectangle, nodes_where};
use grainfrac_core::solver::{
    Axis, CohesiveLaw, Materials, PhaseMaterial, Solver, SolverError, SolverParams, VelocityBc,
    VelocityRamp,
};
use grainfrac_core::topology::{FdemMesh, structured_rectangle};

const EPS: f64 = 1e-9;

fn rock(e: f64) -> PhaseMaterial {
    PhaseMaterial {
        density_kg_m3: 2700.0,
        youngs_modulus_pa: e,
        poisson_ratio: 0.25,
    }
}

fn joint(ft: f64) -> CohesiveLaw {
    CohesiveLaw {
        tensile_strength_pa: ft,
        cohesion_pa: 4.0 * ft,
        tan_friction: 0.6,
        fracture_energy_i_j_m2: 10.0,
        fracture_energy_ii_j_m2: 100.0,
    }
}

/// Compress a column (bottom fixed in y, one corner in x) with the top ramped to `v` (m/s) for
/// `duration` s; returns the solver after the run.
fn compress(
    mesh: &FdemMesh,
    materials: &Materials,
    params: SolverParams,
    v: f64,
    duration: f64,
) -> Solver {
    let h = mesh.node_y.iter().copied().fold(0.0, f64::max);
    let mut s = Solver::new(mesh, materials, params).unwrap();
    s.add_velocity_bc(VelocityBc::new(
        nodes_where(mesh, |_, y| y < EPS),
        Axis::Y,
        0.0,
    ));
    s.add_velocity_bc(VelocityBc::new(
        nodes_where(mesh, |x, y| x < EPS && y < EPS),
        Axis::X,
        0.0,
    ));
    let top = s.add_velocity_bc(VelocityBc::new(
        nodes_where(mesh, |_, y| y > h - EPS),
        Axis::Y,
        0.0,
    ));
    s.add_hook(VelocityRamp {
        bc: top,
        target_m_s: -v,
        ramp_s: duration / 4.0,
    });
    let steps = (duration / s.dt_s()) as u64 / 100 * 100;
    s.run(steps).unwrap();
    s
}

#[test]
fn stiffness_contrast_1_to_100_across_a_boundary() {
    let mesh = layered_rectangle(0.01, 0.02, 5, 10, |row| u16::from(row >= 5));
    let materials = Materials {
        phases: vec![rock(1e9), rock(100e9)],
        phase_joints: vec![joint(500e6), joint(500e6)],
        homophase: joint(500e6),
        interphase: joint(500e6),
    };
    let s = compress(&mesh, &materials, SolverParams::default(), 0.05, 2e-4);
    let e = s.energy();
    assert!(e.balance_error < 0.01, "{e:?}");
    // Uniaxial stress: σ_yy is continuous across the boundary (soft vs stiff row means).
    let mean_syy = |phase: u16| {
        let t: Vec<usize> = (0..mesh.n_triangles())
            .filter(|&t| mesh.tri_phase[t] == phase)
            .collect();
        t.iter().map(|&t| s.triangle_stress(t)[1]).sum::<f64>() / t.len() as f64
    };
    let (soft, stiff) = (mean_syy(0), mean_syy(1));
    assert!(
        soft < 0.0 && ((soft - stiff) / stiff).abs() < 0.05,
        "{soft:e} vs {stiff:e}"
    );
}

/// Smallest interior angle of the triangulation's triangles, degrees.
fn min_angle_deg(mesh: &FdemMesh) -> f64 {
    let mut worst = 180.0f64;
    for t in 0..mesh.n_triangles() {
        let n = FdemMesh::tri_nodes(t);
        for k in 0..3 {
            let (p, q, r) = (n[k], n[(k + 1) % 3], n[(k + 2) % 3]);
            let (ux, uy) = (
                mesh.node_x[q] - mesh.node_x[p],
                mesh.node_y[q] - mesh.node_y[p],
            );
            let (vx, vy) = (
                mesh.node_x[r] - mesh.node_x[p],
                mesh.node_y[r] - mesh.node_y[p],
            );
            let cos = (ux * vx + uy * vy) / (ux.hypot(uy) * vx.hypot(vy));
            worst = worst.min(cos.acos().to_degrees());
        }
    }
    worst
}

#[test]
fn sliver_below_5_degrees_is_stable_at_the_computed_step() {
    let (w, h, n) = (0.01, 0.01, 4);
    let mut tri = structured_rectangle(w, h, n, n);
    // Pull vertex (2, 1) almost onto the bottom edge's neighbours: angles of 3.7°.
    tri.points[(n + 1) + 2][1] -= 0.88 * h / n as f64;
    let mesh = FdemMesh::from_triangulation(&tri);
    assert!(min_angle_deg(&mesh) < 5.0, "{}", min_angle_deg(&mesh));
    let materials = Materials::single(rock(70e9), joint(10e6));
    let s = compress(&mesh, &materials, SolverParams::default(), 0.05, 2e-4);
    let e = s.energy();
    assert!(e.balance_error < 0.01, "{e:?}");
    assert!(e.external_j > 0.0 && e.strain_j > 0.0);
    // The sliver sets a smaller step than the regular mesh.
    let regular = Solver::new(
        &FdemMesh::from_triangulation(&structured_rectangle(w, h, n, n)),
        &materials,
        SolverParams::default(),
    )
    .unwrap();
    assert!(s.dt_s() < 0.8 * regular.dt_s());
}

/// Free vibration of an irregular jointed mesh from a fixed random velocity field, at `factor`
/// × the critical step (the damped one when `damping` > 0).
fn free_vibration(factor: f64, damping: f64, steps: u64) -> Result<Solver, SolverError> {
    let mesh = FdemMesh::from_triangulation(&jittered_rectangle(0.01, 0.01, 4, 4, 0.2, 11));
    let materials = Materials::single(rock(70e9), joint(10e6));
    let base = SolverParams {
        damping_factor: damping,
        fracture: false,
        energy_interval: 10,
        ..SolverParams::default()
    };
    let probe = Solver::new(&mesh, &materials, base.clone())?;
    let params = SolverParams {
        time_step_override_s: Some(factor * probe.time_step().critical_s),
        ..base
    };
    let mut s = Solver::new(&mesh, &materials, params)?;
    {
        let (vx, vy) = s.velocities_mut();
        for i in 0..vx.len() {
            vx[i] = 0.01 * ((i * 7919 % 101) as f64 / 50.0 - 1.0);
            vy[i] = 0.01 * ((i * 104_729 % 97) as f64 / 48.0 - 1.0);
        }
    }
    s.run(steps)?;
    Ok(s)
}

#[test]
fn stability_contract_0_9_critical_bounded_1_1_critical_reported() {
    let stable = free_vibration(0.9, 0.0, 20_000).unwrap();
    let e = stable.energy();
    assert!(e.balance_error < 1e-3, "{e:?}");
    assert_unstable(free_vibration(1.1, 0.0, 20_000));
}

#[test]
fn damped_stability_contract_uses_the_damped_critical_step() {
    // With viscosity the critical step is (2/ω)(√(1+ξ²) − ξ): 0.9 of it is stable, 1.1 is not
    // (and the undamped step would be far too large).
    let stable = free_vibration(0.9, 1.0, 20_000).unwrap();
    let ts = stable.time_step();
    assert!(ts.critical_s < 0.6 * ts.undamped_critical_s, "{ts:?}");
    assert!(
        stable.energy().balance_error < 0.01,
        "{:?}",
        stable.energy()
    );
    assert_unstable(free_vibration(1.1, 1.0, 20_000));
}

fn assert_unstable(run: Result<Solver, SolverError>) {
    match run {
        Err(err @ (SolverError::EnergyGrowth { .. } | SolverError::NonFinite { .. })) => {
            let msg = err.to_string();
            assert!(
                msg.contains("numerical instability") && msg.contains("critical"),
                "{msg}"
            );
        }
        other => panic!("1.1 × Δt_crit must be reported, got {other:?}"),
    }
}

#[test]
fn impact_at_10_m_s_on_a_sticking_wall() {
    let (w, h) = (0.01, 0.02);
    let mesh = FdemMesh::from_triangulation(&structured_rectangle(w, h, 5, 10));
    let materials = Materials::single(rock(70e9), joint(10e6));
    let mut s = Solver::new(&mesh, &materials, SolverParams::default()).unwrap();
    let wall = nodes_where(&mesh, |_, y| y < EPS);
    s.add_velocity_bc(VelocityBc::new(wall.clone(), Axis::Y, 0.0));
    s.add_velocity_bc(VelocityBc::new(wall.clone(), Axis::X, 0.0));
    {
        let (_, vy) = s.velocities_mut();
        vy.iter_mut().for_each(|v| *v = -10.0);
        wall.iter().for_each(|&n| vy[n as usize] = 0.0);
    }
    let transit = h / (70e9f64 / 2700.0).sqrt();
    let steps = (5.0 * transit / s.dt_s()) as u64 / 100 * 100;
    s.run(steps).unwrap();
    let e = s.energy();
    assert!(
        !s.broken_joints().is_empty(),
        "the rebound must break joints"
    );
    assert!(e.fracture_j > 0.0 && e.balance_error < 0.01, "{e:?}");
    assert!(s.x().iter().chain(s.y()).all(|v| v.is_finite()));
}

#[test]
fn penalty_1000_times_e_fractures_stably() {
    let mesh = layered_rectangle(0.01, 0.01, 5, 4, |row| u16::from(row >= 2));
    let materials = Materials {
        phases: vec![rock(70e9), rock(70e9)],
        phase_joints: vec![joint(500e6), joint(500e6)],
        homophase: joint(500e6),
        interphase: joint(5e6),
    };
    let params = SolverParams {
        penalty_factor: 1000.0,
        ..SolverParams::default()
    };
    let mut s = Solver::new(&mesh, &materials, params).unwrap();
    s.add_velocity_bc(VelocityBc::new(
        nodes_where(&mesh, |_, y| y < EPS),
        Axis::Y,
        0.0,
    ));
    s.add_velocity_bc(VelocityBc::new(
        nodes_where(&mesh, |x, y| x < EPS && y < EPS),
        Axis::X,
        0.0,
    ));
    let top = s.add_velocity_bc(VelocityBc::new(
        nodes_where(&mesh, |_, y| y > 0.01 - EPS),
        Axis::Y,
        0.0,
    ));
    s.add_hook(VelocityRamp {
        bc: top,
        target_m_s: 0.05,
        ramp_s: 2e-5,
    });
    let steps = (1.6e-4 / s.dt_s()) as u64 / 100 * 100;
    s.run(steps).unwrap();
    let e = s.energy();
    assert_eq!(s.broken_joints().len(), 5);
    assert!((e.fracture_j / (10.0 * 0.01) - 1.0).abs() < 0.02, "{e:?}");
    assert!(e.balance_error < 0.01, "{e:?}");
}

#[test]
fn million_undamped_steps_keep_energy_bounded() {
    let mesh = FdemMesh::from_triangulation(&structured_rectangle(0.002, 0.002, 1, 1));
    let materials = Materials::single(rock(70e9), joint(10e6));
    let params = SolverParams {
        damping_factor: 0.0,
        energy_interval: 1000,
        ..SolverParams::default()
    };
    let mut s = Solver::new(&mesh, &materials, params).unwrap();
    {
        let (vx, vy) = s.velocities_mut();
        for i in 0..vx.len() {
            vx[i] = 0.01 * (i as f64 - 2.5);
            vy[i] = 0.01 * ((i * 5 % 6) as f64 - 2.5);
        }
    }
    let mut worst = 0.0f64;
    for _ in 0..1000 {
        s.run(1000).unwrap();
        worst = worst.max(s.energy().balance_error);
    }
    assert_eq!(s.steps(), 1_000_000);
    assert!(s.broken_joints().is_empty());
    // Measured: a bounded O(Δt²) oscillation of ≈ 1e-4 (the joint parabola is not quite linear),
    // no trend over the million steps.
    assert!(worst < 5e-4, "energy drift {worst:e}");
}
