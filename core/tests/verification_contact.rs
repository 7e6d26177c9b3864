//! Contact verification (docs/physics.md §7.7, §7.8) through the solver's contact stage.
//!
//! ```text
//!   friction: block sliding on a platen        incline: gravity tilted by θ
//!        v₀ →  ┌──────┐                              g ↙ (g sinθ, −g cosθ)
//!              └──────┘  μ                       ┌──────┐  slides iff tan θ > μ
//!     ▔▔▔▔▔▔▔▔▔▔▔▔▔▔▔▔▔▔▔▔▔▔ platen          ▔▔▔▔▔▔▔▔▔▔▔▔▔▔▔▔
//!   stops after v₀²/(2μg)
//!
//!   elastic impact (no damping, no friction):   fragments: every joint weak, compressed
//!     ┌────┐ →  ← ┌────┐   two blocks            ▁▁▁▁▁▁ platen ↓
//!     └────┘      └────┘                         ▒▒▒▒▒▒ breaks up, still carries load
//!   K + strain + contact constant                ▔▔▔▔▔▔ platen
//! ```

use grainfrac_core::solver::analytical::friction_stopping_distance;
use grainfrac_core::solver::setups::nodes_where;
use grainfrac_core::solver::{
    CohesiveLaw, Hook, Loads, Materials, PhaseMaterial, Platen, Solver, SolverParams, cosine_ramp,
};
use grainfrac_core::topology::{FdemMesh, Triangulation, structured_rectangle};

fn materials(ft: f64, g: f64) -> Materials {
    Materials::single(
        PhaseMaterial {
            density_kg_m3: 2700.0,
            youngs_modulus_pa: 70e9,
            poisson_ratio: 0.25,
        },
        CohesiveLaw {
            tensile_strength_pa: ft,
            cohesion_pa: 2.0 * ft,
            tan_friction: 0.6,
            fracture_energy_i_j_m2: g,
            fracture_energy_ii_j_m2: 10.0 * g,
        },
    )
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// A 2 mm × 1 mm block (cells 0.5 mm) resting on a horizontal platen (y = 0) with friction μ,
/// gravity `g`.
fn block_on_platen(mu: f64, g: [f64; 2]) -> Solver {
    let mesh = FdemMesh::from_triangulation(&structured_rectangle(0.002, 0.001, 4, 2));
    let params = SolverParams {
        gravity_m_s2: g,
        energy_interval: 10,
        ..SolverParams::default()
    };
    let mut s = Solver::new(&mesh, &materials(50e6, 100.0), params).unwrap();
    // Start at the static sinking d = σℓ/p_n under the block's weight (σ = ρ g_n H), so that
    // the undamped block-on-penalty bounce is not excited.
    let (rho, height, edge) = (2700.0, 0.001, 0.0005);
    let sink = rho * (-g[1]) * height * edge / s.default_contact_params().penalty_pa;
    s.add_platen(Platen::new([0.0, 1.0], [0.0, sink], mu));
    s
}

#[test]
fn friction_stopping_distance_is_v0_squared_over_2_mu_g() {
    let (mu, g, v0) = (0.5, 1e5, 1.0);
    let mut s = block_on_platen(mu, [0.0, -g]);
    s.velocities_mut().0.iter_mut().for_each(|v| *v = v0);
    let x0 = mean(s.x());
    let mut stopped_at = None;
    for _ in 0..200_000 {
        s.step().unwrap();
        if mean(s.velocities().0) <= 0.0 {
            stopped_at = Some(mean(s.x()) - x0);
            break;
        }
    }
    let distance = stopped_at.expect("the block must stop");
    let expected = friction_stopping_distance(v0, mu, g);
    eprintln!(
        "stopping distance {:+.3} %",
        100.0 * (distance / expected - 1.0)
    );
    assert!(
        (distance / expected - 1.0).abs() < 0.01,
        "{distance:e} vs {expected:e} m"
    );
    let e = s.energy();
    assert!(e.friction_j > 0.9 * s.initial_energy_j(), "{e:?}");
    assert!(e.balance_error < 0.01, "{e:?}");
}

/// Mass-weighted mean x velocity of the block at `t1` and `t2` (s) with gravity tilted by θ.
fn incline_velocities(mu: f64, theta: f64, g: f64, t1: f64, t2: f64) -> (f64, f64) {
    let mut s = block_on_platen(mu, [g * theta.sin(), -g * theta.cos()]);
    let mass: f64 = s.masses().iter().sum();
    let mean_v = |s: &Solver| {
        s.velocities()
            .0
            .iter()
            .zip(s.masses())
            .map(|(v, m)| v * m)
            .sum::<f64>()
            / mass
    };
    s.run((t1 / s.dt_s()) as u64).unwrap();
    let v1 = mean_v(&s);
    s.run(((t2 - t1) / s.dt_s()) as u64).unwrap();
    assert!(s.energy().balance_error < 0.01, "{:?}", s.energy());
    (v1, mean_v(&s))
}

#[test]
fn incline_slides_iff_tan_theta_exceeds_mu() {
    // The elastic block needs a few shear-wave transits (≈ 1 µs) before its base slides as a
    // whole (the pre-slip); the acceleration after that is the rigid-block answer.
    let (mu, g, t1, t2): (f64, f64, f64, f64) = (0.5, 1e5, 5e-6, 2e-5);
    let theta = (1.2 * mu).atan();
    let (v1, v2) = incline_velocities(mu, theta, g, t1, t2);
    let a = (v2 - v1) / (t2 - t1);
    let expected = g * (theta.sin() - mu * theta.cos());
    eprintln!(
        "incline acceleration {:+.3} % of g (sin θ − μ cos θ)",
        100.0 * (a / expected - 1.0)
    );
    assert!(
        (a / expected - 1.0).abs() < 0.02,
        "{a:e} vs {expected:e} m/s²"
    );
    let theta = (0.8 * mu).atan();
    let (v1, v2) = incline_velocities(mu, theta, g, t1, t2);
    let scale = g * theta.sin() * t2;
    assert!(
        v1.abs() < 1e-3 * scale && v2.abs() < 1e-3 * scale,
        "sticks: {v1:e}, {v2:e} m/s"
    );
}

/// Two 2 × 1 mm blocks, 0.1 mm apart, as one mesh.
fn two_blocks() -> FdemMesh {
    let a = structured_rectangle(0.002, 0.001, 4, 2);
    let mut tri = Triangulation::default();
    for (shift, block) in [(0.0, &a), (0.0021, &a)] {
        let base = tri.points.len() as u32;
        tri.points
            .extend(block.points.iter().map(|p| [p[0] + shift, p[1]]));
        tri.triangles
            .extend(block.triangles.iter().map(|t| t.map(|v| v + base)));
        tri.triangle_grain.extend(&block.triangle_grain);
        tri.triangle_phase.extend(&block.triangle_phase);
    }
    FdemMesh::from_triangulation(&tri)
}

#[test]
fn undamped_elastic_impact_conserves_energy() {
    let mesh = two_blocks();
    let params = SolverParams {
        damping_factor: 0.0,
        fracture: false,
        contact_friction: 0.0,
        energy_interval: 10,
        ..SolverParams::default()
    };
    let mut s = Solver::new(&mesh, &materials(50e6, 100.0), params).unwrap();
    s.activate_contact_now();
    {
        let (vx, _) = s.velocities_mut();
        for i in 0..mesh.n_nodes() {
            vx[i] = if mesh.node_x[i] < 0.00205 { 5.0 } else { -5.0 };
        }
    }
    let left = nodes_where(&mesh, |x, _| x < 0.00205);
    let mut worst = 0.0f64;
    let mut touched = false;
    // 0.05 mm to close at 10 m/s relative: 5 µs; run 40 µs (contact, rebound, separation).
    let steps = (4e-5 / s.dt_s()) as u64 / 10 * 10;
    for _ in 0..steps / 10 {
        s.run(10).unwrap();
        worst = worst.max(s.energy().balance_error);
        touched |= s.last_contact().touching > 0;
    }
    assert!(touched, "the blocks must meet");
    let v_left = left
        .iter()
        .map(|&n| s.velocities().0[n as usize])
        .sum::<f64>()
        / left.len() as f64;
    let e = s.energy();
    let e0 = s.initial_energy_j();
    eprintln!("impact: worst balance {worst:.2e}, left block now {v_left:+.3} m/s, E0 {e0:e} J");
    assert!(v_left < -4.0, "the left block must bounce back: {v_left}");
    assert!(worst < 0.01, "energy not conserved: {worst:e}, {e:?}");
    assert!(e.damping_j == 0.0 && e.friction_j.abs() <= 1e-12 * e0 && e.fracture_j == 0.0);
}

/// Moves the top platen down at `v` after a cosine ramp over `ramp` s.
struct Press {
    platen: usize,
    v: f64,
    ramp: f64,
}

impl Hook for Press {
    fn apply_loads(&mut self, s: &Solver, loads: &mut Loads) {
        let f = cosine_ramp(s.time_s(), self.ramp);
        loads.platens[self.platen].velocity = [0.0, -self.v * f];
    }
}

#[test]
fn fully_fragmented_specimen_under_compression_stays_finite_and_carries_load() {
    let (w, h) = (0.01, 0.02);
    let mesh = FdemMesh::from_triangulation(&structured_rectangle(w, h, 5, 10));
    // Joints so weak that the specimen falls apart almost at once.
    let mut s = Solver::new(&mesh, &materials(0.05e6, 0.001), SolverParams::default()).unwrap();
    s.add_platen(Platen::new([0.0, 1.0], [0.0, 0.0], 0.5));
    let top = s.add_platen(Platen::new([0.0, -1.0], [0.0, h], 0.5));
    s.add_hook(Press {
        platen: top,
        v: 1.0,
        ramp: 2e-6,
    });
    let steps = (3e-5 / s.dt_s()) as u64 / 100 * 100;
    s.run(steps).unwrap();
    let broken = s.broken_joints().len() as f64 / mesh.n_cohesive() as f64;
    let e = s.energy();
    let load = s.platen(top).force[1];
    eprintln!(
        "fragmented: {:.0} % broken, platen load {load:e} N/m, {e:?}",
        100.0 * broken
    );
    assert!(broken > 0.3, "the specimen must fragment: {broken}");
    assert!(s.x().iter().chain(s.y()).all(|v| v.is_finite()));
    assert!(load > 0.0, "the fragments still carry the platen");
    // No fragment falls through a platen.
    let top_y = s.platen(top).point[1];
    let margin = 0.05 * h / 10.0;
    assert!(s.y().iter().all(|&y| y > -margin && y < top_y + margin));
    assert!(e.balance_error < 0.02, "{e:?}");
}
