//! Joint shear under constant normal compression (docs/physics.md §7.6).
//!
//! ```text
//!            σ_n (follower pressure, ramped in, then held)
//!          ↓  ↓  ↓  ↓  ↓
//!        ┌─────┬─────┐ →  top row: every copy v_x prescribed (0, then ramped to v_s)
//!        │ ╲   │   ╱ │ →           v_y free, so the joint carries σ_n
//!        ╞═════╪═════╡    interphase joints: c = 20 MPa, φ = 30°, G_II = 100 J/m²
//!        │ ╱   │   ╲ │
//!        └─────┴─────┘    bottom row: every copy fixed
//!
//!   peak τ = c + |σ_n| tan φ (±2 %); mode II; fracture energy G_II·W (±2 %; with what the joint
//!   stored at breakage ±0.2 %); balance < 1 %
//! ```

use grainfrac_core::solver::analytical::joint_shear_strength;
use grainfrac_core::solver::setups::{boundary_edges_where, layered_rectangle};
use grainfrac_core::solver::{
    Axis, CohesiveLaw, Control, FailureMode, FollowerPressure, Hook, Loads, Materials,
    PhaseMaterial, Solver, SolverParams, VelocityBc, cosine_ramp,
};
use grainfrac_core::topology::FdemMesh;

/// Shear velocity: 0 until `start`, then a cosine ramp to `v` over `ramp`; stops the run once
/// the interface has broken.
struct Shear {
    bc: usize,
    v: f64,
    start: f64,
    ramp: f64,
    joints: usize,
}

impl Hook for Shear {
    fn apply_loads(&mut self, s: &Solver, loads: &mut Loads) {
        let t = (s.time_s() - self.start).max(0.0);
        loads.bcs[self.bc].velocity_m_s = self.v * cosine_ramp(t, self.ramp);
    }

    fn end_of_step(&mut self, s: &Solver) -> Control {
        if s.broken_joints().len() >= self.joints && s.steps() % 100 == 1 {
            Control::Stop("interface broken".into())
        } else {
            Control::Continue
        }
    }
}

#[test]
fn joint_shear_peaks_at_cohesion_plus_friction_times_normal_stress() {
    let (w, h, nx, ny) = (0.004, 0.004, 2, 2);
    let mesh = layered_rectangle(w, h, nx, ny, |row| row as u16);
    let phase = PhaseMaterial {
        density_kg_m3: 2700.0,
        youngs_modulus_pa: 70e9,
        poisson_ratio: 0.25,
    };
    let strong = CohesiveLaw {
        tensile_strength_pa: 500e6,
        cohesion_pa: 500e6,
        tan_friction: 0.6,
        fracture_energy_i_j_m2: 1e4,
        fracture_energy_ii_j_m2: 1e5,
    };
    let (c, tan_phi, gii, sigma_n) = (20e6, 30f64.to_radians().tan(), 100.0, -10e6);
    let weak = CohesiveLaw {
        tensile_strength_pa: 5e6,
        cohesion_pa: c,
        tan_friction: tan_phi,
        fracture_energy_i_j_m2: 10.0,
        fracture_energy_ii_j_m2: gii,
    };
    let materials = Materials {
        phases: vec![phase, phase],
        phase_joints: vec![strong, strong],
        homophase: strong,
        interphase: weak,
    };
    let mut s = Solver::new(&mesh, &materials, SolverParams::default()).unwrap();
    let nodes_of = |phase: u16| -> Vec<u32> {
        (0..mesh.n_triangles())
            .filter(|&t| mesh.tri_phase[t] == phase)
            .flat_map(|t| FdemMesh::tri_nodes(t).map(|n| n as u32))
            .collect()
    };
    s.add_velocity_bc(VelocityBc::new(nodes_of(0), Axis::X, 0.0));
    s.add_velocity_bc(VelocityBc::new(nodes_of(0), Axis::Y, 0.0));
    let top = s.add_velocity_bc(VelocityBc::new(nodes_of(1), Axis::X, 0.0));
    let transit = h / (70e9f64 / 2700.0).sqrt();
    s.add_hook(FollowerPressure {
        edges: boundary_edges_where(&mesh, |_, y| y > h - 1e-9),
        pressure_pa: -sigma_n,
        ramp_s: 20.0 * transit,
    });
    let shear = Shear {
        bc: top,
        v: 0.05,
        start: 40.0 * transit,
        ramp: 20.0 * transit,
        joints: 2,
    };
    // Hooks are owned by the solver; the peak reaction comes back through a shared cell.
    // The reaction is the force the BC applies to the top row, which balances the joint's.
    let peak = std::sync::Arc::new(std::sync::Mutex::new(0.0));
    struct Reader(std::sync::Arc<std::sync::Mutex<f64>>, usize);
    impl Hook for Reader {
        fn end_of_step(&mut self, s: &Solver) -> Control {
            let mut p = self.0.lock().unwrap();
            *p = p.max(s.bc(self.1).reaction_n);
            Control::Continue
        }
    }
    s.add_hook(shear);
    s.add_hook(Reader(peak.clone(), top));
    let end = s.run((5e-4 / s.dt_s()) as u64).unwrap();
    assert!(
        matches!(end, grainfrac_core::solver::RunEnd::Stopped(_)),
        "{end:?}"
    );

    let tau_peak = *peak.lock().unwrap() / w;
    let expected = joint_shear_strength(c, sigma_n, tan_phi);
    let broken = s.broken_joints();
    assert_eq!(broken.len(), 2);
    assert!(
        broken
            .iter()
            .all(|b| b.mode == FailureMode::ModeII && b.mode_ii_ratio > 0.999)
    );
    let energy = s.energy();
    // By dissipated energy: sliding took all but the compression penalty's σ_n²/(2k), which the
    // joint releases into opening when it breaks; the split adds up to the budget's fracture term.
    assert!(
        broken
            .iter()
            .all(|b| b.mixity > 0.99 && b.ygeo_mode == FailureMode::ModeII),
        "{broken:?}"
    );
    let split: f64 = broken
        .iter()
        .map(|b| b.dissipated_j[0] + b.dissipated_j[1])
        .sum();
    assert!(
        (split / energy.fracture_j - 1.0).abs() < 1e-9,
        "{split} vs {energy:?}"
    );
    eprintln!(
        "peak τ {:+.3} % of c + |σ_n| tan φ, fracture vs G_II·W {:+.3} %, balance {:.2e}",
        100.0 * (tau_peak / expected - 1.0),
        100.0 * (energy.fracture_j / (gii * w) - 1.0),
        energy.balance_error
    );
    assert!(
        (tau_peak / expected - 1.0).abs() < 0.02,
        "τ peak {tau_peak:e} vs {expected:e}"
    );
    assert!(
        (energy.fracture_j / (gii * w) - 1.0).abs() < 0.02,
        "{energy:?}"
    );
    // What the joint stored at breakage goes with it: (2/3) f_s s_p + σ_n²/(2k), k = p/h.
    let k = s.penalty_pa() / (w / nx as f64);
    let stored = 2.0 / 3.0 * expected * (2.0 * expected / k) + sigma_n * sigma_n / (2.0 * k);
    let full = (gii + stored) * w;
    assert!(
        (energy.fracture_j / full - 1.0).abs() < 0.002,
        "{energy:?} vs {full}"
    );
    assert!(energy.balance_error < 0.01, "{energy:?}");
}
