//! How the coupled system of one step (eqs. 33–35) is solved: one strategy per module behind
//! [`CoupledSolver`], chosen by `solver.stokes_method`.
//!
//! - [`monolithic`] (the reference): MUMPS's LDLᵀ of the whole coupled matrix, lagged across
//!   steps as FGMRES's preconditioner while the particles move little.
//! - [`ring_schur`]: the fixed fluid operator factorised once per run, then CG on the
//!   multipliers and contact forces (the rigid-ring Schur complement), preconditioned by patch
//!   solves.
//!
//! Both hold hard contacts.
pub mod fluid_order;
pub mod monolithic;
pub mod options;
pub mod ring_schur;
pub mod select;

use super::discrete::context::StepContext;
use crate::particles::unilateral::ContactConstraint;
use crate::petsc::{Petsc, Result, SolveStats, Vector};
pub use fluid_order::FluidOrder;
pub use options::SolverOptions;

/// Work counts of a solver over the run (for run.json).
#[derive(Debug, Clone, Copy, Default)]
pub struct SolverStats {
    /// Numeric factorisations of the coupled matrix.
    pub factorisations: usize,
    /// Sparsity patterns built (each one analysed once).
    pub patterns: usize,
    /// Nested dissections of the fluid (one per run, however often the set-up is redone).
    pub fluid_orderings: usize,
    /// Flops of the last numeric factorisation, when known.
    pub factor_flops: Option<f64>,
    /// Coupled solves (a step, and each re-solve of its contact set).
    pub solves: usize,
    /// Outer Krylov iterations summed over the solves (FGMRES on the coupled system, or CG on
    /// the ring-Schur constraint space).
    pub iterations: usize,
    /// Solves with the fixed fluid operator (ring-schur: one per CG iteration, plus two).
    pub fluid_solves: usize,
    /// Krylov iterations summed over those fluid solves (0 when the fluid is factorised).
    pub fluid_iterations: usize,
}

impl SolverStats {
    /// The counts of two solvers that served one run in turn (the particle list changed).
    pub fn plus(self, later: SolverStats) -> SolverStats {
        SolverStats {
            factorisations: self.factorisations + later.factorisations,
            patterns: self.patterns + later.patterns,
            fluid_orderings: self.fluid_orderings + later.fluid_orderings,
            factor_flops: later.factor_flops.or(self.factor_flops),
            solves: self.solves + later.solves,
            iterations: self.iterations + later.iterations,
            fluid_solves: self.fluid_solves + later.fluid_solves,
            fluid_iterations: self.fluid_iterations + later.fluid_iterations,
        }
    }
}

/// A strategy for the coupled solve. Per step the time loop calls `assemble`, then `solve`;
/// with hard contacts it assembles and solves again while the active set changes.
pub trait CoupledSolver<'p> {
    /// Prepare this step's operator for `ctx.points` and the active hard `contacts`
    /// (collective). Fails for contacts the strategy cannot hold.
    fn assemble(
        &mut self,
        petsc: &'p Petsc<'_>,
        ctx: &StepContext,
        contacts: &[ContactConstraint],
    ) -> Result<()>;

    /// The slot of each active contact in this step's system (see `discrete::contact_rows`).
    fn contact_slots(&self) -> &[usize];

    /// Solve for `rhs` into `solution`, both in the coupled layout (fluid, then λ, W and
    /// contact forces). `resolve`: this step again, after its contact set changed. A failed
    /// factorisation or a diverged iteration is an error carrying the reason.
    fn solve(
        &mut self,
        petsc: &'p Petsc<'_>,
        ctx: &StepContext,
        rhs: &Vector<'p>,
        solution: &mut Vector<'p>,
        resolve: bool,
    ) -> Result<SolveStats>;

    /// Forget what carries over between steps, so that a run continued from a checkpoint
    /// repeats the uninterrupted one.
    fn restart_point(&mut self);

    fn stats(&self) -> SolverStats;
}

/// Which strategy, with what it needs to know at set-up.
pub struct SolverSetup {
    pub method: Method,
    pub options: SolverOptions,
    /// The run solves once (`t_end = 0`): set-up that pays off over many steps is skipped.
    pub single_solve: bool,
    pub eta: f64,
    /// The fluid's pivot order, shared by every coupled system of the run.
    pub fluid_order: FluidOrder,
}

/// The coupled-solve strategies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    Monolithic,
    RingSchur,
}
