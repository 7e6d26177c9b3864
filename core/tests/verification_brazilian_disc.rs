//! Elastic Brazilian disc (docs/physics.md §7.4): a disc squeezed between two flat platens.
//!
//! ```text
//!                 ▁▁▁▁▁▁▁▁▁  top platen, moved down by a smooth pulse, then held;
//!                            loads and stresses averaged over the hold's last part
//!               ╱    P ↓    ╲
//!             ╱               ╲       centre: σxx = 2P/(πDt), σyy = −6P/(πDt)
//!            │  ──────●──────  │      horizontal diameter (|x| ≤ 0.6R):
//!             ╲               ╱        σxx(x) = 2P/(πDt)·[(D²−4x²)/(D²+4x²)]²  (±3 %)
//!               ╲    P ↑    ╱
//!                 ▔▔▔▔▔▔▔▔▔  bottom platen, fixed
//!   mesh: the project's disc mesher (one elastic phase, no grains), fracture off
//! ```

use grainfrac_core::Scene;
use grainfrac_core::mesh::mesh_scene;
use grainfrac_core::solver::analytical::{
    brazilian_centre, brazilian_horizontal_sxx, brazilian_sxx,
};
use grainfrac_core::solver::{Hook, Loads, Platen, Solver};
use grainfrac_core::topology::FdemMesh;

const D: f64 = 0.02;

fn disc_scene() -> Scene {
    let mut v: serde_json::Value =
        serde_json::from_str(include_str!("../../scenes/brazilian-granite.json")).unwrap();
    v["specimen"]["diameter_mm"] = (D * 1e3).into();
    v["grains"]["model"] = "none".into();
    v["mesh"]["element_size_mm"] = 0.7.into();
    let mut phase = v["phases"][1].clone();
    phase["area_fraction"] = 1.0.into();
    v["phases"] = serde_json::json!([phase]);
    v["numerics"]["fracture"] = false.into();
    // Quasi-static loading needs many steps: the largest step docs/physics.md §6 allows, and half the
    // default viscosity (which otherwise halves the critical step of this mesh).
    v["numerics"]["time_step_safety"] = 0.5.into();
    v["numerics"]["damping_factor"] = 0.5.into();
    Scene::from_value(&v).unwrap()
}

/// Top platen velocity: −v₀ sin²(πt/T) for t < T, then 0.
struct Squeeze {
    v0: f64,
    t_load: f64,
}

impl Hook for Squeeze {
    fn apply_loads(&mut self, s: &Solver, loads: &mut Loads) {
        let t = s.time_s();
        let v = if t < self.t_load {
            self.v0 * (std::f64::consts::PI * t / self.t_load).sin().powi(2)
        } else {
            0.0
        };
        loads.platens[1].velocity = [0.0, -v];
    }
}

#[test]
fn brazilian_disc_centre_and_horizontal_diameter_stresses() {
    let scene = disc_scene();
    let mesh = mesh_scene(&scene).unwrap().mesh;
    let r = D / 2.0;
    let ymin = mesh.node_y.iter().copied().fold(f64::INFINITY, f64::min);
    let ymax = mesh
        .node_y
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    let mut s = Solver::from_scene(&mesh, &scene).unwrap();
    s.add_platen(Platen::new([0.0, 1.0], [0.0, ymin], 0.0));
    let top = s.add_platen(Platen::new([0.0, -1.0], [0.0, ymax], 0.0));
    let c = (69e9f64 / 2570.0).sqrt();
    let t_load = 12.0 * D / c;
    // Diametral strain ≈ 5e-4: peak centre tension of a few MPa.
    let squeeze = 5e-4 * D;
    s.add_hook(Squeeze {
        v0: 2.0 * squeeze / t_load,
        t_load,
    });
    // Hold after the pulse and average loads and stresses over the last half pulse length
    // (several periods of the disc's lowest modes), sampled every 10 steps.
    let hold = (1.2 * t_load / s.dt_s()) as u64 / 10 * 10;
    let window = (0.5 * t_load / s.dt_s()) as u64 / 10 * 10;
    s.run(hold).unwrap();
    let nt = mesh.n_triangles();
    let (mut p, mut p_bottom, mut stress, mut samples) = (0.0, 0.0, vec![[0.0; 3]; nt], 0.0);
    for _ in 0..window / 10 {
        s.run(10).unwrap();
        // Reactions on the platens: the disc pushes the top one up and the bottom one down.
        p += s.platen(top).force[1];
        p_bottom -= s.platen(0).force[1];
        for (t, acc) in stress.iter_mut().enumerate() {
            let st = s.triangle_stress(t);
            (0..3).for_each(|k| acc[k] += st[k]);
        }
        samples += 1.0;
    }
    let (p, p_bottom) = (p / samples, p_bottom / samples);
    let stress: Vec<[f64; 3]> = stress.iter().map(|a| a.map(|v| v / samples)).collect();
    assert!(
        p > 0.0 && ((p - p_bottom) / p).abs() < 0.02,
        "loads {p:e} vs {p_bottom:e} N/m"
    );
    let centroid = |t: usize| {
        let n = FdemMesh::tri_nodes(t);
        let x = n.iter().map(|&i| s.x()[i]).sum::<f64>() / 3.0;
        let y = n.iter().map(|&i| s.y()[i]).sum::<f64>() / 3.0;
        (x, y)
    };
    // Centre: area-weighted mean over triangles within 0.1 R.
    let (sc_xx, sc_yy) = brazilian_centre(p, D, 1.0);
    let (mut sxx, mut syy, mut area) = (0.0, 0.0, 0.0);
    for t in 0..mesh.n_triangles() {
        let (x, y) = centroid(t);
        if x.hypot(y) < 0.1 * r {
            let a = mesh.triangle_area(t);
            let st = stress[t];
            sxx += a * st[0];
            syy += a * st[1];
            area += a;
        }
    }
    let (sxx, syy) = (sxx / area, syy / area);
    eprintln!(
        "P = {p:e} N/m: centre σxx {:+.2} %, σyy {:+.2} %",
        100.0 * (sxx / sc_xx - 1.0),
        100.0 * (syy / sc_yy - 1.0)
    );
    assert!((sxx / sc_xx - 1.0).abs() < 0.03, "σxx {sxx:e} vs {sc_xx:e}");
    assert!((syy / sc_yy - 1.0).abs() < 0.03, "σyy {syy:e} vs {sc_yy:e}");
    // Horizontal diameter: bins of 0.1 R, triangles within 0.05 D of it.
    let mut worst = 0.0f64;
    for bin in -6..6 {
        let (x0, x1) = (bin as f64 * 0.1 * r, (bin + 1) as f64 * 0.1 * r);
        let (mut got, mut want, mut a_sum) = (0.0, 0.0, 0.0);
        for t in 0..mesh.n_triangles() {
            let (x, y) = centroid(t);
            if x >= x0 && x < x1 && y.abs() < 0.05 * D {
                let a = mesh.triangle_area(t);
                got += a * stress[t][0];
                // The diameter's profile, plus the field's change over the band's height.
                let off_axis = brazilian_sxx(p, D, 1.0, x, y) - brazilian_sxx(p, D, 1.0, x, 0.0);
                want += a * (brazilian_horizontal_sxx(p, D, 1.0, x) + off_axis);
                a_sum += a;
            }
        }
        worst = worst.max(((got - want) / a_sum / sc_xx).abs());
    }
    eprintln!(
        "horizontal diameter: worst bin error {:.2} % of the centre value",
        100.0 * worst
    );
    assert!(worst < 0.03, "profile error {worst}");
    assert!(s.energy().balance_error < 0.01, "{:?}", s.energy());
}
