//! The time loop's state and one step of the method (paper §3), in its order:
//! magnetostatics → Maxwell-stress forces → coupled Stokes solve with rigid-ring multipliers
//! → particle motion (Euler, then AB2). Particle state is replicated: the rigid velocities
//! live on the last rank and are broadcast, so every rank integrates the same positions.
mod population;

pub use population::{Event, EventKind, PopulationUpdate};

use super::particles::{contact_range, domain_extent, hard_gap, ContactScales, Particles};
use super::RunError;
use crate::case::{Case, ConstraintFill, ContactKind, StokesMethod};
use crate::magnetics::force::magnetic_forces;
use crate::magnetics::near_contact::{NearContact, DEFAULT_RANGE_IN_H};
use crate::magnetics::permeability::{Permeability, Smoothing};
use crate::magnetics::picard::MagneticScene;
use crate::magnetics::{Magnetostatics, WallPotential};
use crate::mesh::{locate::CellLocator, numbering::Distribution, Mesh};
use crate::output::runinfo::{EventTally, PicardSummary};
use crate::particles::contact::{count_chains, min_gap, remove_overlaps};
use crate::particles::rigid_ring::RingLayout;
use crate::particles::stability::{check_displacement, BlowUpMonitor};
use crate::particles::unilateral::{contact_slots, UnilateralContacts};
use crate::particles::{Disk, DiskBins, Walls};
use crate::petsc::{Petsc, SolveStats};
use crate::phases::Phases;
use crate::stokes::discrete::boundary::FlowBoundary;
use crate::stokes::discrete::diagnostics::FlowDiagnostics;
use crate::stokes::discrete::dofs::PressureSplit;
use crate::stokes::flow::Constraints;
use crate::stokes::solver::{FluidOrder, Method, SolverOptions, SolverSetup, SolverStats};
use crate::stokes::{StepContext, StokesDofs, StokesFlow};

/// Everything a run holds between steps.
pub struct Simulation<'p> {
    pub walls: Walls,
    contact_spec: crate::case::ContactSpec,
    pub mesh: Mesh,
    pub dist: Distribution,
    pub locator: CellLocator,
    pub magnetics: Magnetostatics<'p>,
    pub flow: Option<StokesFlow<'p>>,
    pub particles: Particles,
    pub time_dependent_field: bool,
    pub last_magnetic: Option<SolveStats>,
    /// The Picard sweeps of saturating particles over the run (run.json).
    pub picard: PicardSummary,
    pub last_stokes: Option<SolveStats>,
    /// Watches the particle velocities for an unstable time step.
    stability: BlowUpMonitor,
    /// What bounds a stable contact stiffness.
    contact_scales: ContactScales,
    /// The smallest gap the overlap projection allows (`contact.min_gap`).
    pub hard_gap: f64,
    /// Exact magnetic forces within close clusters (None: `contact.magnetic_range = 0`).
    near_contact: Option<NearContact>,
    /// The most particles in near-contact clusters at one solve.
    pub most_clustered: usize,
    /// The work of the coupled systems set up before the current one (the particle list
    /// changed), and what the particles did (`events.csv` totals).
    retired: SolverStats,
    pub tally: EventTally,
    /// What the coupled systems set up during the run share.
    shared: FlowShared,
}

/// What every coupled system of a run shares: whether the run solves once, and the fluid's
/// pivot order (a changing particle list sets the system up again; the fluid stays).
struct FlowShared {
    single_solve: bool,
    fluid_order: FluidOrder,
}

impl<'p> Simulation<'p> {
    /// Set up magnetics, and Stokes when there are particles to move; `single_solve`: the
    /// run solves once (no time steps).
    pub fn new(
        petsc: &'p Petsc<'_>,
        case: &Case,
        built: super::BuiltMesh,
        dist: Distribution,
        phases: &mut Phases,
        single_solve: bool,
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
        // The gap also holds for particles injected later.
        let injected = (case.injection.iter()).map(|j| super::disk(&j.particle([0.0; 2])));
        let sized: Vec<Disk> = disks.iter().copied().chain(injected).collect();
        if built.fitted.is_none() {
            magnetics.smoothing = smoothing(case, mesh.h, &sized);
        }
        let hard_gap = hard_gap(&case.contact, mesh.h, &sized);
        // Touching particles (a chain) start `hard_gap` apart; round-off overlaps go too.
        let walls = Walls::new(&case.domain, &case.flow);
        let initial_projections = remove_overlaps(&mut disks, &walls, hard_gap);
        // No particles in a closed cavity (or flow switched off): nothing moves.
        let still = disks.is_empty() && case.flow.is_closed_cavity();
        let shared = FlowShared {
            single_solve,
            fluid_order: Default::default(),
        };
        let flow = match still || !case.stokes.enabled {
            true => None,
            false => Some(phases.time("stokes_assembly", || {
                new_flow(petsc, case, &mesh, &dist, built.fitted, &disks, &shared)
            })?),
        };
        let unilateral = flow
            .as_ref()
            .filter(|f| f.dofs.contact_slots > 0)
            .map(|_| UnilateralContacts::new(hard_gap));
        Ok(Simulation {
            walls,
            contact_spec: case.contact.clone(),
            locator: CellLocator::new(&mesh),
            contact_scales: ContactScales {
                h: mesh.h,
                dt: case.time.dt,
                eta: case.fluid.viscosity,
                extent: domain_extent(&case.domain),
            },
            mesh,
            dist,
            magnetics,
            flow,
            particles: Particles::new(case, disks, initial_projections, unilateral),
            time_dependent_field,
            last_magnetic: None,
            picard: PicardSummary::default(),
            last_stokes: None,
            stability: BlowUpMonitor::default(),
            hard_gap,
            near_contact,
            most_clustered: 0,
            retired: SolverStats::default(),
            tally: EventTally::default(),
            shared,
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
        let scene = MagneticScene {
            mesh: &self.mesh,
            dist: &self.dist,
            disks: &self.particles.disks,
            bins: &bins,
            t,
        };
        let stats = (self.magnetics)
            .solve_scene(&scene, phases)
            .map_err(|e| RunError::magnetic(e, step, t))?;
        if stats.picard > 0 {
            // The first nonlinear solve and each new maximum at info; the rest at debug.
            let (sweeps, residual) = (stats.picard, stats.residual);
            if self.picard.record(&stats) {
                tracing::info!(step, sweeps, residual, "magnetic Picard");
            } else {
                tracing::debug!(step, sweeps, residual, "magnetic Picard");
            }
        }
        self.last_magnetic = Some(stats.last);
        Ok(())
    }
}

impl<'p> Simulation<'p> {
    /// The magnetic force and torque on every particle (eq. 21 over the cut-off of each),
    /// with the exact multipole forces within close clusters; returns the loads on the rigid
    /// rows (external, repulsion, and the near-contact correction), none without flow.
    /// Collective.
    pub fn forces(
        &mut self,
        petsc: &'p Petsc<'_>,
        phases: &mut Phases,
        t: f64,
    ) -> Result<Vec<[f64; 3]>, RunError> {
        if self.flow.is_none() {
            return Ok(Vec::new());
        }
        let rigid = self.rigid_magnetic_load();
        let bins = &DiskBins::new(&self.particles.disks);
        let p = &mut self.particles;
        let (mesh, dist, mag) = (&self.mesh, &self.dist, &self.magnetics);
        let (sub, mu0) = (mag.cut_subdivisions, mag.mu0());
        let perm = Permeability {
            disks: &p.disks,
            bins,
        };
        p.magnetic = phases.time("particles", || {
            mag.local_potential(|a| magnetic_forces(mesh, dist, a, &perm, mu0, sub, petsc.world()))
        })?;
        if let Some(nc) = &self.near_contact {
            let resolved = p.magnetic.clone();
            let stats = nc.replace(&p.disks, bins, &mut p.magnetic, t);
            self.most_clustered = self.most_clustered.max(stats.clustered);
            tracing::debug!(?stats, "near-contact magnetic forces");
            p.resolved_magnetic = Some(resolved);
        }
        Ok(p.loads(
            &self.contact_spec,
            &self.contact_scales,
            bins,
            &self.walls,
            rigid,
        ))
    }

    /// The magnetic forces load the rigid-body rows instead of the fluid (`stokes.magnetic_load`,
    /// set per flow by `new_flow`).
    pub fn rigid_magnetic_load(&self) -> bool {
        self.flow.as_ref().is_some_and(|f| !f.volume_load)
    }

    /// The coupled Stokes solve for the particles' rigid velocities under `loads` (from
    /// [`Simulation::forces`]); collective.
    pub fn coupled_solve(
        &mut self,
        petsc: &'p Petsc<'_>,
        phases: &mut Phases,
        loads: &[[f64; 3]],
        step: usize,
        t: f64,
    ) -> Result<(), RunError> {
        let bins = DiskBins::new(&self.particles.disks);
        let Some(flow) = self.flow.as_mut() else {
            return Ok(());
        };
        let p = &mut self.particles;
        let ring = flow
            .constraint_points(&self.mesh, &self.locator, &p.disks, &p.theta, &self.walls)
            .map_err(|e| RunError::ParticleLeft {
                step,
                time: t,
                message: e.to_string(),
            })?;
        if let Some(u) = p.unilateral.as_mut() {
            let previous = p.kinematics.previous.as_deref();
            u.start_step(&p.disks, &self.walls, previous, self.contact_scales.dt);
        }
        let ctx = StepContext {
            mesh: &self.mesh,
            dist: &self.dist,
            locator: &self.locator,
            dofs: &flow.dofs,
            disks: &p.disks,
            bins: &bins,
            points: &ring,
        };
        let volume = flow.volume_load.then_some(&self.magnetics);
        let system = &mut flow.system;
        phases.time("stokes_assembly", || {
            system.load(petsc, &ctx, volume, loads)
        })?;
        let solved = (system.solve(petsc, phases, &ctx, p.unilateral.as_mut()))
            .map_err(|e| RunError::at_step(e, step, t))?;
        p.velocity = solved.velocity;
        self.last_stokes = Some(solved.stats);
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
        let (mesh, dist, mag) = (&self.mesh, &self.dist, &self.magnetics);
        let d = flow.diagnostics(petsc, mesh, dist, &perm, mag, &p.velocity)?;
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
        p.projections += remove_overlaps(&mut p.disks, &self.walls, self.hard_gap);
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

    /// The coupled solver's work over the run (every layout it had).
    pub fn solver_stats(&self) -> SolverStats {
        let current = self.flow.as_ref().map(|f| f.system.stats());
        self.retired.plus(current.unwrap_or_default())
    }

    /// Update the smallest gap seen (call after every change of positions).
    pub fn record_gap(&mut self) {
        let p = &mut self.particles;
        let bins = DiskBins::new(&p.disks);
        let reach = p.contact.map_or(self.mesh.h, |c| c.range.max(self.mesh.h));
        p.gap = min_gap(&p.disks, &bins, &self.walls, reach);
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
    if fitted || range <= 0.0 || (case.particles.len() < 2 && case.injection.is_none()) {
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

/// The smoothed permeability of a regular mesh with element length `h` (`mesh.permeability`):
/// None where it would smooth none of `disks` (all particles sampled, as with `"sampled"`).
fn smoothing(case: &Case, h: f64, disks: &[Disk]) -> Option<Smoothing> {
    let max_mu_r = case.mesh.permeability.smoothed_up_to()?;
    let s = Smoothing {
        half_width: 0.5 * h,
        max_mu_r,
    };
    disks.iter().any(|d| s.smooths(d)).then_some(s)
}

/// The magnetic forces load the rigid-body rows: asked for, on a regular mesh (the fitted
/// reference keeps the paper's body force, exact there: T jumps on element edges).
fn rigid_magnetic_load(case: &Case, fitted: bool) -> bool {
    case.stokes.magnetic_load == crate::case::MagneticLoad::Rigid && !fitted
}

/// Hard contacts go into the coupled system: asked for, on a regular mesh (either Stokes
/// method).
fn hard_contacts(case: &Case, fitted: bool) -> bool {
    let c = &case.contact;
    c.kind == ContactKind::Hard && !fitted && !c.disabled
}

/// The Stokes part for `disks`: collocation counts (or the fitted mesh's boundary nodes),
/// DOF layout with contact slots when hard contacts are on, and the coupled solver.
fn new_flow<'p>(
    petsc: &'p Petsc<'_>,
    case: &Case,
    mesh: &Mesh,
    dist: &Distribution,
    fitted: Option<super::FittedParts>,
    disks: &[Disk],
    shared: &FlowShared,
) -> Result<StokesFlow<'p>, RunError> {
    let fitted_mesh = fitted.is_some();
    let constraints = match &fitted {
        Some(f) => Constraints::Fitted(f.boundary_nodes.clone()),
        None => {
            let radii: Vec<f64> = disks.iter().map(|d| d.radius).collect();
            Constraints::Rings(RingLayout::new(&radii, mesh.h, &case.stokes))
        }
    };
    let counts = constraints.counts();
    let split = fitted.as_ref().map(|f| PressureSplit {
        inside: &f.inside,
        boundary_nodes: &f.boundary_nodes,
    });
    let method = match case.solver.stokes_method {
        StokesMethod::Auto | StokesMethod::Monolithic => Method::Monolithic,
        StokesMethod::RingSchur => Method::RingSchur,
    };
    let slots = match hard_contacts(case, fitted.is_some()) {
        true => contact_slots(disks.len()),
        false => 0,
    };
    let boundary = FlowBoundary::new(mesh, &case.flow);
    let dofs = StokesDofs::new(mesh, dist, &counts, boundary, split).with_contact_slots(slots);
    let setup = SolverSetup {
        method,
        options: SolverOptions::read(petsc)?,
        single_solve: shared.single_solve,
        eta: case.fluid.viscosity,
        fluid_order: shared.fluid_order.clone(),
    };
    let mut flow = StokesFlow::new(petsc, mesh, dist, dofs, constraints, &setup)?;
    flow.volume_load = !rigid_magnetic_load(case, fitted_mesh);
    flow.system.spread_load = case.stokes.constraint == ConstraintFill::Area && !fitted_mesh;
    Ok(flow)
}
