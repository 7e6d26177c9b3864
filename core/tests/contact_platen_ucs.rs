//! Platens as a UCS machine: two frictionless platens squeeze an elastic block; each platen's
//! reaction is the measured load σ·W with σ = E/(1−ν²)·ε (plane strain, PHYSICS.md §8), where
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

#[test]
fn squeezed_block_platen_reactions_equal_plane_strain_load() {
    let (w, h, nx, ny) = (0.4, 0.2, 8, 4);
    let (e, nu, p_n) = (1e8, 0.25, 1e10);
    let mut m = Model::new(&blocks(&[(0.0, 0.0, w, h, nx, ny)]), 2000.0, e, nu, 1e11);
    m.damping = 1000.0;
    let params = ContactParams {
        penalty_pa: p_n,
        tangential_ratio: 0.1,
        friction: 0.0,
        skin_m: 1e-4,
    };
    let mut cs = ContactSystem::new(&m.mesh, params);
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
    // σ = M (2u − 2σℓ/p_n)/H  ⇒  σ = 2uM / (H + 2Mℓ/p_n).
    let ell = w / nx as f64;
    let sigma = 2.0 * u_final * modulus / (h + 2.0 * modulus * ell / p_n);
    let load = sigma * w;
    let (bottom, top) = (pl[0].force, pl[1].force);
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
