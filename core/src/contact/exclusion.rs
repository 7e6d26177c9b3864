//! Which triangle pairs may touch (docs/physics.md §5: "intact neighbours are held by their joint
//! and need no contact").
//!
//! * Two triangles sharing an edge interact only once the cohesive joint on that edge broke.
//! * Two triangles sharing only a vertex are excluded while they are still connected through
//!   elastic joints around that vertex (the joints hold them; at rest they touch only at the
//!   point, and under strain a contact there would double-count the joints' stiffness). A joint
//!   that has passed its peak no longer holds the vertex: it may slip by many micrometres
//!   before it breaks, and the fan triangles it used to hold together would interpenetrate
//!   unresisted, then meet contact with that overlap at once when the fan splits (issue 15).
//!
//! Vertices are the groups of node copies tied by joints; "connected through elastic joints" is
//! a component label per node, recomputed for the two vertices of a joint when it softens.

use crate::topology::FdemMesh;

/// No neighbour / no joint.
const NONE: u32 = u32::MAX;

/// Joint connectivity of the mesh and which joints are broken.
#[derive(Debug, Clone, Default)]
pub struct Bonds {
    /// Joint on each triangle edge k (corner k → k+1), or `NONE` on a free surface.
    edge_joint: Vec<[u32; 3]>,
    /// Triangle across each edge, or `NONE`.
    edge_tri: Vec<[u32; 3]>,
    /// Vertex (group of coincident node copies) of each node.
    vertex: Vec<u32>,
    /// Nodes of vertex v: `vertex_nodes[vertex_start[v]..vertex_start[v + 1]]`.
    vertex_start: Vec<u32>,
    vertex_nodes: Vec<u32>,
    /// Component of each node among its vertex's copies under intact joints.
    component: Vec<u32>,
    /// Nodes `[A.P, A.Q, B.P, B.Q]` of each joint.
    joint_nodes: Vec<[u32; 4]>,
    /// Whether each joint is broken.
    broken: Vec<bool>,
    /// Whether each joint has let go of its vertices (softening or broken).
    loose: Vec<bool>,
    /// Whether each vertex lies on a free surface (the outline or a broken joint's face).
    surface: Vec<bool>,
    stack: Vec<u32>,
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[parent[i as usize] as usize];
        parent[i as usize] = p;
        i = p;
    }
    i
}

impl Bonds {
    /// Connectivity of `mesh` with every joint intact.
    pub fn new(mesh: &FdemMesh) -> Self {
        let nt = mesh.n_triangles();
        let nn = mesh.n_nodes();
        let mut edge_joint = vec![[NONE; 3]; nt];
        let mut edge_tri = vec![[NONE; 3]; nt];
        let mut parent: Vec<u32> = (0..nn as u32).collect();
        for (c, (nodes, tris)) in mesh.coh_nodes.iter().zip(&mesh.coh_tris).enumerate() {
            let [ap, _, bp, bq] = *nodes;
            let (ta, tb) = (tris[0] as usize, tris[1] as usize);
            // A's edge starts at A.P; B's edge (running Q→P in B) starts at B.Q.
            let (ka, kb) = ((ap % 3) as usize, (bq % 3) as usize);
            edge_joint[ta][ka] = c as u32;
            edge_tri[ta][ka] = tb as u32;
            edge_joint[tb][kb] = c as u32;
            edge_tri[tb][kb] = ta as u32;
            for (u, v) in [(nodes[0], bp), (nodes[1], bq)] {
                let (ru, rv) = (find(&mut parent, u), find(&mut parent, v));
                if ru != rv {
                    parent[ru.max(rv) as usize] = ru.min(rv);
                }
            }
        }
        let mut vertex = vec![0u32; nn];
        for i in 0..nn as u32 {
            vertex[i as usize] = find(&mut parent, i);
        }
        // Compact vertex ids in node order, then a CSR list of their nodes.
        let mut id = vec![NONE; nn];
        let mut nv = 0u32;
        for i in 0..nn {
            let root = vertex[i] as usize;
            if id[root] == NONE {
                id[root] = nv;
                nv += 1;
            }
            vertex[i] = id[root];
        }
        let mut vertex_start = vec![0u32; nv as usize + 1];
        for &v in &vertex {
            vertex_start[v as usize + 1] += 1;
        }
        for v in 0..nv as usize {
            vertex_start[v + 1] += vertex_start[v];
        }
        let mut fill = vertex_start.clone();
        let mut vertex_nodes = vec![0u32; nn];
        for (i, &v) in vertex.iter().enumerate() {
            vertex_nodes[fill[v as usize] as usize] = i as u32;
            fill[v as usize] += 1;
        }
        // All joints intact: every copy of a vertex is in one component.
        let component = vertex.clone();
        Bonds {
            edge_joint,
            edge_tri,
            vertex,
            vertex_start,
            vertex_nodes,
            component,
            joint_nodes: mesh.coh_nodes.clone(),
            broken: vec![false; mesh.n_cohesive()],
            loose: vec![false; mesh.n_cohesive()],
            surface: vec![false; nv as usize],
            stack: Vec::new(),
        }
    }

    /// Triangles owning a copy of `node`'s vertex (its fan), in node order.
    pub fn fan(&self, node: usize) -> impl Iterator<Item = u32> + '_ {
        let v = self.vertex[node] as usize;
        let (s, e) = (
            self.vertex_start[v] as usize,
            self.vertex_start[v + 1] as usize,
        );
        self.vertex_nodes[s..e].iter().map(|&n| n / 3)
    }

    /// Mark `node`'s vertex as lying on a free surface.
    pub fn mark_surface(&mut self, node: usize) {
        self.surface[self.vertex[node] as usize] = true;
    }

    /// Whether `node`'s vertex lies on a free surface.
    pub fn on_surface(&self, node: usize) -> bool {
        self.surface[self.vertex[node] as usize]
    }

    /// Whether joint `c` is broken.
    pub fn is_broken(&self, c: usize) -> bool {
        self.broken[c]
    }

    /// Mark joint `c` broken (the pair across it may touch), loosening it first if it was not.
    /// Returns false if it was already broken.
    pub fn break_joint(&mut self, c: usize) -> bool {
        if self.broken[c] {
            return false;
        }
        self.loosen_joint(c);
        self.broken[c] = true;
        true
    }

    /// Joint `c` has passed its peak: it no longer holds its two vertices together, so relabel
    /// their node components. The pair across it stays excluded until it breaks. Returns which
    /// of its two vertices (A.P's, A.Q's) split into more components, so that new vertex-sharing
    /// pairs may touch there (none if it was already loose).
    pub fn loosen_joint(&mut self, c: usize) -> [bool; 2] {
        if self.loose[c] {
            return [false; 2];
        }
        self.loose[c] = true;
        let [ap, aq, _, _] = self.joint_nodes[c];
        [ap, aq].map(|node| {
            let v = self.vertex[node as usize] as usize;
            let before = self.components(v);
            self.relabel(v);
            self.components(v) > before
        })
    }

    /// How many components vertex `v`'s copies form (distinct labels; a fan has a few copies).
    fn components(&self, v: usize) -> usize {
        let range = self.vertex_start[v] as usize..self.vertex_start[v + 1] as usize;
        let labels = |i: usize| self.component[self.vertex_nodes[i] as usize];
        range
            .clone()
            .filter(|&i| (range.start..i).all(|j| labels(j) != labels(i)))
            .count()
    }

    /// The copy across elastic joints of `node` through its triangle's edge `k`, if any.
    fn across(&self, node: u32, k: usize) -> Option<u32> {
        let t = (node / 3) as usize;
        let c = self.edge_joint[t][k];
        if c == NONE || self.loose[c as usize] {
            return None;
        }
        let [ap, aq, bp, bq] = self.joint_nodes[c as usize];
        [(ap, bp), (aq, bq), (bp, ap), (bq, aq)]
            .into_iter()
            .find(|&(u, _)| u == node)
            .map(|(_, v)| v)
    }

    /// Flood-fill the components of vertex `v`'s copies over elastic joints.
    fn relabel(&mut self, v: usize) {
        let (s, e) = (
            self.vertex_start[v] as usize,
            self.vertex_start[v + 1] as usize,
        );
        for i in s..e {
            self.component[self.vertex_nodes[i] as usize] = NONE;
        }
        for i in s..e {
            let seed = self.vertex_nodes[i];
            if self.component[seed as usize] != NONE {
                continue;
            }
            self.component[seed as usize] = seed;
            self.stack.clear();
            self.stack.push(seed);
            while let Some(node) = self.stack.pop() {
                let k = (node % 3) as usize;
                // A node at corner k lies on edges k (k→k+1) and k+2 (k−1→k).
                for edge in [k, (k + 2) % 3] {
                    if let Some(other) = self.across(node, edge)
                        && self.component[other as usize] == NONE
                    {
                        self.component[other as usize] = seed;
                        self.stack.push(other);
                    }
                }
            }
        }
    }

    /// Whether triangles `a` and `b` (a ≠ b) may form a contact pair.
    pub fn may_touch(&self, a: usize, b: usize) -> bool {
        for k in 0..3 {
            if self.edge_tri[a][k] == b as u32 {
                return self.broken[self.edge_joint[a][k] as usize];
            }
        }
        for i in FdemMesh::tri_nodes(a) {
            for j in FdemMesh::tri_nodes(b) {
                if self.vertex[i] == self.vertex[j] {
                    return self.component[i] != self.component[j];
                }
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::topology::structured_rectangle;

    #[test]
    fn softened_joints_free_the_fan_pairs_and_only_breaks_free_the_pair_across() {
        // A 4 × 4 grid of squares cut into triangles: the vertex at (0.5, 0.5) has a fan of
        // eight, joined by eight radial joints in a ring.
        let mesh = FdemMesh::from_triangulation(&structured_rectangle(1.0, 1.0, 4, 4));
        let mut bonds = Bonds::new(&mesh);
        let centre = (0..mesh.n_nodes())
            .find(|&n| mesh.node_x[n] == 0.5 && mesh.node_y[n] == 0.5)
            .unwrap();
        let fan: Vec<u32> = bonds.fan(centre).collect();
        assert_eq!(fan.len(), 8);
        let pairs = |b: &Bonds| {
            let mut free = Vec::new();
            for (i, &a) in fan.iter().enumerate() {
                for &t in &fan[i + 1..] {
                    if b.may_touch(a as usize, t as usize) {
                        free.push((a, t));
                    }
                }
            }
            free
        };
        assert!(
            pairs(&bonds).is_empty(),
            "all joints elastic: the fan is held"
        );
        let at_centre: Vec<usize> = (0..mesh.n_cohesive())
            .filter(|&c| {
                let [ap, aq, _, _] = mesh.coh_nodes[c];
                [ap, aq]
                    .iter()
                    .any(|&n| bonds.vertex[n as usize] == bonds.vertex[centre])
            })
            .collect();
        assert_eq!(at_centre.len(), 8);
        // One loose joint leaves the ring connected the other way round: nothing splits.
        let vertex = bonds.vertex.clone();
        let centre_end = |c: usize| {
            let [ap, _, _, _] = mesh.coh_nodes[c];
            usize::from(vertex[ap as usize] != vertex[centre])
        };
        let first = at_centre[0];
        assert!(!bonds.loosen_joint(first)[centre_end(first)]);
        assert!(pairs(&bonds).is_empty());
        assert_eq!(bonds.loosen_joint(first), [false; 2], "already loose");
        // A second one splits the ring: vertex-sharing pairs across the split may touch.
        let second = at_centre[3];
        assert!(bonds.loosen_joint(second)[centre_end(second)]);
        let free = pairs(&bonds);
        assert!(!free.is_empty());
        // Not the pairs across the loose joints: they share an edge and wait for the break.
        for c in [first, second] {
            let [ta, tb] = mesh.coh_tris[c];
            assert!(!bonds.may_touch(ta as usize, tb as usize));
            assert!(bonds.break_joint(c));
            assert!(bonds.may_touch(ta as usize, tb as usize));
        }
        assert_eq!(pairs(&bonds).len(), free.len() + 2);
    }
}
