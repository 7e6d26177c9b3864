//! The 4-node intrinsic cohesive element (docs/physics.md §4; Munjiza 2004 ch. 8; Y-Geo, Mahabadi
//! et al. 2012; softening after Evans & Marathe 1968).
//!
//! Opening o = Δx·n and slip s = Δx·e, Δx = x_B − x_A, on the current mid-line of the two faces,
//! integrated at its two ends and its midpoint with Simpson weights h/6, 4h/6, h/6 (h the initial
//! edge length). Per point, with k = p/h:
//! - o < 0: σ = k·o (penalty, no damage); shear strength f_s = c − σ tan φ; else f_s = c.
//! - o_p = 2h f_t/p = 2f_t/k, s_p = 2f_s/k; σ = g(o/o_p)·z(D)·f_t, τ = sgn(s)·g(|s|/s_p)·z(D)·f_s with
//!   g(ξ) = 2ξ − ξ² below 1 and 1 beyond: the parabolic pre-peak and the softening plateau.
//! - D_I = (o − o_p)/o_t, D_II = (|s| − s_p)/s_t (negative parts 0), D = √(D_I² + D_II²), kept as a
//!   running maximum (no healing); z is the Evans–Marathe curve.
//! - o_t = G_I/(Z̄ f_t), s_t = G_II/(Z̄ f_s), Z̄ = ∫₀¹ z dD = 0.3863 (not Y-Geo's 3G/f_t), so that
//!   the softening branch dissipates exactly G.
//!
//! Energy: for a fixed damage D the law derives from the potential
//! ψ = z(D)·[f_t o_p Γ(o/o_p) + f_s s_p Γ(|s|/s_p)] (plus ½k o² in compression), Γ' = g, so the
//! dissipation of a softening point is its work minus Δψ, accumulated step by step (trapezoid).
//! A joint that breaks releases the elastic energy it still stores (½·(2/3)·f_t·o_p per unit
//! length at most, ≪ G for a stiff penalty) into the fracture term; with contact on, the
//! compression ½k o² of its closed points is handed to contact instead (docs/physics.md §4.9).

use crate::topology::BoundaryKind;

use super::params::CohesiveLaw;

/// Evans–Marathe softening constants a, b, c (docs/physics.md §4).
const EM_A: f64 = 0.63;
const EM_B: f64 = 1.8;
const EM_C: f64 = 6.0;

/// ∫₀¹ z(D) dD of the Evans–Marathe curve (0.3863 to four digits; the exact value is used so that
/// the softening branch dissipates G to round-off).
pub const SOFTENING_INTEGRAL: f64 = 0.386_307_294_744_575;

/// Evans–Marathe softening z(D): z(0) = 1, z(1) = 0, ∫₀¹ z = [`SOFTENING_INTEGRAL`].
#[inline]
pub fn softening(d: f64) -> f64 {
    let ab = EM_A + EM_B;
    let first = 1.0 - (ab - 1.0) / ab * (d * (EM_A + EM_C * EM_B) / (ab * (1.0 - ab))).exp();
    let one_d = 1.0 - d;
    first * (EM_A * one_d + EM_B * one_d.powi(EM_C as i32))
}

/// Shape of the pre-peak parabola and the plateau: g(ξ) = 2ξ − ξ² for ξ < 1, else 1.
#[inline(always)]
fn shape(xi: f64) -> f64 {
    if xi < 1.0 { xi * (2.0 - xi) } else { 1.0 }
}

/// Γ(ξ) = ∫₀^ξ g: ξ² − ξ³/3 for ξ < 1, ξ − 1/3 beyond.
#[inline(always)]
fn shape_integral(xi: f64) -> f64 {
    if xi < 1.0 {
        xi * xi * (1.0 - xi / 3.0)
    } else {
        xi - 1.0 / 3.0
    }
}

/// Failure mode of a broken joint (docs/physics.md §4).
///
/// Two classifications use it. The primary one, [`FailureMode::from_mixity`], reads the share
/// of the joint's dissipated energy spent in sliding. The second, `SofteningState::ygeo_mode`,
/// is the label of Y-Geo (Mahabadi et al. 2012), kept for comparison with that code: which of
/// opening and slip ever passed its peak.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum FailureMode {
    /// Opening: mixity β ≤ [`MODE_I_MAX_MIXITY`] (Y-Geo label: the slip never passed its peak).
    ModeI = 1,
    /// Sliding: β ≥ [`MODE_II_MIN_MIXITY`] (Y-Geo label: the opening never passed its peak).
    ModeII = 2,
    /// Between (Y-Geo label: both passed their peaks).
    Mixed = 3,
}

/// Largest mode mixity β = W_II/(W_I + W_II) labelled mode I: at least three quarters of the
/// joint's fracture energy went into opening (docs/physics.md §4.6).
pub const MODE_I_MAX_MIXITY: f64 = 0.25;

/// Smallest mode mixity labelled mode II: at least three quarters went into sliding.
pub const MODE_II_MIN_MIXITY: f64 = 0.75;

impl FailureMode {
    /// The mode of a joint whose mode mixity (share of the dissipated energy spent in sliding)
    /// is `beta`, 0..1.
    pub fn from_mixity(beta: f64) -> FailureMode {
        if beta <= MODE_I_MAX_MIXITY {
            FailureMode::ModeI
        } else if beta >= MODE_II_MIN_MIXITY {
            FailureMode::ModeII
        } else {
            FailureMode::Mixed
        }
    }
}

/// Mode mixity β = W_II / (W_I + W_II) of dissipated works `w` = [W_I, W_II] (a negative part,
/// round-off of an elastic excursion, counts as 0; 0 when nothing was dissipated).
pub fn mode_mixity(w: [f64; 2]) -> f64 {
    let (wi, wii) = (w[0].max(0.0), w[1].max(0.0));
    if wi + wii > 0.0 {
        wii / (wi + wii)
    } else {
        0.0
    }
}

/// One broken joint, as recorded at the step it broke.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrokenJoint {
    /// Cohesive element index.
    pub cohesive: u32,
    /// What it joined.
    pub kind: BoundaryKind,
    /// How it failed, by dissipated energy ([`FailureMode::from_mixity`]).
    pub mode: FailureMode,
    /// How Y-Geo would label it (`ygeo_mode` of its softening history).
    pub ygeo_mode: FailureMode,
    /// Mode mixity β = W_II/(W_I + W_II): the share of the energy this joint dissipated (softening
    /// and the elastic energy released at breakage) that was spent in sliding, 0..1.
    pub mixity: f64,
    /// Energy the joint dissipated in opening and in sliding, [W_I, W_II], J per metre of
    /// thickness.
    pub dissipated_j: [f64; 2],
    /// D_II / D at breakage, averaged over its broken points (0 pure mode I, 1 pure mode II).
    pub mode_ii_ratio: f64,
    /// Simulated time of breakage, s.
    pub time_s: f64,
    /// Step of breakage.
    pub step: u64,
}

/// Per-law constants of the joint law, SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LawConst {
    ft: f64,
    c: f64,
    tan_phi: f64,
    /// o_t·f_t·Z̄ = G_I: store 1/o_t = Z̄ f_t / G_I.
    inv_ot: f64,
    /// Z̄ / G_II (s_t = G_II/(Z̄ f_s), so 1/s_t = f_s · this).
    z_over_gii: f64,
    /// 1/(4 f_t), 1/Pa: the pre-peak parabola is σ = k·o·(1 − k·o/(4 f_t)).
    inv_4ft: f64,
    /// 1/(4c), 1/Pa: the same for shear without compression.
    inv_4c: f64,
}

impl From<&CohesiveLaw> for LawConst {
    fn from(l: &CohesiveLaw) -> Self {
        Self {
            ft: l.tensile_strength_pa,
            c: l.cohesion_pa,
            tan_phi: l.tan_friction,
            inv_ot: SOFTENING_INTEGRAL * l.tensile_strength_pa / l.fracture_energy_i_j_m2,
            z_over_gii: SOFTENING_INTEGRAL / l.fracture_energy_ii_j_m2,
            inv_4ft: 0.25 / l.tensile_strength_pa,
            inv_4c: 0.25 / l.cohesion_pa,
        }
    }
}

/// Constants of one cohesive element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct CohesiveConst {
    /// `[A.P, A.Q, B.P, B.Q]`.
    pub nodes: [u32; 4],
    /// k = p/h, Pa/m.
    pub k: f64,
    /// h·t: initial length times thickness, m².
    pub ht: f64,
    /// Index into the law table.
    pub law: u32,
}

/// Status codes of a cohesive element.
pub(crate) const ELASTIC: u8 = 0;
pub(crate) const SOFTENING: u8 = 1;
pub(crate) const JUST_BROKEN: u8 = 2;
pub(crate) const BROKEN: u8 = 3;

/// History of a joint that has passed its peak somewhere.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct SofteningState {
    /// Running maximum of D at P, M, Q.
    pub dmax: [f64; 3],
    /// z(dmax) at P, M, Q: the softening curve is evaluated only when damage grows.
    pub z: [f64; 3],
    /// Previous (o, s, σ, τ, ψ) at each point, for the trapezoidal dissipation.
    pub prev: [[f64; 5]; 3],
    /// Previous normal part ψ_n of ψ at each point (the shear part is ψ − ψ_n).
    pub prev_psi_n: [f64; 3],
    /// Dissipated so far in opening and in sliding, [W_I, W_II], J/m² of initial joint area
    /// (Simpson-weighted over the points; the two sum to the joint's dissipation).
    pub work: [f64; 2],
    /// The opening passed its peak at some point and time.
    pub opened: bool,
    /// The slip passed its peak at some point and time.
    pub slid: bool,
    /// D_II/D at breakage.
    pub mode_ii_ratio: f64,
}

/// The histories of the joints that have passed their peak, in joint order.
///
/// Only these joints need a history, and they are sparse among all joints (a third at most in
/// the granite UCS run), so a history per joint made every softening joint a scattered load
/// that missed the cache (perf: an eighth of the cohesive kernel waited on it). Kept dense and
/// sorted, the kernel walks it as one stream next to the joints. Broken joints leave it once
/// their break has been recorded.
#[derive(Debug, Clone, Default)]
pub(crate) struct SofteningPool {
    /// Joint of each history, ascending.
    pub joint: Vec<u32>,
    /// The histories.
    pub state: Vec<SofteningState>,
    spare_joint: Vec<u32>,
    spare_state: Vec<SofteningState>,
}

impl SofteningPool {
    /// The history of joint `c`, if it has one.
    pub fn get(&self, c: usize) -> Option<&SofteningState> {
        let k = self.joint.binary_search(&(c as u32)).ok()?;
        Some(&self.state[k])
    }

    /// Drops the histories of joints whose `status` is [`BROKEN`] and merges in `arrivals`
    /// (joints that passed their peak this step, each chunk's list in joint order, the chunks
    /// in order).
    pub fn update(&mut self, status: &[u8], arrivals: &[Vec<(u32, SofteningState)>]) {
        let (joint, state) = (&self.joint, &self.state);
        let (out_joint, out_state) = (&mut self.spare_joint, &mut self.spare_state);
        out_joint.clear();
        out_state.clear();
        let mut new = arrivals.iter().flatten().peekable();
        // Kept histories are copied a run at a time (one copy per run instead of one per
        // 184-byte history): a run ends where an arrival goes in or a broken joint drops out.
        let mut run = 0;
        for (k, &j) in joint.iter().enumerate() {
            let arrives = new.peek().is_some_and(|e| e.0 < j);
            let broken = status[j as usize] == BROKEN;
            if !(arrives || broken) {
                continue;
            }
            out_joint.extend_from_slice(&joint[run..k]);
            out_state.extend_from_slice(&state[run..k]);
            while let Some(&&(a, ref sa)) = new.peek().filter(|e| e.0 < j) {
                out_joint.push(a);
                out_state.push(*sa);
                new.next();
            }
            run = k + broken as usize;
        }
        out_joint.extend_from_slice(&joint[run..]);
        out_state.extend_from_slice(&state[run..]);
        for &(a, ref sa) in new {
            out_joint.push(a);
            out_state.push(*sa);
        }
        std::mem::swap(&mut self.joint, &mut self.spare_joint);
        std::mem::swap(&mut self.state, &mut self.spare_state);
    }
}

/// The part of the [`SofteningPool`] that one chunk of joints owns.
pub(crate) struct PoolChunk<'a> {
    /// Joint of each history (global index), ascending.
    pub joint: &'a [u32],
    /// The histories.
    pub state: &'a mut [SofteningState],
}

/// Result at one integration point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PointLaw {
    /// Normal traction σ (positive in tension), Pa.
    pub sigma: f64,
    /// Shear traction τ, Pa.
    pub tau: f64,
    /// Updated running maximum of damage.
    pub dmax: f64,
    /// z at that maximum.
    pub z: f64,
    /// Stored energy per unit area ψ, J/m².
    pub psi: f64,
    /// Its normal part (opening or compression penalty), J/m².
    pub psi_n: f64,
    /// Mode I damage part (≥ 0).
    pub d_i: f64,
    /// Mode II damage part (≥ 0).
    pub d_ii: f64,
}

/// The joint law at one point: tractions from opening `o` and slip `s` (m), stiffness `k` = p/h,
/// damage so far `dmax` and `z_at_dmax` = z(dmax) (1 when undamaged).
#[inline(always)]
pub(crate) fn point_law(
    law: &LawConst,
    k: f64,
    o: f64,
    s: f64,
    (dmax, z_at_dmax): (f64, f64),
    fracture: bool,
) -> PointLaw {
    if !fracture {
        // Fracture off: the joint is its linear penalty spring, the tangent of the law at 0.
        return PointLaw {
            sigma: k * o,
            tau: k * s,
            dmax: 0.0,
            z: 1.0,
            psi: 0.5 * k * (o * o + s * s),
            psi_n: 0.5 * k * o * o,
            d_i: 0.0,
            d_ii: 0.0,
        };
    }
    let compression = o < 0.0;
    let sigma_c = k * o;
    let fs = if compression {
        law.c - sigma_c * law.tan_phi
    } else {
        law.c
    };
    let op = 2.0 * law.ft / k;
    let sp = 2.0 * fs / k;
    let abs_s = s.abs();
    let (mut z, mut dnew, mut d_i, mut d_ii) = (z_at_dmax, dmax, 0.0, 0.0);
    if dmax > 0.0 || o > op || abs_s > sp {
        d_i = ((o - op) * law.inv_ot).max(0.0);
        d_ii = ((abs_s - sp) * fs * law.z_over_gii).max(0.0);
        let d = (d_i * d_i + d_ii * d_ii).sqrt();
        if d > dmax {
            dnew = d;
            z = if dnew >= 1.0 { 0.0 } else { softening(dnew) };
        }
    }
    let xi_o = o / op;
    let xi_s = abs_s / sp;
    let (sigma, psi_n) = if compression {
        (sigma_c, 0.5 * sigma_c * o)
    } else {
        (
            z * law.ft * shape(xi_o),
            z * law.ft * op * shape_integral(xi_o),
        )
    };
    let tau_mag = z * fs * shape(xi_s);
    PointLaw {
        sigma,
        tau: if s < 0.0 { -tau_mag } else { tau_mag },
        dmax: dnew,
        z,
        psi: psi_n + z * fs * sp * shape_integral(xi_s),
        psi_n,
        d_i,
        d_ii,
    }
}

/// Tractions (σ, τ) at the three points of a joint that is still before its peak everywhere,
/// or `None` as soon as one point passes it (the caller then runs the full law). The same
/// parabola as [`point_law`], written as σ = k·o·(1 − k·o/(4f_t)) to avoid divisions: this is
/// the hot path of an intact specimen.
#[inline(always)]
fn pre_peak_tractions(
    law: &LawConst,
    k: f64,
    o: &[f64; 3],
    s: &[f64; 3],
) -> Option<[(f64, f64); 3]> {
    let mut out = [(0.0, 0.0); 3];
    for j in 0..3 {
        let ko = k * o[j];
        let ks = k * s[j];
        let (sigma, tau) = if ko < 0.0 {
            let fs = law.c - ko * law.tan_phi;
            if ks.abs() > 2.0 * fs {
                return None;
            }
            (ko, ks * (1.0 - ks.abs() * 0.25 / fs))
        } else {
            if ko > 2.0 * law.ft || ks.abs() > 2.0 * law.c {
                return None;
            }
            (
                ko * (1.0 - ko * law.inv_4ft),
                ks * (1.0 - ks.abs() * law.inv_4c),
            )
        };
        out[j] = (sigma, tau);
    }
    Some(out)
}

/// Joint nodal forces `[AP, AQ, BP, BQ] × (x, y)` (N) from the point tractions: T = σn + τe,
/// Simpson-weighted, the midpoint shared equally by both ends; A gets +, B gets −.
#[inline(always)]
fn joint_forces(
    ht: f64,
    (nx, ny): (f64, f64),
    (ex, ey): (f64, f64),
    t: &[(f64, f64); 3],
) -> [f64; 8] {
    let tx = |j: usize| t[j].0 * nx + t[j].1 * ex;
    let ty = |j: usize| t[j].0 * ny + t[j].1 * ey;
    let fpx = ht * (WEIGHTS[0] * tx(0) + 0.5 * WEIGHTS[1] * tx(1));
    let fpy = ht * (WEIGHTS[0] * ty(0) + 0.5 * WEIGHTS[1] * ty(1));
    let fqx = ht * (WEIGHTS[2] * tx(2) + 0.5 * WEIGHTS[1] * tx(1));
    let fqy = ht * (WEIGHTS[2] * ty(2) + 0.5 * WEIGHTS[1] * ty(1));
    [fpx, fpy, fqx, fqy, -fpx, -fpy, -fqx, -fqy]
}

/// Joints per block of the cohesive kernel (see [`cohesive_chunk`]).
const JOINT_BLOCK: usize = 16;

/// Damage at which a softening joint stops holding its two vertices for contact (the fan
/// triangles only it connected may then touch; docs/physics.md §5.1). A joint is elastic up to
/// its peak, where its end copies have moved apart by nanometres (o_p = 2f_t/k); at D = 0.1 they
/// have moved by a tenth of the softening length (about 0.5 µm in the granite scenes), so contact
/// meets the overlap that sliding drives into the neighbouring fan triangles while it is still
/// small: the overlap's contact energy grows with its cube. Waiting for the break (D = 1) let
/// overlaps of 20–40 µm build unresisted and then kick the pieces apart (issue 15); holding on
/// until D = 0.3 still did in a Brazilian disc, and loosening at the peak itself (D = 0) costs
/// ten times the contact pairs for the same books.
pub(crate) const LOOSE_DAMAGE: f64 = 0.1;

/// Simpson weights of P, M, Q as fractions of h.
const WEIGHTS: [f64; 3] = [1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0];

/// Sums one chunk of the cohesive stage returns.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct CohesiveSums {
    /// Energy dissipated by softening (and released at breakage) this step, J.
    pub dissipated: f64,
    /// Elastic energy stored in unbroken joints, J (only when asked for).
    pub stored: f64,
    /// Joints that broke this step.
    pub newly_broken: usize,
    /// Joints whose break was recorded last step and whose history can now go.
    pub retired: usize,
}

/// The cohesive kernel over one chunk of elements, the first of which is joint `first`: nodal
/// forces `[AP, AQ, BP, BQ] × (x, y)` (N) into `force`, damage and status updated in place, the
/// histories of softening joints in `soft`, those of joints that passed their peak this step
/// pushed to `arrivals` in joint order. `contact_takes_compression`: contact is on, so a joint
/// that breaks while closed hands the compression energy of its closed points to contact (which
/// stores the same overlap, §4.9) instead of releasing it.
#[allow(clippy::too_many_arguments)]
pub(crate) fn cohesive_chunk(
    consts: &[CohesiveConst],
    laws: &[LawConst],
    status: &mut [u8],
    first: usize,
    soft: PoolChunk<'_>,
    arrivals: &mut Vec<(u32, SofteningState)>,
    loosened: &mut Vec<u32>,
    force: &mut [[f64; 8]],
    x: &[f64],
    y: &[f64],
    fracture: bool,
    want_energy: bool,
    contact_takes_compression: bool,
) -> CohesiveSums {
    let mut slow = SlowPath {
        soft,
        cursor: 0,
        arrivals,
        loosened,
        sums: CohesiveSums::default(),
        fracture,
        want_energy,
        contact_takes_compression,
    };
    // Blocks of joints: their geometry first, for the whole block ([`JointBlock::gather`]: the
    // square roots and divisions of neighbouring joints overlap; perf showed a fifth of this
    // kernel waiting on one joint's sqrt → div chain), then the law joint by joint.
    let fast_allowed = fracture && !want_energy;
    let mut block = JointBlock::default();
    let mut base = 0;
    while base < consts.len() {
        let m = JOINT_BLOCK.min(consts.len() - base);
        block.gather(&consts[base..base + m], &status[base..base + m], x, y);
        for b in 0..m {
            let i = base + b;
            if status[i] >= JUST_BROKEN {
                if status[i] == JUST_BROKEN {
                    // Recorded by the solver last step; from now on it carries nothing.
                    status[i] = BROKEN;
                    slow.sums.retired += 1;
                }
                continue;
            }
            let kc = &consts[i];
            let law = &laws[kc.law as usize];
            let ((nx, ny), (ex, ey), o, s) = block.frame(b);
            if status[i] == ELASTIC
                && fast_allowed
                && let Some(t) = pre_peak_tractions(law, kc.k, &o, &s)
            {
                force[i] = joint_forces(kc.ht, (nx, ny), (ex, ey), &t);
                continue;
            }
            force[i] = slow.joint(
                first + i,
                kc,
                law,
                &mut status[i],
                (&o, &s),
                ((nx, ny), (ex, ey)),
            );
        }
        base += m;
    }
    slow.sums
}

/// The geometry of one block of joints, gathered in one pass over their nodes: the kernel's
/// second pass reads it from here instead of loading the four nodes' coordinates again, with
/// their bounds checks (about 55 of the pre-peak path's 260 instructions per joint went to
/// gathering them twice; 1.033× per intact step, 1.011× in an `x86-64-v3` build,
/// docs/performance.md).
struct JointBlock {
    /// Mid-line tangent, unit (x, y).
    ex: [f64; JOINT_BLOCK],
    ey: [f64; JOINT_BLOCK],
    /// Openings and slips at P, M, Q, m.
    o: [[f64; JOINT_BLOCK]; 3],
    s: [[f64; JOINT_BLOCK]; 3],
}

impl Default for JointBlock {
    fn default() -> Self {
        Self {
            ex: [1.0; JOINT_BLOCK],
            ey: [0.0; JOINT_BLOCK],
            o: [[0.0; JOINT_BLOCK]; 3],
            s: [[0.0; JOINT_BLOCK]; 3],
        }
    }
}

impl JointBlock {
    /// The geometry of joints `consts` (at most [`JOINT_BLOCK`]): mid-line frame, openings and
    /// slips. Broken joints get a unit frame and zero openings (they are skipped).
    #[inline(always)]
    fn gather(&mut self, consts: &[CohesiveConst], status: &[u8], x: &[f64], y: &[f64]) {
        let (mut ex_raw, mut ey_raw) = ([1.0; JOINT_BLOCK], [0.0; JOINT_BLOCK]);
        // B's ends relative to A's: P then Q, x then y.
        let mut gap = [[0.0; JOINT_BLOCK]; 4];
        for (b, kc) in consts.iter().enumerate() {
            if status[b] >= JUST_BROKEN {
                continue;
            }
            let [ap, aq, bp, bq] = kc.nodes.map(|n| n as usize);
            let (xap, xaq, xbp, xbq) = (x[ap], x[aq], x[bp], x[bq]);
            let (yap, yaq, ybp, ybq) = (y[ap], y[aq], y[bp], y[bq]);
            ex_raw[b] = 0.5 * (xaq + xbq) - 0.5 * (xap + xbp);
            ey_raw[b] = 0.5 * (yaq + ybq) - 0.5 * (yap + ybp);
            gap[0][b] = xbp - xap;
            gap[1][b] = ybp - yap;
            gap[2][b] = xbq - xaq;
            gap[3][b] = ybq - yaq;
        }
        // A straight loop over the block: the long-latency operations of neighbouring joints
        // overlap.
        for b in 0..JOINT_BLOCK {
            let inv_len = 1.0 / (ex_raw[b] * ex_raw[b] + ey_raw[b] * ey_raw[b]).sqrt();
            let (ex, ey) = (ex_raw[b] * inv_len, ey_raw[b] * inv_len);
            let (nx, ny) = (ey, -ex);
            let [dpx, dpy, dqx, dqy] = [gap[0][b], gap[1][b], gap[2][b], gap[3][b]];
            self.ex[b] = ex;
            self.ey[b] = ey;
            self.o[0][b] = dpx * nx + dpy * ny;
            self.o[1][b] = 0.5 * ((dpx + dqx) * nx + (dpy + dqy) * ny);
            self.o[2][b] = dqx * nx + dqy * ny;
            self.s[0][b] = dpx * ex + dpy * ey;
            self.s[1][b] = 0.5 * ((dpx + dqx) * ex + (dpy + dqy) * ey);
            self.s[2][b] = dqx * ex + dqy * ey;
        }
    }

    /// Joint `b`'s normal n (from A into B), tangent e, openings and slips.
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    fn frame(&self, b: usize) -> ((f64, f64), (f64, f64), [f64; 3], [f64; 3]) {
        let (ex, ey) = (self.ex[b], self.ey[b]);
        (
            (ey, -ex),
            (ex, ey),
            [self.o[0][b], self.o[1][b], self.o[2][b]],
            [self.s[0][b], self.s[1][b], self.s[2][b]],
        )
    }
}

/// The state the slow path of [`cohesive_chunk`] updates besides the joint itself.
struct SlowPath<'a, 'p> {
    /// The chunk's softening histories.
    soft: PoolChunk<'p>,
    /// Next history in `soft` (joints and histories advance together).
    cursor: usize,
    /// Joints that passed their peak this step, with their new histories, in joint order.
    arrivals: &'a mut Vec<(u32, SofteningState)>,
    /// Joints whose damage reached [`LOOSE_DAMAGE`] this step.
    loosened: &'a mut Vec<u32>,
    /// The chunk's sums so far.
    sums: CohesiveSums,
    /// The flags of [`cohesive_chunk`].
    fracture: bool,
    want_energy: bool,
    contact_takes_compression: bool,
}

impl SlowPath<'_, '_> {
    /// The full law at joint `joint` (global index) with status `status`, openings and slips
    /// `(o, s)` and the mid-line frame `(n, e)`: damage, history, dissipation and breakage;
    /// returns the joint's nodal forces (zero once it breaks). Kept out of line: inlined into
    /// the kernel's loop, its many live values made the compiler spill the registers of the
    /// pre-peak path, which nearly every joint of an intact specimen takes.
    #[inline(never)]
    fn joint(
        &mut self,
        joint: usize,
        kc: &CohesiveConst,
        law: &LawConst,
        status: &mut u8,
        (o, s): (&[f64; 3], &[f64; 3]),
        ((nx, ny), (ex, ey)): ((f64, f64), (f64, f64)),
    ) -> [f64; 8] {
        let was_elastic = *status == ELASTIC;
        let mut fresh = SofteningState::default();
        let st = if was_elastic {
            &mut fresh
        } else {
            while (self.soft.joint[self.cursor] as usize) < joint {
                self.cursor += 1;
            }
            debug_assert_eq!(self.soft.joint[self.cursor] as usize, joint);
            &mut self.soft.state[self.cursor]
        };
        let (dmax_in, z_in) = if *status == SOFTENING {
            (st.dmax, st.z)
        } else {
            ([0.0; 3], [1.0; 3])
        };
        // Three calls spelled out: through `array::map` the compiler left the law as an
        // out-of-line closure call per point (perf: 9 % of the granite UCS run).
        let law_at =
            |j: usize| point_law(law, kc.k, o[j], s[j], (dmax_in[j], z_in[j]), self.fracture);
        let pts = [law_at(0), law_at(1), law_at(2)];
        if *status == ELASTIC && pts.iter().any(|p| p.dmax > 0.0) {
            // First step past a peak: start the history (no dissipation yet at the peak).
            *status = SOFTENING;
            *st = SofteningState::default();
            for j in 0..3 {
                st.prev[j] = [o[j], s[j], pts[j].sigma, pts[j].tau, pts[j].psi];
                st.prev_psi_n[j] = pts[j].psi_n;
            }
        }
        if *status == SOFTENING {
            let held = st.dmax.iter().all(|&d| d < LOOSE_DAMAGE);
            let mut dissipated = 0.0;
            let mut broken_points = 0;
            let mut ratio = 0.0;
            for j in 0..3 {
                let p = &pts[j];
                let [o0, s0, sig0, tau0, psi0] = st.prev[j];
                let work =
                    0.5 * (sig0 + p.sigma) * (o[j] - o0) + 0.5 * (tau0 + p.tau) * (s[j] - s0);
                dissipated += WEIGHTS[j] * (work - (p.psi - psi0));
                // The same dissipation split into its opening and sliding parts.
                let work_n = 0.5 * (sig0 + p.sigma) * (o[j] - o0);
                let d_psi_n = p.psi_n - st.prev_psi_n[j];
                let d_psi_s = (p.psi - p.psi_n) - (psi0 - st.prev_psi_n[j]);
                st.work[0] += WEIGHTS[j] * (work_n - d_psi_n);
                st.work[1] += WEIGHTS[j] * (work - work_n - d_psi_s);
                st.prev[j] = [o[j], s[j], p.sigma, p.tau, p.psi];
                st.prev_psi_n[j] = p.psi_n;
                st.dmax[j] = p.dmax;
                st.z[j] = p.z;
                st.opened |= p.d_i > 0.0;
                st.slid |= p.d_ii > 0.0;
                if p.dmax >= 1.0 {
                    broken_points += 1;
                    let d = (p.d_i * p.d_i + p.d_ii * p.d_ii).sqrt();
                    if d > 0.0 {
                        ratio += p.d_ii / d;
                    }
                }
            }
            self.sums.dissipated += kc.ht * dissipated;
            if held && st.dmax.iter().any(|&d| d >= LOOSE_DAMAGE) {
                self.loosened.push(joint as u32);
            }
            if broken_points >= 2 {
                // The elastic energy the joint still holds is released with it, except
                // the compression of closed points when contact takes that overlap over:
                // contact then stores it (releasing it too would count it twice).
                let kept = |j: usize| self.contact_takes_compression && o[j] < 0.0;
                let stored_n: f64 = (0..3)
                    .map(|j| {
                        if kept(j) {
                            0.0
                        } else {
                            WEIGHTS[j] * pts[j].psi_n
                        }
                    })
                    .sum();
                let stored_s: f64 = (0..3)
                    .map(|j| WEIGHTS[j] * (pts[j].psi - pts[j].psi_n))
                    .sum();
                self.sums.dissipated += kc.ht * (stored_n + stored_s);
                st.work[0] += stored_n;
                st.work[1] += stored_s;
                st.mode_ii_ratio = ratio / broken_points as f64;
                *status = JUST_BROKEN;
                self.sums.newly_broken += 1;
                if was_elastic {
                    self.arrivals.push((joint as u32, fresh));
                }
                return [0.0; 8];
            }
        }
        if was_elastic && *status == SOFTENING {
            self.arrivals.push((joint as u32, fresh));
        }
        if self.want_energy {
            let stored: f64 = (0..3).map(|j| WEIGHTS[j] * pts[j].psi).sum();
            self.sums.stored += kc.ht * stored;
        }
        let t = [
            (pts[0].sigma, pts[0].tau),
            (pts[1].sigma, pts[1].tau),
            (pts[2].sigma, pts[2].tau),
        ];
        joint_forces(kc.ht, (nx, ny), (ex, ey), &t)
    }
}

impl SofteningState {
    /// The failure mode by dissipated energy (docs/physics.md §4.6).
    pub fn mode(&self) -> FailureMode {
        FailureMode::from_mixity(self.mixity())
    }

    /// Mode mixity β of the energy dissipated so far ([`mode_mixity`]).
    pub fn mixity(&self) -> f64 {
        mode_mixity(self.work)
    }

    /// Y-Geo's label (Mahabadi et al. 2012): mode I when the slip never passed its peak,
    /// mode II when the opening never did, mixed when both did (docs/physics.md §4.6).
    pub fn ygeo_mode(&self) -> FailureMode {
        match (self.opened, self.slid) {
            (_, false) => FailureMode::ModeI,
            (false, true) => FailureMode::ModeII,
            (true, true) => FailureMode::Mixed,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law() -> LawConst {
        LawConst::from(&CohesiveLaw {
            tensile_strength_pa: 5e6,
            cohesion_pa: 20e6,
            tan_friction: 0.6,
            fracture_energy_i_j_m2: 10.0,
            fracture_energy_ii_j_m2: 100.0,
        })
    }

    #[test]
    fn softening_curve_ends_and_integral() {
        assert!((softening(0.0) - 1.0).abs() < 1e-15);
        assert!(softening(1.0).abs() < 1e-15);
        let n = 100_000;
        let integral: f64 = (0..n)
            .map(|i| softening((i as f64 + 0.5) / n as f64))
            .sum::<f64>()
            / n as f64;
        assert!((integral - SOFTENING_INTEGRAL).abs() < 1e-9, "{integral}");
        assert!((integral - 0.3863).abs() < 5e-5);
    }

    #[test]
    fn pure_opening_peaks_at_tensile_strength_and_dissipates_gi() {
        let l = law();
        let k = 1.4e12 / 1e-3;
        let op = 2.0 * 5e6 / k;
        let ot = 10.0 / (SOFTENING_INTEGRAL * 5e6);
        // Walk the opening to full breakage and integrate σ do.
        let n = 200_000;
        let (mut dmax, mut zmax, mut work, mut prev_sigma, mut peak) = (0.0, 1.0, 0.0, 0.0, 0.0f64);
        let end = op + ot;
        for i in 1..=n {
            let o = end * i as f64 / n as f64;
            let p = point_law(&l, k, o, 0.0, (dmax, zmax), true);
            (dmax, zmax) = (p.dmax, p.z);
            work += 0.5 * (prev_sigma + p.sigma) * end / n as f64;
            prev_sigma = p.sigma;
            peak = peak.max(p.sigma);
        }
        assert!((peak / 5e6 - 1.0).abs() < 1e-6);
        let expected = 10.0 + 2.0 / 3.0 * 5e6 * op;
        assert!((work / expected - 1.0).abs() < 1e-4, "{work} vs {expected}");
        assert!(dmax >= 1.0);
    }

    #[test]
    fn pre_peak_fast_path_equals_the_full_law() {
        let l = law();
        let k = 7e14;
        let o = [3e-9, -2e-9, 1.1e-8];
        let s = [-2e-8, 5e-9, 4e-8];
        let fast = pre_peak_tractions(&l, k, &o, &s).unwrap();
        for j in 0..3 {
            let full = point_law(&l, k, o[j], s[j], (0.0, 1.0), true);
            assert!((fast[j].0 - full.sigma).abs() <= 1e-9 * full.sigma.abs());
            assert!((fast[j].1 - full.tau).abs() <= 1e-9 * full.tau.abs());
        }
        assert!(pre_peak_tractions(&l, k, &[2.0 * 5e6 / k * 1.01, 0.0, 0.0], &[0.0; 3]).is_none());
    }

    /// Drives one joint of length 1 mm (A's edge from (0, 0) to (1 mm, 0), n = (0, −1) into B,
    /// e = (1, 0)) through the kernel: B's nodes are moved to opening `o(t)` and slip `s(t)` for
    /// t = 1..=steps until it breaks. Returns its history at breakage and the total dissipation
    /// the kernel reported, J/m of thickness.
    fn drive(
        law: &CohesiveLaw,
        k: f64,
        path: impl Fn(f64) -> (f64, f64),
        steps: usize,
    ) -> (SofteningState, f64) {
        let h = 1e-3;
        let consts = [CohesiveConst {
            nodes: [0, 1, 2, 3],
            k,
            ht: h,
            law: 0,
        }];
        let laws = [LawConst::from(law)];
        let mut status = [ELASTIC];
        let mut pool = SofteningPool::default();
        let mut force = [[0.0; 8]];
        let mut dissipated = 0.0;
        for t in 1..=steps {
            let (o, sl) = path(t as f64 / steps as f64);
            // B = A + o·n + s·e with n = (0, −1), e = (1, 0).
            let x = [0.0, h, sl, h + sl];
            let y = [0.0, 0.0, -o, -o];
            let mut arrivals = Vec::new();
            let sums = cohesive_chunk(
                &consts,
                &laws,
                &mut status,
                0,
                PoolChunk {
                    joint: &pool.joint,
                    state: &mut pool.state,
                },
                &mut arrivals,
                &mut Vec::new(),
                &mut force,
                &x,
                &y,
                true,
                false,
                false,
            );
            dissipated += sums.dissipated;
            if status[0] == JUST_BROKEN {
                let st = match arrivals.first() {
                    Some((_, st)) => *st,
                    None => *pool.get(0).unwrap(),
                };
                return (st, dissipated);
            }
            pool.update(&status, &[arrivals]);
        }
        panic!("the joint did not break in {steps} steps");
    }

    #[test]
    fn hand_built_histories_get_both_classifications() {
        // f_t = c = 5 MPa, G_I = 10, G_II = 100 J/m², k = 10¹⁴ Pa/m: o_p = s_p = 0.1 µm,
        // o_t = 5.2 µm, s_t = 52 µm.
        let l = CohesiveLaw {
            tensile_strength_pa: 5e6,
            cohesion_pa: 5e6,
            tan_friction: 0.6,
            fracture_energy_i_j_m2: 10.0,
            fracture_energy_ii_j_m2: 100.0,
        };
        let k = 1e14;
        let n = 20_000;
        let check = |st: &SofteningState, total: f64| {
            // The split adds up to what the kernel dissipated (h·t = 1 mm · 1 m).
            let split = 1e-3 * (st.work[0] + st.work[1]);
            assert!((split / total - 1.0).abs() < 1e-9, "{split} vs {total}");
        };
        // Pure opening: mode I both ways, β = 0; it dissipates G_I plus what the peak stored.
        let (st, total) = drive(&l, k, |t| (6e-6 * t, 0.0), n);
        check(&st, total);
        assert_eq!(st.work[1], 0.0);
        assert_eq!(
            (st.mode(), st.ygeo_mode()),
            (FailureMode::ModeI, FailureMode::ModeI)
        );
        let op = 2.0 * 5e6 / k;
        let expected = 10.0 + 2.0 / 3.0 * 5e6 * op;
        assert!((st.work[0] / expected - 1.0).abs() < 1e-3, "{:?}", st.work);
        // Opening with a slip of 5 % of it: the slip passes its small peak, so Y-Geo says
        // mixed, but sliding took only a few per cent of the energy: mode I by energy.
        let (st, total) = drive(&l, k, |t| (6e-6 * t, 0.3e-6 * t), n);
        check(&st, total);
        assert!(st.mixity() < 0.1, "β {}", st.mixity());
        assert_eq!(
            (st.mode(), st.ygeo_mode()),
            (FailureMode::ModeI, FailureMode::Mixed)
        );
        // Slip under a constant compression: mode II both ways.
        let (st, total) = drive(&l, k, |t| (-0.05e-6, 80e-6 * t), n);
        check(&st, total);
        assert!(st.mixity() > 0.99, "β {}", st.mixity());
        assert_eq!(
            (st.mode(), st.ygeo_mode()),
            (FailureMode::ModeII, FailureMode::ModeII)
        );
        // Opening and slip growing together, slip twice the opening: both take a large share.
        let (st, total) = drive(&l, k, |t| (6e-6 * t, 12e-6 * t), n);
        check(&st, total);
        let beta = st.mixity();
        assert!(beta > 0.25 && beta < 0.75, "β {beta}, {:?}", st.work);
        assert_eq!(
            (st.mode(), st.ygeo_mode()),
            (FailureMode::Mixed, FailureMode::Mixed)
        );
    }

    #[test]
    fn mixity_thresholds_and_degenerate_works() {
        assert_eq!(FailureMode::from_mixity(0.0), FailureMode::ModeI);
        assert_eq!(FailureMode::from_mixity(0.25), FailureMode::ModeI);
        assert_eq!(FailureMode::from_mixity(0.2501), FailureMode::Mixed);
        assert_eq!(FailureMode::from_mixity(0.7499), FailureMode::Mixed);
        assert_eq!(FailureMode::from_mixity(0.75), FailureMode::ModeII);
        assert_eq!(mode_mixity([0.0, 0.0]), 0.0);
        assert_eq!(mode_mixity([-1e-12, 3.0]), 1.0);
        assert_eq!(mode_mixity([3.0, 1.0]), 0.25);
    }

    #[test]
    fn compression_raises_shear_strength_by_friction() {
        let l = law();
        let k = 1e15;
        let o = -10e6 / k; // σ_n = −10 MPa
        let mut peak = 0.0f64;
        let (mut dmax, mut zmax) = (0.0, 1.0);
        for i in 1..2000 {
            let s = i as f64 * 1e-10;
            let p = point_law(&l, k, o, s, (dmax, zmax), true);
            (dmax, zmax) = (p.dmax, p.z);
            peak = peak.max(p.tau);
        }
        let expected = 20e6 + 10e6 * 0.6;
        assert!((peak / expected - 1.0).abs() < 1e-4, "{peak}");
    }
}
