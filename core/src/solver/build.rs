//! Building a solver: checks of the parameters, element constants, lumped masses with selective
//! mass scaling, the joint law table and the gather table, then the set-up calls that add hooks,
//! boundary conditions, contact and platens before the first step.

use crate::contact::ContactSystem;
use crate::scene::Scene;
use crate::summary::EnergyBudget;
use crate::topology::{BoundaryKind, FdemMesh};

use super::cohesive::{self, CohesiveConst, LawConst, SofteningPool};
use super::time_step::{self, own_step_estimate};
use super::{
    COH_CHUNK, ContactParams, ContactStep, EnergyAccumulator, Hook, Loads, Materials, Platen,
    Solver, SolverError, SolverParams, StageTimers, TimeStepInfo, VelocityBc, triangle,
};

impl Solver {
    /// A solver for a scene's materials and numerics on its mesh, with contact on (default
    /// parameters) when the scene asks for it.
    pub fn from_scene(mesh: &FdemMesh, scene: &Scene) -> Result<Solver, SolverError> {
        let params = SolverParams::from_scene(scene);
        let materials = Materials::from_scene(scene, params.mass_scaling);
        let contact = params.contact;
        let mut solver = Solver::new(mesh, &materials, params)?;
        if contact {
            solver.enable_contact(solver.default_contact_params());
        }
        Ok(solver)
    }

    /// A solver at rest in the mesh's initial configuration.
    pub fn new(
        mesh: &FdemMesh,
        materials: &Materials,
        params: SolverParams,
    ) -> Result<Solver, SolverError> {
        let bad = SolverError::InvalidParameter;
        if !(params.penalty_factor > 0.0 && params.penalty_factor.is_finite()) {
            return Err(bad("penalty_factor must be > 0".into()));
        }
        if !(params.time_step_safety > 0.0 && params.time_step_safety <= 1.0) {
            return Err(bad("time_step_safety must lie in (0, 1]".into()));
        }
        if !(params.thickness_m > 0.0 && params.thickness_m.is_finite()) {
            return Err(bad("thickness_m must be > 0".into()));
        }
        if params.damping_factor < 0.0 || params.energy_interval == 0 {
            return Err(bad(
                "damping_factor must be ≥ 0 and energy_interval ≥ 1".into()
            ));
        }
        if mesh.n_triangles() == 0 {
            return Err(SolverError::InvalidMesh("no triangles".into()));
        }
        let nph = materials.phases.len();
        if materials.phase_joints.len() != nph {
            return Err(bad("one intraphase joint law per phase is needed".into()));
        }
        let penalty_pa = params.penalty_factor * materials.max_youngs_modulus_pa();
        let tri = triangle::precompute(
            mesh,
            &materials.phases,
            params.damping_factor,
            params.thickness_m,
        )
        .map_err(SolverError::InvalidMesh)?;

        let n = mesh.n_nodes();
        let own_steps: Vec<f64> = (0..tri.len())
            .map(|t| {
                own_step_estimate(
                    &materials.phases[mesh.tri_phase[t] as usize],
                    triangle::min_altitude(mesh, t),
                    penalty_pa,
                )
            })
            .collect();
        let (mass_factor, _) =
            time_step::selective_mass_factors(&own_steps, params.selective_mass_quantile);
        let mut mass = vec![0.0; n];
        let (mut base_mass, mut added_mass) = (0.0, 0.0);
        for (t, k) in tri.iter().enumerate() {
            let rho = materials.phases[mesh.tri_phase[t] as usize].density_kg_m3;
            base_mass += rho * k.volume;
            added_mass += (mass_factor[t] - 1.0) * rho * k.volume;
            for node in FdemMesh::tri_nodes(t) {
                mass[node] = mass_factor[t] * rho * k.volume / 3.0;
            }
        }
        let inv_mass = mass.iter().map(|m| 1.0 / m).collect();

        let mut laws: Vec<LawConst> = materials.phase_joints.iter().map(LawConst::from).collect();
        laws.push(LawConst::from(&materials.homophase));
        laws.push(LawConst::from(&materials.interphase));
        let coh: Vec<CohesiveConst> = (0..mesh.n_cohesive())
            .map(|c| {
                let h = mesh.cohesive_length(c);
                let law = match mesh.coh_kind[c] {
                    BoundaryKind::Intraphase => mesh.tri_phase[mesh.coh_tris[c][0] as usize] as u32,
                    BoundaryKind::Homophase => nph as u32,
                    BoundaryKind::Interphase => nph as u32 + 1,
                };
                CohesiveConst {
                    nodes: mesh.coh_nodes[c],
                    k: penalty_pa / h,
                    ht: h * params.thickness_m,
                    law,
                }
            })
            .collect();
        if let Some(c) = coh.iter().position(|c| !(c.k.is_finite() && c.k > 0.0)) {
            return Err(SolverError::InvalidMesh(format!(
                "cohesive element {c} has zero length"
            )));
        }

        // Node → its two joint force slots, in element order (the gather order is fixed): a
        // node lies on two edges of its triangle, each with at most one joint. A missing joint
        // points at the zero row after the last joint's.
        let zero_row = (8 * coh.len()) as u32;
        let mut node_coh = vec![[zero_row; 2]; n];
        let mut filled = vec![0u8; n];
        for (ci, c) in coh.iter().enumerate() {
            for (j, &node) in c.nodes.iter().enumerate() {
                let f = &mut filled[node as usize];
                if *f == 2 {
                    return Err(SolverError::InvalidMesh(format!(
                        "node {node} is on more than two joints (cohesive element {ci})"
                    )));
                }
                node_coh[node as usize][*f as usize] = (8 * ci + 2 * j) as u32;
                *f += 1;
            }
        }

        let nc = coh.len();
        let mut solver = Solver {
            params,
            mesh: mesh.clone(),
            penalty_pa,
            time_step: TimeStepInfo {
                critical_s: 0.0,
                undamped_critical_s: 0.0,
                estimate_s: 0.0,
                omega_max: 0.0,
                dt_s: 0.0,
                added_mass_fraction: added_mass / base_mass,
            },
            x: mesh.node_x.clone(),
            y: mesh.node_y.clone(),
            vx: vec![0.0; n],
            vy: vec![0.0; n],
            fx: vec![0.0; n],
            fy: vec![0.0; n],
            fvx: vec![0.0; n],
            fvy: vec![0.0; n],
            mass,
            inv_mass,
            tri,
            coh,
            laws,
            coh_status: vec![cohesive::ELASTIC; nc],
            coh_soft: SofteningPool::default(),
            coh_arrivals: vec![Vec::new(); nc.div_ceil(COH_CHUNK)],
            coh_loosened: vec![Vec::new(); nc.div_ceil(COH_CHUNK)],
            coh_force: vec![[0.0; 8]; nc + 1],
            node_coh,
            step: 0,
            time_s: 0.0,
            loads: Loads::default(),
            hooks: Vec::new(),
            contact: None,
            contact_active: false,
            last_contact: ContactStep::default(),
            platen_prev_velocity: Vec::new(),
            acc: EnergyAccumulator::default(),
            budget: EnergyBudget::default(),
            budget_step: 0,
            broken: Vec::new(),
            timers: StageTimers::default(),
            stop: None,
            scratch_coh: Vec::new(),
            scratch_tri: Vec::new(),
            scratch_int: Vec::new(),
        };
        solver.time_step = solver.compute_time_step(materials);
        Ok(solver)
    }

    // ----- set-up -------------------------------------------------------------------------

    /// Add a hook; hooks run in the order they were added.
    pub fn add_hook(&mut self, hook: impl Hook + 'static) {
        self.hooks.push(Box::new(hook));
    }

    /// Add a prescribed-velocity constraint; returns its index (for hooks and reactions).
    pub fn add_velocity_bc(&mut self, bc: VelocityBc) -> usize {
        self.loads.bcs.push(bc);
        self.loads.bcs.len() - 1
    }

    /// Contact parameters matching this solver: p_n = p/6, p_t/p_n = 0.1,
    /// μ = [`SolverParams::contact_friction`], Verlet skin 0.1 × the mean joint length.
    ///
    /// Why p/6: Munjiza's symmetric potential pushes two faces that overlap by δ apart with
    /// 6·p_n·δ·h/a (h the edge, a the altitude; φ = 3δ/a from each side), while the joint in
    /// compression pushed with p·δ. With p_n = p/6 a joint that breaks while closed hands over
    /// to contact without a jump in force or energy (docs/physics.md §4, "known energy pump"); with
    /// p_n = p the handover injects five times the joint's compression energy. A platen then
    /// sinks by 6σℓ/p (≈ 4·10⁻⁷ m at 200 MPa, ℓ = 0.5 mm, p = 1.4 TPa).
    pub fn default_contact_params(&self) -> ContactParams {
        let n = self.coh.len().max(1) as f64;
        let mean_h = if self.coh.is_empty() {
            (2.0 * self.tri[0].volume / self.params.thickness_m).sqrt()
        } else {
            self.coh.iter().map(|c| c.ht).sum::<f64>() / self.params.thickness_m / n
        };
        ContactParams {
            penalty_pa: self.penalty_pa / 6.0,
            tangential_ratio: 0.1,
            friction: self.params.contact_friction,
            skin_m: 0.1 * mean_h,
        }
    }

    /// Switch contact on (docs/physics.md §5) with these parameters. Joints broken so far become
    /// candidates; the search runs once a joint has broken, or at once if there are platens.
    /// Contact forces are per metre of thickness: use it with `thickness_m` = 1.
    pub fn enable_contact(&mut self, params: ContactParams) {
        let mut system = ContactSystem::new(&self.mesh, params);
        for (&c, st) in self.coh_soft.joint.iter().zip(&self.coh_soft.state) {
            if st.dmax.iter().any(|&d| d >= cohesive::LOOSE_DAMAGE) {
                system.activate_softened(&self.mesh, c as usize);
            }
        }
        for b in &self.broken {
            system.activate_broken(&self.mesh, b.cohesive as usize);
        }
        self.contact_active = !self.broken.is_empty();
        self.contact = Some(system);
    }

    /// Run the contact stage from now on even while every joint is intact (a mesh of separate
    /// bodies). Switches contact on with the default parameters if needed.
    pub fn activate_contact_now(&mut self) {
        if self.contact.is_none() {
            self.enable_contact(self.default_contact_params());
        }
        self.contact_active = true;
    }

    /// Add a rigid platen (contact is switched on with [`Solver::default_contact_params`] if it
    /// is not yet); returns its index. Hooks set its velocity through [`Loads::platens`]; the
    /// solver moves it and accounts its work.
    pub fn add_platen(&mut self, platen: Platen) -> usize {
        if self.contact.is_none() {
            self.enable_contact(self.default_contact_params());
        }
        self.loads.platens.push(platen);
        self.platen_prev_velocity.push(platen.velocity);
        self.loads.platens.len() - 1
    }

    /// A platen, with the reaction on it from the last step's contact (N per m).
    pub fn platen(&self, index: usize) -> &Platen {
        &self.loads.platens[index]
    }

    /// Positions (m) for setting an initial state; call before the first step.
    pub fn positions_mut(&mut self) -> (&mut [f64], &mut [f64]) {
        (&mut self.x, &mut self.y)
    }

    /// Velocities (m/s) for setting an initial state (taken as v^{−½}).
    pub fn velocities_mut(&mut self) -> (&mut [f64], &mut [f64]) {
        (&mut self.vx, &mut self.vy)
    }
}
