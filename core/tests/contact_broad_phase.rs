//! Broad phase: the cell grid finds exactly the brute-force pairs, the Verlet list is reused
//! while motion stays inside the skin, and intact joints hold pairs out (docs/physics.md §5).
//!
//! ```text
//!   random triangles          a meshed block with broken joints     skin reuse
//!    ▲   ◣  ◥                 ┌──┬──┬──┐                            ●→→→→ (motion < skin:
//!      ◤   ▲  ◢               │ ╱│╲ ┆ ╱│  ┆ = broken joint            list kept)
//!    ◢  ▲    ◣                └──┴──┴──┘
//! ```

mod common;

use common::{Rng, blocks};
use grainfrac_core::contact::broad::{CellGrid, Circles};
use grainfrac_core::contact::{ContactParams, ContactSystem, NodalState, Platen};
use grainfrac_core::topology::{FdemMesh, Triangulation, structured_rectangle};

fn params(skin: f64) -> ContactParams {
    ContactParams {
        penalty_pa: 1e9,
        tangential_ratio: 0.1,
        friction: 0.5,
        skin_m: skin,
    }
}

/// `n` separate random triangles (sizes 0.2..1 of `size`) scattered over a square of side `box`.
fn random_soup(rng: &mut Rng, n: usize, size: f64, side: f64) -> Triangulation {
    let mut t = Triangulation::default();
    for k in 0..n {
        let (cx, cy) = (rng.uniform(0.0, side), rng.uniform(0.0, side));
        let s = size * rng.uniform(0.2, 1.0);
        let th = rng.uniform(0.0, std::f64::consts::TAU);
        for j in 0..3 {
            let a = th + j as f64 * std::f64::consts::TAU / 3.0 + rng.uniform(-0.5, 0.5);
            t.points.push([cx + s * a.cos(), cy + s * a.sin()]);
        }
        let b = 3 * k as u32;
        t.triangles.push([b, b + 1, b + 2]);
        t.triangle_grain.push(k as u32);
        t.triangle_phase.push(0);
    }
    t
}

#[test]
fn cell_grid_equals_brute_force_on_random_triangle_soups() {
    let mut rng = Rng(42);
    for case in 0..40 {
        let n = 10 + (rng.next_u64() % 400) as usize;
        let side = rng.uniform(0.5, 20.0);
        let skin = rng.uniform(0.0, 0.2);
        let mesh = FdemMesh::from_triangulation(&random_soup(&mut rng, n, 0.3, side));
        let mut cs = ContactSystem::new(&mesh, params(skin));
        assert_eq!(cs.candidates().len(), n);
        cs.search(&mesh.node_x, &mesh.node_y);
        let brute = cs.brute_force_pairs(&mesh.node_x, &mesh.node_y);
        assert_eq!(
            cs.pairs(),
            &brute[..],
            "case {case}: n {n}, side {side}, skin {skin}"
        );
        if case == 0 {
            assert!(!brute.is_empty());
        }
    }
}

#[test]
fn circles_placed_after_the_search_are_found_like_the_searched_ones() {
    // Circles 0..n0 are searched; the rest are placed later, some far outside the searched box.
    // Every query (searched or placed circle) must then be offered every circle within reach.
    let mut rng = Rng(7);
    for case in 0..30 {
        let n0 = 2 + (rng.next_u64() % 200) as usize;
        let n1 = n0 + (rng.next_u64() % 100) as usize;
        let (side, skin, r_cells) = (rng.uniform(1.0, 10.0), rng.uniform(0.0, 0.1), 0.3);
        let mut c = Circles::default();
        for i in 0..n1 {
            // A third of the late circles lie up to two sides beyond the box.
            let reach = if i >= n0 && i % 3 == 0 { 3.0 } else { 1.0 };
            c.cx.push(rng.uniform(-side * (reach - 1.0), side * reach));
            c.cy.push(rng.uniform(-side * (reach - 1.0), side * reach));
            c.r.push(rng.uniform(0.01, r_cells));
        }
        let searched = Circles {
            cx: c.cx[..n0].to_vec(),
            cy: c.cy[..n0].to_vec(),
            r: c.r[..n0].to_vec(),
        };
        let mut grid = CellGrid::default();
        grid.search(&searched, skin, r_cells, |_, _| true, &mut Vec::new());
        // Placed in two batches, as two updates would.
        let half = (n0 + n1) / 2;
        let partial = Circles {
            cx: c.cx[..half].to_vec(),
            cy: c.cy[..half].to_vec(),
            r: c.r[..half].to_vec(),
        };
        assert!(grid.insert(&partial, n0), "case {case}");
        assert!(grid.insert(&c, half), "case {case}");
        for i in 0..n1 {
            let mut found = Vec::new();
            assert!(grid.for_each_near(c.cx[i], c.cy[i], c.r[i], |j| {
                if j != i && c.near(i, j, skin) {
                    found.push(j);
                }
            }));
            found.sort_unstable();
            let want: Vec<usize> = (0..n1).filter(|&j| j != i && c.near(i, j, skin)).collect();
            assert_eq!(
                found, want,
                "case {case}: circle {i} of {n1} ({n0} searched)"
            );
        }
    }
    // A circle larger than the cells allow is refused, and the grid still answers as before.
    let mut c = Circles {
        cx: vec![0.0, 1.0],
        cy: vec![0.0, 0.0],
        r: vec![0.1, 0.1],
    };
    let mut grid = CellGrid::default();
    grid.search(&c, 0.0, 0.2, |_, _| true, &mut Vec::new());
    c.cx.push(0.5);
    c.cy.push(0.0);
    c.r.push(0.5);
    assert!(!grid.insert(&c, 2));
    let mut offered = Vec::new();
    assert!(grid.for_each_near(0.0, 0.0, 0.1, |j| offered.push(j)));
    assert!(!offered.contains(&2));
}

#[test]
fn cell_grid_equals_brute_force_on_a_jostled_block_with_broken_joints() {
    let mut rng = Rng(7);
    for case in 0..20 {
        let mesh = FdemMesh::from_triangulation(&structured_rectangle(1.2, 0.8, 12, 8));
        let mut cs = ContactSystem::new(&mesh, params(0.01));
        for c in 0..mesh.n_cohesive() {
            if rng.uniform(0.0, 1.0) < 0.3 {
                cs.activate_broken(&mesh, c);
            }
        }
        let amp = 0.01 * case as f64;
        let x: Vec<f64> = mesh
            .node_x
            .iter()
            .map(|v| v + rng.uniform(-amp, amp))
            .collect();
        let y: Vec<f64> = mesh
            .node_y
            .iter()
            .map(|v| v + rng.uniform(-amp, amp))
            .collect();
        cs.search(&x, &y);
        let brute = cs.brute_force_pairs(&x, &y);
        assert!(!brute.is_empty());
        assert_eq!(cs.pairs(), &brute[..], "case {case}");
        for &(a, b) in cs.pairs() {
            assert!(cs.may_touch(a as usize, b as usize));
        }
    }
}

#[test]
fn breaks_update_the_list_without_a_search_and_change_no_force() {
    //   ┌──┬──┬──┐  joints break a few at a time while the nodes drift inside the skin.
    //   │ ╱┆╲ │ ╱┆  After each step the updated list holds every pair that can touch now
    //   └──┴──┴──┘  (brute force, no skin), and the forces equal those of a system that
    //               searches from scratch every step, bit for bit.
    let mesh = FdemMesh::from_triangulation(&structured_rectangle(1.2, 0.8, 12, 8));
    let skin = 0.02;
    let mut incremental = ContactSystem::new(&mesh, params(skin));
    let mut fresh = ContactSystem::new(&mesh, params(skin));
    let n = mesh.n_nodes();
    let mut rng = Rng(11);
    // A fixed jostle direction per node, so positions drift smoothly by up to 0.9 skin.
    let dir: Vec<[f64; 2]> = (0..n)
        .map(|_| [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)])
        .collect();
    let v: Vec<f64> = (0..n).map(|_| rng.uniform(-0.1, 0.1)).collect();
    let mut order: Vec<usize> = (0..mesh.n_cohesive()).collect();
    for i in (1..order.len()).rev() {
        order.swap(i, (rng.next_u64() % (i as u64 + 1)) as usize);
    }
    let steps = 40;
    let mut touching = 0;
    for s in 0..steps {
        for &c in order.iter().skip(s * 3).take(3) {
            incremental.activate_broken(&mesh, c);
            fresh.activate_broken(&mesh, c);
        }
        let a = 0.9 * skin / std::f64::consts::SQRT_2 * s as f64 / steps as f64;
        let x: Vec<f64> = (0..n).map(|i| mesh.node_x[i] + a * dir[i][0]).collect();
        let y: Vec<f64> = (0..n).map(|i| mesh.node_y[i] + a * dir[i][1]).collect();
        let (mut f1x, mut f1y) = (vec![0.0; n], vec![0.0; n]);
        let (mut f2x, mut f2y) = (vec![0.0; n], vec![0.0; n]);
        let r1 = incremental.compute(
            NodalState::new(&x, &y, &v, &v, &mut f1x, &mut f1y),
            1e-6,
            &mut [],
        );
        fresh.search(&x, &y);
        let r2 = fresh.compute(
            NodalState::new(&x, &y, &v, &v, &mut f2x, &mut f2y),
            1e-6,
            &mut [],
        );
        let must = incremental.brute_force_pairs_within(&x, &y, 0.0);
        let listed = incremental.pairs();
        for p in &must {
            assert!(
                listed.binary_search(p).is_ok(),
                "step {s}: pair {p:?} missing"
            );
        }
        for &(a, b) in listed {
            assert!(incremental.may_touch(a as usize, b as usize));
        }
        assert_eq!(f1x, f2x, "step {s}");
        assert_eq!(f1y, f2y, "step {s}");
        assert_eq!(r1.contact_energy_j, r2.contact_energy_j);
        assert_eq!(r1.touching, r2.touching);
        touching += r1.touching;
    }
    assert!(touching > 0, "the jostle must make pieces touch");
    // One search at the first step; the breaks of every later step were an update.
    assert_eq!(incremental.searches(), 1);
    assert_eq!(incremental.updates(), steps - 1);
}

#[test]
fn intact_joints_hold_pairs_out_and_a_block_at_rest_feels_no_contact() {
    //   ┌──┬──┐  every free-surface triangle is a candidate, but triangles bonded along an
    //   │ ╱│╲ │  edge or through the joints around a shared vertex never pair, so at rest
    //   └──┴──┘  the contact forces are exactly zero.
    let mesh = FdemMesh::from_triangulation(&structured_rectangle(1.0, 0.5, 8, 4));
    let mut cs = ContactSystem::new(&mesh, params(0.05));
    let n = mesh.n_nodes();
    let (mut fx, mut fy) = (vec![0.0; n], vec![0.0; n]);
    let v = vec![0.0; n];
    let step = cs.compute(
        NodalState::new(&mesh.node_x, &mesh.node_y, &v, &v, &mut fx, &mut fy),
        1e-6,
        &mut [],
    );
    // Listed pairs are never neighbours: no shared vertex (node copies joined by joints).
    let vertex_of = |t: u32| {
        FdemMesh::tri_nodes(t as usize)
            .map(|n| (mesh.node_x[n].to_bits(), mesh.node_y[n].to_bits()))
    };
    for &(a, b) in cs.pairs() {
        let (va, vb) = (vertex_of(a), vertex_of(b));
        assert!(
            va.iter().all(|p| !vb.contains(p)),
            "bonded pair ({a}, {b}) listed"
        );
    }
    assert!(
        step.pairs > 0,
        "the free surface has nearby non-neighbour pairs"
    );
    assert_eq!(step.touching, 0);
    assert!(fx.iter().chain(&fy).all(|f| *f == 0.0));
    // Breaking one joint lets exactly the pair across it interact.
    let c = mesh
        .coh_tris
        .iter()
        .position(|t| cs.candidates().contains(&t[0]) && cs.candidates().contains(&t[1]))
        .unwrap();
    let before = cs.candidates().len();
    cs.activate_broken(&mesh, c);
    let after = cs.candidates().len();
    cs.activate_broken(&mesh, c); // a second call for the same joint changes nothing
    assert_eq!(cs.candidates().len(), after);
    assert!(after >= before);
    let step = cs.compute(
        NodalState::new(&mesh.node_x, &mesh.node_y, &v, &v, &mut fx, &mut fy),
        1e-6,
        &mut [],
    );
    let [ta, tb] = mesh.coh_tris[c];
    assert!(step.searched);
    assert!(cs.pairs().contains(&(ta.min(tb), ta.max(tb))));
    // They touch along the broken face only: still no force at rest.
    let max_f = fx.iter().chain(&fy).fold(0.0f64, |m, f| m.max(f.abs()));
    assert!(max_f < 1e-9, "spurious force {max_f} N/m at rest");
}

#[test]
fn verlet_list_is_reused_until_motion_exceeds_the_skin() {
    //  ●  ●   two blocks drifting apart at speed v: the list is searched once,
    //  ●  ●   reused while drift < skin, and searched again right after.
    let tri = blocks(&[(0.0, 0.0, 0.4, 0.2, 4, 2), (0.41, 0.0, 0.4, 0.2, 4, 2)]);
    let mesh = FdemMesh::from_triangulation(&tri);
    let skin = 0.01;
    let mut cs = ContactSystem::new(&mesh, params(skin));
    let n = mesh.n_nodes();
    let (mut fx, mut fy) = (vec![0.0; n], vec![0.0; n]);
    let (mut x, y) = (mesh.node_x.clone(), mesh.node_y.clone());
    let (vx, vy) = (vec![0.0; n], vec![0.0; n]);
    let dx = skin / 100.0;
    let mut first_rerun = None;
    for s in 0..150 {
        let st = cs.compute(
            NodalState::new(&x, &y, &vx, &vy, &mut fx, &mut fy),
            1e-6,
            &mut [] as &mut [Platen],
        );
        if s > 0 && st.searched && first_rerun.is_none() {
            first_rerun = Some(s);
        }
        for i in n / 2..n {
            x[i] += dx;
        }
    }
    // After step s the right block has moved s·dx; the list is stale once s·dx > skin.
    assert_eq!(first_rerun, Some(101));
    assert_eq!(cs.searches(), 2);
}

#[test]
fn intact_block_under_random_strain_feels_no_contact() {
    //   ┌──┬──┐   nodes jostled by ±2 % of h with every joint intact: neighbours overlap
    //   │ ╱│╲ │   (edge- and vertex-sharing), but intact joints exclude them, so contact adds
    //   └──┴──┘   nothing; the joints alone carry that deformation.
    let mesh = FdemMesh::from_triangulation(&structured_rectangle(1.0, 0.5, 10, 5));
    let mut cs = ContactSystem::new(&mesh, params(0.05));
    let mut rng = Rng(99);
    let h = 0.1;
    let x: Vec<f64> = mesh
        .node_x
        .iter()
        .map(|v| v + rng.uniform(-0.02, 0.02) * h)
        .collect();
    let y: Vec<f64> = mesh
        .node_y
        .iter()
        .map(|v| v + rng.uniform(-0.02, 0.02) * h)
        .collect();
    let n = mesh.n_nodes();
    let (mut fx, mut fy) = (vec![0.0; n], vec![0.0; n]);
    let v = vec![0.0; n];
    let st = cs.compute(
        NodalState::new(&x, &y, &v, &v, &mut fx, &mut fy),
        1e-6,
        &mut [],
    );
    assert!(st.pairs > 0);
    assert_eq!(st.touching, 0);
    assert!(fx.iter().chain(&fy).all(|f| *f == 0.0));
    // Without the exclusion the same configuration would touch: check through the narrow phase.
    let mut overlapping_neighbours = 0;
    for a in 0..mesh.n_triangles() {
        for b in a + 1..mesh.n_triangles() {
            let tri = |t: usize| {
                let [i, j, k] = FdemMesh::tri_nodes(t);
                [[x[i], y[i]], [x[j], y[j]], [x[k], y[k]]]
            };
            if !cs.may_touch(a, b)
                && grainfrac_core::contact::narrow::triangle_pair(&tri(a), &tri(b), 1e9).touching
            {
                overlapping_neighbours += 1;
            }
        }
    }
    assert!(
        overlapping_neighbours > 20,
        "only {overlapping_neighbours} bonded overlaps"
    );
}

#[test]
fn a_split_fan_in_the_bulk_lists_its_vertex_pairs_without_becoming_candidates() {
    //   ┌─┬─┬─┬─┐  the vertex at the centre has a fan of eight. Two loose joints split it;
    //   ├─┼─●─┼─┤  one triangle's copy of the vertex is pushed into a triangle of the other
    //   ├─┼─┼─┼─┤  arc. Every pair that touches must be listed, though no triangle of the
    //   └─┴─┴─┴─┘  fan (none has a free face) is a candidate.
    let mesh = FdemMesh::from_triangulation(&structured_rectangle(1.0, 1.0, 4, 4));
    let mut cs = ContactSystem::new(&mesh, params(0.01));
    let n = mesh.n_nodes();
    let at_centre = |k: usize| mesh.node_x[k] == 0.5 && mesh.node_y[k] == 0.5;
    let fan: Vec<u32> = (0..n)
        .filter(|&k| at_centre(k))
        .map(|k| (k / 3) as u32)
        .collect();
    assert_eq!(fan.len(), 8);
    let radial: Vec<usize> = (0..mesh.n_cohesive())
        .filter(|&c| mesh.coh_nodes[c].iter().any(|&k| at_centre(k as usize)))
        .collect();
    assert_eq!(radial.len(), 8);
    assert!(
        !cs.activate_softened(&mesh, radial[0]),
        "one loose joint splits nothing"
    );
    // A second one, not next to the first, that splits the fan into two arcs.
    let opposite = radial
        .iter()
        .copied()
        .find(|&c| {
            let [a, b] = mesh.coh_tris[c];
            let [a0, b0] = mesh.coh_tris[radial[0]];
            ![a0, b0].contains(&a) && ![a0, b0].contains(&b) && {
                let mut probe = cs.clone();
                probe.activate_softened(&mesh, c)
            }
        })
        .unwrap();
    assert!(cs.activate_softened(&mesh, opposite));
    for t in &fan {
        assert!(
            !cs.candidates().contains(t),
            "fan triangle {t} became a candidate"
        );
    }
    // Push one fan triangle's corner into a triangle of the other arc, towards its centroid.
    let (a, b) = fan
        .iter()
        .flat_map(|&a| fan.iter().map(move |&b| (a, b)))
        .find(|&(a, b)| a < b && cs.may_touch(a as usize, b as usize))
        .unwrap();
    let (mut x, mut y) = (mesh.node_x.clone(), mesh.node_y.clone());
    let corner = FdemMesh::tri_nodes(a as usize)
        .into_iter()
        .find(|&k| at_centre(k))
        .unwrap();
    let g = FdemMesh::tri_nodes(b as usize)
        .into_iter()
        .fold([0.0; 2], |g, k| {
            [g[0] + mesh.node_x[k] / 3.0, g[1] + mesh.node_y[k] / 3.0]
        });
    x[corner] += 0.1 * (g[0] - 0.5);
    y[corner] += 0.1 * (g[1] - 0.5);
    let (mut fx, mut fy) = (vec![0.0; n], vec![0.0; n]);
    let v = vec![0.0; n];
    let step = cs.compute(
        NodalState::new(&x, &y, &v, &v, &mut fx, &mut fy),
        1e-6,
        &mut [],
    );
    assert!(step.touching > 0, "the pushed corner must touch");
    assert!(fx[corner] != 0.0 || fy[corner] != 0.0);
    // Brute force over every triangle pair: each one that overlaps and may touch is listed.
    let corners = |t: usize| FdemMesh::tri_nodes(t).map(|k| [x[k], y[k]]);
    let mut overlapping = 0;
    for p in 0..mesh.n_triangles() {
        for q in p + 1..mesh.n_triangles() {
            let c = grainfrac_core::contact::narrow::triangle_pair(&corners(p), &corners(q), 1e9);
            if c.touching && cs.may_touch(p, q) {
                overlapping += 1;
                assert!(
                    cs.pairs().contains(&(p as u32, q as u32)),
                    "({p}, {q}) not listed"
                );
            }
        }
    }
    assert!(overlapping > 0);
}
