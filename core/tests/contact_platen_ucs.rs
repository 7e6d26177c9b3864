//! Platens as a UCS machine: two frictionless platens squeeze an elastic block; each platen's
//! reaction is the measured load σ·W with σ = E/(1−ν²)·ε (plane strain, docs/physics.md §8), where
//! the specimen strain ε excludes the two platen penetrations d = σℓ/p_n.
//!
//! ```text
//!   ▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒   top platen, normal ↓, moves down by u
//!     ┌──┬──┬──┬──┐
//!     │╱ │ ╲│╱ │ ╲│    H     σ = M (2u − 2d)/H,  M = E/(1−ν²)
//!     └──┴──┴──┴──┘
//!   ▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒   bottom platen, normal ↑, moves up by u
//!          W
//! ```

mod common;

use common::{Model, blocks};
use grainfrac_core::contact::{ContactParams, ContactSystem, Platen};

/// Squeeze the block (optionally cut through at mid-height by breaking every joint on that
/// line) and return the two platens' reactions and the expected load.
fn squeeze(cracked: bool, p_n: f64) -> ([f64; 2], [f64; 2], f64, f64) {
    let (w, h, nx, ny) = (0.4, 0.2, 8, 4);
    let (e, nu) = (1e8, 0.25);
    let mut m = Model::new(&blocks(&[(0.0, 0.0, w, h, nx, ny)]), 2000.0, e, nu, 1e11);
    m.damping = 1000.0;
    let params = ContactParams {
        penalty_pa: p_n,
        tangential_ratio: 0.1,
        friction: 0.0,
        skin_m: 1e-4,
    };
    let mut cs = ContactSystem::new(&m.mesh, params);
    let mut broken = 0;
    if cracked {
        for c in 0..m.mesh.n_cohesive() {
            let [p, q, _, _] = m.mesh.coh_nodes[c].map(|n| n as usize);
            if m.mesh.node_y[p] == 0.5 * h && m.mesh.node_y[q] == 0.5 * h {
                cs.activate_broken(&m.mesh, c);
                m.mesh.coh_nodes[c] = [0; 4]; // the test model's joint spring goes too
                broken += 1;
            }
        }
        assert_eq!(broken, nx);
    }
    let mut pl = [
        Platen::new([0.0, 1.0], [0.0, 0.0], 0.0),
        Platen::new([0.0, -1.0], [0.0, h], 0.0),
    ];
    let (u_final, ramp, dt) = (1e-5, 5e-3, 1e-6);
    let steps = (15e-3 / dt) as usize;
    for s in 0..steps {
        // Cosine ramp of the platen displacement, then hold.
        let t = (s as f64 * dt / ramp).min(1.0);
        let u = u_final * 0.5 * (1.0 - (std::f64::consts::PI * t).cos());
        let v = if t < 1.0 {
            u_final * 0.5 * std::f64::consts::PI / ramp * (std::f64::consts::PI * t).sin()
        } else {
            0.0
        };
        pl[0].point = [0.0, u];
        pl[0].velocity = [0.0, v];
        pl[1].point = [0.0, h - u];
        pl[1].velocity = [0.0, -v];
        m.step(&mut cs, &mut pl, dt);
    }
    let modulus = e / (1.0 - nu * nu);
    // Shortening 2u = σH/M + 2σℓ/p_n (platens) + σ h_y/(6 p_n) (the closed crack: two
    // triangles of altitude h_y across it, see `narrow`).
    let (ell, h_y) = (w / nx as f64, h / ny as f64);
    let crack = if cracked { h_y / (6.0 * p_n) } else { 0.0 };
    let sigma = 2.0 * u_final / (h / modulus + 2.0 * ell / p_n + crack);
    let uncracked = 2.0 * u_final / (h / modulus + 2.0 * ell / p_n);
    (pl[0].force, pl[1].force, sigma * w, uncracked * w)
}

#[test]
fn squeezed_block_platen_reactions_equal_plane_strain_load() {
    let (bottom, top, load, _) = squeeze(false, 1e10);
    eprintln!("load σW = {load:.6} N/m; bottom platen {bottom:?}, top platen {top:?}");
    for (f, sign) in [(bottom, -1.0), (top, 1.0)] {
        let err = (sign * f[1] - load).abs() / load;
        assert!(err < 0.01, "platen load error {err}: {f:?} vs {load}");
        assert!(
            f[0].abs() < 1e-9 * load,
            "frictionless platen took a shear {}",
            f[0]
        );
    }
    assert!(
        (bottom[1] + top[1]).abs() < 1e-6 * load,
        "platens out of balance"
    );
}

#[test]
fn load_crosses_a_closed_crack_through_contact() {
    //   ▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒
    //     ┌──┬──┬──┬──┐
    //     ├┄┄┼┄┄┼┄┄┼┄┄┤   every joint on the mid-height line broken (activate_broken):
    //     └──┴──┴──┴──┘   two separate halves, the load passes by contact across the crack
    //   ▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒
    // A soft penalty, so that the crack's closure is a visible part of the compliance.
    let (bottom, top, load, intact) = squeeze(true, 2e7);
    eprintln!(
        "cracked: load {load:.6} N/m (without the crack term {intact:.6}); platens {bottom:?}, {top:?}"
    );
    for f in [-bottom[1], top[1]] {
        let err = (f - load).abs() / load;
        assert!(err < 0.01, "load across the crack: error {err}");
    }
    // The crack's closure d = σh/(6p_n) is a visible part of the answer.
    assert!(
        load < 0.97 * intact,
        "crack compliance invisible: {load} vs {intact}"
    );
}
