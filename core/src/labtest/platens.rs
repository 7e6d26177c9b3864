//! Rigid flat platens and piece-to-piece contact as the solver's [`ContactModel`]
//! (PHYSICS.md §5, §8): the contact module's [`ContactSystem`] plus moving [`Platen`]s.
//!
//! Each platen moves along its own normal (into the specimen) with a prescribed speed programme
//! (a cosine ramp, [`SpeedProgramme`]); the contact step writes its reaction, which the lab test
//! reads through a shared [`PlatenReadout`]. The platens' work on the specimen is reported as the
//! contact model's boundary work, so the energy budget closes with moving platens.
//!
//! Platen work: a rigid platen moving from p to p + Δp against nodes frozen at xⁿ does the work
//! E(p + Δp, xⁿ) − E(p, xⁿ) on the penalty energy E = (p_n/2)∫δ² of the edges it touches (the
//! nodes' own motion is the contact force's work, inside the solver's budget). Evaluating that
//! difference exactly, instead of F·Δp, keeps the budget closed from the first touch, where the
//! energy grows like a high power of the travel and a one-sided sum would lag it.

use std::sync::{Arc, Mutex};

use crate::contact::platen::edge_penetration;
use crate::contact::{ContactParams, ContactSystem, Platen};
use crate::solver::{ContactModel, ContactSums};
use crate::topology::FdemMesh;

/// Speed of a platen or grip against time: 0 before `start_s`, a cosine ramp from 0 to
/// `speed_m_s` over `ramp_s` (PHYSICS.md §6: smooth start over ≳ 10 wave transits), then constant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedProgramme {
    /// Final speed, m/s.
    pub speed_m_s: f64,
    /// When the ramp starts, s.
    pub start_s: f64,
    /// Ramp duration, s.
    pub ramp_s: f64,
}

impl SpeedProgramme {
    /// Speed at time `t`, m/s.
    pub fn at(&self, t: f64) -> f64 {
        let tau = t - self.start_s;
        if tau <= 0.0 {
            0.0
        } else if tau >= self.ramp_s {
            self.speed_m_s
        } else {
            0.5 * self.speed_m_s * (1.0 - (std::f64::consts::PI * tau / self.ramp_s).cos())
        }
    }
}

/// What the lab test reads of the platens after each step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlatenReadout {
    /// Reaction force on each platen, N per metre of thickness.
    pub force: Vec<[f64; 2]>,
    /// Distance each platen has travelled along its normal (into the specimen), m.
    pub travel_m: Vec<f64>,
}

/// Contact for a lab test: pieces (after joints break) and rigid platens.
pub struct LabContact {
    system: ContactSystem,
    platens: Vec<Platen>,
    programmes: Vec<SpeedProgramme>,
    travel_m: Vec<f64>,
    time_s: f64,
    pieces: bool,
    readout: Arc<Mutex<PlatenReadout>>,
    /// Free edges that may touch a platen (node pairs), as the contact system lists them.
    edges: Vec<(u32, u32)>,
    penalty_pa: f64,
}

impl std::fmt::Debug for LabContact {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LabContact")
            .field("platens", &self.platens)
            .field("pieces", &self.pieces)
            .finish_non_exhaustive()
    }
}

impl LabContact {
    /// Contact on `mesh` with these platens (each with its speed programme). With `pieces`
    /// false only the platens act (broken joints never become contact faces).
    pub fn new(
        mesh: &FdemMesh,
        params: ContactParams,
        platens: Vec<(Platen, SpeedProgramme)>,
        pieces: bool,
    ) -> Self {
        let n = platens.len();
        let (platens, programmes) = platens.into_iter().unzip();
        LabContact {
            system: ContactSystem::new(mesh, params),
            platens,
            programmes,
            travel_m: vec![0.0; n],
            time_s: 0.0,
            pieces,
            readout: Arc::new(Mutex::new(PlatenReadout {
                force: vec![[0.0; 2]; n],
                travel_m: vec![0.0; n],
            })),
            edges: mesh
                .boundary_edges
                .iter()
                .map(|&(t, k)| (3 * t + k as u32, 3 * t + (k as u32 + 1) % 3))
                .collect(),
            penalty_pa: params.penalty_pa,
        }
    }

    /// Penalty energy (J per m) of the listed edges against a platen at `point`, nodes at x, y.
    fn platen_energy(&self, normal: [f64; 2], point: [f64; 2], x: &[f64], y: &[f64]) -> f64 {
        let gap = |i: u32| {
            let i = i as usize;
            (x[i] - point[0]) * normal[0] + (y[i] - point[1]) * normal[1]
        };
        self.edges
            .iter()
            .filter_map(|&(a, b)| edge_penetration(gap(a), gap(b)))
            .map(|pen| self.penalty_pa * pen.half_sq)
            .sum()
    }

    /// The shared readout (clone the `Arc` before handing the model to the solver).
    pub fn readout(&self) -> Arc<Mutex<PlatenReadout>> {
        Arc::clone(&self.readout)
    }
}

impl ContactModel for LabContact {
    fn activate_broken(&mut self, mesh: &FdemMesh, cohesive: usize) {
        if self.pieces {
            self.system.activate_broken(mesh, cohesive);
            // Both faces become free edges (the same ones the contact system adds).
            let [ap, _, _, bq] = mesh.coh_nodes[cohesive];
            let [ta, tb] = mesh.coh_tris[cohesive];
            for (t, k) in [(ta, ap % 3), (tb, bq % 3)] {
                self.edges.push((3 * t + k, 3 * t + (k + 1) % 3));
            }
        }
    }

    fn compute(
        &mut self,
        x: &[f64],
        y: &[f64],
        vx: &[f64],
        vy: &[f64],
        dt: f64,
        fx: &mut [f64],
        fy: &mut [f64],
    ) -> ContactSums {
        // The platen speed of the interval [t, t + Δt], taken at its middle.
        let t_mid = self.time_s + 0.5 * dt;
        for (p, prog) in self.platens.iter_mut().zip(&self.programmes) {
            let v = prog.at(t_mid);
            p.velocity = [v * p.normal[0], v * p.normal[1]];
        }
        let step = self
            .system
            .compute(x, y, vx, vy, dt, fx, fy, &mut self.platens);
        let mut work = 0.0;
        for i in 0..self.platens.len() {
            let p = self.platens[i];
            let next = [p.point[0] + p.velocity[0] * dt, p.point[1] + p.velocity[1] * dt];
            if p.velocity != [0.0, 0.0] {
                work += self.platen_energy(p.normal, next, x, y)
                    - self.platen_energy(p.normal, p.point, x, y);
            }
            self.platens[i].point = next;
            self.travel_m[i] += (p.velocity[0] * p.normal[0] + p.velocity[1] * p.normal[1]) * dt;
        }
        self.time_s += dt;
        if let Ok(mut r) = self.readout.lock() {
            for (i, p) in self.platens.iter().enumerate() {
                r.force[i] = p.force;
                r.travel_m[i] = self.travel_m[i];
            }
        }
        ContactSums {
            friction_dissipated_j: step.friction_dissipated_j,
            contact_energy_j: step.contact_energy_j,
            boundary_work_j: work,
            pairs: step.pairs,
        }
    }

    fn always_active(&self) -> bool {
        !self.platens.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speed_programme_is_a_smooth_delayed_ramp() {
        let p = SpeedProgramme {
            speed_m_s: 2.0,
            start_s: 1.0,
            ramp_s: 2.0,
        };
        assert_eq!(p.at(0.5), 0.0);
        assert_eq!(p.at(1.0), 0.0);
        assert!((p.at(2.0) - 1.0).abs() < 1e-12);
        assert_eq!(p.at(3.0), 2.0);
        assert_eq!(p.at(10.0), 2.0);
        // Zero slope at both ends of the ramp.
        let d = 1e-6;
        assert!((p.at(1.0 + d) - p.at(1.0)) / d < 1e-5);
        assert!((p.at(3.0) - p.at(3.0 - d)) / d < 1e-5);
    }
}
