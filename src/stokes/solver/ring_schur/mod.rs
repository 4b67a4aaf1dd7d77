//! The coupled Stokes step by the rigid-ring Schur complement (capacitance) method.
//!
//! The mesh never moves, so the fluid operator K = [A Bᵀ; B 0] (eqs. 33–34) is fixed for the
//! whole run: its solver (by default a MUMPS LDLᵀ) is set up once and reused every step. Only
//! the rigid-ring part changes. Eliminating the fluid unknowns x = K⁻¹(f - Cᵀλ) from the
//! coupled system (see `monolithic`) leaves, for the multipliers λ, the hard-contact forces μ
//! and the rigid motions W (`constraint`),
//!
//! ```text
//! S λ + G W = C K⁻¹ f,   H W = rate,   Gᵀλ + Hᵀμ = -F_ext,   S = C K⁻¹ Cᵀ  (SPD on active points)
//! ```
//!
//! Writing z = (λ, μ) = z₀ + δ with B z₀ = -F_ext (z₀ from the previous solve: a warm start)
//! and δ = P_B δ, this is CG (prefix `stokes_ring_`) on P_B [S 0; 0 0] P_B, a matrix-free
//! operator preconditioned by local Stokes problems on patches around clusters of particles
//! (`patch`). Each CG iteration costs one fluid solve (prefix `stokes_fluid_`, `fluid`).
//! Afterwards x = K⁻¹(f - Cᵀλ), and W is the rigid motion that the fluid velocity at the
//! points matches.
//!
//! The residual tolerance is relative to the velocity scale ‖C K⁻¹(f - Cᵀλ₀)‖ of the step,
//! not to the (warm-started, already small) initial residual.
pub mod constraint;
pub mod fluid;
pub mod patch;

use super::{CoupledSolver, SolverSetup, SolverStats};
use crate::mesh::{numbering::Distribution, Mesh};
use crate::particles::unilateral::ContactConstraint;
use crate::petsc::shell::LinearMap;
use crate::petsc::{Ksp, KspDefaults, Petsc, PetscError, Result, SolveStats, Vector};
use crate::stokes::discrete::contact_rows::Pair;
use crate::stokes::discrete::fluid::FluidBlocks;
use crate::stokes::discrete::ring::RigidProjector;
use crate::stokes::{StepContext, StokesDofs};
use constraint::ConstraintSpace;
use fluid::{broadcast_from_last, fluid_defaults, FluidSolve, RingStats, FLUID_PREFIX};
use patch::RingPatches;
use std::collections::HashMap;

/// Options prefix of the multiplier (Schur complement) iteration.
pub const RING_PREFIX: &str = "stokes_ring_";

/// Default multiplier iteration: preconditioned CG to 1e-9 of the velocity scale.
pub fn ring_defaults() -> KspDefaults {
    KspDefaults {
        ksp_type: "cg",
        pc_type: "shell",
        rtol: 1e-9,
        atol: 0.0,
        max_it: 2_000,
        factor_solver: None,
    }
}

/// Solver state kept between steps.
pub struct RingSchur<'p> {
    /// The fixed fluid operator K, owned for the run (its solver holds it).
    _fluid: FluidBlocks<'p>,
    fluid_ksp: Ksp<'p>,
    ring_ksp: Ksp<'p>,
    f: Vector<'p>,
    t: Vector<'p>,
    z: Vector<'p>,
    rhs_ring: Vector<'p>,
    delta: Vector<'p>,
    /// Last step's multipliers (replicated), the warm start.
    lambda: Vec<f64>,
    /// This step's λ-row right-hand side r (last rank): C_free u - G W = r, where r carries
    /// the prescribed boundary velocity (`discrete::load::add_boundary_ring_load`).
    ring_offset: Vec<f64>,
    /// This step's active hard contacts (slot c holds contact c) and their slots.
    contacts: Vec<ContactConstraint>,
    slots: Vec<usize>,
    /// The last solve's contact forces by pair, the warm start of a contact still active.
    forces: HashMap<Pair, f64>,
    /// The preconditioner: local Stokes problems on patches around clusters.
    patches: RingPatches<'p>,
    /// Work of the last step.
    stats: RingStats,
    /// Fluid solves and their Krylov iterations over the run.
    fluid_solves: usize,
    fluid_iterations: usize,
}

impl<'p> RingSchur<'p> {
    /// Solvers for the fixed fluid operator (factorised on the first solve).
    pub fn new(
        petsc: &'p Petsc<'_>,
        mesh: &Mesh,
        dist: &Distribution,
        dofs: &StokesDofs,
        fluid: FluidBlocks<'p>,
        setup: &SolverSetup,
    ) -> Result<Self> {
        let patches = RingPatches::new(mesh, setup.eta, setup.options.patch_margin);
        let fluid_ksp = Ksp::new(petsc, FLUID_PREFIX, &fluid_defaults())?;
        fluid_ksp.set_operator(&fluid.operator)?;
        if fluid_ksp.pc_type()? == "fieldsplit" {
            fluid::iterative_fluid(petsc, &fluid_ksp, mesh, dist, dofs, setup.eta)?;
        }
        let ring_ksp = ring_solver(petsc)?;
        let (flo, fhi) = dofs.my_fluid_range();
        let f = Vector::mpi(petsc, fhi - flo)?;
        let npts = (dofs.ring_len() - 3 * (dofs.particle_offsets.len() - 1)) / 2;
        let last = dofs.rank + 1 == dofs.size;
        let rhs_ring = Vector::mpi(petsc, if last { 2 * npts } else { 0 })?;
        Ok(RingSchur {
            _fluid: fluid,
            z: f.duplicate()?,
            t: f.duplicate()?,
            f,
            delta: rhs_ring.duplicate()?,
            rhs_ring,
            fluid_ksp,
            ring_ksp,
            lambda: vec![0.0; 2 * npts],
            ring_offset: Vec::new(),
            contacts: Vec::new(),
            slots: Vec::new(),
            forces: HashMap::new(),
            patches,
            stats: RingStats::default(),
            fluid_solves: 0,
            fluid_iterations: 0,
        })
    }
}

/// The multiplier CG (made again when the number of active contacts, and so the size of its
/// operator, changes).
fn ring_solver<'p>(petsc: &'p Petsc<'_>) -> Result<Ksp<'p>> {
    let ksp = Ksp::new(petsc, RING_PREFIX, &ring_defaults())?;
    // Tolerances are velocities [m/s]: measure the true residual, not M⁺r.
    ksp.set_unpreconditioned_norm()?;
    ksp.configure()?;
    Ok(ksp)
}

/// The matrix-free P_B [S 0; 0 0] P_B (identity on inactive points) for PETSc's CG.
struct ProjectedSchur<'a, 'b, 'p> {
    fluid: FluidSolve<'a, 'p>,
    ctx: &'a StepContext<'b>,
    space: &'a ConstraintSpace,
}

impl LinearMap for ProjectedSchur<'_, '_, '_> {
    fn apply(&mut self, x: &[f64], y: &mut [f64]) -> Result<()> {
        let ctx = self.ctx;
        let mut z = vec![0.0; self.space.len()];
        if !x.is_empty() {
            z.copy_from_slice(x);
        }
        broadcast_from_last(self.fluid.world, ctx.dofs, &mut z);
        self.space.project(&mut z);
        let mut s = self.fluid.schur(ctx, &z[..2 * ctx.points.len()])?;
        if !y.is_empty() {
            s.resize(z.len(), 0.0);
            self.space.project(&mut s);
            y.copy_from_slice(&s);
            pass_inactive(self.space.rigid(), x, y);
        }
        Ok(())
    }
}

/// Inactive multipliers are an identity block (they stay zero).
fn pass_inactive(proj: &RigidProjector, x: &[f64], y: &mut [f64]) {
    let points = proj.points();
    for j in (0..points).filter(|&j| !proj.is_active(j)) {
        y[2 * j] = x[2 * j];
        y[2 * j + 1] = x[2 * j + 1];
    }
}

/// P_B M P_B with M ≈ the inverse of the reduced operator from this step's factorised cluster
/// patches (last rank only: no communication).
struct RingPreconditioner<'a, 'p> {
    space: &'a ConstraintSpace,
    patches: &'a mut RingPatches<'p>,
}

impl LinearMap for RingPreconditioner<'_, '_> {
    fn apply(&mut self, x: &[f64], y: &mut [f64]) -> Result<()> {
        if x.is_empty() {
            return Ok(());
        }
        let mut px = x.to_vec();
        self.space.project(&mut px);
        self.patches.apply(&px, y)?;
        self.space.project(y);
        pass_inactive(self.space.rigid(), x, y);
        Ok(())
    }
}

impl<'p> RingSchur<'p> {
    /// Solve the coupled system for `rhs` (coupled layout: fluid load, then F_ext in the
    /// rigid rows) into `solution` (coupled layout: fluid unknowns, λ, W, contact forces).
    /// Collective.
    fn solve_ring(
        &mut self,
        petsc: &'p Petsc<'_>,
        ctx: &StepContext,
        rhs: &Vector<'p>,
        solution: &mut Vector<'p>,
    ) -> Result<SolveStats> {
        self.stats = RingStats::default();
        let n = ctx.disks.len();
        let nl = 2 * ctx.points.len();
        let target = self.load_rhs(petsc.world(), ctx, rhs)?;
        let space = ConstraintSpace::new(RigidProjector::new(n, ctx.points), nl, &self.contacts);
        let z0 = self.warm_start(&space, &target);
        self.initial_residual(petsc, ctx, &space, &z0)?;
        let (z, stats) = self.iterate(petsc, ctx, &space, &z0)?;
        let s = self.loaded_velocity(petsc, ctx, &z[..nl])?;
        self.stats.ring_iterations = stats.iterations;
        self.store_solution(ctx.dofs, space.rigid(), &z, &s, solution)?;
        self.keep(z, nl);
        self.fluid_solves += self.stats.fluid_solves;
        self.fluid_iterations += self.stats.fluid_iterations as usize;
        tracing::debug!(stats = ?self.stats, "ring-Schur step");
        Ok(stats)
    }

    /// z₀ = (λ₀, μ₀) with B z₀ = -F_ext: the last step's multipliers and the last solve's
    /// force of each contact still active, projected onto the balance.
    fn warm_start(&self, space: &ConstraintSpace, target: &[[f64; 3]]) -> Vec<f64> {
        let mut z0 = self.lambda.clone();
        let force = |c: &ContactConstraint| self.forces.get(&(c.i, c.j)).copied();
        z0.extend(self.contacts.iter().map(|c| force(c).unwrap_or(0.0)));
        space.impose(&mut z0, target);
        z0
    }

    /// C K⁻¹(f - Cᵀλ) - r on the last rank: the point velocities of the step's load and
    /// `lambda`, with the prescribed boundary velocity's share.
    fn loaded_velocity(
        &mut self,
        petsc: &Petsc<'_>,
        ctx: &StepContext,
        lambda: &[f64],
    ) -> Result<Vec<f64>> {
        let mut fluid = FluidSolve {
            world: petsc.world(),
            ksp: &self.fluid_ksp,
            t: &mut self.t,
            z: &mut self.z,
            stats: &mut self.stats,
        };
        let mut s = fluid.solve_and_sample(ctx, &self.f, lambda)?;
        s.iter_mut()
            .zip(&self.ring_offset)
            .for_each(|(v, r)| *v -= r);
        Ok(s)
    }

    /// The CG right-hand side P_B (C K⁻¹(f - Cᵀλ₀), rate) into `rhs_ring` (made again with
    /// the CG when the number of contacts changed), its absolute tolerance from the velocity
    /// scale, and this step's patches.
    fn initial_residual(
        &mut self,
        petsc: &'p Petsc<'_>,
        ctx: &StepContext,
        space: &ConstraintSpace,
        z0: &[f64],
    ) -> Result<()> {
        let mut b = self.loaded_velocity(petsc, ctx, &z0[..2 * ctx.points.len()])?;
        let mut scale = [b.iter().map(|v| v * v).sum::<f64>().sqrt()];
        broadcast_from_last(petsc.world(), ctx.dofs, &mut scale);
        if ctx.is_last_rank() {
            b.extend(self.contacts.iter().map(|c| c.rate));
            space.project(&mut b);
            self.patches.update(petsc, ctx, &self.contacts)?;
        }
        if self.rhs_ring.global_len()? != space.len() {
            let len = if ctx.is_last_rank() { space.len() } else { 0 };
            self.rhs_ring = Vector::mpi(petsc, len)?;
            self.delta = self.rhs_ring.duplicate()?;
            self.ring_ksp = ring_solver(petsc)?;
        }
        self.rhs_ring.write(|v| v.copy_from_slice(&b))?;
        let (rtol, _) = self.ring_ksp.tolerances()?;
        self.ring_ksp.set_atol(rtol * scale[0])?;
        self.delta.set_all(0.0)
    }

    /// CG on the constraint space: z = z₀ + P_B δ on every rank.
    fn iterate(
        &mut self,
        petsc: &'p Petsc<'_>,
        ctx: &StepContext,
        space: &ConstraintSpace,
        z0: &[f64],
    ) -> Result<(Vec<f64>, SolveStats)> {
        let fluid = FluidSolve {
            world: petsc.world(),
            ksp: &self.fluid_ksp,
            t: &mut self.t,
            z: &mut self.z,
            stats: &mut self.stats,
        };
        let mut pc = RingPreconditioner {
            space,
            patches: &mut self.patches,
        };
        let mut op = ProjectedSchur { fluid, ctx, space };
        let len = if ctx.is_last_rank() { space.len() } else { 0 };
        let stats = (self.ring_ksp).solve_matrix_free(
            len,
            &mut op,
            &mut pc,
            &self.rhs_ring,
            &mut self.delta,
        )?;
        let mut z = vec![0.0; space.len()];
        if ctx.is_last_rank() {
            self.delta.read(|v| z.copy_from_slice(v))?;
        }
        broadcast_from_last(petsc.world(), ctx.dofs, &mut z);
        space.project(&mut z);
        z.iter_mut().zip(z0).for_each(|(d, z0)| *d += z0);
        Ok((z, stats))
    }

    /// Keep this solve's multipliers and contact forces (by pair) as the next warm start.
    fn keep(&mut self, mut z: Vec<f64>, nl: usize) {
        self.forces = (self.contacts.iter())
            .zip(&z[nl..])
            .map(|(c, &mu)| ((c.i, c.j), mu))
            .collect();
        z.truncate(nl);
        self.lambda = z;
    }

    /// Copy the fluid load into `f` and the λ rows into `ring_offset`; return the target
    /// Gᵀλ = -F_ext of every particle.
    fn load_rhs(
        &mut self,
        world: &mpi::topology::SimpleCommunicator,
        ctx: &StepContext,
        rhs: &Vector<'p>,
    ) -> Result<Vec<[f64; 3]>> {
        let (dofs, n) = (ctx.dofs, ctx.disks.len());
        let lo = dofs.my_range().0;
        let nf = dofs.my_fluid_range().1 - lo;
        let mut fext = vec![0.0; 3 * n];
        let offset = &mut self.ring_offset;
        offset.clear();
        let fluid = rhs.read(|v| {
            if ctx.is_last_rank() {
                for i in 0..n {
                    for (c, g) in dofs.rigid(i).iter().enumerate() {
                        fext[3 * i + c] = v[*g as usize - lo];
                    }
                }
                for p in ctx.points {
                    offset.extend(dofs.multiplier(p.particle, p.k).map(|g| v[g as usize - lo]));
                }
            }
            v[..nf].to_vec()
        })?;
        self.f.write(|v| v.copy_from_slice(&fluid))?;
        broadcast_from_last(world, dofs, &mut fext);
        Ok(fext.chunks(3).map(|c| [-c[0], -c[1], -c[2]]).collect())
    }

    /// Write z (fluid), λ, the fitted rigid motions W and the contact forces μ (after λ in
    /// `lam`) into the coupled solution vector.
    fn store_solution(
        &self,
        dofs: &StokesDofs,
        proj: &RigidProjector,
        lam: &[f64],
        s: &[f64],
        solution: &mut Vector<'p>,
    ) -> Result<()> {
        let fluid = self.z.read(|v| v.to_vec())?;
        let lo = dofs.my_range().0;
        let last = dofs.rank + 1 == dofs.size;
        let n = dofs.particle_offsets.len() - 1;
        let mut offset = 0;
        let mut starts = Vec::with_capacity(n);
        for i in 0..n {
            starts.push(offset);
            offset += (dofs.particle_offsets[i + 1] - dofs.particle_offsets[i] - 3) / 2;
        }
        solution.write(|v| {
            v[..fluid.len()].copy_from_slice(&fluid);
            if !last {
                return;
            }
            for i in 0..n {
                let w = proj.fit_motion(i, s);
                for (c, g) in dofs.rigid(i).iter().enumerate() {
                    v[*g as usize - lo] = w[c];
                }
                let count = (dofs.particle_offsets[i + 1] - dofs.particle_offsets[i] - 3) / 2;
                for k in 0..count {
                    let j = starts[i] + k;
                    for (c, g) in dofs.multiplier(i, k).iter().enumerate() {
                        v[*g as usize - lo] = lam[2 * j + c];
                    }
                }
            }
            for slot in 0..dofs.contact_slots {
                v[dofs.contact(slot) as usize - lo] = 0.0;
            }
            for (c, &slot) in self.slots.iter().enumerate() {
                v[dofs.contact(slot) as usize - lo] = lam[2 * offset + c];
            }
        })
    }
}

impl<'p> CoupledSolver<'p> for RingSchur<'p> {
    /// Nothing to assemble: the ring is applied matrix-free; the contacts are kept for the
    /// constraint space of the solve, contact c in slot c.
    fn assemble(
        &mut self,
        _petsc: &'p Petsc<'_>,
        ctx: &StepContext,
        contacts: &[ContactConstraint],
    ) -> Result<()> {
        if contacts.len() > ctx.dofs.contact_slots {
            return Err(PetscError::InvalidOption {
                name: "contact",
                message: format!(
                    "{} active contacts, {} slots reserved",
                    contacts.len(),
                    ctx.dofs.contact_slots
                ),
            });
        }
        self.contacts = contacts.to_vec();
        self.slots = (0..contacts.len()).collect();
        Ok(())
    }

    fn contact_slots(&self) -> &[usize] {
        &self.slots
    }

    fn solve(
        &mut self,
        petsc: &'p Petsc<'_>,
        ctx: &StepContext,
        rhs: &Vector<'p>,
        solution: &mut Vector<'p>,
        _resolve: bool,
    ) -> Result<SolveStats> {
        self.solve_ring(petsc, ctx, rhs, solution)
    }

    /// Forget the warm starts (multipliers, contact forces) and the kept patches: a run
    /// continued from a checkpoint starts without them.
    fn restart_point(&mut self) {
        self.lambda.fill(0.0);
        self.forces.clear();
        self.patches.forget();
    }

    fn stats(&self) -> SolverStats {
        SolverStats {
            fluid_solves: self.fluid_solves,
            fluid_iterations: self.fluid_iterations,
            ..SolverStats::default()
        }
    }
}
