//! The force stages of a step: joint tractions, damage and breakage into per-element buffers,
//! then the triangle forces written straight into the nodes each triangle owns, with a gather of
//! the joint forces in a fixed order. Both run over fixed-size parallel chunks.

use rayon::prelude::*;

use super::cohesive::{self, CohesiveSums};
use super::triangle::{self, TRI_BLOCK};
use super::{COH_CHUNK, Solver};

/// Triangles per parallel chunk (fixed: chunking defines the order of float sums).
const TRI_CHUNK: usize = 512;

impl Solver {
    /// Joint forces into the per-element buffers, in parallel chunks.
    pub(super) fn cohesive_stage(&mut self, want_energy: bool) -> CohesiveSums {
        let (x, y, laws) = (&self.x, &self.y, &self.laws);
        let fracture = self.params.fracture;
        let contact_takes_compression = self.params.contact && self.contact.is_some();
        // Each chunk's share of the softening pool (the pool is in joint order).
        let mut pool = Vec::with_capacity(self.coh_arrivals.len());
        let (mut joints, mut states) = (&self.coh_soft.joint[..], &mut self.coh_soft.state[..]);
        for chunk in 0..self.coh_arrivals.len() {
            let end = joints.partition_point(|&j| (j as usize) < (chunk + 1) * COH_CHUNK);
            let (j_here, j_rest) = joints.split_at(end);
            let (s_here, s_rest) = std::mem::take(&mut states).split_at_mut(end);
            pool.push(cohesive::PoolChunk {
                joint: j_here,
                state: s_here,
            });
            (joints, states) = (j_rest, s_rest);
        }
        self.coh
            .par_chunks(COH_CHUNK)
            .zip(self.coh_status.par_chunks_mut(COH_CHUNK))
            .zip(pool)
            .zip(self.coh_arrivals.par_iter_mut())
            .zip(self.coh_loosened.par_iter_mut())
            .zip(self.coh_force[..self.coh.len()].par_chunks_mut(COH_CHUNK))
            .enumerate()
            .map(|(chunk, (((((k, st), so), arr), loose), f))| {
                arr.clear();
                loose.clear();
                let first = chunk * COH_CHUNK;
                cohesive::cohesive_chunk(
                    k,
                    laws,
                    st,
                    first,
                    so,
                    arr,
                    loose,
                    f,
                    x,
                    y,
                    fracture,
                    want_energy,
                    contact_takes_compression,
                )
            })
            .collect_into_vec(&mut self.scratch_coh);
        let mut total = CohesiveSums::default();
        for s in &self.scratch_coh {
            total.dissipated += s.dissipated;
            total.stored += s.stored;
            total.newly_broken += s.newly_broken;
            total.retired += s.retired;
        }
        if total.retired > 0 || self.coh_arrivals.iter().any(|a| !a.is_empty()) {
            self.coh_soft.update(&self.coh_status, &self.coh_arrivals);
        }
        total
    }

    /// Triangle forces into the nodes they own, plus the joint forces on those nodes.
    pub(super) fn triangle_stage(&mut self, want_energy: bool) -> f64 {
        let (x, y, vx, vy) = (&self.x, &self.y, &self.vx, &self.vy);
        let (tri, cf, node_coh) = (&self.tri, self.coh_force.as_flattened(), &self.node_coh);
        self.fx
            .par_chunks_mut(3 * TRI_CHUNK)
            .zip(self.fy.par_chunks_mut(3 * TRI_CHUNK))
            .zip(self.fvx.par_chunks_mut(3 * TRI_CHUNK))
            .zip(self.fvy.par_chunks_mut(3 * TRI_CHUNK))
            .enumerate()
            .map(|(chunk, (((fx, fy), fvx), fvy))| {
                let first = chunk * TRI_CHUNK;
                let nt = fx.len() / 3;
                let mut energy = 0.0;
                let mut out = triangle::BlockForces::default();
                let mut lt0 = 0;
                while lt0 < nt {
                    let m = TRI_BLOCK.min(nt - lt0);
                    let n0 = 3 * (first + lt0);
                    let nodes = n0..n0 + 3 * m;
                    triangle::triangle_block(
                        &tri[first + lt0..first + lt0 + m],
                        &x[nodes.clone()],
                        &y[nodes.clone()],
                        &vx[nodes.clone()],
                        &vy[nodes],
                        &mut out,
                    );
                    for b in 0..m {
                        let lt = lt0 + b;
                        for c in 0..3 {
                            let node = n0 + 3 * b + c;
                            let [ia, ib] = node_coh[node].map(|i| i as usize);
                            let l = 3 * lt + c;
                            fx[l] = out.fx[c][b] + cf[ia] + cf[ib];
                            fy[l] = out.fy[c][b] + cf[ia + 1] + cf[ib + 1];
                            fvx[l] = out.fvx[c][b];
                            fvy[l] = out.fvy[c][b];
                        }
                        if want_energy {
                            energy += out.strain_energy[b];
                        }
                    }
                    lt0 += m;
                }
                energy
            })
            .collect_into_vec(&mut self.scratch_tri);
        self.scratch_tri.iter().sum()
    }
}
