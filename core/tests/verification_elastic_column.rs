//! Elastic column (docs/physics.md §7.2, §8): uniaxial compression of a jointed column, fracture off.
//!
//! ```text
//!          v(t) = v₀ sin²(πt/T), then 0         top copies: prescribed v_y
//!        ┌──────────────┐  ↓ ↓ ↓ ↓
//!        │ ╲  │ ╱  │ ╲  │   sides free: lateral strain ε_xx from the mean x of the side nodes
//!        │────┼────┼────│
//!    H   │ ╱  │ ╲  │ ╱  │   plane strain: slope M = σ/ε_yy = E/(1−ν²),
//!        │────┼────┼────│                 lateral ratio ν' = −ε_xx/ε_yy = ν/(1−ν)
//!        │ ╲  │ ╱  │ ╲  │   joints on every edge add 2Δx/(pΔy) to 1/M
//!        └──────────────┘
//!        ▲    ▲    ▲    ▲   bottom copies: v_y = 0; bottom-left corner also v_x = 0
//!                  W
//! ```

use grainfrac_core::solver::analytical::{remove_joint_compliance, uniaxial_equivalents};
use grainfrac_core::solver::setups::{column_supports, nodes_where};
use grainfrac_core::solver::{
    CohesiveLaw, Hook, Loads, Materials, PhaseMaterial, Solver, SolverParams,
};
use grainfrac_core::topology::{FdemMesh, structured_rectangle};

const E: f64 = 70e9;
const NU: f64 = 0.25;
const W: f64 = 0.01;
const H: f64 = 0.02;
const NX: usize = 5;
const NY: usize = 10;

/// A smooth velocity pulse on one BC: v₀ sin²(πt/T) for t < T, then 0 (displacement v₀T/2).
struct Pulse {
    bc: usize,
    v0: f64,
    t_load: f64,
}

impl Hook for Pulse {
    fn apply_loads(&mut self, s: &Solver, loads: &mut Loads) {
        let t = s.time_s();
        loads.bcs[self.bc].velocity_m_s = if t < self.t_load {
            self.v0 * (std::f64::consts::PI * t / self.t_load).sin().powi(2)
        } else {
            0.0
        };
    }
}

/// Measured (M_app, ν'_app) of the column and the penalty.
fn measure(penalty_factor: f64) -> (f64, f64, f64) {
    let mesh = FdemMesh::from_triangulation(&structured_rectangle(W, H, NX, NY));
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
    let params = SolverParams {
        penalty_factor,
        fracture: false,
        ..SolverParams::default()
    };
    let mut s = Solver::new(&mesh, &Materials::single(phase, joint), params).unwrap();
    let eps = 1e-9;
    let top = column_supports(&mut s);
    let c = (E / 2700.0).sqrt();
    let t_load = 20.0 * H / c;
    let strain = 1e-4;
    s.add_hook(Pulse {
        bc: top,
        v0: -2.0 * strain * H / t_load,
        t_load,
    });
    let total = (3.0 * t_load / s.dt_s()) as u64;
    let window = total / 5;
    s.run(total - window).unwrap();
    let left = nodes_where(&mesh, |x, _| x < eps);
    let right = nodes_where(&mesh, |x, _| x > W - eps);
    let top_nodes = nodes_where(&mesh, |_, y| y > H - eps);
    let mean = |v: &[f64], nodes: &[u32]| {
        nodes.iter().map(|&n| v[n as usize]).sum::<f64>() / nodes.len() as f64
    };
    let (mut sig, mut exx, mut eyy) = (0.0, 0.0, 0.0);
    for _ in 0..window {
        s.step().unwrap();
        sig += s.bc(top).reaction_n / W;
        exx += (mean(s.x(), &right) - mean(s.x(), &left) - W) / W;
        eyy += (mean(s.y(), &top_nodes) - H) / H;
    }
    let (sig, exx, eyy) = (
        sig / window as f64,
        exx / window as f64,
        eyy / window as f64,
    );
    assert!(s.energy().balance_error < 0.01, "{:?}", s.energy());
    (sig / eyy, -exx / eyy, s.penalty_pa())
}

#[test]
fn elastic_column_recovers_e_and_nu_after_joint_compliance_correction() {
    let (m_app, nu_app, p) = measure(20.0);
    // Without the correction the modulus is visibly low (docs/physics.md §4: ≈ −9 % at p/E = 10).
    let (e_raw, _) = uniaxial_equivalents(m_app, nu_app);
    assert!(e_raw < 0.95 * E, "joint compliance should show: {e_raw:e}");
    let m = remove_joint_compliance(m_app, p, (W / NX as f64) / (H / NY as f64));
    let nu_prime = nu_app * m / m_app;
    let (e, nu) = uniaxial_equivalents(m, nu_prime);
    eprintln!(
        "p/E = 20: M_app {m_app:e}, E {e:e} ({:+.3} %), ν {nu:.4}",
        100.0 * (e / E - 1.0)
    );
    assert!((e / E - 1.0).abs() < 0.01, "E = {e:e}");
    assert!((nu / NU - 1.0).abs() < 0.01, "ν = {nu}");
}

#[test]
fn elastic_column_stiff_penalty_returns_input_e_and_nu() {
    // docs/physics.md §8: with penalty_factor ≥ 1000 the uniaxial-stress equivalents of the raw
    // plane-strain measurements give the input E within 2 % and ν within 0.02.
    let (m_app, nu_app, _) = measure(1000.0);
    let (e, nu) = uniaxial_equivalents(m_app, nu_app);
    eprintln!(
        "p/E = 1000: E {e:e} ({:+.3} %), ν {nu:.4}",
        100.0 * (e / E - 1.0)
    );
    assert!((e / E - 1.0).abs() < 0.02, "E = {e:e}");
    assert!((nu - NU).abs() < 0.02, "ν = {nu}");
}
