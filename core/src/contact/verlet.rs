//! Upkeep of the Verlet list (docs/physics.md §5): a full broad-phase search when a candidate node has
//! moved beyond the skin, an incremental update when joints broke, and the merge that carries
//! each surviving pair's stored slip over to the new list.

use crate::topology::FdemMesh;

use super::ContactSystem;
use super::broad::{self, Circles};
use super::friction::SlipSpring;

impl ContactSystem {
    /// Appends the bounding circles of triangles `tris` at positions `x`, `y` to `c`.
    pub(super) fn push_circles(c: &mut Circles, tris: &[u32], x: &[f64], y: &[f64]) {
        for &t in tris {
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

    /// Records positions `x`, `y` of the nodes of the candidates from index `from` on as their
    /// reference for the skin test.
    pub(super) fn mark_searched(&mut self, from: usize, x: &[f64], y: &[f64]) {
        for &t in &self.candidates[from..] {
            for n in FdemMesh::tri_nodes(t as usize) {
                self.x_search[n] = x[n];
                self.y_search[n] = y[n];
            }
        }
    }

    /// The brute-force reference list for positions `x`, `y`: every allowed candidate pair
    /// whose skin-grown bounding circles overlap, sorted (for tests of the broad phase).
    pub fn brute_force_pairs(&self, x: &[f64], y: &[f64]) -> Vec<(u32, u32)> {
        self.brute_force_pairs_within(x, y, self.params.skin_m)
    }

    /// As [`ContactSystem::brute_force_pairs`] with circles grown by `skin` (m) instead of the
    /// parameter's: with `skin` = 0, the pairs that every valid Verlet list must hold.
    pub fn brute_force_pairs_within(&self, x: &[f64], y: &[f64], skin: f64) -> Vec<(u32, u32)> {
        let mut circles = Circles::default();
        Self::push_circles(&mut circles, &self.candidates, x, y);
        let (cands, bonds) = (&self.candidates, &self.bonds);
        let mut out: Vec<(u32, u32)> = broad::brute_force(&circles, skin, |i, j| {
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
        self.circles.cx.clear();
        self.circles.cy.clear();
        self.circles.r.clear();
        Self::push_circles(&mut self.circles, &self.candidates, x, y);
        self.n_gridded = self.candidates.len();
        self.dirty.clear();
        self.scratch_pairs.clear();
        let (cands, bonds) = (&self.candidates, &self.bonds);
        self.grid.search(
            &self.circles,
            self.params.skin_m,
            self.r_cells,
            |i, j| bonds.may_touch(cands[i] as usize, cands[j] as usize),
            &mut self.scratch_pairs,
        );
        for p in self.scratch_pairs.iter_mut() {
            let (a, b) = (cands[p.0 as usize], cands[p.1 as usize]);
            *p = (a.min(b), a.max(b));
        }
        self.fan_pairs.sort_unstable();
        self.fan_pairs.dedup();
        self.scratch_pairs.extend_from_slice(&self.fan_pairs);
        self.fan_fresh = self.fan_pairs.len();
        self.scratch_pairs.sort_unstable();
        self.scratch_pairs.dedup();
        self.merge_pairs();
        self.mark_searched(0, x, y);
        self.needs_search = false;
        self.searches += 1;
    }

    /// Brings the list up to date after joints broke, without a search: the circles of the new
    /// candidates (at `x`, `y`, which become their reference for the skin test), placed in the
    /// last search's grid, and, for every dirty triangle, its partners among the circles in the
    /// grid (those of the search and those added since). Every circle stays at its own
    /// reference positions, and each node is tested against its own reference, so the Verlet
    /// guarantee holds as after a full search. Returns false, changing no pair, when a full
    /// search is needed instead: a new circle larger than the grid's cells allow, or more added
    /// circles than a quarter of the search's (the search then grids them afresh).
    pub(super) fn update(&mut self, x: &[f64], y: &[f64]) -> bool {
        let from = self.circles.r.len();
        Self::push_circles(&mut self.circles, &self.candidates[from..], x, y);
        self.mark_searched(from, x, y);
        let added = self.candidates.len() - self.n_gridded;
        if added > (self.n_gridded / 4).max(128) || !self.grid.insert(&self.circles, from) {
            return false;
        }
        self.dirty.sort_unstable();
        self.dirty.dedup();
        self.scratch_pairs.clear();
        let (cands, index, bonds) = (&self.candidates, &self.cand_index, &self.bonds);
        let (circles, grid, skin) = (&self.circles, &self.grid, self.params.skin_m);
        let out = &mut self.scratch_pairs;
        let mut consider = |i: usize, j: usize| {
            if i != j && circles.near(i, j, skin) {
                let (a, b) = (cands[i], cands[j]);
                if bonds.may_touch(a as usize, b as usize) {
                    out.push((a.min(b), a.max(b)));
                }
            }
        };
        for &t in &self.dirty {
            let i = index[t as usize] as usize;
            if i == u32::MAX as usize {
                continue;
            }
            let (cx, cy, r) = (circles.cx[i], circles.cy[i], circles.r[i]);
            // The grid holds the circles of the last search and those added since.
            if !grid.for_each_near(cx, cy, r, |j| consider(i, j)) {
                return false;
            }
        }
        self.dirty.clear();
        self.scratch_pairs
            .extend_from_slice(&self.fan_pairs[self.fan_fresh..]);
        self.fan_fresh = self.fan_pairs.len();
        self.scratch_pairs.sort_unstable();
        self.scratch_pairs.dedup();
        self.insert_pairs();
        self.updates += 1;
        true
    }

    /// Adds the sorted, deduplicated `scratch_pairs` that are not listed yet to the list, in
    /// place and in order, with unloaded springs. An update adds a few pairs to a list of up to
    /// 10⁵: each new pair's place is found by bisection and the listed pairs above it move up
    /// as whole runs, instead of the list being rebuilt pair by pair.
    fn insert_pairs(&mut self) {
        let listed = &self.pairs;
        self.scratch_pairs
            .retain(|p| listed.binary_search(p).is_err());
        let (n, m) = (self.pairs.len(), self.scratch_pairs.len());
        if m == 0 {
            return;
        }
        self.pairs.resize(n + m, (0, 0));
        self.pair_slip.resize(n + m, SlipSpring::default());
        // From the largest new pair down: the listed pairs in [at, end) lie above new pair k and
        // below those placed already, so they move up by the k + 1 new pairs not yet placed.
        let mut end = n;
        for (k, &p) in self.scratch_pairs.iter().enumerate().rev() {
            let at = self.pairs[..end].partition_point(|q| *q < p);
            self.pairs.copy_within(at..end, at + k + 1);
            self.pair_slip.copy_within(at..end, at + k + 1);
            self.pairs[at + k] = p;
            self.pair_slip[at + k] = SlipSpring::default();
            end = at;
        }
        self.match_twin_capacity();
    }

    /// Replaces the list by the sorted `scratch_pairs`, carrying over the slip springs of pairs
    /// already listed (new pairs start unloaded).
    pub(super) fn merge_pairs(&mut self) {
        std::mem::swap(&mut self.pairs, &mut self.old_pairs);
        std::mem::swap(&mut self.pair_slip, &mut self.old_slip);
        self.pairs.clear();
        self.pair_slip.clear();
        // The new list is `scratch_pairs`; a pair already listed keeps its spring.
        self.pairs.extend_from_slice(&self.scratch_pairs);
        let (old, old_slip) = (&self.old_pairs, &self.old_slip);
        let mut i = 0;
        self.pair_slip.extend(self.scratch_pairs.iter().map(|p| {
            while i < old.len() && old[i] < *p {
                i += 1;
            }
            if i < old.len() && old[i] == *p {
                old_slip[i]
            } else {
                SlipSpring::default()
            }
        }));
        self.match_twin_capacity();
    }

    /// Keeps the twin buffers as large as the live ones, so that the next swap does not
    /// allocate.
    fn match_twin_capacity(&mut self) {
        let (live, spare) = (self.pairs.capacity(), self.old_pairs.capacity());
        if spare < live {
            self.old_pairs.reserve_exact(live - self.old_pairs.len());
            self.old_slip.reserve_exact(live - self.old_slip.len());
        }
    }

    /// Writes the bounding box of every candidate at positions `x`, `y` into `boxes`, and
    /// returns whether the node of some listed candidate (one with a circle; those added since
    /// get theirs in the next update) has moved more than the skin from its reference: one
    /// pass over the candidates' corners for both.
    pub(super) fn boxes_and_skin(&mut self, x: &[f64], y: &[f64]) -> bool {
        let s2 = self.params.skin_m * self.params.skin_m;
        let listed = self.circles.r.len();
        let mut moved = false;
        for &t in &self.candidates[..listed] {
            let c = Self::corners(x, y, t as usize);
            self.boxes[t as usize] = super::bounding_box(&c);
            for (p, n) in c.iter().zip(FdemMesh::tri_nodes(t as usize)) {
                let (dx, dy) = (p[0] - self.x_search[n], p[1] - self.y_search[n]);
                moved |= dx * dx + dy * dy > s2;
            }
        }
        for &t in self.candidates[listed..].iter().chain(&self.fan_tris) {
            self.boxes[t as usize] = super::bounding_box(&Self::corners(x, y, t as usize));
        }
        moved
    }
}
