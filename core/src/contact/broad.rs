//! Broad phase: a uniform cell grid over bounding circles with a Verlet skin
//! (Munjiza 2004, ch. 3, NBS idea; docs/physics.md §5).
//!
//! Each candidate triangle is bounded by the circle about its centroid through its farthest
//! corner (radius r; docs/physics.md names the circumradius, which this replaces because it is
//! tighter for obtuse triangles and just as safe). A pair is kept when |c_i − c_j| ≤ r_i + r_j + 2·skin.
//! While no node has moved more than `skin` since the search, every triangle stays inside its
//! circle grown by `skin`, so every pair that can touch is already in the list and the search
//! need not rerun. Cells are 2·(r_max + skin) wide, so a partner always lies in the same or a
//! neighbouring cell. Cells are found by sorting (cell key, index): no hashing, no array
//! sized by the domain, deterministic order, allocation-free once the buffers have grown.

/// The cell grid of the last search: its sorted (cell key, circle index) entries and the frame
/// that maps a point to its cell, kept so that later circles can be looked up in it
/// ([`CellGrid::for_each_near`]). Buffers are reused between searches.
#[derive(Debug, Clone, Default)]
pub struct CellGrid {
    keys: Vec<(u64, u32)>,
    frame: Option<Frame>,
    /// Circles placed since the search ([`CellGrid::insert`]): sorted (cell key, circle index)
    /// entries in the search's frame, and `stray`, those outside it.
    added: Vec<(u64, u32)>,
    stray: Vec<u32>,
    /// Scratch of the merge into `added`.
    merged: Vec<(u64, u32)>,
}

/// Where the cells of the last search lie: origin, width, columns, rows, and the largest radius
/// the width was made for.
#[derive(Debug, Clone, Copy)]
struct Frame {
    x0: f64,
    y0: f64,
    cell: f64,
    ncol: u64,
    nrow: u64,
    r_max: f64,
}

/// Bounding circles of the candidates: centres and radii, m.
#[derive(Debug, Clone, Default)]
pub struct Circles {
    /// Centre x of each circle, m.
    pub cx: Vec<f64>,
    /// Centre y of each circle, m.
    pub cy: Vec<f64>,
    /// Radius of each circle, m.
    pub r: Vec<f64>,
}

impl Circles {
    /// Whether circles `i` and `j` grown by `skin` each (m) overlap.
    #[inline]
    pub fn near(&self, i: usize, j: usize, skin: f64) -> bool {
        let (dx, dy) = (self.cx[i] - self.cx[j], self.cy[i] - self.cy[j]);
        let reach = self.r[i] + self.r[j] + 2.0 * skin;
        dx * dx + dy * dy <= reach * reach
    }
}

impl CellGrid {
    /// Capacity of the scratch buffer (elements).
    pub fn capacity(&self) -> usize {
        self.keys.capacity()
            + self.added.capacity()
            + self.stray.capacity()
            + self.merged.capacity()
    }

    /// All pairs `(i, j)`, i < j, of circles within reach (`Circles::near`) for which
    /// `allowed(i, j)` holds, appended to `out` in an order that depends only on the input
    /// (the caller sorts them). Cells are sized for circles of radius up to the largest of `c`
    /// and `r_cells` (m), so that [`CellGrid::for_each_near`] can later place circles that
    /// large.
    pub fn search(
        &mut self,
        c: &Circles,
        skin: f64,
        r_cells: f64,
        mut allowed: impl FnMut(usize, usize) -> bool,
        out: &mut Vec<(u32, u32)>,
    ) {
        let n = c.r.len();
        self.keys.clear();
        self.added.clear();
        self.stray.clear();
        self.frame = None;
        if n < 2 {
            return;
        }
        let r_max = c.r.iter().cloned().fold(r_cells, f64::max);
        let (mut x0, mut y0) = (f64::INFINITY, f64::INFINITY);
        let (mut x1, mut y1) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        for i in 0..n {
            x0 = x0.min(c.cx[i]);
            y0 = y0.min(c.cy[i]);
            x1 = x1.max(c.cx[i]);
            y1 = y1.max(c.cy[i]);
        }
        // Cells at least 2·(r_max + skin) wide; wider only when a piece flew so far that the
        // grid would exceed 2²⁰ cells a side (wider cells stay correct, just slower).
        let extent = (x1 - x0).max(y1 - y0);
        let cell = (2.0 * (r_max + skin)).max(extent / (1u64 << 20) as f64);
        if !(cell.is_finite() && cell > 0.0) {
            // Non-finite positions (a blown-up run): no pairs; the solver's NaN/energy check
            // reports the cause.
            return;
        }
        let ncol = ((x1 - x0) / cell).floor() as u64 + 1;
        let col_row = |i: usize| {
            let ix = ((c.cx[i] - x0) / cell).floor() as u64;
            let iy = ((c.cy[i] - y0) / cell).floor() as u64;
            (ix.min(ncol - 1), iy)
        };
        for i in 0..n {
            let (ix, iy) = col_row(i);
            self.keys.push((iy * ncol + ix, i as u32));
        }
        self.keys.sort_unstable();
        self.frame = Some(Frame {
            x0,
            y0,
            cell,
            ncol,
            nrow: self.keys.last().map_or(1, |e| e.0 / ncol + 1),
            r_max,
        });
        let keys = &self.keys;
        let range = |key: u64| {
            let lo = keys.partition_point(|e| e.0 < key);
            let hi = lo + keys[lo..].partition_point(|e| e.0 == key);
            lo..hi
        };
        let mut consider = |a: u32, b: u32, out: &mut Vec<(u32, u32)>| {
            let (i, j) = (a.min(b) as usize, a.max(b) as usize);
            if c.near(i, j, skin) && allowed(i, j) {
                out.push((i as u32, j as u32));
            }
        };
        for (pos, &(key, i)) in keys.iter().enumerate() {
            // Same cell: the later entries only, so each pair is seen once.
            for &(k2, j) in &keys[pos + 1..] {
                if k2 != key {
                    break;
                }
                consider(i, j, out);
            }
            // Forward half of the 8 neighbours: (+1, 0), (−1, +1), (0, +1), (+1, +1).
            let (ix, iy) = (key % ncol, key / ncol);
            for (dx, dy) in [(1i64, 0i64), (-1, 1), (0, 1), (1, 1)] {
                let jx = ix as i64 + dx;
                if jx < 0 || jx >= ncol as i64 {
                    continue;
                }
                let nkey = (iy + dy as u64) * ncol + jx as u64;
                for e in range(nkey) {
                    consider(i, keys[e].1, out);
                }
            }
        }
    }
}

impl CellGrid {
    /// Places circles `from..` of `c` (those added since the search) in the search's cells, so
    /// that [`CellGrid::for_each_near`] finds them too; circles outside the searched box are
    /// kept aside and offered to every query. Returns false, placing nothing, when the grid
    /// cannot hold them: no search yet, or a circle larger than its cells were sized for (or not
    /// finite). Circles already placed must not be placed again.
    pub fn insert(&mut self, c: &Circles, from: usize) -> bool {
        let Some(fr) = self.frame else {
            return false;
        };
        let n = c.r.len();
        if !(from..n).all(|i| c.r[i] <= fr.r_max && c.cx[i].is_finite() && c.cy[i].is_finite()) {
            return false;
        }
        let tail = self.added.len();
        for i in from..n {
            let ix = ((c.cx[i] - fr.x0) / fr.cell).floor();
            let iy = ((c.cy[i] - fr.y0) / fr.cell).floor();
            if ix < 0.0 || iy < 0.0 || ix >= fr.ncol as f64 || iy >= fr.nrow as f64 {
                self.stray.push(i as u32);
            } else {
                self.added.push((iy as u64 * fr.ncol + ix as u64, i as u32));
            }
        }
        // Merge the sorted new entries into the sorted old ones (a few per update into
        // thousands: no full sort).
        self.added[tail..].sort_unstable();
        self.merged.clear();
        let (old, new) = self.added.split_at(tail);
        let (mut i, mut j) = (0, 0);
        while i < old.len() && j < new.len() {
            if old[i] <= new[j] {
                self.merged.push(old[i]);
                i += 1;
            } else {
                self.merged.push(new[j]);
                j += 1;
            }
        }
        self.merged.extend_from_slice(&old[i..]);
        self.merged.extend_from_slice(&new[j..]);
        std::mem::swap(&mut self.added, &mut self.merged);
        true
    }

    /// Calls `f(j)` for every circle `j` of the last search, or placed since by
    /// [`CellGrid::insert`], that may lie within reach of a circle of radius `r` at (`cx`, `cy`)
    /// grown by the same skin: those in its cell and the 8 around it, and every placed circle
    /// outside the searched box. Returns false, calling nothing, when the grid cannot answer: no
    /// search yet, or `r` is larger than the radius its cells were sized for (then a partner may
    /// lie two cells away). The caller tests the candidates with [`Circles::near`].
    pub fn for_each_near(&self, cx: f64, cy: f64, r: f64, mut f: impl FnMut(usize)) -> bool {
        let Some(fr) = self.frame else {
            return false;
        };
        if !(r <= fr.r_max && cx.is_finite() && cy.is_finite()) {
            return false;
        }
        for &j in &self.stray {
            f(j as usize);
        }
        // Signed cells: a circle outside the searched box still sees the cells along its edge.
        let ix = ((cx - fr.x0) / fr.cell).floor();
        let iy = ((cy - fr.y0) / fr.cell).floor();
        let (ncol, nrow) = (fr.ncol as f64, fr.nrow as f64);
        if ix < -1.0 || iy < -1.0 || ix > ncol || iy > nrow {
            // More than a cell away from every circle in the box: nothing there within reach.
            return true;
        }
        let (ix, iy) = (ix as i64, iy as i64);
        for keys in [&self.keys, &self.added] {
            for jy in (iy - 1).max(0)..=(iy + 1).min(fr.nrow as i64 - 1) {
                let lo_key = jy as u64 * fr.ncol + (ix - 1).max(0) as u64;
                let hi_key = jy as u64 * fr.ncol + (ix + 1).min(fr.ncol as i64 - 1) as u64;
                if hi_key < lo_key {
                    continue;
                }
                let lo = keys.partition_point(|e| e.0 < lo_key);
                for e in &keys[lo..] {
                    if e.0 > hi_key {
                        break;
                    }
                    f(e.1 as usize);
                }
            }
        }
        true
    }
}

/// The reference answer: every pair i < j within reach for which `allowed(i, j)` holds, O(n²).
pub fn brute_force(
    c: &Circles,
    skin: f64,
    mut allowed: impl FnMut(usize, usize) -> bool,
) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    for i in 0..c.r.len() {
        for j in i + 1..c.r.len() {
            if c.near(i, j, skin) && allowed(i, j) {
                out.push((i as u32, j as u32));
            }
        }
    }
    out
}
