//! Test-only helpers for the contact tests: a tiny explicit FDEM-like model (St Venant–Kirchhoff
//! constant-strain triangles, joints as stiff zero-length node springs, symplectic Euler) and a
//! portable random generator. Not part of the library: the real solver lives in `solver`.
#![allow(dead_code)]

use grainfrac_core::contact::{ContactStep, ContactSystem, Platen};
use grainfrac_core::topology::{FdemMesh, Triangulation, structured_rectangle};

/// SplitMix64: a small portable generator, so seeded loops give the same cases everywhere.
pub struct Rng(pub u64);

impl Rng {
    /// Next raw 64-bit value.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// Several structured rectangles `(x0, y0, w, h, nx, ny)` in one triangulation (separate
/// bodies: no shared vertices between them).
pub fn blocks(specs: &[(f64, f64, f64, f64, usize, usize)]) -> Triangulation {
    let mut out = Triangulation::default();
    for &(x0, y0, w, h, nx, ny) in specs {
        let b = structured_rectangle(w, h, nx, ny);
        let base = out.points.len() as u32;
        out.points
            .extend(b.points.iter().map(|p| [p[0] + x0, p[1] + y0]));
        out.triangles
            .extend(b.triangles.iter().map(|t| t.map(|v| v + base)));
        out.triangle_grain.extend(&b.triangle_grain);
        out.triangle_phase.extend(&b.triangle_phase);
    }
    out
}

/// A small explicit model: elastic triangles, joint node springs, gravity, mass damping.
pub struct Model {
    pub mesh: FdemMesh,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
    pub fx: Vec<f64>,
    pub fy: Vec<f64>,
    pub mass: Vec<f64>,
    /// Plane-strain Lamé constants, Pa.
    pub lambda: f64,
    pub mu: f64,
    /// Joint node-spring stiffness, N/m per m.
    pub tie_k: f64,
    /// Gravity, m/s².
    pub gravity: [f64; 2],
    /// Mass-proportional damping, 1/s.
    pub damping: f64,
    /// Nodes held in place (velocity kept zero).
    pub fixed: Vec<bool>,
    dm_inv: Vec<[f64; 4]>,
    area0: Vec<f64>,
}

impl Model {
    /// The model of `tri` with density `rho` (kg/m³), Young's modulus `e` (Pa), Poisson `nu`
    /// and joint springs `tie_k`.
    pub fn new(tri: &Triangulation, rho: f64, e: f64, nu: f64, tie_k: f64) -> Self {
        let mesh = FdemMesh::from_triangulation(tri);
        let nn = mesh.n_nodes();
        let mut mass = vec![0.0; nn];
        let mut dm_inv = Vec::new();
        let mut area0 = Vec::new();
        for t in 0..mesh.n_triangles() {
            let a = mesh.triangle_area(t);
            let [i, j, k] = FdemMesh::tri_nodes(t);
            for n in [i, j, k] {
                mass[n] = rho * a / 3.0;
            }
            let (a11, a12) = (
                mesh.node_x[j] - mesh.node_x[i],
                mesh.node_x[k] - mesh.node_x[i],
            );
            let (a21, a22) = (
                mesh.node_y[j] - mesh.node_y[i],
                mesh.node_y[k] - mesh.node_y[i],
            );
            let det = a11 * a22 - a12 * a21;
            dm_inv.push([a22 / det, -a12 / det, -a21 / det, a11 / det]);
            area0.push(a);
        }
        Model {
            x: mesh.node_x.clone(),
            y: mesh.node_y.clone(),
            vx: vec![0.0; nn],
            vy: vec![0.0; nn],
            fx: vec![0.0; nn],
            fy: vec![0.0; nn],
            mass,
            lambda: e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)),
            mu: e / (2.0 * (1.0 + nu)),
            tie_k,
            gravity: [0.0, 0.0],
            damping: 0.0,
            fixed: vec![false; nn],
            dm_inv,
            area0,
            mesh,
        }
    }

    /// Zero the forces, add elastic, joint-spring and gravity forces; return the elastic energy
    /// (strain + joint springs), J per m.
    pub fn internal_forces(&mut self) -> f64 {
        self.fx.iter_mut().for_each(|f| *f = 0.0);
        self.fy.iter_mut().for_each(|f| *f = 0.0);
        let mut energy = 0.0;
        let (lam, mu) = (self.lambda, self.mu);
        for t in 0..self.mesh.n_triangles() {
            let [i, j, k] = FdemMesh::tri_nodes(t);
            let d = self.dm_inv[t];
            let (s11, s12) = (self.x[j] - self.x[i], self.x[k] - self.x[i]);
            let (s21, s22) = (self.y[j] - self.y[i], self.y[k] - self.y[i]);
            // F = Ds · Dm⁻¹
            let f = [
                s11 * d[0] + s12 * d[2],
                s11 * d[1] + s12 * d[3],
                s21 * d[0] + s22 * d[2],
                s21 * d[1] + s22 * d[3],
            ];
            // Green–Lagrange E = ½(FᵀF − I)
            let e11 = 0.5 * (f[0] * f[0] + f[2] * f[2] - 1.0);
            let e22 = 0.5 * (f[1] * f[1] + f[3] * f[3] - 1.0);
            let e12 = 0.5 * (f[0] * f[1] + f[2] * f[3]);
            let tr = e11 + e22;
            let (p11, p22, p12) = (
                lam * tr + 2.0 * mu * e11,
                lam * tr + 2.0 * mu * e22,
                2.0 * mu * e12,
            );
            let a0 = self.area0[t];
            energy += a0 * (0.5 * lam * tr * tr + mu * (e11 * e11 + e22 * e22 + 2.0 * e12 * e12));
            // P = F S; H = −A0 P Dm⁻ᵀ gives the forces on nodes j, k.
            let p = [
                f[0] * p11 + f[1] * p12,
                f[0] * p12 + f[1] * p22,
                f[2] * p11 + f[3] * p12,
                f[2] * p12 + f[3] * p22,
            ];
            let h = [
                -a0 * (p[0] * d[0] + p[1] * d[1]),
                -a0 * (p[0] * d[2] + p[1] * d[3]),
                -a0 * (p[2] * d[0] + p[3] * d[1]),
                -a0 * (p[2] * d[2] + p[3] * d[3]),
            ];
            self.fx[j] += h[0];
            self.fy[j] += h[2];
            self.fx[k] += h[1];
            self.fy[k] += h[3];
            self.fx[i] -= h[0] + h[1];
            self.fy[i] -= h[2] + h[3];
        }
        for c in 0..self.mesh.n_cohesive() {
            let [ap, aq, bp, bq] = self.mesh.coh_nodes[c].map(|n| n as usize);
            for (u, v) in [(ap, bp), (aq, bq)] {
                let (dx, dy) = (self.x[v] - self.x[u], self.y[v] - self.y[u]);
                energy += 0.5 * self.tie_k * (dx * dx + dy * dy);
                self.fx[u] += self.tie_k * dx;
                self.fy[u] += self.tie_k * dy;
                self.fx[v] -= self.tie_k * dx;
                self.fy[v] -= self.tie_k * dy;
            }
        }
        for n in 0..self.x.len() {
            self.fx[n] += self.mass[n] * self.gravity[0];
            self.fy[n] += self.mass[n] * self.gravity[1];
        }
        energy
    }

    /// One symplectic-Euler step (v += f/m·dt, x += v·dt). Returns the contact step and the
    /// energy at the start position x_n: kinetic energy of the synchronised velocity
    /// ½(v_{n−½} + v_{n+½}) + elastic + contact (gravity not included).
    pub fn step(
        &mut self,
        contact: &mut ContactSystem,
        platens: &mut [Platen],
        dt: f64,
    ) -> (ContactStep, f64) {
        let elastic = self.internal_forces();
        let cs = contact.compute(
            &self.x,
            &self.y,
            &self.vx,
            &self.vy,
            dt,
            &mut self.fx,
            &mut self.fy,
            platens,
        );
        let mut kinetic = 0.0;
        let keep = 1.0 / (1.0 + self.damping * dt);
        for n in 0..self.x.len() {
            if self.fixed[n] {
                continue;
            }
            let (ux, uy) = (self.vx[n], self.vy[n]);
            let wx = (ux + self.fx[n] / self.mass[n] * dt) * keep;
            let wy = (uy + self.fy[n] / self.mass[n] * dt) * keep;
            kinetic += 0.5 * self.mass[n] * (0.25 * (ux + wx).powi(2) + 0.25 * (uy + wy).powi(2));
            self.vx[n] = wx;
            self.vy[n] = wy;
            self.x[n] += wx * dt;
            self.y[n] += wy * dt;
        }
        (cs, kinetic + elastic + cs.contact_energy_j)
    }

    /// Total mass, kg per m.
    pub fn total_mass(&self) -> f64 {
        self.mass.iter().sum()
    }

    /// Mass-weighted mean position and velocity of the nodes `range` (m, m/s).
    pub fn mean(&self, range: std::ops::Range<usize>) -> ([f64; 2], [f64; 2]) {
        let (mut m, mut p, mut v) = (0.0, [0.0; 2], [0.0; 2]);
        for n in range {
            m += self.mass[n];
            p[0] += self.mass[n] * self.x[n];
            p[1] += self.mass[n] * self.y[n];
            v[0] += self.mass[n] * self.vx[n];
            v[1] += self.mass[n] * self.vy[n];
        }
        ([p[0] / m, p[1] / m], [v[0] / m, v[1] / m])
    }
}
