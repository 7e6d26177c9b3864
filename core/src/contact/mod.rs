//! Contact between pieces that can touch: broad phase, potential-based narrow phase, friction,
//! rigid platens (docs/physics.md §5; Munjiza 2004, ch. 2–3).
//!
//! Candidates are the triangles on a free surface: those owning a `boundary_edges` entry and,
//! once [`ContactSystem::activate_broken`] is called, both triangles of every broken joint, each
//! with the triangles that touch that face at one of its end vertices.
//! Pairs held by joints that have not yet yielded never interact ([`exclusion`]);
//! [`ContactSystem::activate_softened`] lets go of a vertex once its joints have, and lists the
//! vertex-sharing pairs that frees (its fan triangles need not be candidates).
//!
//! Order within a solver step: triangle and joint forces at x_n; [`ContactSystem::activate_broken`]
//! for every joint that broke in that update; then one call of [`ContactSystem::compute`] with
//! x_n and the current (half-step) velocities, before the velocity update: it reruns the broad
//! phase only when some candidate node has moved more than the Verlet skin since the last
//! search; after joints broke it only adds the pairs they freed (partners of the triangles
//! around the broken joints, looked up in the last search's cell grid, where the candidates
//! added since are placed too). It then evaluates
//! Munjiza's potential contact for every listed pair, applies Coulomb friction with a slip
//! spring, then the platens, and ADDS the forces into `fx`, `fy`.
//!
//! A listed pair that does not touch carries no force and no stored slip, so any list that holds
//! every pair that can touch gives the same forces, bit for bit: the incremental update and a
//! fresh search differ only in how many idle pairs they list (tested).
//!
//! Pairs are evaluated in parallel but summed serially in sorted pair order: bit-identical for
//! the same input on any thread count.
//!
//! ```
//! use grainfrac_core::contact::{ContactParams, ContactSystem, NodalState, Platen};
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
//! let nodes = NodalState::new(&mesh.node_x, &mesh.node_y, &v, &v, &mut fx, &mut fy);
//! let step = contact.compute(nodes, 1e-7, &mut platens);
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
mod verlet;

pub use platen::Platen;

use crate::topology::FdemMesh;
use broad::{CellGrid, Circles};
use exclusion::Bonds;
use friction::SlipSpring;
use narrow::Tri;
use rayon::prelude::*;

/// Contact parameters (docs/physics.md §5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactParams {
    /// Normal penalty p_n, Pa: the potential's scale (narrow phase: flat contact pressure
    /// σ = 3 p_n d (1/H_A + 1/H_B)) and the platen pressure p_n·δ/ℓ. For a crack closing as
    /// stiffly as its joint was (σ = (p/h)·o, docs/physics.md §4) take p_n ≈ p·H/(6h), about 0.14 p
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

/// The nodal state contact reads and the force buffers it adds into: one view of the caller's
/// structure-of-arrays, every slice indexed by node.
#[derive(Debug)]
pub struct NodalState<'a> {
    /// Positions x, m.
    pub x: &'a [f64],
    /// Positions y, m.
    pub y: &'a [f64],
    /// Velocities x (the half-step ones of the integrator), m/s.
    pub vx: &'a [f64],
    /// Velocities y, m/s.
    pub vy: &'a [f64],
    /// Forces x, N per m: contact ADDS into them.
    pub fx: &'a mut [f64],
    /// Forces y, N per m.
    pub fy: &'a mut [f64],
}

impl<'a> NodalState<'a> {
    /// A view of positions `x`, `y` (m), velocities `vx`, `vy` (m/s) and forces `fx`, `fy` (N
    /// per m).
    pub fn new(
        x: &'a [f64],
        y: &'a [f64],
        vx: &'a [f64],
        vy: &'a [f64],
        fx: &'a mut [f64],
        fy: &'a mut [f64],
    ) -> Self {
        NodalState {
            x,
            y,
            vx,
            vy,
            fx,
            fy,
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
    /// The platens' part of `contact_energy_j`, J per m.
    pub platen_energy_j: f64,
    /// Narrow-phase pairs tested (the Verlet list's length).
    pub pairs: usize,
    /// Listed pairs the narrow phase ran on: their bounding boxes overlap and no separating
    /// axis parts them (or they still hold a slip spring to release).
    pub live: usize,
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
    /// Index of each triangle in `candidates`, or `u32::MAX` if it is not one.
    cand_index: Vec<u32>,
    /// Candidate triangles (free-surface ones first, then broken-joint faces as they appear).
    candidates: Vec<u32>,
    /// Candidate edges `(triangle, local edge)` for platen contact.
    edges: Vec<(u32, u8)>,
    /// Node positions at the last search, m (all nodes).
    x_search: Vec<f64>,
    y_search: Vec<f64>,
    /// A full search is due (nothing searched yet).
    needs_search: bool,
    searches: usize,
    updates: usize,
    /// Triangles whose pairs a broken joint may have freed since the list was last brought up
    /// to date: the fans of the joint's two vertices.
    dirty: Vec<u32>,
    /// Bounding circles of the candidates, each at its node positions in `x_search`: the first
    /// `n_gridded` from the last full search (they are in `grid`), the rest added since.
    circles: Circles,
    n_gridded: usize,
    /// Radius the grid's cells are sized for, m: 1.25× the largest bounding circle of any
    /// triangle at rest, so that faces freed later fit the grid of the last search.
    r_cells: f64,
    grid: CellGrid,
    scratch_pairs: Vec<(u32, u32)>,
    /// Verlet list: triangle pairs (a < b), sorted, with their slip springs.
    pairs: Vec<(u32, u32)>,
    pair_slip: Vec<SlipSpring>,
    old_pairs: Vec<(u32, u32)>,
    old_slip: Vec<SlipSpring>,
    /// Slip spring of each (edge, platen), edge-major.
    platen_slip: Vec<SlipSpring>,
    /// Whether each joint's faces are in `edges` (exposed to the platens).
    exposed: Vec<bool>,
    n_platens: usize,
    /// Per-chunk pair results (reused).
    results: Vec<PairResult>,
    /// Bounding boxes `[x_min, x_max, y_min, y_max]` (m) of the candidates this step, by triangle.
    boxes: Vec<[f64; 4]>,
    /// The listed pairs whose boxes overlap this step (indices into `pairs`), and their springs.
    live: Vec<u32>,
    live_slip: Vec<SlipSpring>,
    /// Scratch of the pair filter: indices into `pairs` whose boxes overlap or whose spring is
    /// loaded.
    near: Vec<u32>,
    /// The vertex-sharing pairs that loosened joints freed (a < b): listed on every search
    /// whether or not their triangles are candidates. Sorted and each once up to `fan_fresh`
    /// (every search makes it so); those added since, possibly again when a vertex splits once
    /// more, are not in the list yet.
    fan_pairs: Vec<(u32, u32)>,
    fan_fresh: usize,
    /// Triangles of `fan_pairs` (each once), boxed every step with the candidates.
    fan_tris: Vec<u32>,
    in_fan_tris: Vec<bool>,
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
            cand_index: vec![u32::MAX; nt],
            candidates: Vec::new(),
            edges: mesh.boundary_edges.clone(),
            x_search: vec![0.0; mesh.n_nodes()],
            y_search: vec![0.0; mesh.n_nodes()],
            needs_search: true,
            searches: 0,
            updates: 0,
            dirty: Vec::new(),
            circles: Circles::default(),
            n_gridded: 0,
            r_cells: 0.0,
            grid: CellGrid::default(),
            scratch_pairs: Vec::new(),
            pairs: Vec::new(),
            pair_slip: Vec::new(),
            old_pairs: Vec::new(),
            old_slip: Vec::new(),
            platen_slip: Vec::new(),
            exposed: vec![false; mesh.n_cohesive()],
            n_platens: 0,
            results: Vec::new(),
            boxes: vec![[0.0; 4]; nt],
            live: Vec::new(),
            live_slip: Vec::new(),
            near: Vec::new(),
            fan_pairs: Vec::new(),
            fan_fresh: 0,
            fan_tris: Vec::new(),
            in_fan_tris: vec![false; nt],
        };
        let all: Vec<u32> = (0..nt as u32).collect();
        let mut rest = Circles::default();
        Self::push_circles(&mut rest, &all, &mesh.node_x, &mesh.node_y);
        sys.r_cells = 1.25 * rest.r.iter().copied().fold(0.0, f64::max);
        for &(t, k) in &mesh.boundary_edges {
            sys.add_face(t, k);
        }
        sys
    }

    /// Make the face (triangle `t`, local edge `k`) a contact surface: its end vertices become
    /// surface vertices, and its triangle and every triangle in their fans candidates. The fan triangles that
    /// touch the surface only at a vertex complete the potential there: without them a piece
    /// pressed in at a vertex would meet the one-sided contribution of their neighbours'
    /// interior edges, and nothing of their own.
    fn add_face(&mut self, t: u32, k: u8) {
        let ends = [
            3 * t as usize + k as usize,
            3 * t as usize + (k as usize + 1) % 3,
        ];
        for node in ends {
            self.bonds.mark_surface(node);
            self.add_fan_candidates(node);
        }
    }

    /// Every triangle of `node`'s vertex fan becomes a candidate (those not one yet).
    fn add_fan_candidates(&mut self, node: usize) {
        let (index, candidates) = (&mut self.cand_index, &mut self.candidates);
        for f in self.bonds.fan(node) {
            if index[f as usize] == u32::MAX {
                index[f as usize] = candidates.len() as u32;
                candidates.push(f);
            }
        }
    }

    /// Joint `cohesive` has broken: both its faces become candidates (triangles, with their end
    /// vertices' fans, and edges) and the pair across it may now interact. The next `compute`
    /// adds the pairs this frees to the list (an incremental update of the broad phase, see
    /// [`ContactSystem::compute`]). Calling it again for the same joint does nothing.
    pub fn activate_broken(&mut self, mesh: &FdemMesh, cohesive: usize) {
        if !self.bonds.break_joint(cohesive) {
            return;
        }
        let [ap, aq, _, bq] = mesh.coh_nodes[cohesive];
        let [ta, tb] = mesh.coh_tris[cohesive];
        // Only pairs at the joint's two vertices change: the pair across it, and vertex-sharing
        // pairs that intact joints no longer hold apart. All lie in the two fans.
        for node in [ap, aq] {
            let fan = self.bonds.fan(node as usize);
            self.dirty.extend(fan);
        }
        for (t, k) in [(ta, (ap % 3) as u8), (tb, (bq % 3) as u8)] {
            self.add_face(t, k);
        }
        self.expose_to_platens(mesh, cohesive);
    }

    /// Joint `cohesive`'s two faces become platen contact edges (once), and its end vertices
    /// surface vertices.
    fn expose_to_platens(&mut self, mesh: &FdemMesh, cohesive: usize) {
        if std::mem::replace(&mut self.exposed[cohesive], true) {
            return;
        }
        let [ap, aq, _, bq] = mesh.coh_nodes[cohesive];
        let [ta, tb] = mesh.coh_tris[cohesive];
        for node in [ap, aq] {
            self.bonds.mark_surface(node as usize);
        }
        for (t, k) in [(ta, (ap % 3) as u8), (tb, (bq % 3) as u8)] {
            self.edges.push((t, k));
            for _ in 0..self.n_platens {
                self.platen_slip.push(SlipSpring::default());
            }
        }
    }

    /// Joint `cohesive` has passed its peak: it no longer holds its two vertices, so triangles of
    /// their fans that only it connected may touch (the pair across it waits for the break).
    /// The vertex-sharing pairs this frees are listed from the next `compute` on. Calling it
    /// again for the same joint does nothing. Returns whether some pair may now touch that
    /// could not before.
    ///
    /// Only those pairs are listed, not every pair of the fan's triangles: a triangle whose
    /// three edges are still joined (a fan triangle in the bulk) can touch nothing but the
    /// triangles that share a vertex with it, so making it a candidate would list idle pairs
    /// with every candidate within reach (twice the pairs of the granite UCS run, for the same
    /// forces). Once one of its joints breaks it becomes a candidate like any other.
    ///
    /// A loosened joint with an end on the surface also exposes its faces to the platens: the
    /// copy of a surface vertex that only this joint held to its neighbours would otherwise sink
    /// into a platen unresisted as the joint slides, and meet it all at once at the break.
    pub fn activate_softened(&mut self, mesh: &FdemMesh, cohesive: usize) -> bool {
        let [ap, aq, _, _] = mesh.coh_nodes[cohesive];
        let split = self.bonds.loosen_joint(cohesive);
        for (node, split) in [ap, aq].into_iter().zip(split) {
            if split {
                self.add_fan_pairs(node as usize);
            }
        }
        let surface = [ap, aq].iter().any(|&n| self.bonds.on_surface(n as usize));
        if surface {
            // Platen contact runs whenever there are platens: no need to wake the pairs.
            self.expose_to_platens(mesh, cohesive);
        }
        split.contains(&true)
    }

    /// The pairs of `node`'s vertex fan that may touch join `fan_pairs` (from the next
    /// `compute` on), their triangles `fan_tris`.
    fn add_fan_pairs(&mut self, node: usize) {
        let bonds = &self.bonds;
        for (i, a) in bonds.fan(node).enumerate() {
            for b in bonds.fan(node).skip(i + 1) {
                if bonds.may_touch(a as usize, b as usize) {
                    self.fan_pairs.push((a.min(b), a.max(b)));
                }
            }
            if !std::mem::replace(&mut self.in_fan_tris[a as usize], true) {
                self.fan_tris.push(a);
            }
        }
    }

    /// Largest nodal stiffness contact can add anywhere in `mesh`, N/m per m: the maximum of
    /// [`narrow::node_stiffness_bound`] over all triangles (any may become a candidate) and the
    /// platen's p_n/2. Use it with the nodal mass in the stable time step (docs/physics.md §6).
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

    /// How many full broad-phase searches have run.
    pub fn searches(&self) -> usize {
        self.searches
    }

    /// How many incremental updates (pairs freed by broken joints added without a search) ran.
    pub fn updates(&self) -> usize {
        self.updates
    }

    /// Total capacity (elements) of the buffers `compute` reuses: unchanged between warm steps
    /// means `compute` did not allocate (tested).
    pub fn buffer_capacity(&self) -> usize {
        self.circles.cx.capacity()
            + self.circles.cy.capacity()
            + self.circles.r.capacity()
            + self.grid.capacity()
            + self.scratch_pairs.capacity()
            + self.dirty.capacity()
            + self.pairs.capacity()
            + self.pair_slip.capacity()
            + self.old_pairs.capacity()
            + self.old_slip.capacity()
            + self.platen_slip.capacity()
            + self.results.capacity()
            + self.live.capacity()
            + self.live_slip.capacity()
            + self.near.capacity()
    }

    /// Whether triangles `a`, `b` may interact (not held by intact joints).
    pub fn may_touch(&self, a: usize, b: usize) -> bool {
        a != b && self.bonds.may_touch(a, b)
    }

    #[inline]
    fn corners(x: &[f64], y: &[f64], t: usize) -> Tri {
        let n = 3 * t;
        [[x[n], y[n]], [x[n + 1], y[n + 1]], [x[n + 2], y[n + 2]]]
    }

    /// One contact step at the current positions and velocities of `nodes` with time step `dt`
    /// (s): ADDS the contact forces (N per m) into `nodes.fx`, `nodes.fy`, writes each platen's
    /// reaction into `platens[i].force`, and reports energies.
    pub fn compute(
        &mut self,
        mut nodes: NodalState<'_>,
        dt: f64,
        platens: &mut [Platen],
    ) -> ContactStep {
        let (x, y) = (nodes.x, nodes.y);
        let mut step = ContactStep::default();
        // The boxes are those of the current positions whatever the list does next.
        let moved = self.boxes_and_skin(x, y);
        if self.needs_search || moved {
            self.search(x, y);
            step.searched = true;
        } else if !self.dirty.is_empty() || self.fan_fresh < self.fan_pairs.len() {
            if !self.update(x, y) {
                self.search(x, y);
            }
            step.searched = true;
        }
        let p = self.params;
        step.pairs = self.pairs.len();
        // Most listed pairs are idle (5 % touched in the granite UCS run): a pass over the
        // candidates' boxes and the pair list picks the pairs whose boxes overlap and which no
        // separating axis parts, and only those run the narrow phase. An idle pair carries no
        // force and loses its stored slip (`pair_step` handles only pairs that passed).
        self.live.clear();
        self.live_slip.clear();
        // First a branch-free pass: the pairs whose boxes overlap or whose spring is loaded.
        self.near.resize(self.pairs.len(), 0);
        let mut n_near = 0;
        let (near, boxes) = (&mut self.near[..], &self.boxes[..]);
        for (k, (&(a, b), slip)) in self.pairs.iter().zip(&self.pair_slip).enumerate() {
            near[n_near] = k as u32;
            let overlap = boxes_overlap(&boxes[a as usize], &boxes[b as usize]);
            n_near += (overlap | (slip.stiffness > 0.0)) as usize;
        }
        for &k in &self.near[..n_near] {
            let k = k as usize;
            let (a, b) = self.pairs[k];
            if !boxes_overlap(&self.boxes[a as usize], &self.boxes[b as usize]) {
                // An idle pair with a loaded spring: it lets go (most idle pairs hold none).
                step.friction_dissipated_j += self.pair_slip[k].release();
                continue;
            }
            // Of these most do not overlap either: a division-free separating-axis test ends
            // them here, as `pair_step` would (no force; an unloaded spring stays unloaded, so
            // skipping it changes no bit). A loaded spring goes on, to be released there in
            // pair order.
            let slip = self.pair_slip[k];
            if slip == SlipSpring::default()
                && !narrow::may_overlap(
                    &Self::corners(x, y, a as usize),
                    &Self::corners(x, y, b as usize),
                )
            {
                continue;
            }
            self.live.push(k as u32);
            self.live_slip.push(slip);
        }
        step.live = self.live.len();
        // Live pairs are evaluated in parallel chunks into a reused buffer, then scattered
        // serially in pair order: the result does not depend on the thread count.
        if self.results.len() < CHUNK {
            self.results.resize(CHUNK, PairResult::default());
        }
        let mut start = 0;
        while start < self.live.len() {
            let end = (start + CHUNK).min(self.live.len());
            let results = &mut self.results[..end - start];
            let live = &self.live[start..end];
            let slips = &mut self.live_slip[start..end];
            let pairs = &self.pairs;
            let state = &nodes;
            let work = |((r, &k), slip): ((&mut PairResult, &u32), &mut SlipSpring)| {
                let (a, b) = pairs[k as usize];
                *r = pair_step(&p, state, a as usize, b as usize, dt, slip);
            };
            if live.len() < PARALLEL_MIN {
                // Too little work to be worth waking the pool (same function, same bits).
                results
                    .iter_mut()
                    .zip(live)
                    .zip(slips.iter_mut())
                    .for_each(work);
            } else {
                results
                    .par_iter_mut()
                    .zip(live.par_iter())
                    .zip(slips.par_iter_mut())
                    .with_min_len(128)
                    .for_each(work);
            }
            for ((r, &k), &slip) in results.iter().zip(live).zip(slips.iter()) {
                self.pair_slip[k as usize] = slip;
                step.friction_dissipated_j += r.dissipated_j;
                if !r.touching {
                    continue;
                }
                step.touching += 1;
                step.contact_energy_j += r.energy_j;
                let (a, b) = self.pairs[k as usize];
                let (a, b) = (a as usize, b as usize);
                for i in 0..3 {
                    nodes.fx[3 * a + i] += r.fa[i][0];
                    nodes.fy[3 * a + i] += r.fa[i][1];
                    nodes.fx[3 * b + i] += r.fb[i][0];
                    nodes.fy[3 * b + i] += r.fb[i][1];
                }
            }
            start = end;
        }
        self.platens(&mut nodes, dt, platens, &mut step);
        step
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
/// slip spring (a pair that stops touching releases it: `dissipated_j` then holds what it
/// stored). Called only for pairs whose bounding boxes overlap.
fn pair_step(
    p: &ContactParams,
    nodes: &NodalState<'_>,
    a: usize,
    b: usize,
    dt: f64,
    slip: &mut SlipSpring,
) -> PairResult {
    let (x, y, vx, vy) = (nodes.x, nodes.y, nodes.vx, nodes.vy);
    let mut out = PairResult::default();
    let ta = ContactSystem::corners(x, y, a);
    let tb = ContactSystem::corners(x, y, b);
    let c = narrow::triangle_pair(&ta, &tb, p.penalty_pa);
    if !c.touching {
        out.dissipated_j = slip.release();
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
        out.dissipated_j = slip.release();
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
    let r = slip.step(t, dv * dt, k_t, p.friction, f_n);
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

/// Axis-aligned bounding box `[x_min, x_max, y_min, y_max]` of a triangle, m.
#[inline]
fn bounding_box(t: &Tri) -> [f64; 4] {
    [
        t[0][0].min(t[1][0]).min(t[2][0]),
        t[0][0].max(t[1][0]).max(t[2][0]),
        t[0][1].min(t[1][1]).min(t[2][1]),
        t[0][1].max(t[1][1]).max(t[2][1]),
    ]
}

/// Whether two bounding boxes (as [`bounding_box`] gives them) overlap.
#[inline]
fn boxes_overlap(a: &[f64; 4], b: &[f64; 4]) -> bool {
    // `&`, not `&&`: four compares and no branch (the caller's one branch is hard enough to
    // predict).
    (a[0] <= b[1]) & (b[0] <= a[1]) & (a[2] <= b[3]) & (b[2] <= a[3])
}
