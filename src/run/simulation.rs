//! The time loop (paper §3): per step, magnetostatics → Maxwell stress → coupled Stokes with
//! rigid-ring multipliers → particle motion (Euler, then AB2). Particle state is replicated:
//! the rigid velocities live on the last rank and are broadcast, so every rank integrates the
//! same positions.
use super::phases::Phases;
use super::RunError;
use crate::case::Case;
use crate::case::{ContactKind, StokesMethod};
use crate::magnetics::force::magnetic_forces;
use crate::magnetics::near_contact::{NearContact, DEFAULT_RANGE_IN_H};
use crate::magnetics::permeability::Permeability;
use crate::magnetics::{Magnetostatics, WallPotential};
use crate::mesh::{locate::CellLocator, numbering::Distribution, Mesh};
use crate::particles::contact::{count_chains, min_gap, remove_overlaps, ContactModel};
use crate::particles::motion::{Kinematics, RigidVelocity};
use crate::particles::rigid_ring::{
    boundary_node_constraints, collocation_count, rigid_ring_constraints,
};
use crate::particles::stability::{check_displacement, BlowUpMonitor};
use crate::particles::unilateral::{contact_slots, UnilateralContacts};
use crate::particles::{Disk, DiskBins};
use crate::petsc::{Petsc, SolveStats};
use crate::stokes::contact_rows::{contact_forces, set_contact_rhs};
use crate::stokes::coupled::particle_values;
use crate::stokes::diagnostics::{diagnose, FlowDiagnostics, SolvedState, VelocityGhosts};
use crate::stokes::dofs::PressureSplit;
use crate::stokes::load::{add_external_loads, add_magnetic_load};
use crate::stokes::ring_schur::RingStep;
use crate::stokes::{StokesDofs, StokesSystem};

/// Replicated state of all particles.
#[derive(Debug, Clone)]
pub struct Particles {
    pub disks: Vec<Disk>,
    /// Rotation angles θ_i.
    pub theta: Vec<f64>,
    /// Rigid velocities (U_x, U_y, ω) of the last solve.
    pub velocity: Vec<RigidVelocity>,
    /// Magnetic force and torque (F_x, F_y, τ) of the last solve.
    pub magnetic: Vec<[f64; 3]>,
    /// Prescribed external force and torque per particle.
    pub external: Vec<[f64; 3]>,
    pub kinematics: Kinematics,
    /// The repulsion, fixed at the first solve (None: not yet derived, or disabled).
    pub contact: Option<ContactModel>,
    /// Smallest gap now and over the run, and how often the overlap projection acted.
    pub gap: f64,
    pub min_gap: f64,
    pub projections: usize,
    /// Hard contacts solved with the flow (`particles::unilateral`); None: repulsion only.
    pub unilateral: Option<UnilateralContacts>,
    /// The mesh's magnetic forces of the last solve, before the near-contact replacement.
    pub resolved_magnetic: Option<Vec<[f64; 3]>>,
}

/// The Stokes part: DOF layout, system, collocation counts.
pub struct Flow<'p> {
    pub dofs: StokesDofs,
    pub system: StokesSystem<'p>,
    pub counts: Vec<usize>,
    /// Collocation points of the last solve.
    pub ring: Vec<crate::particles::rigid_ring::RingPoint>,
    /// Boundary-fitted reference: the particle's boundary nodes carry the constraints.
    fitted_boundary: Option<Vec<usize>>,
    ghosts: VelocityGhosts<'p>,
    eta: f64,
}

impl Particles {
    /// At rest, before the first solve: the case's `disks` (after `projections` moves of the
    /// overlap projection) with its prescribed external loads.
    fn new(
        case: &Case,
        disks: Vec<Disk>,
        projections: usize,
        unilateral: Option<UnilateralContacts>,
    ) -> Self {
        let n = disks.len();
        let external = case
            .particles
            .iter()
            .map(|p| [p.force[0], p.force[1], p.torque])
            .collect();
        Particles {
            disks,
            theta: vec![0.0; n],
            velocity: vec![[0.0; 3]; n],
            magnetic: vec![[0.0; 3]; n],
            external,
            kinematics: Kinematics::new(),
            contact: None,
            gap: f64::INFINITY,
            min_gap: f64::INFINITY,
            projections,
            unilateral,
            resolved_magnetic: None,
        }
    }

    /// The prescribed external loads plus the soft repulsion's forces. The repulsion is
    /// derived at the first solve from the magnetic forces, unless contacts are off or hard;
    /// `scales` as in `derive_contact`.
    fn loads(
        &mut self,
        spec: &crate::case::ContactSpec,
        (h, scales): (f64, [f64; 3]),
        bins: &DiskBins,
        domain: &crate::case::Domain,
    ) -> Vec<[f64; 3]> {
        if self.contact.is_none() && !spec.disabled && self.unilateral.is_none() {
            let model = derive_contact(spec, h, &self.disks, &self.magnetic, scales);
            tracing::info!(contact = ?model, "contact repulsion (Glowinski et al. 2001)");
            self.contact = Some(model);
        }
        let mut loads = self.external.clone();
        if let Some(model) = &self.contact {
            for (l, c) in loads
                .iter_mut()
                .zip(model.forces(&self.disks, bins, domain))
            {
                l[0] += c[0];
                l[1] += c[1];
            }
        }
        loads
    }
}

impl<'p> Flow<'p> {
    /// The Stokes part for `disks`: collocation counts (or the fitted mesh's boundary nodes),
    /// DOF layout with contact slots when hard contacts are on, and the coupled system.
    fn new(
        petsc: &'p Petsc<'_>,
        case: &Case,
        mesh: &Mesh,
        dist: &Distribution,
        fitted: Option<super::FittedParts>,
        disks: &[Disk],
        phases: &mut Phases,
    ) -> Result<Self, RunError> {
        let counts: Vec<usize> = match &fitted {
            Some(f) => vec![f.boundary_nodes.len()],
            None => disks
                .iter()
                .map(|d| match case.stokes.collocation_points {
                    Some(c) => c,
                    None => collocation_count(d.radius, mesh.h, case.stokes.collocation_density),
                })
                .collect(),
        };
        let split = fitted.as_ref().map(|f| PressureSplit {
            inside: &f.inside,
            boundary_nodes: &f.boundary_nodes,
        });
        let ring_schur = match case.solver.stokes_method {
            StokesMethod::Auto | StokesMethod::Monolithic => false,
            StokesMethod::RingSchur => true,
        };
        let slots = match hard_contacts(case, ring_schur, fitted.is_some()) {
            true => contact_slots(disks.len()),
            false => 0,
        };
        let dofs = StokesDofs::new(mesh, dist, &counts, split).with_contact_slots(slots);
        let system = phases.time("stokes_assembly", || {
            StokesSystem::new(petsc, mesh, dist, &dofs, case.fluid.viscosity, ring_schur)
        })?;
        let ghosts = VelocityGhosts::new(petsc, mesh, dist, &dofs, &system.solution)?;
        Ok(Flow {
            dofs,
            system,
            counts,
            ring: Vec::new(),
            fitted_boundary: fitted.map(|f| f.boundary_nodes),
            ghosts,
            eta: case.fluid.viscosity,
        })
    }
}

/// Everything a run holds between steps.
pub struct Simulation<'p> {
    pub domain: crate::case::Domain,
    contact_spec: crate::case::ContactSpec,
    pub mesh: Mesh,
    pub dist: Distribution,
    pub locator: CellLocator,
    pub magnetics: Magnetostatics<'p>,
    pub flow: Option<Flow<'p>>,
    pub particles: Particles,
    pub time_dependent_field: bool,
    pub last_magnetic: Option<SolveStats>,
    pub last_stokes: Option<SolveStats>,
    /// Watches the particle velocities for an unstable time step.
    stability: BlowUpMonitor,
    /// dt, η and the domain's extent: what bounds a stable contact stiffness.
    contact_scales: [f64; 3],
    /// The smallest gap the overlap projection allows (`contact.min_gap`).
    pub hard_gap: f64,
    /// Exact magnetic forces within close clusters (None: `contact.magnetic_range = 0`).
    near_contact: Option<NearContact>,
    /// The most particles in near-contact clusters at one solve.
    pub most_clustered: usize,
}

impl<'p> Simulation<'p> {
    /// Set up magnetics, and Stokes when there are particles to move.
    pub fn new(
        petsc: &'p Petsc<'_>,
        case: &Case,
        built: super::BuiltMesh,
        dist: Distribution,
        phases: &mut Phases,
    ) -> Result<Self, RunError> {
        let mesh = built.mesh;
        let wall = WallPotential::from_case(case);
        let time_dependent_field = wall.is_time_dependent();
        let mu0 = case.fluid.permeability;
        let near_contact = near_contact(case, mesh.h, &wall, built.fitted.is_some());
        let mut magnetics = Magnetostatics::new(petsc, &mesh, &dist, wall, mu0)?;
        // A fitted mesh has no cut cells: its edges follow the particle boundary.
        magnetics.cut_subdivisions = match built.fitted {
            Some(_) => 1,
            None => case.mesh.cut_subdivisions,
        };
        let mut disks = super::disks(case);
        let hard_gap = hard_gap(&case.contact, mesh.h, &disks);
        // Touching particles (a chain) start `hard_gap` apart; round-off overlaps go too.
        let initial_projections = remove_overlaps(&mut disks, &case.domain, hard_gap);
        let flow = match disks.is_empty() || !case.stokes.enabled {
            true => None, // no particles (or flow switched off): nothing moves
            false => Some(Flow::new(
                petsc,
                case,
                &mesh,
                &dist,
                built.fitted,
                &disks,
                phases,
            )?),
        };
        let unilateral = flow
            .as_ref()
            .filter(|f| f.dofs.contact_slots > 0)
            .map(|_| UnilateralContacts::new(hard_gap));
        Ok(Simulation {
            domain: case.domain.clone(),
            contact_spec: case.contact.clone(),
            locator: CellLocator::new(&mesh),
            mesh,
            dist,
            magnetics,
            flow,
            particles: Particles::new(case, disks, initial_projections, unilateral),
            time_dependent_field,
            last_magnetic: None,
            last_stokes: None,
            stability: BlowUpMonitor::default(),
            hard_gap,
            near_contact,
            most_clustered: 0,
            contact_scales: [
                case.time.dt,
                case.fluid.viscosity,
                domain_extent(&case.domain),
            ],
        })
    }

    /// Solve the magnetic problem at time `t` if anything it depends on changed.
    pub fn magnetic_step(
        &mut self,
        phases: &mut Phases,
        step: usize,
        t: f64,
        moved: bool,
    ) -> Result<(), RunError> {
        if !(step == 0 || moved || self.time_dependent_field) {
            return Ok(());
        }
        let bins = DiskBins::new(&self.particles.disks);
        let (m, mesh, dist) = (&mut self.magnetics, &self.mesh, &self.dist);
        let disks = &self.particles.disks;
        phases.time("magnetic_assembly", || {
            m.assemble(mesh, dist, disks, &bins, t)
        })?;
        let stats = phases
            .time("magnetic_solve", || m.solve())
            .map_err(|e| RunError::at_step(e, step, t))?;
        self.last_magnetic = Some(stats);
        Ok(())
    }
}

impl<'p> Simulation<'p> {
    /// Magnetic forces, then the coupled Stokes solve for the particles' rigid velocities.
    pub fn flow_step(
        &mut self,
        petsc: &'p Petsc<'_>,
        phases: &mut Phases,
        step: usize,
        t: f64,
    ) -> Result<(), RunError> {
        let Some(flow) = self.flow.as_mut() else {
            return Ok(());
        };
        let p = &mut self.particles;
        let bins = DiskBins::new(&p.disks);
        let (mesh, dist, mag) = (&self.mesh, &self.dist, &self.magnetics);
        let (sub, mu0) = (mag.cut_subdivisions, mag.mu0());
        let perm = Permeability {
            disks: &p.disks,
            bins: &bins,
        };
        p.magnetic = phases.time("particles", || {
            mag.local_potential(|a| magnetic_forces(mesh, dist, a, &perm, mu0, sub, petsc.world()))
        })?;
        let ring = match &flow.fitted_boundary {
            Some(nodes) => boundary_node_constraints(mesh, nodes, p.disks[0].center),
            None => rigid_ring_constraints(mesh, &self.locator, &p.disks, &p.theta, &flow.counts)
                .map_err(|e| RunError::ParticleLeft {
                step,
                time: t,
                message: e.to_string(),
            })?,
        };
        if let Some(nc) = &self.near_contact {
            let resolved = p.magnetic.clone();
            let stats = nc.replace(&p.disks, &bins, &mut p.magnetic, t);
            self.most_clustered = self.most_clustered.max(stats.clustered);
            tracing::debug!(?stats, step, "near-contact magnetic forces");
            p.resolved_magnetic = Some(resolved);
        }
        let scales = (mesh.h, self.contact_scales);
        let mut loads = p.loads(&self.contact_spec, scales, &bins, &self.domain);
        // The body force of eq. (33) carries the mesh's forces; the loads add the difference.
        for (l, (m, r)) in loads
            .iter_mut()
            .zip(p.magnetic.iter().zip(p.resolved_magnetic.iter().flatten()))
        {
            for c in 0..3 {
                l[c] += m[c] - r[c];
            }
        }
        // Again: `loads` may fix the repulsion, so it borrowed the particles mutably.
        let perm = Permeability {
            disks: &p.disks,
            bins: &bins,
        };
        if let Some(u) = p.unilateral.as_mut() {
            let previous = p.kinematics.previous.as_deref();
            u.start_step(&p.disks, &self.domain, previous, self.contact_scales[0]);
        }
        let sys = &mut flow.system;
        let dofs = &flow.dofs;
        phases.time("stokes_assembly", || -> Result<(), RunError> {
            sys.rhs.set_all(0.0)?;
            add_magnetic_load(&sys.rhs, mesh, dist, dofs, mag, &perm)?;
            add_external_loads(&sys.rhs, dofs, &loads)?;
            sys.rhs.assemble()?;
            Ok(())
        })?;
        let space = (mesh, dist, &self.locator, &bins);
        let stats = solve_coupled(petsc, phases, flow, p, space, &ring, (step, t))?;
        self.last_stokes = Some(stats);
        flow.ring = ring;
        Ok(())
    }

    /// Stop on a blown-up time integration before its output is written (the replicated
    /// velocities are identical on every rank, so every rank stops together).
    pub fn check_motion(&mut self, step: usize, t: f64, dt: f64) -> Result<(), RunError> {
        if self.flow.is_none() {
            return Ok(());
        }
        let p = &self.particles;
        let radii: Vec<f64> = p.disks.iter().map(|d| d.radius).collect();
        self.stability
            .check(&p.velocity, &radii, dt)
            .map_err(|message| RunError::Unstable {
                step,
                time: t,
                message,
            })
    }

    /// Consistency checks of the last coupled solve (collective), if there was one.
    pub fn diagnostics(
        &mut self,
        petsc: &'p Petsc<'_>,
    ) -> Result<Option<FlowDiagnostics>, RunError> {
        let Some(flow) = self.flow.as_mut() else {
            return Ok(None);
        };
        let p = &self.particles;
        let bins = DiskBins::new(&p.disks);
        let perm = Permeability {
            disks: &p.disks,
            bins: &bins,
        };
        let state = SolvedState {
            mesh: &self.mesh,
            dist: &self.dist,
            dofs: &flow.dofs,
            perm: &perm,
            ring: &flow.ring,
            velocity: &p.velocity,
            eta: flow.eta,
            mu0: self.magnetics.mu0(),
            sub: self.magnetics.cut_subdivisions,
        };
        let (ghosts, solution) = (&mut flow.ghosts, &flow.system.solution);
        let d = self
            .magnetics
            .local_potential(|a| diagnose(petsc, ghosts, solution, &state, a))??;
        Ok(Some(d))
    }

    /// Move the particles over `dt` (Euler on the first step, AB2 after); a step that moves a
    /// particle more than half its radius is an unstable time step (`step` and `t` for the
    /// message).
    pub fn advance(&mut self, dt: f64, step: usize, t: f64) -> Result<(), RunError> {
        let p = &mut self.particles;
        let before: Vec<[f64; 2]> = p.disks.iter().map(|d| d.center).collect();
        let mut x = before.clone();
        p.kinematics.advance(&mut x, &mut p.theta, &p.velocity, dt);
        for (d, xi) in p.disks.iter_mut().zip(x) {
            d.center = xi;
        }
        p.projections += remove_overlaps(&mut p.disks, &self.domain, self.hard_gap);
        self.record_gap();
        let p = &self.particles;
        let after: Vec<[f64; 2]> = p.disks.iter().map(|d| d.center).collect();
        let radii: Vec<f64> = p.disks.iter().map(|d| d.radius).collect();
        check_displacement(&before, &after, &radii, dt).map_err(|message| RunError::Unstable {
            step,
            time: t,
            message,
        })
    }

    /// Update the smallest gap seen (call after every change of positions).
    pub fn record_gap(&mut self) {
        let p = &mut self.particles;
        let bins = DiskBins::new(&p.disks);
        let reach = p.contact.map_or(self.mesh.h, |c| c.range.max(self.mesh.h));
        p.gap = min_gap(&p.disks, &bins, &self.domain, reach);
        p.min_gap = p.min_gap.min(p.gap);
    }

    /// The near-contact cluster gap (None: the replacement is off).
    pub fn magnetic_range(&self) -> Option<f64> {
        self.near_contact.as_ref().map(|nc| nc.range)
    }

    /// The gap below which two particles belong to one chain: `contact.chain_gap`, by default
    /// twice the contact range ρ [length].
    pub fn chain_gap(&self) -> f64 {
        let spec = &self.contact_spec;
        spec.chain_gap
            .unwrap_or_else(|| 2.0 * contact_range(spec, self.mesh.h, &self.particles.disks))
    }

    /// Number of chains: groups of particles closer than the chain gap.
    pub fn chains(&self) -> usize {
        let disks = &self.particles.disks;
        count_chains(disks, &DiskBins::new(disks), self.chain_gap())
    }
}

/// The near-contact replacement of the magnetic forces, unless the case turns it off or the mesh
/// is boundary-fitted (one particle, no gaps); range `contact.magnetic_range`, default 3 h.
fn near_contact(case: &Case, h: f64, wall: &WallPotential, fitted: bool) -> Option<NearContact> {
    let range = case
        .contact
        .magnetic_range
        .unwrap_or(DEFAULT_RANGE_IN_H * h);
    if fitted || range <= 0.0 || case.particles.len() < 2 {
        return None;
    }
    tracing::info!(
        range,
        "near-contact magnetic forces from the multipole solution"
    );
    Some(NearContact::new(
        range,
        wall.clone(),
        case.fluid.permeability,
    ))
}

/// The repulsion's range and strength: as given, or range = min(h/2, a_min/4) and strength =
/// 3 × the largest magnetic force at the first solve (at least a tiny positive value): strong
/// enough to hold touching particles at a gap of about 0.4 ρ, soft enough for the explicit step.
/// The repulsion's range ρ and strength F0 (force at zero gap), unless the case sets them:
/// ρ = min(h/2, a/4); F0 = the largest magnetic force at t = 0, capped by the explicit stability
/// limit of the time step. The law F0 ((ρ - g)/ρ)² has stiffness 2F0/ρ at contact; an
/// explicit step of a particle with mobility M is stable if dt M 2F0/ρ < 1. M is bounded by a
/// 2-D disk's mobility in a cavity of the domain's extent L, ln(L/a)/(2π η). (With F0 = 3 max
/// |F_mag| and no cap, the chain cases' contacts oscillated and blasted the chain apart.)
fn derive_contact(
    spec: &crate::case::ContactSpec,
    h: f64,
    disks: &[Disk],
    magnetic: &[[f64; 3]],
    [dt, eta, extent]: [f64; 3],
) -> ContactModel {
    let a_min = disks.iter().map(|d| d.radius).fold(f64::INFINITY, f64::min);
    let f_max = magnetic
        .iter()
        .map(|f| f[0].hypot(f[1]))
        .fold(0.0, f64::max);
    let range = contact_range(spec, h, disks);
    let mobility = (extent / a_min).ln().max(1.0) / (2.0 * std::f64::consts::PI * eta);
    let stable = range / (2.0 * dt * mobility);
    ContactModel {
        range,
        strength: spec.strength.unwrap_or(f_max.min(stable).max(1e-12)),
    }
}

/// The default contact range ρ = min(h/2, a_min/4), or the case's.
fn contact_range(spec: &crate::case::ContactSpec, h: f64, disks: &[Disk]) -> f64 {
    let a_min = disks.iter().map(|d| d.radius).fold(f64::INFINITY, f64::min);
    spec.range.unwrap_or((0.5 * h).min(0.25 * a_min))
}

/// `contact.min_gap`, by default the range ρ (0 without particles).
fn hard_gap(spec: &crate::case::ContactSpec, h: f64, disks: &[Disk]) -> f64 {
    match disks.is_empty() {
        true => 0.0,
        false => spec
            .min_gap
            .unwrap_or_else(|| contact_range(spec, h, disks)),
    }
}

/// Hard contacts go into the coupled matrix: asked for, on the monolithic path of a regular
/// mesh.
fn hard_contacts(case: &Case, ring_schur: bool, fitted: bool) -> bool {
    let c = &case.contact;
    c.kind == ContactKind::Hard && !ring_schur && !fitted && !c.disabled
}

/// Largest extent of the domain (rectangle: longer side; circle: diameter).
fn domain_extent(d: &crate::case::Domain) -> f64 {
    match d {
        crate::case::Domain::Rectangle { x, y } => (x[1] - x[0]).max(y[1] - y[0]),
        crate::case::Domain::Circle { radius, .. } => 2.0 * radius,
    }
}

/// Solve this step's coupled system for the rigid velocities (the right-hand side already
/// holds the magnetic and external loads), and solve it again while the hard contacts' active
/// set changes (`particles::unilateral`). Collective.
fn solve_coupled<'p>(
    petsc: &'p Petsc<'_>,
    phases: &mut Phases,
    flow: &mut Flow<'p>,
    p: &mut Particles,
    (mesh, dist, locator, bins): (&Mesh, &Distribution, &CellLocator, &DiskBins),
    ring: &[crate::particles::rigid_ring::RingPoint],
    (step, t): (usize, f64),
) -> Result<SolveStats, RunError> {
    let (sys, dofs) = (&mut flow.system, &flow.dofs);
    let ring_step = RingStep {
        dofs,
        mesh,
        locator,
        points: ring,
        disks: &p.disks,
        bins,
    };
    let mut resolve = false;
    loop {
        let contacts = p.unilateral.as_ref().map_or(&[][..], |u| &u.active[..]);
        phases.time("stokes_assembly", || -> crate::petsc::Result<()> {
            sys.assemble(petsc, dofs, mesh, dist, (ring, contacts))?;
            let slots = sys.contact_slots().to_vec();
            set_contact_rhs(&mut sys.rhs, dofs, (contacts, &slots))
        })?;
        let stats = phases
            .time("stokes_solve", || sys.solve(petsc, &ring_step, resolve))
            .map_err(|e| RunError::at_step(e, step, t))?;
        p.velocity = rigid_velocities(petsc, dofs, &sys.solution, p.disks.len())?;
        let Some(u) = p.unilateral.as_mut() else {
            return Ok(stats);
        };
        let mu = contact_forces(petsc, dofs, &sys.solution, sys.contact_slots())?;
        if !u.update(&mu, &p.velocity) {
            return Ok(stats);
        }
        resolve = true;
    }
}

/// (U_x, U_y, ω) of every particle, read on the last rank and broadcast to all.
fn rigid_velocities(
    petsc: &Petsc,
    dofs: &StokesDofs,
    solution: &crate::petsc::Vector,
    n: usize,
) -> Result<Vec<RigidVelocity>, RunError> {
    let idx: Vec<i32> = (0..n).flat_map(|i| dofs.rigid(i)).collect();
    let flat = particle_values(petsc, dofs, solution, &idx)?;
    Ok(flat.chunks(3).map(|c| [c[0], c[1], c[2]]).collect())
}
