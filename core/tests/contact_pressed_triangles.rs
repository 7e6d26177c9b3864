//! Two triangles pressed together at a pressure σ (docs/physics.md §5, Munjiza 2004 ch. 2).
//!
//! ```text
//!          apex (L/2, H − d)
//!            /\        B, pushed down by σ·L
//!           /  \
//!   y = −d ‾‾‾‾‾‾‾‾     ← B's base has sunk d into A
//!   y = 0  ________     ← A's top edge
//!           \  /
//!            \/        A, held
//!          apex (L/2, −H)
//! ```
//! Flat contact, equal altitudes H: σ = 3 p_n d (2/H), so d = σH/(6 p_n) (see `narrow`).

use grainfrac_core::contact::narrow::{
    PairContact, Tri, may_overlap, node_stiffness_bound, triangle_pair,
};

const P_N: f64 = 1e10;
const L: f64 = 0.1;
const H: f64 = 0.08;

fn pair(d: f64) -> (Tri, Tri) {
    let a = [[0.0, 0.0], [L / 2.0, -H], [L, 0.0]];
    let b = [[0.0, -d], [L, -d], [L / 2.0, H - d]];
    (a, b)
}

fn push_on_b(d: f64) -> f64 {
    let (a, b) = pair(d);
    let c = triangle_pair(&a, &b, P_N);
    c.fb.iter().map(|f| f[1]).sum()
}

#[test]
fn equilibrium_penetration_matches_sigma_h_over_6pn() {
    for sigma in [1e6, 1e7, 5e7] {
        // Bisection on d for push(d) = σL (the push grows monotonically with d).
        let (mut lo, mut hi) = (0.0, 1e-2 * H);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if push_on_b(mid) < sigma * L {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let d = 0.5 * (lo + hi);
        let exact = sigma * H / (6.0 * P_N);
        let err = (d - exact).abs() / exact;
        eprintln!("σ = {sigma:e} Pa: d = {d:.6e} m, σH/(6p_n) = {exact:.6e} m, error {err:.2e}");
        assert!(err < 0.02, "penetration error {err}");
    }
}

fn net_force_and_moment(a: &Tri, b: &Tri) -> ([f64; 2], f64, f64) {
    let c = triangle_pair(a, b, P_N);
    let (mut f, mut m, mut scale) = ([0.0; 2], 0.0, 0.0);
    for (t, forces) in [(a, &c.fa), (b, &c.fb)] {
        for i in 0..3 {
            f[0] += forces[i][0];
            f[1] += forces[i][1];
            m += t[i][0] * forces[i][1] - t[i][1] * forces[i][0];
            scale += forces[i][0].hypot(forces[i][1]);
        }
    }
    (f, m, scale)
}

#[test]
fn forces_are_equal_and_opposite_with_zero_net_moment() {
    // The aligned case and a set of rotated, shifted, skewed overlaps.
    let (a, b) = pair(1e-4);
    let (f, m, s) = net_force_and_moment(&a, &b);
    assert!(s > 0.0);
    assert!(
        f[0].abs() < 1e-12 * s && f[1].abs() < 1e-12 * s,
        "{f:?} vs {s}"
    );
    assert!(m.abs() < 1e-12 * s * L, "moment {m}");
    let mut seed = 1u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut tested = 0;
    for _ in 0..200 {
        let (th, sx, sy) = (rnd() * 6.3, 0.3 * rnd() - 0.15, 0.1 * rnd() - 0.05);
        let (cs, sn) = (th.cos(), th.sin());
        let b: Tri = [[0.0, 0.0], [0.09, 0.01], [0.03, 0.07]].map(|p| {
            [
                0.5 + sx + cs * p[0] - sn * p[1],
                0.5 + sy + sn * p[0] + cs * p[1],
            ]
        });
        let a: Tri = [[0.45, 0.45], [0.6, 0.47], [0.5, 0.56]];
        let (f, m, s) = net_force_and_moment(&a, &b);
        if s == 0.0 {
            continue;
        }
        tested += 1;
        assert!(
            f[0].abs() < 1e-12 * s && f[1].abs() < 1e-12 * s,
            "{f:?} vs {s}"
        );
        assert!(m.abs() < 1e-12 * s, "moment {m} vs {s}");
    }
    assert!(tested > 50, "only {tested} overlapping cases");
}

#[test]
fn force_is_the_gradient_of_the_contact_energy() {
    // Central differences of E_A + E_B against every node force of a generic overlap.
    let a: Tri = [[0.0, 0.0], [0.1, 0.01], [0.03, 0.08]];
    let b: Tri = [[0.05, 0.05], [0.14, 0.03], [0.11, 0.12]];
    let c = triangle_pair(&a, &b, P_N);
    assert!(c.touching);
    let h = 1e-7;
    for (which, forces) in [(0, c.fa), (1, c.fb)] {
        for i in 0..3 {
            for d in 0..2 {
                let energy = |delta: f64| {
                    let (mut aa, mut bb) = (a, b);
                    if which == 0 {
                        aa[i][d] += delta;
                    } else {
                        bb[i][d] += delta;
                    }
                    triangle_pair(&aa, &bb, P_N).energy_j
                };
                let fd = -(energy(h) - energy(-h)) / (2.0 * h);
                let scale = forces.iter().map(|f| f[0].hypot(f[1])).fold(0.0, f64::max);
                assert!(
                    (fd - forces[i][d]).abs() < 1e-5 * scale,
                    "node {which}.{i} dir {d}: force {} vs −dE/dx {fd}",
                    forces[i][d]
                );
            }
        }
    }
}

#[test]
fn nodal_stiffness_stays_below_the_time_step_bound() {
    // Finite-difference diagonal stiffness −∂f_i/∂x_i of every node over many random overlaps,
    // against node_stiffness_bound (the number the solver's stable Δt uses).
    let mut seed = 5u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let (mut worst, mut tested) = (0.0f64, 0);
    for _ in 0..300 {
        let (th, sx, sy) = (rnd() * 6.3, 0.1 * rnd() - 0.05, 0.1 * rnd() - 0.05);
        let (cs, sn) = (th.cos(), th.sin());
        let s = 0.5 + rnd();
        let b: Tri = [[0.0, 0.0], [0.09, 0.01], [0.03, 0.07]].map(|p| {
            [
                0.5 + sx + s * (cs * p[0] - sn * p[1]),
                0.5 + sy + s * (sn * p[0] + cs * p[1]),
            ]
        });
        let a: Tri = [[0.45, 0.45], [0.6, 0.47], [0.5, 0.56]];
        if !triangle_pair(&a, &b, P_N).touching {
            continue;
        }
        tested += 1;
        let bound = node_stiffness_bound(&a, P_N).max(node_stiffness_bound(&b, P_N));
        let h = 1e-8;
        for i in 0..3 {
            for d in 0..2 {
                let f = |delta: f64| {
                    let mut aa = a;
                    aa[i][d] += delta;
                    triangle_pair(&aa, &b, P_N).fa[i][d]
                };
                let k = -(f(h) - f(-h)) / (2.0 * h);
                worst = worst.max(k / bound);
            }
        }
    }
    eprintln!("{tested} overlaps: largest diagonal stiffness = {worst:.3} × bound");
    assert!(tested > 50);
    assert!(worst <= 1.0, "stiffness {worst} × the bound");
    assert!(worst > 0.05, "the bound is uselessly loose: {worst}");
}

#[test]
fn overlap_area_matches_the_analytic_intersections() {
    use grainfrac_core::contact::narrow::{area_coordinates, overlap_area, twice_area};
    let area_of = |c: &Tri, t: &Tri| {
        let a2 = twice_area(t);
        overlap_area(&c.map(|p| area_coordinates(t, a2, p)), a2)
    };
    let unit: Tri = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
    let shift = |t: &Tri, dx: f64, dy: f64| t.map(|p| [p[0] + dx, p[1] + dy]);
    // The unit right triangle against itself moved by (¼, ¼): the common part is the right
    // triangle with legs ½, area ⅛.
    let moved = shift(&unit, 0.25, 0.25);
    // A star of David: the triangle and its point reflection through the centroid share a
    // hexagon of 2/3 of the triangle's area.
    let eq: Tri = [[0.0, 0.0], [1.0, 0.0], [0.5, 3f64.sqrt() / 2.0]];
    let g = [0.5, 3f64.sqrt() / 6.0];
    let star = eq.map(|p| [2.0 * g[0] - p[0], 2.0 * g[1] - p[1]]);
    let star = [star[0], star[1], star[2]];
    let eq_area = 3f64.sqrt() / 4.0;
    let cases: [(&str, Tri, Tri, f64); 5] = [
        ("itself", unit, unit, 0.5),
        ("moved by (1/4, 1/4)", unit, moved, 0.125),
        ("disjoint", unit, shift(&unit, 2.0, 0.0), 0.0),
        (
            "inside",
            shift(&unit.map(|p| [0.25 * p[0], 0.25 * p[1]]), 0.1, 0.1),
            unit,
            1.0 / 32.0,
        ),
        ("star of David", eq, star, 2.0 / 3.0 * eq_area),
    ];
    for (what, c, t, want) in cases {
        for (got, way) in [(area_of(&c, &t), "C in T"), (area_of(&t, &c), "T in C")] {
            assert!(
                (got - want).abs() < 1e-14,
                "{what}, {way}: {got} against {want}"
            );
        }
    }
}

#[test]
fn triangles_sharing_a_platen_row_store_no_spurious_energy() {
    // Two triangles from a granite UCS run after the crack between them reached the top
    // platen: both top edges lie on the gripped row (y equal to the bit), and their corners
    // there are 5.6 nm apart, so they overlap in a sliver of about 10⁻¹⁷ m². The area used to
    // come from ½∮ x·n ds over the contact segments, which counted the shared piece of line
    // twice: 29 J and a 5·10⁴ N force for one step.
    const P: f64 = 3e11;
    let y = 0.04992046843882071;
    let a: Tri = [
        [0.015542396282834018, y],
        [0.016173335350637398, 0.04942292736685522],
        [0.016160729432066822, y],
    ];
    let b: Tri = [
        [0.016577317952824373, y],
        [0.016160723850201487, y],
        [0.01661184735103742, 0.04944275635008045],
    ];
    let c = triangle_pair(&a, &b, P);
    // φ ≤ 1 on both sides, over less than 10⁻¹⁶ m².
    assert!(c.energy_j < 2.0 * P * 1e-16, "{} J", c.energy_j);
    let fmax =
        c.fa.iter()
            .chain(c.fb.iter())
            .map(|f| f[0].hypot(f[1]))
            .fold(0.0, f64::max);
    assert!(fmax < 1.0, "{fmax} N");
    // No origin in the energy: the pair moved next to the origin stores the same.
    let near = |t: &Tri| t.map(|p| [p[0] - 0.016, p[1] - 0.0499]);
    let moved = triangle_pair(&near(&a), &near(&b), P);
    assert!(
        (moved.energy_j - c.energy_j).abs() < 1e-9,
        "{} against {} J",
        moved.energy_j,
        c.energy_j
    );
}

/// Counter-clockwise copy of a triangle given in either orientation.
fn ccw(t: Tri) -> Tri {
    let a2 = (t[1][0] - t[0][0]) * (t[2][1] - t[0][1]) - (t[2][0] - t[0][0]) * (t[1][1] - t[0][1]);
    if a2 < 0.0 { [t[0], t[2], t[1]] } else { t }
}

proptest::proptest! {
    // Cheap cases, many of them; a fixed generator seed keeps CI reproducible.
    #![proptest_config(proptest::prelude::ProptestConfig {
        cases: 4096,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20_261_222),
        failure_persistence: None,
        ..proptest::prelude::ProptestConfig::default()
    })]
    /// The contact step skips a pair that `may_overlap` rejects, so that must be exact: every
    /// rejected pair gets nothing from `triangle_pair` (no force, no energy, not touching), and
    /// every touching pair passes.
    #[test]
    fn the_separating_axis_filter_rejects_only_pairs_that_carry_nothing(
        c in proptest::array::uniform6(-1.0f64..1.0),
        d in proptest::array::uniform6(-1.0f64..1.0),
    ) {
        let a = ccw([[c[0], c[1]], [c[2], c[3]], [c[4], c[5]]]);
        let b = ccw([[d[0], d[1]], [d[2], d[3]], [d[4], d[5]]]);
        let contact = triangle_pair(&a, &b, P_N);
        if !may_overlap(&a, &b) {
            proptest::prop_assert_eq!(contact, PairContact::default());
        }
        if contact.touching {
            proptest::prop_assert!(may_overlap(&a, &b));
        }
        proptest::prop_assert_eq!(may_overlap(&a, &b), may_overlap(&b, &a));
    }
}

#[test]
fn the_separating_axis_filter_parts_a_split_fan_and_keeps_an_overlap() {
    // Two triangles of a fan around the origin, 1 nm apart at the vertex: their boxes overlap,
    // the triangles do not.
    let a = [[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]];
    let b = [[-1e-9, 0.0], [-0.5, 1.0], [-1.0, 0.0]];
    assert!(!may_overlap(&a, &b));
    // Pushed 1 µm into each other, they do.
    let b_in = b.map(|p| [p[0] + 1e-6, p[1]]);
    assert!(may_overlap(&a, &b_in));
    assert!(triangle_pair(&a, &b_in, P_N).touching);
    // An inverted triangle never takes part.
    assert!(!may_overlap(&[a[0], a[2], a[1]], &b_in));
}
