//! Undamped, frictionless elastic impact: kinetic + strain + joint-spring + contact energy is
//! conserved to O(Δt²) (docs/physics.md §7.8).
//!
//! ```text
//!   ┌──┬──┬──┬──┐     ┌──┬──┬──┬──┐
//!   │╱ │ ╲│╱ │ ╲│     │╱ │ ╲│╱ │ ╲│ ← v₀      (block B offset upward by 0.03 m,
//!   └──┴──┴──┴──┘ gap └──┴──┴──┴──┘             so corners strike faces)
//!      block A at rest    block B
//!
//!   and a block dropped at v₀ onto a frictionless platen ▒▒▒▒▒▒▒▒
//! ```
//! The symplectic-Euler velocities live at half steps; the energy at x_n uses the
//! synchronised ½(v_{n−½} + v_{n+½}), which makes the scheme's energy error second order.

mod common;

use common::{Model, blocks};
use grainfrac_core::contact::{ContactParams, ContactSystem, Platen};

fn params() -> ContactParams {
    ContactParams {
        penalty_pa: 1e7,
        tangential_ratio: 0.1,
        friction: 0.0,
        skin_m: 2e-3,
    }
}

/// Largest |E(t) − E(0)| / E(0) over the run, and how much contact energy was stored at most.
fn two_block_impact(dt: f64) -> (f64, f64, usize) {
    let tri = blocks(&[(0.0, 0.0, 0.4, 0.2, 4, 2), (0.401, 0.03, 0.4, 0.2, 4, 2)]);
    let mut m = Model::new(&tri, 2000.0, 1e8, 0.25, 1e9);
    let n = m.x.len();
    for i in n / 2..n {
        m.vx[i] = -1.0;
    }
    let mut cs = ContactSystem::new(&m.mesh, params());
    let mut e0 = None;
    let (mut worst, mut max_contact, mut touching_steps) = (0.0f64, 0.0f64, 0);
    for _ in 0..(8e-3 / dt).round() as usize {
        let (st, e) = m.step(&mut cs, &mut [], dt);
        let e0 = *e0.get_or_insert(e);
        worst = worst.max((e - e0).abs() / e0);
        max_contact = max_contact.max(st.contact_energy_j / e0);
        touching_steps += (st.touching > 0) as usize;
    }
    // The blocks must have separated again (equal masses: B nearly stops, A takes its speed).
    let (_, va) = m.mean(0..n / 2);
    let (_, vb) = m.mean(n / 2..n);
    assert!(
        vb[0] - va[0] > 0.5,
        "no rebound: v_A = {va:?}, v_B = {vb:?}"
    );
    (worst, max_contact, touching_steps)
}

#[test]
fn two_block_impact_conserves_energy_to_second_order() {
    let (e1, c1, s1) = two_block_impact(4e-6);
    let (e2, c2, _) = two_block_impact(2e-6);
    let ratio = e1 / e2;
    eprintln!(
        "dt 4e-6: error {e1:.3e} (contact up to {c1:.2} of E, {s1} steps touching); \
         dt 2e-6: error {e2:.3e} (contact {c2:.2}); ratio {ratio:.2}"
    );
    assert!(
        c1 > 0.1,
        "the impact stored only {c1} of the energy in contact"
    );
    assert!(e1 < 1e-3, "energy error {e1}");
    assert!(
        (3.0..5.5).contains(&ratio),
        "halving dt changed the error by {ratio}"
    );
}

fn platen_drop(dt: f64, tilt: f64) -> (f64, f64) {
    let mut tri = blocks(&[(0.0, 0.0, 0.4, 0.2, 4, 2)]);
    // Tilted about the lower-left corner, lifted 1 mm: it lands on a corner, edges partly in.
    let (c, s) = (tilt.cos(), tilt.sin());
    for p in tri.points.iter_mut() {
        *p = [c * p[0] - s * p[1], s * p[0] + c * p[1] + 0.001];
    }
    let mut m = Model::new(&tri, 2000.0, 1e8, 0.25, 1e9);
    m.vy.iter_mut().for_each(|v| *v = -1.0);
    let mut cs = ContactSystem::new(&m.mesh, params());
    let mut platens = [Platen::new([0.0, 1.0], [0.0, 0.0], 0.0)];
    let (mut e0, mut worst, mut max_contact) = (None, 0.0f64, 0.0f64);
    for _ in 0..(8e-3 / dt).round() as usize {
        let (st, e) = m.step(&mut cs, &mut platens, dt);
        let e0 = *e0.get_or_insert(e);
        worst = worst.max((e - e0).abs() / e0);
        max_contact = max_contact.max(st.contact_energy_j / e0);
    }
    (worst, max_contact)
}

#[test]
fn block_dropped_on_frictionless_platen_conserves_energy_to_second_order() {
    //   flat landing            corner landing (tilted 20°)
    //   ┌──┬──┐                    ╱╲
    //   └──┴──┘ ↓ v₀              ╱  ╲ ↓ v₀
    //   ▒▒▒▒▒▒▒▒▒                 ▒▒▒▒▒▒▒▒▒
    for (tilt, min_contact) in [(0.0, 0.3), (-0.35, 0.3)] {
        let (e1, c1) = platen_drop(4e-6, tilt);
        let (e2, _) = platen_drop(2e-6, tilt);
        let ratio = e1 / e2;
        eprintln!(
            "tilt {tilt}: dt 4e-6: error {e1:.3e} (contact up to {c1:.2}); dt 2e-6: {e2:.3e}; \
             ratio {ratio:.2}"
        );
        assert!(c1 > min_contact, "contact stored only {c1} of the energy");
        assert!(e1 < 1e-3, "energy error {e1}");
        assert!(
            (3.0..5.5).contains(&ratio),
            "halving dt changed the error by {ratio}"
        );
    }
}
