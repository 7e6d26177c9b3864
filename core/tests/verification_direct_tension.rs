//! Direct tension (docs/physics.md §7.5): a bar pulled across a row of joints aligned with the load.
//!
//! ```text
//!          ↑ ↑ ↑ ↑ ↑ ↑   top copies: v_y ramped (cosine) to v
//!        ┌───────────┐
//!        │  phase 1  │   strong intraphase joints
//!        ╞═══════════╡ ← interphase joints: f_t = 5 MPa, G_I = 10 J/m² (the crack, length W)
//!        │  phase 0  │
//!        └───────────┘
//!          ▲ ▲ ▲ ▲ ▲ ▲   bottom copies: v_y = 0 (bottom-left also v_x = 0)
//!
//!   peak stress = f_t (±2 %); fracture energy = G_I·W·t (±2 %; the joint also releases the
//!   (2/3) f_t o_p it stored at its peak, checked to ±0.5 %); energy balance < 1 %
//! ```

use grainfrac_core::solver::analytical::mode_i_dissipation;
use grainfrac_core::solver::setups::{column_supports, layered_rectangle};
use grainfrac_core::solver::{
    CohesiveLaw, Control, FailureMode, Hook, Materials, PhaseMaterial, Solver, SolverParams,
    VelocityRamp,
};
use grainfrac_core::topology::BoundaryKind;

/// Records the largest reaction of one BC.
struct PeakReaction {
    bc: usize,
    peak: std::sync::Arc<std::sync::Mutex<f64>>,
}

impl Hook for PeakReaction {
    fn end_of_step(&mut self, s: &Solver) -> Control {
        let mut p = self.peak.lock().unwrap();
        *p = p.max(s.bc(self.bc).reaction_n);
        Control::Continue
    }
}

#[test]
fn direct_tension_peaks_at_ft_and_dissipates_gi_times_length() {
    let (w, h, nx, ny) = (0.01, 0.01, 5, 4);
    let mesh = layered_rectangle(w, h, nx, ny, |row| if row < ny / 2 { 0 } else { 1 });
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
    let (ft, gi) = (5e6, 10.0);
    let weak = CohesiveLaw {
        tensile_strength_pa: ft,
        cohesion_pa: 50e6,
        tan_friction: 0.577,
        fracture_energy_i_j_m2: gi,
        fracture_energy_ii_j_m2: 100.0,
    };
    let materials = Materials {
        phases: vec![phase, phase],
        phase_joints: vec![strong, strong],
        homophase: strong,
        interphase: weak,
    };
    let mut s = Solver::new(&mesh, &materials, SolverParams::default()).unwrap();
    let top = column_supports(&mut s);
    let c = (70e9f64 / 2700.0).sqrt();
    s.add_hook(VelocityRamp {
        bc: top,
        target_m_s: 0.01,
        ramp_s: 20.0 * h / c,
    });
    let peak = std::sync::Arc::new(std::sync::Mutex::new(0.0));
    s.add_hook(PeakReaction {
        bc: top,
        peak: peak.clone(),
    });
    // Opening to full breakage ≈ 5.2 µm at 0.01 m/s ≈ 0.55 ms; run 0.65 ms.
    let steps = (6.5e-4 / s.dt_s()).ceil() as u64 / 100 * 100;
    s.run(steps).unwrap();

    let interface = (0..mesh.n_cohesive())
        .filter(|&c| mesh.coh_kind[c] == BoundaryKind::Interphase)
        .count();
    assert_eq!(interface, nx);
    let broken = s.broken_joints();
    assert_eq!(broken.len(), nx, "only the interface breaks");
    assert!(broken.iter().all(|b| b.kind == BoundaryKind::Interphase));
    assert!(
        broken
            .iter()
            .all(|b| b.mode == FailureMode::ModeI && b.mode_ii_ratio < 1e-6)
    );
    // By dissipated energy (docs/physics.md §4.6): all of it went into opening, and the split
    // adds up to the fracture energy of the budget; Y-Geo's label agrees here.
    assert!(
        broken
            .iter()
            .all(|b| b.mixity < 1e-9 && b.ygeo_mode == FailureMode::ModeI)
    );
    let split: f64 = broken
        .iter()
        .map(|b| b.dissipated_j[0] + b.dissipated_j[1])
        .sum();
    assert!(
        (split / s.energy().fracture_j - 1.0).abs() < 1e-9,
        "{split} vs {:?}",
        s.energy()
    );

    let sigma_peak = *peak.lock().unwrap() / w;
    let energy = s.energy();
    let g_expected = gi * w;
    let with_peak = mode_i_dissipation(gi, ft, w / nx as f64, s.penalty_pa(), w, 1.0);
    eprintln!(
        "peak {:+.3} %, fracture vs G·W {:+.3} %, vs G·W + peak store {:+.3} %, balance {:.2e}",
        100.0 * (sigma_peak / ft - 1.0),
        100.0 * (energy.fracture_j / g_expected - 1.0),
        100.0 * (energy.fracture_j / with_peak - 1.0),
        energy.balance_error
    );
    assert!(
        (sigma_peak / ft - 1.0).abs() < 0.02,
        "peak {sigma_peak:e} Pa"
    );
    assert!(
        (energy.fracture_j / g_expected - 1.0).abs() < 0.02,
        "{energy:?}"
    );
    assert!(
        (energy.fracture_j / with_peak - 1.0).abs() < 0.005,
        "{energy:?}"
    );
    assert!(energy.balance_error < 0.01, "{energy:?}");
    assert!(energy.damping_j > 0.0 && energy.external_j > 0.0);
}
