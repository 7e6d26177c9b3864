//! How each lab test holds and loads the specimen (docs/physics.md §6, §8), and how its load and
//! strains are read back.
//!
//! - `ucs`, `elastic`, `biaxial`: the top and bottom node sets move towards the centre with
//!   prescribed vertical velocity and free horizontal motion — a bonded, frictionless rigid
//!   platen; one bottom vertex near the centre line is held horizontally against rigid drift.
//!   The load is the sum of the constraint reactions.
//! - `tension`: the same grips pulling apart.
//! - `biaxial`: a follower pressure σ₃ on both free sides, ramped in first (platens at rest),
//!   held, then axial loading.
//! - `brazilian`: two rigid flat platens (the solver's contact platens, no mesh) touching the
//!   disc's top and bottom; the load is the platen reaction. Platens need contact, so a
//!   Brazilian test has contact on whatever `numerics.contact` says.
//!
//! Contact between broken pieces is the solver's (`numerics.contact`, on by default): off until
//! the first joint breaks.
//!
//! Every speed starts with a cosine ramp over [`RAMP_TRANSITS`] transits of the mean P wave
//! across the loading length.

use crate::scene::{LoadingControl, Scene, Specimen, TestKind};
use crate::solver::setups::{boundary_edges_where, nodes_where};
use crate::solver::{Axis, FollowerPressure, Hook, Loads, Platen, Solver, VelocityBc};
use crate::topology::FdemMesh;

use super::platens::{DamageServo, PlatenDrive, SpeedProgramme, drive_speed};

/// Length of the loading ramp, in P-wave transits across the specimen (docs/physics.md §6: ≳ 10).
pub const RAMP_TRANSITS: f64 = 10.0;
/// Biaxial: the confining pressure is held this many ramp lengths before axial loading starts.
pub const CONFINEMENT_HOLD_RAMPS: f64 = 0.5;
/// Coulomb friction between a rigid platen and the specimen (lubricated steel on rock).
pub const PLATEN_FRICTION: f64 = 0.1;
/// Brazilian seating: the platens start this fraction of the diameter inside the disc's extreme
/// points. Labs apply a small seating load; here it is tens of newtons per metre (≈ 0.03 % of the
/// failure load), but it gives the energy budget a physical input from step 0, far above the
/// round-off energy of the mesh at rest, which the solver's relative instability check would
/// otherwise compare against while the cosine ramp is still in its first microseconds.
pub const SEATING_OVERLAP_FRACTION: f64 = 1e-6;

/// Sets a pair of opposite velocity constraints from a [`SpeedProgramme`] every step, scaled
/// by the adaptive loading control when there is one.
#[derive(Debug, Clone)]
struct GripDrive {
    /// (BC index, direction ±1) of each grip.
    grips: Vec<(usize, f64)>,
    programme: SpeedProgramme,
    servo: Option<DamageServo>,
}

impl Hook for GripDrive {
    fn apply_loads(&mut self, solver: &Solver, loads: &mut Loads) {
        let v = drive_speed(&self.programme, self.servo.as_mut(), solver);
        for &(bc, dir) in &self.grips {
            loads.bcs[bc].velocity_m_s = dir * v;
        }
    }
}

/// Where the load comes from.
#[derive(Debug, Clone)]
enum Loader {
    /// Velocity constraints on the top and bottom node sets (BC indices).
    Grips { top: usize, bottom: usize },
    /// Solver platens (top, bottom) and their initial face points.
    Platens {
        top: usize,
        bottom: usize,
        start: [[f64; 2]; 2],
    },
}

/// A specimen installed in its loading frame: what to read after each step.
#[derive(Debug, Clone)]
pub struct Frame {
    kind: TestKind,
    loader: Loader,
    /// Loading length: height or diameter, m.
    pub length_m: f64,
    /// Loaded width: width or diameter, m.
    pub width_m: f64,
    /// +1 when the load compresses, −1 in tension.
    pub sign: f64,
    /// Confining pressure σ₃, Pa.
    pub confinement_pa: f64,
    /// When the axial loading ramp starts, s.
    pub axial_start_s: f64,
    /// Duration of each ramp, s.
    pub ramp_s: f64,
    /// Speed of each platen, m/s.
    pub speed_m_s: f64,
    thickness_m: f64,
    top: Vec<u32>,
    bottom: Vec<u32>,
    left: Vec<u32>,
    right: Vec<u32>,
}

fn mean(v: &[f64], nodes: &[u32]) -> f64 {
    if nodes.is_empty() {
        return 0.0;
    }
    nodes.iter().map(|&n| v[n as usize]).sum::<f64>() / nodes.len() as f64
}

/// Mean plane-strain P-wave speed across the specimen (with mass scaling), m/s: the time
/// average of the phases' speeds weighted by area fraction, c̄ = 1/Σ(f_i/c_i), so that L/c̄ is
/// the transit time of a wave crossing grains in proportion to their area (Wyllie's time-average
/// rule). The slowest phase alone (biotite, 7 % of granite) would make the ramp a third longer
/// than ten transits of the rock.
pub fn transit_p_wave_m_s(scene: &Scene) -> f64 {
    let total: f64 = scene.phases.iter().map(|p| p.area_fraction).sum();
    let slowness: f64 = scene
        .phases
        .iter()
        .map(|p| {
            let (e, nu) = (p.youngs_modulus_gpa * 1e9, p.poisson_ratio);
            let m = e * (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu));
            p.area_fraction / (m / (p.density_kg_m3 * scene.numerics.mass_scaling)).sqrt()
        })
        .sum();
    total / slowness
}

impl Frame {
    /// Install the loading of `scene` on `solver` (BCs, hooks, contact model).
    pub fn install(scene: &Scene, mesh: &FdemMesh, solver: &mut Solver) -> Frame {
        let (length_m, width_m) = match scene.specimen {
            Specimen::Rectangle {
                width_mm,
                height_mm,
            } => (height_mm * 1e-3, width_mm * 1e-3),
            Specimen::Disc { diameter_mm } => (diameter_mm * 1e-3, diameter_mm * 1e-3),
        };
        let eps = 1e-6 * length_m;
        let ramp_s = RAMP_TRANSITS * length_m / transit_p_wave_m_s(scene);
        let speed = scene.loading.platen_velocity_m_s;
        let kind = scene.test.kind;
        let sign = if kind == TestKind::Tension { -1.0 } else { 1.0 };
        let confinement_pa = if kind == TestKind::Biaxial {
            scene.loading.confinement_mpa * 1e6
        } else {
            0.0
        };
        let axial_start_s = if confinement_pa > 0.0 {
            (1.0 + CONFINEMENT_HOLD_RAMPS) * ramp_s
        } else {
            0.0
        };
        let programme = SpeedProgramme {
            speed_m_s: speed,
            start_s: axial_start_s,
            ramp_s,
        };
        // The adaptive control (docs/physics.md §6.6) settles a change of speed within
        // `settle_transits` P-wave transits.
        let servo = match scene.loading.control {
            LoadingControl::Constant {} => None,
            LoadingControl::Adaptive {
                max_speedup,
                dissipation_power_fraction,
                settle_transits,
            } => Some(DamageServo::new(
                max_speedup,
                dissipation_power_fraction,
                ramp_s * settle_transits / RAMP_TRANSITS,
            )),
        };
        let thickness_m = solver.params().thickness_m;

        match scene.specimen {
            Specimen::Rectangle { .. } => {
                let (w, hh) = (width_m, length_m);
                let top = nodes_where(mesh, |_, y| y > hh - eps);
                let bottom = nodes_where(mesh, |_, y| y < eps);
                let left = nodes_where(mesh, |x, _| x < eps);
                let right = nodes_where(mesh, |x, _| x > w - eps);
                // Hold one bottom vertex (all its copies) horizontally: the one nearest x = W/2.
                let centre = bottom
                    .iter()
                    .map(|&n| mesh.node_x[n as usize])
                    .min_by(|a, b| (a - 0.5 * w).abs().total_cmp(&(b - 0.5 * w).abs()))
                    .unwrap_or(0.5 * w);
                let pin = nodes_where(mesh, |x, y| y < eps && (x - centre).abs() < eps);
                let top_bc = solver.add_velocity_bc(VelocityBc::new(top.clone(), Axis::Y, 0.0));
                let bottom_bc =
                    solver.add_velocity_bc(VelocityBc::new(bottom.clone(), Axis::Y, 0.0));
                solver.add_velocity_bc(VelocityBc::new(pin, Axis::X, 0.0));
                solver.add_hook(GripDrive {
                    grips: vec![(top_bc, -sign), (bottom_bc, sign)],
                    programme,
                    servo,
                });
                if confinement_pa > 0.0 {
                    let edges = boundary_edges_where(mesh, |x, _| x < eps || x > w - eps)
                        .into_iter()
                        .filter(|&(p, q)| {
                            let xp = mesh.node_x[p as usize];
                            let xq = mesh.node_x[q as usize];
                            (xp < eps && xq < eps) || (xp > w - eps && xq > w - eps)
                        })
                        .collect();
                    solver.add_hook(FollowerPressure {
                        edges,
                        pressure_pa: confinement_pa,
                        ramp_s,
                    });
                }
                Frame {
                    kind,
                    loader: Loader::Grips {
                        top: top_bc,
                        bottom: bottom_bc,
                    },
                    length_m,
                    width_m,
                    sign,
                    confinement_pa,
                    axial_start_s,
                    ramp_s,
                    speed_m_s: speed,
                    thickness_m,
                    top,
                    bottom,
                    left,
                    right,
                }
            }
            Specimen::Disc { .. } => {
                let r = 0.5 * length_m;
                let y_max = mesh.node_y.iter().copied().fold(f64::MIN, f64::max);
                let y_min = mesh.node_y.iter().copied().fold(f64::MAX, f64::min);
                let seat = SEATING_OVERLAP_FRACTION * length_m;
                let top_platen = Platen::new([0.0, -1.0], [0.0, y_max - seat], PLATEN_FRICTION);
                let bottom_platen = Platen::new([0.0, 1.0], [0.0, y_min + seat], PLATEN_FRICTION);
                let top = solver.add_platen(top_platen);
                let bottom = solver.add_platen(bottom_platen);
                solver.add_hook(PlatenDrive {
                    platens: vec![top, bottom],
                    programme,
                    servo,
                });
                // Horizontal diameter: the rim nodes within 5 % of R of the x axis.
                let left = nodes_where(mesh, |x, y| x < -0.9 * r && y.abs() < 0.05 * r);
                let right = nodes_where(mesh, |x, y| x > 0.9 * r && y.abs() < 0.05 * r);
                Frame {
                    kind,
                    loader: Loader::Platens {
                        top,
                        bottom,
                        start: [top_platen.point, bottom_platen.point],
                    },
                    length_m,
                    width_m,
                    sign,
                    confinement_pa,
                    axial_start_s,
                    ramp_s,
                    speed_m_s: speed,
                    thickness_m,
                    top: Vec::new(),
                    bottom: Vec::new(),
                    left,
                    right,
                }
            }
        }
    }

    /// The test kind.
    pub fn kind(&self) -> TestKind {
        self.kind
    }

    /// Platen force along the load (compression positive, or tension positive in `tension`),
    /// N per metre of thickness, after the last step.
    pub fn axial_force_n(&self, solver: &Solver) -> f64 {
        match &self.loader {
            Loader::Grips { top, bottom } => {
                // The constraint pushes the top nodes down (reaction < 0) and the bottom up.
                0.5 * self.sign * (solver.bc(*bottom).reaction_n - solver.bc(*top).reaction_n)
            }
            Loader::Platens { top, bottom, .. } => {
                // Reaction on the top platen points up (+y) under compression.
                0.5 * (solver.platen(*top).force[1] - solver.platen(*bottom).force[1])
            }
        }
    }

    /// Stress of a force along the load, MPa: F/(W t), or 2P/(πDt) for the Brazilian disc.
    pub fn stress_mpa(&self, force_n: f64) -> f64 {
        let t = self.thickness_m;
        match self.loader {
            Loader::Grips { .. } => force_n / (self.width_m * t) * 1e-6,
            Loader::Platens { .. } => {
                2.0 * force_n / (std::f64::consts::PI * self.length_m * t) * 1e-6
            }
        }
    }

    /// Axial strain along the load from the platen or grip displacement, –.
    pub fn axial_strain(&self, solver: &Solver) -> f64 {
        match &self.loader {
            Loader::Grips { .. } => {
                let l = mean(solver.y(), &self.top) - mean(solver.y(), &self.bottom);
                self.sign * (self.length_m - l) / self.length_m
            }
            Loader::Platens { top, bottom, start } => {
                let travel: f64 = [(*top, start[0]), (*bottom, start[1])]
                    .iter()
                    .map(|&(i, p0)| {
                        let p = solver.platen(i);
                        (p.point[0] - p0[0]) * p.normal[0] + (p.point[1] - p0[1]) * p.normal[1]
                    })
                    .sum();
                travel / self.length_m
            }
        }
    }

    /// Lateral strain (extension positive) from the mean x of the two sides, –.
    pub fn lateral_strain(&self, solver: &Solver, mesh: &FdemMesh) -> f64 {
        if self.left.is_empty() || self.right.is_empty() {
            return 0.0;
        }
        let w0 = mean(&mesh.node_x, &self.right) - mean(&mesh.node_x, &self.left);
        let w = mean(solver.x(), &self.right) - mean(solver.x(), &self.left);
        (w - w0) / w0
    }

    /// Volumetric strain, compression positive (plane strain), –.
    pub fn volumetric_strain(&self, axial: f64, lateral: f64) -> f64 {
        // Geometric strains: ε_yy = −sign·axial, ε_xx = lateral; ε_v = −(ε_xx + ε_yy).
        self.sign * axial - lateral
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The time-average speed from first principles: transit of a column made of the phases in
    /// layers as thick as their area fractions.
    #[test]
    fn transit_speed_is_the_time_average_of_the_phases() {
        let mut v: serde_json::Value =
            serde_json::from_str(include_str!("../../../scenes/ucs-granite.json")).unwrap();
        let scene = Scene::from_value(&v).unwrap();
        let c = |e_gpa: f64, nu: f64, rho: f64| {
            (e_gpa * 1e9 * (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu)) / rho).sqrt()
        };
        let transit: f64 = scene
            .phases
            .iter()
            .map(|p| p.area_fraction / c(p.youngs_modulus_gpa, p.poisson_ratio, p.density_kg_m3))
            .sum();
        let got = transit_p_wave_m_s(&scene);
        assert!((got * transit - 1.0).abs() < 1e-12, "{got}");
        // Granite: between its slowest (biotite) and fastest (plagioclase) mineral.
        assert!(got > 5_500.0 && got < 6_200.0, "{got}");
        // Mass scaling k² slows every wave by k.
        v["numerics"]["mass_scaling"] = 4.0.into();
        let scaled = transit_p_wave_m_s(&Scene::from_value(&v).unwrap());
        assert!((scaled * 2.0 / got - 1.0).abs() < 1e-12);
    }
}
