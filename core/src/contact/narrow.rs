//! Narrow phase: Munjiza's distributed potential contact between two triangles
//! (Munjiza 2004, ch. 2, "potential contact force"; docs/physics.md §5).
//!
//! Each triangle T carries the potential φ_T = 3·min(λ₀, λ₁, λ₂) of its area coordinates:
//! zero on its boundary, 1 at its centroid, piecewise linear on the three sub-triangles cut by
//! the lines from the centroid to the corners. For a contactor C and a target T the stored
//! energy is E_T = p_n ∫_{C∩T} φ_T dA (J per m thickness), and the pair stores E_T + E_C
//! (Munjiza's symmetric treatment: each triangle is contactor once and target once).
//!
//! The force is the exact gradient of that energy, written as Munjiza's boundary form:
//! * on each contactor edge, f = −p_n ∫ φ_T n ds (n the edge's outward normal), integrated
//!   exactly over the part of the edge inside T (φ_T is piecewise linear there: closed-form
//!   integrals on each linear piece) and shared by the edge's two nodes with their linear
//!   shape functions;
//! * the equal and opposite reaction goes to the target's nodes by their area coordinates at
//!   every point of the segment, so action and reaction act at the same points: zero net force
//!   and zero net moment;
//! * plus the self-equilibrated term −E_T ∇λ_i on target node i (zero net force and moment),
//!   which is what makes the force field exactly conservative when the target deforms
//!   (integration by parts of ∫ λ_i ∇φ_T dA). It is of relative size d/h (penetration over
//!   element size) and keeps undamped impacts energy-conserving.
//!
//! The energy follows by the divergence theorem (see [`triangle_pair`]) from the same contact
//! segments as the forces, plus the overlap's area, which one clip of a triangle by the other
//! gives ([`overlap_area`]): one pair costs two passes over three edges, and a clip when the
//! two touch.
//!
//! Flat contact between two triangles with altitudes H_C, H_T onto the contact line gives the
//! pressure σ = 3 p_n d (1/H_C + 1/H_T), i.e. the penetration d = σ / (3 p_n (1/H_C + 1/H_T))
//! (= σH/(6 p_n) for equal altitudes): docs/physics.md's d = σh/p_n with h = H/6.

/// A triangle's corners (counter-clockwise), m.
pub type Tri = [[f64; 2]; 3];

/// Twice the signed area of a triangle, m².
#[inline]
pub fn twice_area(t: &Tri) -> f64 {
    (t[1][0] - t[0][0]) * (t[2][1] - t[0][1]) - (t[2][0] - t[0][0]) * (t[1][1] - t[0][1])
}

/// Area coordinates (λ₀, λ₁, λ₂) of point `p` in triangle `t` with twice-area `a2`.
#[inline]
pub fn area_coordinates(t: &Tri, a2: f64, p: [f64; 2]) -> [f64; 3] {
    let cross =
        |u: [f64; 2], v: [f64; 2]| (u[0] - p[0]) * (v[1] - p[1]) - (v[0] - p[0]) * (u[1] - p[1]);
    [
        cross(t[1], t[2]) / a2,
        cross(t[2], t[0]) / a2,
        cross(t[0], t[1]) / a2,
    ]
}

/// Gradients ∇λ_i of the area coordinates of `t` (constant over the triangle), 1/m.
#[inline]
pub fn area_coordinate_gradients(t: &Tri, a2: f64) -> [[f64; 2]; 3] {
    let mut g = [[0.0; 2]; 3];
    for i in 0..3 {
        let (j, k) = ((i + 1) % 3, (i + 2) % 3);
        g[i] = [(t[j][1] - t[k][1]) / a2, (t[k][0] - t[j][0]) / a2];
    }
    g
}

/// Upper estimate of the nodal contact stiffness triangle `t` can present, N/m per m: a node of
/// an edge of length ℓ pressed flat onto a triangle of altitude H feels 1.5 p_n ℓ/H from each
/// side of the symmetric treatment, so k ≤ 3 p_n ℓ_max/H_min = 3 p_n ℓ_max²/(2A). For the
/// solver's stable time step (docs/physics.md §6); ≈ 3.5 p_n for an equilateral triangle.
pub fn node_stiffness_bound(t: &Tri, p_n: f64) -> f64 {
    let l2 = (0..3)
        .map(|k| {
            let (p, q) = (t[k], t[(k + 1) % 3]);
            (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)
        })
        .fold(0.0, f64::max);
    3.0 * p_n * l2 / twice_area(t).abs()
}

/// Contact of one triangle pair (A, B): node forces, energy, and what friction needs.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PairContact {
    /// Normal contact force on A's three nodes, N per m thickness.
    pub fa: [[f64; 2]; 3],
    /// Normal contact force on B's three nodes, N per m thickness.
    pub fb: [[f64; 2]; 3],
    /// Stored potential energy E_A + E_B, J per m thickness.
    pub energy_j: f64,
    /// Σ of the edge-force magnitudes p_n ∫ φ ds over both directions, N per m (weights of the
    /// centre of pressure).
    pub weight: f64,
    /// Σ weight · position (for the centre of pressure), N.
    pub moment: [f64; 2],
    /// Normal stiffness estimate p_n ∫ |∇φ| ds over the contact segments, N/m per m: the
    /// tangential slip spring is `tangential_ratio` times this.
    pub stiffness: f64,
    /// Whether the two triangles overlap at all.
    pub touching: bool,
}

impl PairContact {
    /// Centre of pressure (force-weighted mean point of the contact segments), m.
    pub fn centre(&self) -> [f64; 2] {
        [self.moment[0] / self.weight, self.moment[1] / self.weight]
    }
}

/// Boundary integrals of one contactor → target pass, for the energy (see [`triangle_pair`]).
#[derive(Default)]
struct Pass {
    /// Σ over contactor segments inside the target of ∫ φ_T (x − G_T)·n ds, m².
    flux: f64,
    /// Whether any contactor segment lies inside the target.
    hit: bool,
}

/// Area of C ∩ T, m², from the area coordinates in T of C's corners (`c_in_t`) and T's twice
/// area `a2t`: C clipped by the three half-planes λ_i ≥ 0, then the shoelace formula in the
/// (λ₁, λ₂) plane, which maps to the plane by x = P₀ + λ₁(P₁ − P₀) + λ₂(P₂ − P₀) with
/// Jacobian a2t.
///
/// Why not ½∮ x·n ds over the contact segments the force passes already have: where two
/// triangles share a line (a crack face and its neighbour's, both pinned to a platen row
/// at the same height), rounding lets both passes count the shared piece, or neither, and the
/// contour no longer closes. A nanometre of unclosed contour at 5 cm from the origin
/// made a 29 J energy out of a sliver of 10⁻¹⁷ m², and through the −E_T ∇λ term a
/// 5·10⁴ N self-equilibrated force for one step (the granite UCS runs that ended with
/// `energy_growth_after_peak`). Clipping in T's own coordinates involves no origin and keeps
/// a sliver a sliver.
pub fn overlap_area(c_in_t: &[[f64; 3]; 3], a2t: f64) -> f64 {
    let mut poly = [[0.0; 3]; 6];
    poly[..3].copy_from_slice(c_in_t);
    let mut n = 3;
    for i in 0..3 {
        let mut out = [[0.0; 3]; 6];
        let mut m = 0;
        for k in 0..n {
            let (p, q) = (poly[k], poly[(k + 1) % n]);
            if p[i] >= 0.0 {
                out[m] = p;
                m += 1;
            }
            if (p[i] >= 0.0) != (q[i] >= 0.0) {
                let t = p[i] / (p[i] - q[i]);
                let mut r = [0.0; 3];
                for (j, rj) in r.iter_mut().enumerate() {
                    *rj = p[j] + t * (q[j] - p[j]);
                }
                r[i] = 0.0;
                out[m] = r;
                m += 1;
            }
        }
        // A convex polygon cut by a line gains at most one vertex: 3 → 4 → 5 → 6.
        (poly, n) = (out, m);
        if n < 3 {
            return 0.0;
        }
    }
    let mut twice = 0.0;
    for k in 0..n {
        let (p, q) = (poly[k], poly[(k + 1) % n]);
        twice += p[1] * q[2] - q[1] * p[2];
    }
    (0.5 * twice * a2t).max(0.0)
}

/// The three edges of contactor `c` against the potential of target `t` (`lam`: area
/// coordinates in t of c's corners; `t_grad`: gradients of t's area coordinates). Adds forces into `fc` (contactor) and `ft` (target).
fn directed_edges(
    c: &Tri,
    t: &Tri,
    lam: &[[f64; 3]; 3],
    t_grad: &[[f64; 2]; 3],
    p_n: f64,
    fc: &mut [[f64; 2]; 3],
    ft: &mut [[f64; 2]; 3],
    out: &mut PairContact,
) -> Pass {
    let mut pass = Pass::default();
    let t_grad_norm = t_grad.map(|g| (g[0] * g[0] + g[1] * g[1]).sqrt());
    let g = [
        (t[0][0] + t[1][0] + t[2][0]) / 3.0,
        (t[0][1] + t[1][1] + t[2][1]) / 3.0,
    ];
    for k in 0..3 {
        let (ip, iq) = (k, (k + 1) % 3);
        let (p, q) = (c[ip], c[iq]);
        let (lp, lq) = (lam[ip], lam[iq]);
        // Part of the segment inside t: all λ_i(s) = lp + s(lq − lp) ≥ 0.
        let (mut s0, mut s1) = (0.0f64, 1.0f64);
        let mut empty = false;
        for i in 0..3 {
            let (a, b) = (lp[i], lq[i]);
            if a < 0.0 && b < 0.0 {
                empty = true;
                break;
            } else if a < 0.0 {
                s0 = s0.max(a / (a - b));
            } else if b < 0.0 {
                s1 = s1.min(a / (a - b));
            }
        }
        if empty || s1 <= s0 {
            continue;
        }
        // Breakpoints where the minimum switches between area coordinates.
        let mut cuts = [s0, 0.0, 0.0, 0.0, s1];
        let mut nc = 1;
        for (i, j) in [(0, 1), (0, 2), (1, 2)] {
            let (dp, dq) = (lp[i] - lp[j], lq[i] - lq[j]);
            if dp * dq < 0.0 {
                let s = dp / (dp - dq);
                if s > s0 && s < s1 {
                    cuts[nc] = s;
                    nc += 1;
                }
            }
        }
        cuts[nc] = s1;
        // Insertion sort of the (at most three) interior cuts.
        for i in 2..nc {
            let mut j = i;
            while j > 1 && cuts[j - 1] > cuts[j] {
                cuts.swap(j - 1, j);
                j -= 1;
            }
        }
        let (ex, ey) = (q[0] - p[0], q[1] - p[1]);
        let len = (ex * ex + ey * ey).sqrt();
        // Unnormalised outward normal m = ℓ·n (counter-clockwise triangle: n = (e_y, −e_x)/ℓ).
        let m = [ey, -ex];
        let (mut ip_w, mut iq_w) = (0.0, 0.0);
        let mut it = [0.0; 3];
        let mut stiff = 0.0;
        // φ is linear on each piece and continuous at the cuts, so each integral of φ times a
        // linear function g over [sa, sb] is exact as h/6·(φa(2ga + gb) + φb(ga + 2gb)).
        let at = |s: f64| {
            let l = [
                lp[0] + s * (lq[0] - lp[0]),
                lp[1] + s * (lq[1] - lp[1]),
                lp[2] + s * (lq[2] - lp[2]),
            ];
            (l, 3.0 * l[0].min(l[1]).min(l[2]).max(0.0))
        };
        let (mut la, mut phia) = at(cuts[0]);
        for piece in 0..nc {
            let (sa, sb) = (cuts[piece], cuts[piece + 1]);
            let (lb, phib) = at(sb);
            let h = sb - sa;
            if h > 0.0 {
                let w = h / 6.0;
                ip_w += w
                    * (phia * (2.0 * (1.0 - sa) + (1.0 - sb))
                        + phib * ((1.0 - sa) + 2.0 * (1.0 - sb)));
                iq_w += w * (phia * (2.0 * sa + sb) + phib * (sa + 2.0 * sb));
                for i in 0..3 {
                    it[i] += w * (phia * (2.0 * la[i] + lb[i]) + phib * (la[i] + 2.0 * lb[i]));
                }
                // The piece's minimum coordinate, read at its midpoint.
                let mid = [la[0] + lb[0], la[1] + lb[1], la[2] + lb[2]];
                let j = if mid[0] <= mid[1] && mid[0] <= mid[2] {
                    0
                } else if mid[1] <= mid[2] {
                    1
                } else {
                    2
                };
                stiff += h * len * 3.0 * t_grad_norm[j];
            }
            (la, phia) = (lb, phib);
        }
        // Force on contactor nodes −p_n ∫ φ N n ds = −p_n (∫ φ N ds_param) m; reaction on the
        // target by area coordinates at the same points.
        for d in 0..2 {
            fc[ip][d] -= p_n * ip_w * m[d];
            fc[iq][d] -= p_n * iq_w * m[d];
            for i in 0..3 {
                ft[i][d] += p_n * it[i] * m[d];
            }
        }
        let w = p_n * (ip_w + iq_w) * len;
        out.weight += w;
        out.moment[0] += p_n * len * (ip_w * p[0] + iq_w * q[0]);
        out.moment[1] += p_n * len * (ip_w * p[1] + iq_w * q[1]);
        out.stiffness += p_n * stiff;
        // On a straight segment (x − G)·n is constant.
        pass.hit = true;
        pass.flux += ((p[0] - g[0]) * m[0] + (p[1] - g[1]) * m[1]) * (ip_w + iq_w);
    }
    pass
}

/// Whether triangles `a` and `b` (counter-clockwise corners, m) may overlap: false when either
/// is inverted or degenerate, or when all corners of one lie outside the same edge of the other
/// (a separating axis). Exactly the pairs for which [`triangle_pair`] gets past its first tests.
///
/// The area coordinates are λ = c/2A with 2A > 0, so the sign test reads the cross products c
/// themselves, the same expressions [`area_coordinates`] divides: no division. The contact step
/// runs it on every pair whose boxes overlap, and most of those end here (the fan triangles
/// around a loosened vertex always have overlapping boxes).
#[inline]
pub fn may_overlap(a: &Tri, b: &Tri) -> bool {
    if twice_area(a) <= 0.0 || twice_area(b) <= 0.0 {
        return false;
    }
    // Whether every point of `c` lies strictly outside some edge of `t` (edge i opposite corner
    // i). Each edge's test stops at the first corner inside it, and the whole at the first
    // edge that separates: the fan pairs of a split vertex, most of the pairs tested, are
    // mostly parted by the first edges tried.
    let outside = |t: &Tri, c: &Tri| {
        (0..3).any(|i| {
            let (u, v) = (t[(i + 1) % 3], t[(i + 2) % 3]);
            c.iter()
                .all(|p| (u[0] - p[0]) * (v[1] - p[1]) - (v[0] - p[0]) * (u[1] - p[1]) < 0.0)
        })
    };
    !(outside(b, a) || outside(a, b))
}

/// Full symmetric potential contact between triangles `a` and `b` (counter-clockwise corners,
/// current positions, m) with penalty `p_n` (Pa). Returns zero forces when they do not
/// overlap or either is inverted.
pub fn triangle_pair(a: &Tri, b: &Tri, p_n: f64) -> PairContact {
    let mut out = PairContact::default();
    let (a2a, a2b) = (twice_area(a), twice_area(b));
    if a2a <= 0.0 || a2b <= 0.0 {
        return out;
    }
    let a_in_b = a.map(|p| area_coordinates(b, a2b, p));
    let b_in_a = b.map(|p| area_coordinates(a, a2a, p));
    // Separating axis: all corners of one triangle outside the same edge of the other. Most
    // pairs the boxes pass end here (fan triangles around a vertex always have overlapping
    // boxes), so the gradients wait until the pair is known to overlap.
    for i in 0..3 {
        if a_in_b.iter().all(|l| l[i] < 0.0) || b_in_a.iter().all(|l| l[i] < 0.0) {
            return out;
        }
    }
    let ga = area_coordinate_gradients(a, a2a);
    let gb = area_coordinate_gradients(b, a2b);
    let (mut fa, mut fb) = ([[0.0; 2]; 3], [[0.0; 2]; 3]);
    let ab = directed_edges(a, b, &a_in_b, &gb, p_n, &mut fa, &mut fb, &mut out);
    let ba = directed_edges(b, a, &b_in_a, &ga, p_n, &mut fb, &mut fa, &mut out);
    if !(ab.hit || ba.hit) {
        return out;
    }
    // ∫_Ω φ_T dA by the divergence theorem with the continuous field (x − G_T)·φ_T, whose
    // divergence is 3φ_T − 1 (φ_T is linear with φ_T(G_T) = 1 on each sub-triangle) and which
    // vanishes on ∂T: ∫_Ω φ_T = (∮_{∂C∩T} φ_T (x − G_T)·n ds + |Ω|)/3. The flux is robust
    // where the triangles share a line (φ_T = 0 there); the area comes from clipping.
    let area = overlap_area(&a_in_b, a2b);
    let eb = p_n * (ab.flux + area) / 3.0;
    let ea = p_n * (ba.flux + area) / 3.0;
    out.touching = true;
    out.energy_j = ea + eb;
    // Self-equilibrated part of the exact gradient: −E_T ∇λ_i on each target node.
    for i in 0..3 {
        for d in 0..2 {
            fb[i][d] -= eb * gb[i][d];
            fa[i][d] -= ea * ga[i][d];
        }
    }
    out.fa = fa;
    out.fb = fb;
    out
}
