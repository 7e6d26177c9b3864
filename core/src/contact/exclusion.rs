//! Which triangle pairs may touch (docs/physics.md §5: "intact neighbours are held by their joint
//! and need no contact").
//!
//! * Two triangles sharing an edge interact only once the cohesive joint on that edge broke.
//! * Two triangles sharing only a vertex are excluded while they are still connected through
//!   intact joints around that vertex (the joints hold them; at rest they touch only at the
//!   point, and under strain a contact there would double-count the joints' stiffness).
//!
//! Vertices are the groups of node copies tied by joints; "connected through intact joints" is
//! a component label per node, recomputed for the two vertices of a joint when it breaks.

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

    /// Whether joint `c` is broken.
    pub fn is_broken(&self, c: usize) -> bool {
        self.broken[c]
    }

    /// Mark joint `c` broken and relabel the node components of its two vertices.
    /// Returns false if it was already broken.
    pub fn break_joint(&mut self, c: usize) -> bool {
        if self.broken[c] {
            return false;
        }
        self.broken[c] = true;
        let [ap, aq, _, _] = self.joint_nodes[c];
        for node in [ap, aq] {
            self.relabel(self.vertex[node as usize] as usize);
        }
        true
    }

    /// The copy across intact joints of `node` through its triangle's edge `k`, if any.
    fn across(&self, node: u32, k: usize) -> Option<u32> {
        let t = (node / 3) as usize;
        let c = self.edge_joint[t][k];
        if c == NONE || self.broken[c as usize] {
            return None;
        }
        let [ap, aq, bp, bq] = self.joint_nodes[c as usize];
        [(ap, bp), (aq, bq), (bp, ap), (bq, aq)]
            .into_iter()
            .find(|&(u, _)| u == node)
            .map(|(_, v)| v)
    }

    /// Flood-fill the components of vertex `v`'s copies over intact joints.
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
