//! Coulomb friction against a platen (docs/physics.md §7.7).
//!
//! ```text
//!   v₀ →  ┌──┬──┐            stops after s = v₀²/(2μg)
//!         └──┴──┘ ─ ─ ─ ─ ─ →│
//!   ▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒▒  platen, μ
//!
//!   incline θ (gravity tilted):  slides iff tan θ > μ, then a = g (sin θ − μ cos θ)
//! ```

mod common;

use common::{Model, blocks};
use grainfrac_core::contact::{ContactParams, ContactSystem, NodalState, Platen};
use grainfrac_core::topology::FdemMesh;

const MU: f64 = 0.5;
const G: f64 = 10.0;
const DT: f64 = 2e-5;
const P_N: f64 = 1e7;

fn setup(gravity_normal: f64, p_n: f64) -> (Model, ContactSystem, [Platen; 1]) {
    let mut m = Model::new(
        &blocks(&[(0.0, 0.0, 0.4, 0.2, 4, 2)]),
        2000.0,
        1e8,
        0.25,
        1e9,
    );
    let params = ContactParams {
        penalty_pa: p_n,
        tangential_ratio: 0.1,
        friction: MU,
        skin_m: 1e-3,
    };
    let mut cs = ContactSystem::new(&m.mesh, params);
    let mut platens = [Platen::new([0.0, 1.0], [0.0, 0.0], MU)];
    // Settle under the normal part of gravity, damped, then release undamped.
    m.gravity = [0.0, -gravity_normal];
    m.damping = 2000.0;
    for _ in 0..3000 {
        m.step(&mut cs, &mut platens, DT);
    }
    m.damping = 0.0;
    (m, cs, platens)
}

#[test]
fn sliding_block_stops_after_v0_squared_over_2_mu_g() {
    let (mut m, mut cs, mut platens) = setup(G, P_N);
    let v0 = 1.0;
    m.vx.iter_mut().for_each(|v| *v += v0);
    let all = 0..m.x.len();
    let x_start = m.mean(all.clone()).0[0];
    let mut dissipated = 0.0;
    let mut stopped = None;
    for s in 0..40_000 {
        let (st, _) = m.step(&mut cs, &mut platens, DT);
        dissipated += st.friction_dissipated_j;
        let (p, v) = m.mean(all.clone());
        if v[0] <= 0.0 {
            stopped = Some((s, p[0] - x_start));
            break;
        }
    }
    let (steps, dist) = stopped.expect("the block never stopped");
    let exact = v0 * v0 / (2.0 * MU * G);
    let err = (dist - exact).abs() / exact;
    let ke0 = 0.5 * m.total_mass() * v0 * v0;
    eprintln!(
        "stopped after {steps} steps at {dist:.6e} m, v0²/(2μg) = {exact:.6e} m, error {err:.2e}; \
         friction dissipated {dissipated:.4} J/m of KE {ke0:.4} J/m"
    );
    assert!(err < 0.01, "stopping distance error {err}");
    // Friction took the kinetic energy (less what the slip springs and vibration still hold).
    assert!(
        (dissipated - ke0).abs() < 0.02 * ke0,
        "dissipated {dissipated} vs {ke0}"
    );
}

/// Tilt gravity by θ (tan θ given) at once and record the mean x position and velocity of the
/// block every step for `t` seconds.
fn incline(tan_theta: f64, t: f64) -> (Vec<f64>, Vec<f64>, f64) {
    let th = tan_theta.atan();
    let (mut m, mut cs, mut platens) = setup(G * th.cos(), P_N);
    m.gravity = [G * th.sin(), -G * th.cos()];
    let all = 0..m.x.len();
    let (mut xs, mut vs) = (Vec::new(), Vec::new());
    for _ in 0..(t / DT) as usize {
        m.step(&mut cs, &mut platens, DT);
        let (p, v) = m.mean(all.clone());
        xs.push(p[0]);
        vs.push(v[0]);
    }
    // Slip of the whole block's springs at the Coulomb cap: u = μN / Σk_t (4 bottom edges).
    let pre_slip = MU * m.total_mass() * G * th.cos() / (0.1 * P_N * 4.0);
    (xs, vs, pre_slip)
}

#[test]
fn block_on_incline_slides_iff_tan_theta_exceeds_mu() {
    let (t, n) = (0.2, (0.2 / DT) as usize);
    // Below the friction angle: the sudden tilt overshoots the springs (a few pre-slips of
    // sliding), then the block sticks and only oscillates on its slip springs.
    let (xs, _, pre) = incline(0.9 * MU, t);
    let late = &xs[n / 2..];
    let spread = late.iter().cloned().fold(f64::MIN, f64::max)
        - late.iter().cloned().fold(f64::MAX, f64::min);
    eprintln!(
        "tanθ = 0.9μ: moved {:.3e} m in all, {spread:.3e} m in the second half (pre-slip {pre:.3e} m)",
        xs[n - 1] - xs[0]
    );
    assert!(
        spread < 0.5 * pre,
        "a sticking block still moves: {spread} m"
    );
    // Above it: slides with a = g (sin θ − μ cos θ), measured between t/4 and t.
    let (xs, vs, pre) = incline(1.1 * MU, t);
    let th = (1.1 * MU).atan();
    let expected = G * (th.sin() - MU * th.cos());
    let a = (vs[n - 1] - vs[n / 4]) / ((n - 1 - n / 4) as f64 * DT);
    let err = (a - expected).abs() / expected;
    let late_move = xs[n - 1] - xs[n / 2];
    eprintln!(
        "tanθ = 1.1μ: a = {a:.5} m/s², g(sinθ − μcosθ) = {expected:.5} m/s², error {err:.2e}; \
         moved {late_move:.3e} m in the second half"
    );
    assert!(err < 0.02, "sliding acceleration error {err}");
    assert!(late_move > 10.0 * pre);
}

#[test]
fn block_sliding_on_a_fixed_block_stops_after_v0_squared_over_2_mu_g() {
    //   v₀ → ┌──┬──┐              triangle–triangle friction (Munjiza potential + slip
    //        └──┴──┘               spring per pair) instead of a platen
    //   ┌──┬──┬──┬──┬──┬──┬──┬──┐  fixed block
    //   └──┴──┴──┴──┴──┴──┴──┴──┘
    let tri = blocks(&[(0.0, -0.1, 1.2, 0.1, 12, 1), (0.1, 0.0, 0.4, 0.2, 4, 2)]);
    let mut m = Model::new(&tri, 2000.0, 1e8, 0.25, 1e9);
    let lower = 6 * 12;
    for n in 0..lower {
        m.fixed[n] = true;
    }
    let params = ContactParams {
        penalty_pa: 1e6,
        tangential_ratio: 0.1,
        friction: MU,
        skin_m: 2e-3,
    };
    let mut cs = ContactSystem::new(&m.mesh, params);
    m.gravity = [0.0, -G];
    m.damping = 2000.0;
    for _ in 0..3000 {
        m.step(&mut cs, &mut [], DT);
    }
    m.damping = 0.0;
    let upper = lower..m.x.len();
    let v0 = 1.0;
    for n in upper.clone() {
        m.vx[n] += v0;
    }
    let x_start = m.mean(upper.clone()).0[0];
    let (mut dissipated, mut stopped) = (0.0, None);
    for s in 0..40_000 {
        let (st, _) = m.step(&mut cs, &mut [], DT);
        dissipated += st.friction_dissipated_j;
        let (p, v) = m.mean(upper.clone());
        if v[0] <= 0.0 {
            stopped = Some((s, p[0] - x_start));
            break;
        }
    }
    let (steps, dist) = stopped.expect("the block never stopped");
    let exact = v0 * v0 / (2.0 * MU * G);
    let err = (dist - exact).abs() / exact;
    let ke0 = 0.5 * 2000.0 * 0.08 * v0 * v0;
    eprintln!(
        "block on block: stopped after {steps} steps at {dist:.6e} m, v0²/(2μg) = {exact:.6e} m, \
         error {err:.2e}; dissipated {dissipated:.4} of {ke0:.4} J/m"
    );
    assert!(err < 0.01, "stopping distance error {err}");
    assert!(
        (dissipated - ke0).abs() < 0.02 * ke0,
        "dissipated {dissipated} vs {ke0}"
    );
}

/// Work the bodies do on the contact, W = −Σ ½(F^{n−1} + F^n)·(x^n − x^{n−1}), against what the
/// contact books, ΔE + ΣD (stored energy, normal and slip spring, and friction dissipation), for
/// a wedge driven into a block's top face, pushed sideways, pressed deeper (the contact grows, so
/// its tangent spring stiffens) and pulled out. Returns the largest |ΔE + ΣD − W| over the run,
/// the friction dissipation, both over the largest stored energy, and the smallest D of a step
/// (J/m).
fn driven_wedge_books(sideways_m: f64, mu: f64) -> (f64, f64, f64) {
    //        ╲    ╱   wedge, tip at (0.15, 0.2), driven: down d₁, sideways s, down to d₂, out
    //   ──────╲╱──────  top face of a fixed 4 × 2 block
    let mut tri = blocks(&[(0.0, 0.0, 0.4, 0.2, 4, 2)]);
    let base = tri.points.len() as u32;
    tri.points.extend([[0.15, 0.2], [0.19, 0.26], [0.11, 0.26]]);
    tri.triangles.push([base, base + 1, base + 2]);
    tri.triangle_grain.push(1);
    tri.triangle_phase.push(0);
    let mesh = FdemMesh::from_triangulation(&tri);
    let wedge = FdemMesh::tri_nodes(mesh.n_triangles() - 1);
    let params = ContactParams {
        penalty_pa: 1e9,
        tangential_ratio: 0.1,
        friction: mu,
        skin_m: 1e-3,
    };
    let mut cs = ContactSystem::new(&mesh, params);
    let n = mesh.n_nodes();
    let (x0, y0) = (mesh.node_x.clone(), mesh.node_y.clone());
    let (dt, steps) = (1e-6, 2000);
    // The wedge's offset (m) at step s of four phases of `steps` each.
    let (d1, d2) = (2e-4, 8e-4);
    let offset = |s: usize| -> [f64; 2] {
        let f = (s % steps) as f64 / steps as f64;
        match s / steps {
            0 => [0.0, -d1 * f],
            1 => [sideways_m * f, -d1],
            2 => [sideways_m, -d1 - (d2 - d1) * f],
            _ => [sideways_m, -d2 + (d2 + 1e-4) * f],
        }
    };
    let (mut x, mut y) = (x0.clone(), y0.clone());
    let (mut vx, mut vy) = (vec![0.0; n], vec![0.0; n]);
    let (mut fx_old, mut fy_old) = (vec![0.0; n], vec![0.0; n]);
    let (mut work, mut dissipated, mut min_d) = (0.0, 0.0, f64::MAX);
    let (mut worst, mut e_max) = (0.0f64, 0.0f64);
    for s in 0..4 * steps {
        let o = offset(s);
        for &i in &wedge {
            let (nx, ny) = (x0[i] + o[0], y0[i] + o[1]);
            (vx[i], vy[i]) = ((nx - x[i]) / dt, (ny - y[i]) / dt);
            (x[i], y[i]) = (nx, ny);
        }
        let (mut fx, mut fy) = (vec![0.0; n], vec![0.0; n]);
        let st = cs.compute(
            NodalState::new(&x, &y, &vx, &vy, &mut fx, &mut fy),
            dt,
            &mut [],
        );
        for &i in &wedge {
            work -= 0.5 * ((fx_old[i] + fx[i]) * vx[i] + (fy_old[i] + fy[i]) * vy[i]) * dt;
        }
        dissipated += st.friction_dissipated_j;
        min_d = min_d.min(st.friction_dissipated_j);
        e_max = e_max.max(st.contact_energy_j);
        worst = worst.max((st.contact_energy_j + dissipated - work).abs());
        (fx_old, fy_old) = (fx, fy);
    }
    (worst / e_max, dissipated / e_max, min_d)
}

#[test]
fn a_growing_sticking_contact_closes_its_books_and_creates_no_energy() {
    // Frictionless, then sideways less than the pre-slip (the wedge sticks) and more (it slides).
    for (sideways, mu) in [(0.0, 0.0), (2e-5, MU), (2e-3, MU)] {
        let (err, dissipated, min_d) = driven_wedge_books(sideways, mu);
        eprintln!(
            "sideways {sideways:e} m, μ {mu}: books off by {err:.2e} of the largest stored \
             energy, friction dissipated {dissipated:.3e} of it, smallest step D {min_d:.3e} J/m"
        );
        assert!(
            err < 1e-5,
            "the contact's books are off by {err} of its stored energy"
        );
        assert!(min_d >= -1e-12, "friction created {min_d} J/m in one step");
        if mu > 0.0 {
            assert!(dissipated > 0.0);
        }
    }
}
