//! Contact between pieces that can touch: broad phase, potential-based narrow phase, friction,
//! rigid platens (PHYSICS.md §5; Munjiza 2004, ch. 2–3).
//!
//! Candidates are the triangles on a free surface: those owning a `boundary_edges` entry and,
//! once [`ContactSystem::activate_broken`] is called, both triangles of every broken joint, each
//! with the triangles that touch that face at one of its end vertices.
//! Pairs bonded by intact joints never interact ([`exclusion`]).
//!
//! Order within a solver step: triangle and joint forces at x_n; [`ContactSystem::activate_broken`]
//! for every joint that broke in that update; then one call of [`ContactSystem::compute`] with
//! x_n and the current (half-step) velocities, before the velocity update: it reruns the broad phase only when some candidate node has moved
//! more than the Verlet skin since the last search (or after a joint broke), evaluates Munjiza's
//! potential contact for every listed pair, applies Coulomb friction with a slip spring, then
//! the platens, and ADDS the forces into `fx`, `fy`.
//!
//! Pairs are evaluated in parallel but summed serially in sorted pair order: bit-identical for
//! the same input on any thread count.
//!
//! ```
//! use grainfrac_core::contact::{ContactParams, ContactSystem, Platen};
//! use grainfrac_core::topology::{FdemMesh, structured_rectangle};
//!
//! let mesh = FdemMesh::from_triangulation(&structured_rectangle(0.4, 0.2, 4, 2));
//! let params = ContactParams { penalty_pa: 1e10, tangential_ratio: 0.1, friction: 0.5, skin_m: 1e-3 };
//! let mut contact = ContactSystem::new(&mesh, params);
//! // A bottom platen pushed 1 µm into the specimen.
//! let mut platens = [Platen::new([0.0, 1.0], [0.0, 1e-6], 0.5)];
//! let n = mesh.n_nodes();
//! let (mut fx, mut fy) = (vec![0.0; n], vec![0.0; n]);
//! let v = vec![0.0; n];
//! // Each step: internal forces into fx, fy; activate_broken(&mesh, c) for joints that broke;
//! let step = contact.compute(&mesh.node_x, &mesh.node_y, &v, &v, 1e-7, &mut fx, &mut fy, &mut platens);
//! // ... then v += f/m·dt, x += v·dt. The platen's reaction is the measured load:
//! // p_n·δ per bottom edge (4 of them), plus a sliver of the two side edges.
//! assert!((platens[0].force[1] / (-1e10 * 1e-6 * 4.0) - 1.0).abs() < 1e-5);
//! assert!(step.contact_energy_j > 0.0);
//! ```

pub mod broad;
pub mod exclusion;
pub mod friction;
pub mod narrow;
pub mod platen;

pub use platen::Platen;

use crate::topology::FdemMesh;
use broad::{CellGrid, Circles};
use exclusion::Bonds;
use narrow::Tri;
use rayon::prelude::*;

/// Contact parameters (PHYSICS.md §5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactParams {
    /// Normal penalty p_n, Pa: the potential's scale (narrow phase: flat contact pressure
    /// σ = 3 p_n d (1/H_A + 1/H_B)) and the platen pressure p_n·δ/ℓ. For a crack closing as
    /// stiffly as its joint was (σ = (p/h)·o, PHYSICS.md §4) take p_n ≈ p·H/(6h), about 0.14 p
    /// on equilateral triangles; the nodal stiffness is then about that of the joints.
    pub penalty_pa: f64,
    /// Tangential penalty ratio p_t/p_n of the elastic slip spring (≈ 0.1).
    pub tangential_ratio: f64,
    /// Coulomb friction coefficient μ between specimen pieces.
    pub friction: f64,
    /// Verlet skin, m: the broad phase reruns once a candidate node has moved this far.
    pub skin_m: f64,
}

impl Default for ContactParams {
    /// p_n = 1e12 Pa (granite scale), p_t/p_n = 0.1, μ = 0.5, skin 0 (set it from the mesh: a
    /// fraction of the element size).
    fn default() -> Self {
        ContactParams {
            penalty_pa: 1e12,
            tangential_ratio: 0.1,
            friction: 0.5,
            skin_m: 0.0,
        }
    }
}

/// What one contact step did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactStep {
    /// Energy dissipated by Coulomb sliding during this step (pairs and platens), J per m.
    pub friction_dissipated_j: f64,
    /// Energy stored now in the normal and tangential penalty springs, J per m.
    pub contact_energy_j: f64,
    /// Narrow-phase pairs tested (the Verlet list's length).
    pub pairs: usize,
    /// Pairs that actually overlap.
    pub touching: usize,
    /// Whether this step reran the broad phase.
    pub searched: bool,
}

/// Contact state of a mesh: candidates, Verlet pair list with stored slip, platen slips.
#[derive(Debug, Clone)]
pub struct ContactSystem {
    params: ContactParams,
    bonds: Bonds,
    /// Whether each triangle is a candidate.
    is_candidate: Vec<bool>,
    /// Candidate triangles (free-surface ones first, then broken-joint faces as they appear).
    candidates: Vec<u32>,
    /// Candidate edges `(triangle, local edge)` for platen contact.
    edges: Vec<(u32, u8)>,
    /// Node positions at the last search, m (all nodes).
    x_search: Vec<f64>,
    y_search: Vec<f64>,
    needs_search: bool,
    searches: usize,
    circles: Circles,
    grid: CellGrid,
    scratch_pairs: Vec<(u32, u32)>,
    /// Verlet list: triangle pairs (a < b), sorted, with their stored elastic slip (m).
    pairs: Vec<(u32, u32)>,
    pair_slip: Vec<f64>,
    old_pairs: Vec<(u32, u32)>,
    old_slip: Vec<f64>,
    /// Stored slip of each (edge, platen), edge-major.
    platen_slip: Vec<f64>,
    n_platens: usize,
    /// Per-chunk pair results (reused).
    results: Vec<PairResult>,
}

impl ContactSystem {
    /// Contact for `mesh` with every joint intact: candidates are the triangles owning
    /// `mesh.boundary_edges` and the triangles sharing those edges' end vertices. Panics on
    /// non-finite or negative parameters (p_n must be > 0).
    pub fn new(mesh: &FdemMesh, params: ContactParams) -> Self {
        assert!(
            params.penalty_pa > 0.0
                && params.tangential_ratio >= 0.0
                && params.friction >= 0.0
                && params.skin_m >= 0.0
                && [
                    params.penalty_pa,
                    params.tangential_ratio,
                    params.friction,
                    params.skin_m
                ]
                .iter()
                .all(|v| v.is_finite()),
            "contact parameters must be finite, p_n > 0 and the rest ≥ 0: {params:?}"
        );
        let nt = mesh.n_triangles();
        let mut sys = ContactSystem {
            params,
            bonds: Bonds::new(mesh),
            is_candidate: vec![false; nt],
            candidates: Vec::new(),
            edges: mesh.boundary_edges.clone(),
            x_search: vec![0.0; mesh.n_nodes()],
            y_search: vec![0.0; mesh.n_nodes()],
            needs_search: true,
            searches: 0,
            circles: Circles::default(),
            grid: CellGrid::default(),
            scratch_pairs: Vec::new(),
            pairs: Vec::new(),
            pair_slip: Vec::new(),
            old_pairs: Vec::new(),
            old_slip: Vec::new(),
            platen_slip: Vec::new(),
            n_platens: 0,
            results: Vec::new(),
        };
        for &(t, k) in &mesh.boundary_edges {
            sys.add_face(t, k);
        }
        sys
    }

    /// Make the face (triangle `t`, local edge `k`) a contact surface: its triangle and every
    /// triangle in the fans of its two end vertices become candidates. The fan triangles that
    /// touch the surface only at a vertex complete the potential there: without them a piece
    /// pressed in at a vertex would meet the one-sided contribution of their neighbours'
    /// interior edges, and nothing of their own.
    fn add_face(&mut self, t: u32, k: u8) {
        let ends = [
            3 * t as usize + k as usize,
            3 * t as usize + (k as usize + 1) % 3,
        ];
        for node in ends {
            for f in self.bonds.fan(node) {
                if !self.is_candidate[f as usize] {
                    self.is_candidate[f as usize] = true;
                    self.candidates.push(f);
                }
            }
        }
    }

    /// Joint `cohesive` has broken: both its faces become candidates (triangles, with their end
    /// vertices' fans, and edges) and the pair across it may now interact. Forces a new search at the next `compute`.
    /// Calling it again for the same joint does nothing.
    pub fn activate_broken(&mut self, mesh: &FdemMesh, cohesive: usize) {
        if !self.bonds.break_joint(cohesive) {
            return;
        }
        let [ap, _, _, bq] = mesh.coh_nodes[cohesive];
        let [ta, tb] = mesh.coh_tris[cohesive];
        for (t, k) in [(ta, (ap % 3) as u8), (tb, (bq % 3) as u8)] {
            self.add_face(t, k);
            self.edges.push((t, k));
            for _ in 0..self.n_platens {
                self.platen_slip.push(0.0);
            }
        }
        self.needs_search = true;
    }

    /// Largest nodal stiffness contact can add anywhere in `mesh`, N/m per m: the maximum of
    /// [`narrow::node_stiffness_bound`] over all triangles (any may become a candidate) and the
    /// platen's p_n/2. Use it with the nodal mass in the stable time step (PHYSICS.md §6).
    pub fn max_node_stiffness(mesh: &FdemMesh, params: &ContactParams) -> f64 {
        (0..mesh.n_triangles())
            .map(|t| {
                narrow::node_stiffness_bound(
                    &Self::corners(&mesh.node_x, &mesh.node_y, t),
                    params.penalty_pa,
                )
            })
            .fold(0.5 * params.penalty_pa, f64::max)
    }

    /// The parameters.
    pub fn params(&self) -> &ContactParams {
        &self.params
    }

    /// Candidate triangles.
    pub fn candidates(&self) -> &[u32] {
        &self.candidates
    }

    /// The current Verlet list: triangle pairs (a < b), sorted.
    pub fn pairs(&self) -> &[(u32, u32)] {
        &self.pairs
    }

    /// How many broad-phase searches have run.
    pub fn searches(&self) -> usize {
        self.searches
    }

    /// Total capacity (elements) of the buffers `compute` reuses: unchanged between warm steps
    /// means `compute` did not allocate (tested).
    pub fn buffer_capacity(&self) -> usize {
        self.circles.cx.capacity()
            + self.circles.cy.capacity()
            + self.circles.r.capacity()
            + self.grid.capacity()
            + self.scratch_pairs.capacity()
            + self.pairs.capacity()
            + self.pair_slip.capacity()
            + self.old_pairs.capacity()
            + self.old_slip.capacity()
            + self.platen_slip.capacity()
            + self.results.capacity()
    }

    /// Whether triangles `a`, `b` may interact (not held by intact joints).
    pub fn may_touch(&self, a: usize, b: usize) -> bool {
        a != b && self.bonds.may_touch(a, b)
    }

    fn corners(x: &[f64], y: &[f64], t: usize) -> Tri {
        let n = 3 * t;
        [[x[n], y[n]], [x[n + 1], y[n + 1]], [x[n + 2], y[n + 2]]]
    }

    fn fill_circles(&mut self, x: &[f64], y: &[f64]) {
        let c = &mut self.circles;
        c.cx.clear();
        c.cy.clear();
        c.r.clear();
        for &t in &self.candidates {
            let p = Self::corners(x, y, t as usize);
            let gx = (p[0][0] + p[1][0] + p[2][0]) / 3.0;
            let gy = (p[0][1] + p[1][1] + p[2][1]) / 3.0;
            let r2 = p
                .iter()
                .map(|q| (q[0] - gx).powi(2) + (q[1] - gy).powi(2))
                .fold(0.0, f64::max);
            c.cx.push(gx);
            c.cy.push(gy);
            c.r.push(r2.sqrt());
        }
    }

    /// The brute-force reference list for positions `x`, `y`: every allowed candidate pair
    /// whose skin-grown bounding circles overlap, sorted (for tests of the broad phase).
    pub fn brute_force_pairs(&mut self, x: &[f64], y: &[f64]) -> Vec<(u32, u32)> {
        self.fill_circles(x, y);
        let (cands, bonds) = (&self.candidates, &self.bonds);
        let mut out: Vec<(u32, u32)> =
            broad::brute_force(&self.circles, self.params.skin_m, |i, j| {
                bonds.may_touch(cands[i] as usize, cands[j] as usize)
            })
            .into_iter()
            .map(|(i, j)| {
                let (a, b) = (cands[i as usize], cands[j as usize]);
                (a.min(b), a.max(b))
            })
            .collect();
        out.sort_unstable();
        out
    }

    /// Rerun the broad phase at positions `x`, `y`, keeping the stored slip of surviving pairs.
    pub fn search(&mut self, x: &[f64], y: &[f64]) {
        self.fill_circles(x, y);
        self.scratch_pairs.clear();
        let (cands, bonds) = (&self.candidates, &self.bonds);
        self.grid.search(
            &self.circles,
            self.params.skin_m,
            |i, j| bonds.may_touch(cands[i] as usize, cands[j] as usize),
            &mut self.scratch_pairs,
        );
        for p in self.scratch_pairs.iter_mut() {
            let (a, b) = (cands[p.0 as usize], cands[p.1 as usize]);
            *p = (a.min(b), a.max(b));
        }
        self.scratch_pairs.sort_unstable();
        std::mem::swap(&mut self.pairs, &mut self.old_pairs);
        std::mem::swap(&mut self.pair_slip, &mut self.old_slip);
        self.pairs.clear();
        self.pair_slip.clear();
        let mut k = 0;
        for &p in &self.scratch_pairs {
            while k < self.old_pairs.len() && self.old_pairs[k] < p {
                k += 1;
            }
            let slip = if k < self.old_pairs.len() && self.old_pairs[k] == p {
                self.old_slip[k]
            } else {
                0.0
            };
            self.pairs.push(p);
            self.pair_slip.push(slip);
        }
        // Keep the twin buffers as large as the live ones, so the next swap does not allocate.
        let (live, spare) = (self.pairs.capacity(), self.old_pairs.capacity());
        if spare < live {
            self.old_pairs.reserve_exact(live - self.old_pairs.len());
            self.old_slip.reserve_exact(live - self.old_slip.len());
        }
        for &t in &self.candidates {
            for n in FdemMesh::tri_nodes(t as usize) {
                self.x_search[n] = x[n];
                self.y_search[n] = y[n];
            }
        }
        self.needs_search = false;
        self.searches += 1;
    }

    /// Whether some candidate node has moved more than the skin since the last search.
    fn moved_beyond_skin(&self, x: &[f64], y: &[f64]) -> bool {
        let s2 = self.params.skin_m * self.params.skin_m;
        self.candidates.iter().any(|&t| {
            FdemMesh::tri_nodes(t as usize).into_iter().any(|n| {
                let (dx, dy) = (x[n] - self.x_search[n], y[n] - self.y_search[n]);
                dx * dx + dy * dy > s2
            })
        })
    }

    /// One contact step at current positions `x`, `y` (m) and velocities `vx`, `vy` (m/s)
    /// with time step `dt` (s): ADDS the contact forces (N per m) into `fx`, `fy`, writes each
    /// platen's reaction into `platens[i].force`, and reports energies.
    pub fn compute(
        &mut self,
        x: &[f64],
        y: &[f64],
        vx: &[f64],
        vy: &[f64],
        dt: f64,
        fx: &mut [f64],
        fy: &mut [f64],
        platens: &mut [Platen],
    ) -> ContactStep {
        let mut step = ContactStep::default();
        if self.needs_search || self.moved_beyond_skin(x, y) {
            self.search(x, y);
            step.searched = true;
        }
        let p = self.params;
        step.pairs = self.pairs.len();
        // Pairs are evaluated in parallel chunks into a reused buffer, then scattered serially
        // in pair order: the result does not depend on the thread count.
        if self.results.len() < CHUNK {
            self.results.resize(CHUNK, PairResult::default());
        }
        let mut start = 0;
        while start < self.pairs.len() {
            let end = (start + CHUNK).min(self.pairs.len());
            let results = &mut self.results[..end - start];
            let pairs = &self.pairs[start..end];
            let slips = &mut self.pair_slip[start..end];
            let work = |((r, &(a, b)), slip): ((&mut PairResult, &(u32, u32)), &mut f64)| {
                *r = pair_step(&p, x, y, vx, vy, a as usize, b as usize, dt, slip);
            };
            if pairs.len() < PARALLEL_MIN {
                // Too little work to be worth waking the pool (same function, same bits).
                results
                    .iter_mut()
                    .zip(pairs)
                    .zip(slips.iter_mut())
                    .for_each(work);
            } else {
                results
                    .par_iter_mut()
                    .zip(pairs.par_iter())
                    .zip(slips.par_iter_mut())
                    .with_min_len(128)
                    .for_each(work);
            }
            for (r, &(a, b)) in results.iter().zip(pairs) {
                if !r.touching {
                    continue;
                }
                step.touching += 1;
                step.contact_energy_j += r.energy_j;
                step.friction_dissipated_j += r.dissipated_j;
                let (a, b) = (a as usize, b as usize);
                for i in 0..3 {
                    fx[3 * a + i] += r.fa[i][0];
                    fy[3 * a + i] += r.fa[i][1];
                    fx[3 * b + i] += r.fb[i][0];
                    fy[3 * b + i] += r.fb[i][1];
                }
            }
            start = end;
        }
        self.platens(x, y, vx, vy, dt, fx, fy, platens, &mut step);
        step
    }

    /// Every candidate edge against every platen (see [`platen`]).
    fn platens(
        &mut self,
        x: &[f64],
        y: &[f64],
        vx: &[f64],
        vy: &[f64],
        dt: f64,
        fx: &mut [f64],
        fy: &mut [f64],
        platens: &mut [Platen],
        step: &mut ContactStep,
    ) {
        let np = platens.len();
        if np != self.n_platens {
            self.n_platens = np;
            self.platen_slip.clear();
            self.platen_slip.resize(self.edges.len() * np, 0.0);
        }
        let p = self.params;
        for (ip, pl) in platens.iter_mut().enumerate() {
            pl.force = [0.0, 0.0];
            let n = pl.normal;
            let t = [-n[1], n[0]];
            for (ie, &(tri, k)) in self.edges.iter().enumerate() {
                let a = 3 * tri as usize + k as usize;
                let b = 3 * tri as usize + (k as usize + 1) % 3;
                let gap = |i: usize| (x[i] - pl.point[0]) * n[0] + (y[i] - pl.point[1]) * n[1];
                let slip = &mut self.platen_slip[ie * np + ip];
                let Some(pen) = platen::edge_penetration(gap(a), gap(b)) else {
                    *slip = 0.0;
                    continue;
                };
                let f_n = p.penalty_pa * (pen.ia + pen.ib);
                let (wa, wb) = (pen.ia / (pen.ia + pen.ib), pen.ib / (pen.ia + pen.ib));
                let ve = [wa * vx[a] + wb * vx[b], wa * vy[a] + wb * vy[b]];
                let dv = (ve[0] - pl.velocity[0]) * t[0] + (ve[1] - pl.velocity[1]) * t[1];
                let k_t = p.tangential_ratio * p.penalty_pa * pen.fraction;
                let r = friction::return_map(slip, dv * dt, k_t, pl.friction, f_n);
                step.friction_dissipated_j += r.dissipated_j;
                step.contact_energy_j += p.penalty_pa * pen.half_sq + r.stored_j;
                let fa = [
                    p.penalty_pa * pen.ia * n[0] + r.force * wa * t[0],
                    p.penalty_pa * pen.ia * n[1] + r.force * wa * t[1],
                ];
                let fb = [
                    p.penalty_pa * pen.ib * n[0] + r.force * wb * t[0],
                    p.penalty_pa * pen.ib * n[1] + r.force * wb * t[1],
                ];
                fx[a] += fa[0];
                fy[a] += fa[1];
                fx[b] += fb[0];
                fy[b] += fb[1];
                pl.force[0] -= fa[0] + fb[0];
                pl.force[1] -= fa[1] + fb[1];
            }
        }
    }
}

/// Pairs evaluated per parallel chunk.
const CHUNK: usize = 4096;

/// Below this many pairs in a chunk, evaluate serially.
const PARALLEL_MIN: usize = 512;

/// One pair's contribution in a step.
#[derive(Debug, Clone, Copy, Default)]
struct PairResult {
    fa: [[f64; 2]; 3],
    fb: [[f64; 2]; 3],
    energy_j: f64,
    dissipated_j: f64,
    touching: bool,
}

/// Normal potential contact plus Coulomb friction of triangles `a` < `b`, updating the pair's
/// stored elastic slip `slip` (m).
fn pair_step(
    p: &ContactParams,
    x: &[f64],
    y: &[f64],
    vx: &[f64],
    vy: &[f64],
    a: usize,
    b: usize,
    dt: f64,
    slip: &mut f64,
) -> PairResult {
    let mut out = PairResult::default();
    let ta = ContactSystem::corners(x, y, a);
    let tb = ContactSystem::corners(x, y, b);
    if !boxes_overlap(&ta, &tb) {
        *slip = 0.0;
        return out;
    }
    let c = narrow::triangle_pair(&ta, &tb, p.penalty_pa);
    if !c.touching {
        *slip = 0.0;
        return out;
    }
    out.touching = true;
    out.energy_j = c.energy_j;
    out.fa = c.fa;
    out.fb = c.fb;
    // Friction: normal = direction of the push on B; slip of B relative to A at the centre of
    // pressure, by area-coordinate interpolation of the velocities.
    let mut fnb = [0.0; 2];
    for f in &c.fb {
        fnb[0] += f[0];
        fnb[1] += f[1];
    }
    let f_n = (fnb[0] * fnb[0] + fnb[1] * fnb[1]).sqrt();
    if !(f_n > 0.0 && c.weight > 0.0) {
        *slip = 0.0;
        return out;
    }
    let n = [fnb[0] / f_n, fnb[1] / f_n];
    let t = [-n[1], n[0]];
    let xc = c.centre();
    let la = narrow::area_coordinates(&ta, narrow::twice_area(&ta), xc);
    let lb = narrow::area_coordinates(&tb, narrow::twice_area(&tb), xc);
    let mut dv = 0.0;
    for i in 0..3 {
        let (na, nb) = (3 * a + i, 3 * b + i);
        dv += lb[i] * (vx[nb] * t[0] + vy[nb] * t[1]) - la[i] * (vx[na] * t[0] + vy[na] * t[1]);
    }
    let k_t = p.tangential_ratio * c.stiffness;
    let r = friction::return_map(slip, dv * dt, k_t, p.friction, f_n);
    out.dissipated_j = r.dissipated_j;
    out.energy_j += r.stored_j;
    for i in 0..3 {
        for d in 0..2 {
            out.fb[i][d] += r.force * t[d] * lb[i];
            out.fa[i][d] -= r.force * t[d] * la[i];
        }
    }
    out
}

/// Whether the axis-aligned bounding boxes of two triangles overlap.
#[inline]
fn boxes_overlap(a: &Tri, b: &Tri) -> bool {
    let lo = |t: &Tri, d: usize| t[0][d].min(t[1][d]).min(t[2][d]);
    let hi = |t: &Tri, d: usize| t[0][d].max(t[1][d]).max(t[2][d]);
    (0..2).all(|d| lo(a, d) <= hi(b, d) && lo(b, d) <= hi(a, d))
}
