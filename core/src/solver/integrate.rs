//! The integrator: central differences v^{n+½} = v^{n−½} + Δt (f/m + g), x^{n+1} = x^n + Δt v^{n+½},
//! over all nodes in parallel chunks, with the kinetic energy and the damping and gravity powers
//! the energy budget sums.

use rayon::prelude::*;

use super::Solver;
use super::lanes::{F2, Real};

/// Nodes per parallel chunk of the integrator.
const NODE_CHUNK: usize = 2048;

/// Per-chunk sums of the integrator.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct IntegrateSums {
    pub(super) kinetic: f64,
    pub(super) damping_a: f64,
    pub(super) damping_b: f64,
    pub(super) gravity_a: f64,
    pub(super) gravity_b: f64,
}

/// One chunk's read-only nodal inputs to the integrator.
struct NodalInputs<'a> {
    fx: &'a [f64],
    fy: &'a [f64],
    fvx: &'a [f64],
    fvy: &'a [f64],
    mass: &'a [f64],
    inv_mass: &'a [f64],
}

/// One node's (or, in lanes, two nodes') central-difference update and energy terms.
struct NodeStep<R> {
    /// v^{n+½}, m/s.
    v1: [R; 2],
    /// x^{n+1}, m.
    x1: [R; 2],
    /// The terms of [`IntegrateSums`] in its field order: kinetic energy, J; damping power
    /// before and after the update and gravity power before and after, W (unsigned).
    terms: [R; 5],
}

/// The update of node(s) with mass `m` (inverse `im`), position `x0`, velocity `v0` (v^{n−½}),
/// force `f` and its viscous part `fv`: v^{n+½} = v^{n−½} + Δt (f/m + g), x += Δt v^{n+½}, and
/// the terms the energy budget sums. Written once over [`Real`], so that lanes do exactly the
/// scalar arithmetic.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn node_step<R: Real, const GRAVITY: bool>(
    dt: R,
    g: [R; 2],
    m: R,
    im: R,
    x0: [R; 2],
    v0: [R; 2],
    f: [R; 2],
    fv: [R; 2],
) -> NodeStep<R> {
    let zero = R::splat(0.0);
    let v1 = if GRAVITY {
        [
            v0[0] + dt * (f[0] * im + g[0]),
            v0[1] + dt * (f[1] * im + g[1]),
        ]
    } else {
        [v0[0] + dt * (f[0] * im), v0[1] + dt * (f[1] * im)]
    };
    let (gravity_a, gravity_b) = if GRAVITY {
        (
            m * (g[0] * v0[0] + g[1] * v0[1]),
            m * (g[0] * v1[0] + g[1] * v1[1]),
        )
    } else {
        (zero, zero)
    };
    NodeStep {
        v1,
        x1: [x0[0] + dt * v1[0], x0[1] + dt * v1[1]],
        terms: [
            R::splat(0.5) * m * (v0[0] * v1[0] + v0[1] * v1[1]),
            fv[0] * v0[0] + fv[1] * v0[1],
            fv[0] * v1[0] + fv[1] * v1[1],
            gravity_a,
            gravity_b,
        ],
    }
}

impl IntegrateSums {
    /// Add one node's [`NodeStep::terms`] (nodes in order keep the sums' bits).
    #[inline(always)]
    fn add<const GRAVITY: bool>(&mut self, [k, da, db, ga, gb]: [f64; 5]) {
        self.kinetic += k;
        self.damping_a -= da;
        self.damping_b -= db;
        if GRAVITY {
            self.gravity_a += ga;
            self.gravity_b += gb;
        }
    }
}

/// Central differences over one chunk of nodes, with its energy sums. `GRAVITY` false skips the
/// gravity work (zero then) when g = 0, the usual case. Two nodes per vector in lanes; the sums
/// still take one node after the other, so the bits are those of a node-by-node loop.
#[inline(always)]
fn integrate_chunk<const GRAVITY: bool>(
    dt: f64,
    [gx, gy]: [f64; 2],
    n: &NodalInputs<'_>,
    x: &mut [f64],
    y: &mut [f64],
    vx: &mut [f64],
    vy: &mut [f64],
) -> IntegrateSums {
    let mut s = IntegrateSums::default();
    let len = x.len();
    let (fx, fy, fvx, fvy) = (&n.fx[..len], &n.fy[..len], &n.fvx[..len], &n.fvy[..len]);
    let (mass, inv_mass) = (&n.mass[..len], &n.inv_mass[..len]);
    let (y, vx, vy) = (&mut y[..len], &mut vx[..len], &mut vy[..len]);
    let mut i = 0;
    while i + 2 <= len {
        let l = |a: &[f64]| F2([a[i], a[i + 1]]);
        let r = node_step::<F2, GRAVITY>(
            F2::splat(dt),
            [F2::splat(gx), F2::splat(gy)],
            l(mass),
            l(inv_mass),
            [l(x), l(y)],
            [l(vx), l(vy)],
            [l(fx), l(fy)],
            [l(fvx), l(fvy)],
        );
        for lane in 0..2 {
            s.add::<GRAVITY>(r.terms.map(|t| t.0[lane]));
        }
        [vx[i], vx[i + 1]] = r.v1[0].0;
        [vy[i], vy[i + 1]] = r.v1[1].0;
        [x[i], x[i + 1]] = r.x1[0].0;
        [y[i], y[i + 1]] = r.x1[1].0;
        i += 2;
    }
    if i < len {
        let r = node_step::<f64, GRAVITY>(
            dt,
            [gx, gy],
            mass[i],
            inv_mass[i],
            [x[i], y[i]],
            [vx[i], vy[i]],
            [fx[i], fy[i]],
            [fvx[i], fvy[i]],
        );
        s.add::<GRAVITY>(r.terms);
        [vx[i], vy[i]] = r.v1;
        [x[i], y[i]] = r.x1;
    }
    s
}

impl Solver {
    /// Central differences over all nodes, with the kinetic energy and the power sums.
    pub(super) fn integrate_stage(&mut self) -> IntegrateSums {
        let dt = self.time_step.dt_s;
        let [gx, gy] = self.params.gravity_m_s2;
        let (fx, fy, fvx, fvy) = (&self.fx, &self.fy, &self.fvx, &self.fvy);
        let (mass, inv_mass) = (&self.mass, &self.inv_mass);
        self.x
            .par_chunks_mut(NODE_CHUNK)
            .zip(self.y.par_chunks_mut(NODE_CHUNK))
            .zip(self.vx.par_chunks_mut(NODE_CHUNK))
            .zip(self.vy.par_chunks_mut(NODE_CHUNK))
            .enumerate()
            .map(|(chunk, (((x, y), vx), vy))| {
                let r = chunk * NODE_CHUNK..chunk * NODE_CHUNK + x.len();
                let nodal = NodalInputs {
                    fx: &fx[r.clone()],
                    fy: &fy[r.clone()],
                    fvx: &fvx[r.clone()],
                    fvy: &fvy[r.clone()],
                    mass: &mass[r.clone()],
                    inv_mass: &inv_mass[r],
                };
                if gx == 0.0 && gy == 0.0 {
                    integrate_chunk::<false>(dt, [gx, gy], &nodal, x, y, vx, vy)
                } else {
                    integrate_chunk::<true>(dt, [gx, gy], &nodal, x, y, vx, vy)
                }
            })
            .collect_into_vec(&mut self.scratch_int);
        let mut t = IntegrateSums::default();
        for s in &self.scratch_int {
            t.kinetic += s.kinetic;
            t.damping_a += s.damping_a;
            t.damping_b += s.damping_b;
            t.gravity_a += s.gravity_a;
            t.gravity_b += s.gravity_b;
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_two_lane_integrator_gives_the_bits_of_one_node_at_a_time() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let n = 37; // odd: the last node takes the one-lane path
        let mut v = |scale: f64| -> Vec<f64> {
            (0..n)
                .map(|_| scale * rng.random_range(-1.0..1.0))
                .collect()
        };
        let (fx, fy, fvx, fvy) = (v(1e3), v(1e3), v(10.0), v(10.0));
        let mass: Vec<f64> = v(1e-6).iter().map(|m| m.abs() + 1e-7).collect();
        let inv_mass: Vec<f64> = mass.iter().map(|m| 1.0 / m).collect();
        let (x0, y0, vx0, vy0) = (v(1e-2), v(1e-2), v(1.0), v(1.0));
        let dt = 3e-8;
        let inputs = NodalInputs {
            fx: &fx,
            fy: &fy,
            fvx: &fvx,
            fvy: &fvy,
            mass: &mass,
            inv_mass: &inv_mass,
        };
        for g in [[0.0, 0.0], [0.3, -9.81]] {
            let mut state = (x0.clone(), y0.clone(), vx0.clone(), vy0.clone());
            let (x, y, vx, vy) = (&mut state.0, &mut state.1, &mut state.2, &mut state.3);
            let sums = if g == [0.0, 0.0] {
                integrate_chunk::<false>(dt, g, &inputs, x, y, vx, vy)
            } else {
                integrate_chunk::<true>(dt, g, &inputs, x, y, vx, vy)
            };
            // The scalar central-difference update and sums, node after node.
            let mut want = IntegrateSums::default();
            for i in 0..n {
                let (ax, ay) = (fx[i] * inv_mass[i], fy[i] * inv_mass[i]);
                let (v1x, v1y) = if g == [0.0, 0.0] {
                    (vx0[i] + dt * ax, vy0[i] + dt * ay)
                } else {
                    (vx0[i] + dt * (ax + g[0]), vy0[i] + dt * (ay + g[1]))
                };
                want.kinetic += 0.5 * mass[i] * (vx0[i] * v1x + vy0[i] * v1y);
                want.damping_a -= fvx[i] * vx0[i] + fvy[i] * vy0[i];
                want.damping_b -= fvx[i] * v1x + fvy[i] * v1y;
                if g != [0.0, 0.0] {
                    want.gravity_a += mass[i] * (g[0] * vx0[i] + g[1] * vy0[i]);
                    want.gravity_b += mass[i] * (g[0] * v1x + g[1] * v1y);
                }
                assert_eq!(vx[i].to_bits(), v1x.to_bits(), "vx {i}, g {g:?}");
                assert_eq!(vy[i].to_bits(), v1y.to_bits(), "vy {i}, g {g:?}");
                assert_eq!(
                    x[i].to_bits(),
                    (x0[i] + dt * v1x).to_bits(),
                    "x {i}, g {g:?}"
                );
                assert_eq!(
                    y[i].to_bits(),
                    (y0[i] + dt * v1y).to_bits(),
                    "y {i}, g {g:?}"
                );
            }
            assert_eq!(sums.kinetic.to_bits(), want.kinetic.to_bits());
            assert_eq!(sums.damping_a.to_bits(), want.damping_a.to_bits());
            assert_eq!(sums.damping_b.to_bits(), want.damping_b.to_bits());
            assert_eq!(sums.gravity_a.to_bits(), want.gravity_a.to_bits());
            assert_eq!(sums.gravity_b.to_bits(), want.gravity_b.to_bits());
        }
    }
}
