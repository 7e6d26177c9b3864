//! Bar wave (docs/physics.md §7.3): a velocity step v₀ at the left end of a long bar (ν = 0).
//!
//! ```text
//!   v₀ →│▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒│  free end
//!       │<-------- L/2 -------->|                     │
//!       x = 0            stress gauge column      x = L: free-end velocity gauge
//!
//!   front speed c = √(M_app/ρ), M = E (ν = 0) softened by the joints: 1/M_app = 1/E + 2Δy/(pΔx)
//!   stress behind the front σ = −ρ c v₀ (compression); the free end jumps to 2v₀ at t = L/c
//! ```

use grainfrac_core::solver::analytical::{joint_compliant_modulus, wave_stress};
use grainfrac_core::solver::setups::nodes_where;
use grainfrac_core::solver::{
    Axis, CohesiveLaw, Materials, PhaseMaterial, Solver, SolverParams, VelocityBc,
};
use grainfrac_core::topology::{FdemMesh, structured_rectangle};

#[test]
fn bar_wave_arrives_at_l_over_c_with_amplitude_rho_c_v0() {
    let (l, h, nx, ny) = (0.2, 0.002, 200, 2);
    let (e, rho, v0) = (70e9, 2700.0, 1.0);
    let mesh = FdemMesh::from_triangulation(&structured_rectangle(l, h, nx, ny));
    let phase = PhaseMaterial {
        density_kg_m3: rho,
        youngs_modulus_pa: e,
        poisson_ratio: 0.0,
    };
    let joint = CohesiveLaw {
        tensile_strength_pa: 5e6,
        cohesion_pa: 20e6,
        tan_friction: 0.6,
        fracture_energy_i_j_m2: 10.0,
        fracture_energy_ii_j_m2: 100.0,
    };
    let params = SolverParams {
        penalty_factor: 100.0,
        damping_factor: 0.2,
        fracture: false,
        ..SolverParams::default()
    };
    let mut s = Solver::new(&mesh, &Materials::single(phase, joint), params).unwrap();
    let eps = 1e-9;
    s.add_velocity_bc(VelocityBc::new(
        nodes_where(&mesh, |x, _| x < eps),
        Axis::X,
        v0,
    ));
    let far = nodes_where(&mesh, |x, _| x > l - eps);
    let (dx, dy) = (l / nx as f64, h / ny as f64);
    let m_app = joint_compliant_modulus(e, s.penalty_pa(), dy / dx);
    let c = (m_app / rho).sqrt();
    // Gauge: the column of cells [L/2, L/2 + Δx]; its centroids average at L/2 + Δx/2.
    let gauge: Vec<usize> = (0..mesh.n_triangles())
        .filter(|&t| {
            let xc = FdemMesh::tri_nodes(t)
                .iter()
                .map(|&n| mesh.node_x[n])
                .sum::<f64>()
                / 3.0;
            xc > l / 2.0 && xc < l / 2.0 + dx
        })
        .collect();
    let x_gauge = l / 2.0 + dx / 2.0;
    let steps = (1.4 * l / c / s.dt_s()) as u64;
    let mut history = Vec::with_capacity(steps as usize);
    for _ in 0..steps {
        s.step().unwrap();
        let sxx = gauge.iter().map(|&t| s.triangle_stress(t)[0]).sum::<f64>() / gauge.len() as f64;
        let vend = far
            .iter()
            .map(|&n| s.velocities().0[n as usize])
            .sum::<f64>()
            / far.len() as f64;
        history.push((s.time_s(), sxx, vend));
    }
    let sigma = wave_stress(rho, c, v0);
    // Arrival: the first crossing of half the expected jump.
    let t_stress = history.iter().find(|h| -h.1 > 0.5 * sigma).unwrap().0;
    let t_end = history.iter().find(|h| h.2 > v0).unwrap().0;
    let plateau: Vec<f64> = history
        .iter()
        .filter(|h| h.0 > 0.7 * l / c && h.0 < 1.3 * l / c)
        .map(|h| -h.1)
        .collect();
    let amplitude = plateau.iter().sum::<f64>() / plateau.len() as f64;
    eprintln!(
        "gauge arrival {:+.3} %, end arrival {:+.3} %, amplitude {:+.3} %",
        100.0 * (t_stress * c / x_gauge - 1.0),
        100.0 * (t_end * c / l - 1.0),
        100.0 * (amplitude / sigma - 1.0)
    );
    assert!(
        (t_stress * c / x_gauge - 1.0).abs() < 0.02,
        "gauge arrival {t_stress:e} s"
    );
    assert!(
        (t_end * c / l - 1.0).abs() < 0.02,
        "end arrival {t_end:e} s"
    );
    assert!(
        (amplitude / sigma - 1.0).abs() < 0.02,
        "amplitude {amplitude:e} vs {sigma:e} Pa"
    );
    assert!(s.energy().balance_error < 0.01, "{:?}", s.energy());
}
