//! The Stokes part of a time step (paper §3.2): this step's collocation points, the
//! right-hand side (the magnetic load -∫T:D(v), eq. 33, and the particles' loads, on their
//! rigid rows or spread over the filled particles),
//! the coupled solve by the chosen strategy, again while the hard contacts' active set
//! changes, and the rigid velocities read from the solution.
use super::discrete::contact_rows::{contact_forces, set_contact_rhs, SlottedContacts};
use super::discrete::context::StepContext;
use super::discrete::diagnostics::{diagnose, FlowDiagnostics, SolvedState, VelocityGhosts};
use super::discrete::dofs::StokesDofs;
use super::discrete::fluid::{boundary_lift, FluidBlocks};
use super::discrete::load::{add_boundary_ring_load, add_external_loads, add_magnetic_load};
use super::discrete::readout::rigid_velocities;
use super::discrete::spread::SpreadLoad;
use super::solver::select;
use super::solver::{CoupledSolver, SolverSetup, SolverStats};
use crate::magnetics::permeability::Permeability;
use crate::magnetics::Magnetostatics;
use crate::mesh::{locate::CellLocator, numbering::Distribution, Mesh};
use crate::particles::motion::RigidVelocity;
use crate::particles::rigid_ring::{
    boundary_node_constraints, rigid_ring_constraints, OutsideMesh, RingLayout, RingPoint,
};
use crate::particles::unilateral::UnilateralContacts;
use crate::particles::{Disk, Walls};
use crate::petsc::{Petsc, Result, SolveStats, Vector};
use crate::phases::Phases;

/// The coupled system's right-hand side and solution, and the strategy that solves it.
pub struct CoupledSystem<'p> {
    solver: Box<dyn CoupledSolver<'p> + 'p>,
    pub rhs: Vector<'p>,
    /// The last solution (also the next solve's initial guess).
    pub solution: Vector<'p>,
    /// The lifting of a non-zero prescribed boundary velocity (fixed for the run).
    lift: Option<Vector<'p>>,
    /// Solves and their outer iterations over the run.
    solves: usize,
    iterations: usize,
    /// Spread the particles' forces over their disks (the filled particle); else all on the
    /// rigid rows.
    pub spread_load: bool,
    /// This step's spread load (empty when not spread).
    pub spread: SpreadLoad,
}

/// What a coupled solve gives the particles.
pub struct Solved {
    pub stats: SolveStats,
    pub velocity: Vec<RigidVelocity>,
}

impl<'p> CoupledSystem<'p> {
    /// Set the right-hand side: -∫T:D(v) of this step's field (unless `volume` is None, the
    /// magnetic force then being in `loads`), the `loads` (F_x, F_y, τ per particle) on the
    /// rigid rows or with their forces spread over the disks (`spread_load`), and the
    /// prescribed boundary velocity (collective).
    pub fn load(
        &mut self,
        petsc: &Petsc<'_>,
        ctx: &StepContext,
        volume: Option<&Magnetostatics>,
        loads: &[[f64; 3]],
    ) -> Result<()> {
        let rhs = &self.rhs;
        rhs.set_all(0.0)?;
        if let Some(magnetics) = volume {
            let perm = ctx.permeability();
            add_magnetic_load(rhs, ctx.mesh, ctx.dist, ctx.dofs, magnetics, &perm)?;
        }
        if self.spread_load {
            let (spread, rest) = SpreadLoad::apply(rhs, ctx, loads, petsc.world())?;
            self.spread = spread;
            add_external_loads(rhs, ctx.dofs, &rest)?;
        } else {
            add_external_loads(rhs, ctx.dofs, loads)?;
        }
        add_boundary_ring_load(rhs, ctx)?;
        rhs.assemble()?;
        match &self.lift {
            Some(lift) => self.rhs.axpy(1.0, lift),
            None => Ok(()),
        }
    }

    /// Solve for the rigid velocities; with hard contacts, solve again while their active
    /// set changes (`particles::unilateral`). Collective.
    pub fn solve(
        &mut self,
        petsc: &'p Petsc<'_>,
        phases: &mut Phases,
        ctx: &StepContext,
        mut unilateral: Option<&mut UnilateralContacts>,
    ) -> Result<Solved> {
        let mut resolve = false;
        loop {
            let contacts = unilateral.as_deref().map_or(&[][..], |u| &u.active[..]);
            phases.time("stokes_assembly", || -> Result<()> {
                self.solver.assemble(petsc, ctx, contacts)?;
                let active = SlottedContacts {
                    contacts,
                    slots: self.solver.contact_slots(),
                };
                set_contact_rhs(&mut self.rhs, ctx.dofs, active)
            })?;
            let stats = phases.time("stokes_solve", || {
                (self.solver).solve(petsc, ctx, &self.rhs, &mut self.solution, resolve)
            })?;
            self.solves += 1;
            self.iterations += stats.iterations.max(0) as usize;
            let velocity = rigid_velocities(petsc, ctx.dofs, &self.solution, ctx.disks.len())?;
            let solved = Solved { stats, velocity };
            let Some(u) = unilateral.as_deref_mut() else {
                return Ok(solved);
            };
            let slots = self.solver.contact_slots();
            let mu = contact_forces(petsc, ctx.dofs, &self.solution, slots)?;
            if !u.update(&mu, &solved.velocity) {
                return Ok(solved);
            }
            resolve = true;
        }
    }

    /// Forget what carries over between steps (called at checkpoints), so that a run
    /// continued from the checkpoint repeats the uninterrupted one: no initial guess either.
    pub fn restart_point(&mut self) -> Result<()> {
        self.solution.set_all(0.0)?;
        self.solver.restart_point();
        Ok(())
    }

    pub fn stats(&self) -> SolverStats {
        SolverStats {
            solves: self.solves,
            iterations: self.iterations,
            ..self.solver.stats()
        }
    }
}

/// How the particles enter the Stokes problem.
pub enum Constraints {
    /// Rigid-ring collocation points (eq. 35): how many per particle, and where.
    Rings(RingLayout),
    /// Boundary-fitted reference: the particle's boundary nodes carry the constraint.
    Fitted(Vec<usize>),
}

impl Constraints {
    /// Constraint points per particle.
    pub fn counts(&self) -> Vec<usize> {
        match self {
            Constraints::Fitted(nodes) => vec![nodes.len()],
            Constraints::Rings(ring) => ring.counts.clone(),
        }
    }
}

/// The Stokes part of a run: layout, the coupled system, the last step's points.
pub struct StokesFlow<'p> {
    pub dofs: StokesDofs,
    pub system: CoupledSystem<'p>,
    pub constraints: Constraints,
    /// Collocation points of the last solve.
    pub ring: Vec<RingPoint>,
    /// The magnetic force loads the fluid as the body force of eq. (33) (`stokes.magnetic_load`).
    pub volume_load: bool,
    ghosts: VelocityGhosts<'p>,
    eta: f64,
}

impl<'p> StokesFlow<'p> {
    /// Assemble the fixed fluid blocks for `dofs` and set up the solver (collective).
    pub fn new(
        petsc: &'p Petsc<'_>,
        mesh: &Mesh,
        dist: &Distribution,
        dofs: StokesDofs,
        constraints: Constraints,
        setup: &SolverSetup,
    ) -> Result<Self> {
        let fluid = FluidBlocks::assemble(petsc, mesh, dist, &dofs, setup.eta)?;
        let solver = select::build(petsc, mesh, dist, &dofs, fluid, setup)?;
        let (lo, hi) = dofs.my_range();
        let rhs = Vector::mpi(petsc, hi - lo)?;
        let solution = rhs.duplicate()?;
        let lift = boundary_lift(mesh, dist, &dofs, setup.eta, &rhs)?;
        let ghosts = VelocityGhosts::new(petsc, mesh, dist, &dofs, &solution)?;
        Ok(StokesFlow {
            dofs,
            system: CoupledSystem {
                solver,
                rhs,
                solution,
                lift,
                solves: 0,
                iterations: 0,
                spread_load: false,
                spread: SpreadLoad::default(),
            },
            constraints,
            ring: Vec::new(),
            volume_load: true,
            ghosts,
            eta: setup.eta,
        })
    }

    /// This step's constraint points for particles at `disks` turned by `theta`.
    pub fn constraint_points(
        &self,
        mesh: &Mesh,
        locator: &CellLocator,
        disks: &[Disk],
        theta: &[f64],
        walls: &Walls,
    ) -> std::result::Result<Vec<RingPoint>, OutsideMesh> {
        match &self.constraints {
            Constraints::Fitted(nodes) => {
                Ok(boundary_node_constraints(mesh, nodes, disks[0].center))
            }
            Constraints::Rings(counts) => {
                rigid_ring_constraints(mesh, locator, disks, theta, counts, walls)
            }
        }
    }

    /// Collocation points per particle (for run.json).
    pub fn counts(&self) -> Vec<usize> {
        self.constraints.counts()
    }

    /// Consistency checks of the last coupled solve (collective), for the field `magnetics`
    /// and the particles' `velocity`.
    pub fn diagnostics(
        &mut self,
        petsc: &'p Petsc<'_>,
        mesh: &Mesh,
        dist: &Distribution,
        perm: &Permeability,
        magnetics: &Magnetostatics,
        velocity: &[RigidVelocity],
    ) -> Result<FlowDiagnostics> {
        let state = SolvedState {
            volume_load: self.volume_load,
            spread: &self.system.spread,
            mesh,
            dist,
            dofs: &self.dofs,
            perm,
            ring: &self.ring,
            velocity,
            eta: self.eta,
            mu0: magnetics.mu0(),
            sub: magnetics.cut_subdivisions,
        };
        let (ghosts, solution) = (&mut self.ghosts, &self.system.solution);
        magnetics.local_potential(|a| diagnose(petsc, ghosts, solution, &state, a))?
    }
}
