//! The monolithic coupled solve, the reference strategy: the whole system of one step
//! (eqs. 33–35), the fixed fluid blocks plus the rigid-ring rows and columns of the
//! particles' current positions,
//!
//! ```text
//! [ A   Bᵀ  Cᵀ  0  ] [u]   [-∫T:D(v)]
//! [ B   0   0   0  ] [p] = [   0    ]
//! [ C   0   0  -G  ] [λ]   [   0    ]
//! [ 0   0  -Gᵀ  0  ] [W]   [  F_ext ]
//! ```
//!
//! with C the Q2 point evaluation at the collocation points and G the rigid motion
//! W = (U_i, ω_i) ↦ U_i + ω_i × (x_k - X_i). The W rows are the force and torque balance
//! -Σ_k λ_k = F_ext, -Σ_k r_k × λ_k = T_ext (eqs. 29–30 through the combined weak form: -λ_k
//! is the force point k of the ring exerts on the fluid), and hard contacts add their rows
//! (`discrete::contact_rows`).
//!
//! The matrix keeps its pattern while the ring points stay in their reserved cells
//! (`matrix`, `reservation`); it is factorised by MUMPS's LDLᵀ in a fixed fluid order
//! (`direct`, `ordering`), and an earlier step's factorisation preconditions FGMRES while the
//! particles have moved little (`lag`).
pub mod direct;
pub mod lag;
pub mod matrix;
pub mod ordering;
pub mod reservation;

use super::{CoupledSolver, SolverSetup, SolverStats};
use crate::mesh::Mesh;
use crate::particles::unilateral::ContactConstraint;
use crate::petsc::{Ksp, KspDefaults, Matrix, Petsc, PetscError, Result, SolveStats, Vector};
use crate::stokes::discrete::fluid::FluidBlocks;
use crate::stokes::solver::FluidOrder;
use crate::stokes::{StepContext, StokesDofs};
use direct::FixedOrderLdlt;
use lag::{ContactRow, LagPolicy, Outcome, RingState, MAX_LAGGED_ITERATIONS};
use matrix::StepMatrix;

/// Options prefix of the coupled solver.
pub const PREFIX: &str = "stokes_";

/// Default: FGMRES preconditioned by a MUMPS factorisation of an earlier step's system (a
/// lagged factorisation); `-stokes_ksp_type preonly` gives a fresh direct solve every step.
/// The system is symmetric by construction (Cᵀ beside C, -G beside -Gᵀ, the contact rows beside
/// their columns), so the factorisation is an LDLᵀ (`cholesky`, MUMPS SYM = 2), cheaper than
/// the LU; FGMRES keeps the preconditioned directions, so forming the solution costs no extra
/// triangular solve.
pub fn defaults() -> KspDefaults {
    KspDefaults {
        ksp_type: "fgmres",
        pc_type: "cholesky",
        rtol: 1e-12,
        atol: 1e-50,
        max_it: MAX_LAGGED_ITERATIONS,
        factor_solver: Some("mumps"),
    }
}

/// The monolithic solver's state between steps.
pub struct Monolithic<'p> {
    fluid: FluidBlocks<'p>,
    /// This step's matrix in its reserved pattern.
    step: StepMatrix<'p>,
    /// The matrix whose factorisation preconditions the lagged solves, when PETSc's MUMPS
    /// factorises (the fixed-order LDLᵀ keeps its factors itself and needs no copy), and the
    /// pattern it has.
    factored: Option<Matrix<'p>>,
    factored_pattern: usize,
    /// The collocation points and contact rows of the factorised matrix, and this step's
    /// contact rows (the lag compares them, `lag::RingState`).
    factored_from: RingState,
    contact_rows: Vec<ContactRow>,
    /// The preconditioner is a factorisation that can be lagged (set at configuration).
    lagged: bool,
    /// MUMPS's LDLᵀ in a fixed fluid order, unless PETSc's MUMPS keeps the factorisation
    /// (`-stokes_fixed_ordering false`, another PC type such as `lu`, or a single solve).
    direct: Option<FixedOrderLdlt<'p>>,
    /// MUMPS's ordering (ICNTL(7)) when PETSc drives it: AMF, or METIS on fitted meshes.
    petsc_ordering: &'static str,
    fixed_ordering: bool,
    /// The run's fluid order (kept across the set-ups of a changing particle list).
    fluid_order: FluidOrder,
    lag: LagPolicy,
    factorisations: usize,
    ksp: Ksp<'p>,
    configured: bool,
}

impl<'p> Monolithic<'p> {
    pub fn new(
        petsc: &'p Petsc<'_>,
        mesh: &Mesh,
        dofs: &StokesDofs,
        fluid: FluidBlocks<'p>,
        setup: &SolverSetup,
    ) -> Result<Self> {
        let options = &setup.options;
        // The fitted O-grid (the only mesh with a pressure split) factorises faster in METIS's
        // order, the regular mesh in AMF's.
        let fitted = dofs.inside.iter().any(|&c| c);
        Ok(Monolithic {
            step: StepMatrix::new(&fluid, mesh, dofs, options)?,
            fluid,
            factored: None,
            factored_pattern: 0,
            factored_from: RingState::default(),
            contact_rows: Vec::new(),
            lagged: false,
            direct: None,
            petsc_ordering: if fitted { "5" } else { "2" },
            fixed_ordering: options.fixed_ordering.unwrap_or(!setup.single_solve),
            fluid_order: setup.fluid_order.clone(),
            lag: LagPolicy::with_max_drift(options.lag_max_drift),
            factorisations: 0,
            ksp: Ksp::new(petsc, PREFIX, &defaults())?,
            configured: false,
        })
    }

    /// At the first assembly: the KSP from the options, and the factorisation it asks for.
    fn configure(&mut self, petsc: &'p Petsc<'_>, dofs: &StokesDofs) -> Result<()> {
        self.ksp.set_right_preconditioning()?;
        self.ksp.configure()?;
        self.direct = match self.fixed_ordering {
            true => fixed_order_factorisation(&self.ksp, petsc, dofs, &self.fluid_order)?,
            false => None,
        };
        if self.direct.is_none() {
            let name = format!("-{PREFIX}mat_mumps_icntl_7");
            petsc.default_option(&name, self.petsc_ordering)?;
        }
        let petsc_factor = matches!(self.ksp.pc_type()?.as_str(), "lu" | "cholesky");
        let direct = self.direct.is_some() || petsc_factor;
        self.lagged = direct && self.ksp.ksp_type()? != "preonly";
        self.configured = true;
        Ok(())
    }

    /// One solve of the coupled KSP, preconditioned by `direct` when it is the factorisation.
    fn ksp_solve(&mut self, rhs: &Vector<'p>, solution: &mut Vector<'p>) -> Result<SolveStats> {
        match self.direct.as_mut() {
            Some(d) => self.ksp.solve_preconditioned(d, rhs, solution),
            None => self.ksp.solve(rhs, solution),
        }
    }

    /// A fresh factorisation and solve every step (`-stokes_ksp_type preonly`); a failed
    /// solve is factorised again from a new analysis of a new matrix object.
    fn solve_fresh(&mut self, rhs: &Vector<'p>, solution: &mut Vector<'p>) -> Result<SolveStats> {
        self.factorisations += 1;
        if let Some(d) = self.direct.as_mut() {
            d.factorise(self.step.matrix(), self.step.patterns, false)?;
            return self.ksp_solve(rhs, solution);
        }
        let direct = matches!(self.ksp.pc_type()?.as_str(), "lu" | "cholesky");
        match self.ksp.solve(rhs, solution) {
            Err(PetscError::Diverged { .. }) if direct => {
                let fresh = self.step.matrix().duplicate()?;
                self.ksp.replace_operator(&fresh)?;
                self.step.replace(fresh);
                self.factorisations += 1;
                self.ksp.solve(rhs, solution)
            }
            other => other,
        }
    }
}

impl<'p> Monolithic<'p> {
    /// FGMRES preconditioned by an earlier matrix's factorisation, warm-started from the last
    /// solution, when [`LagPolicy`] says it may win; else, or if it fails to converge within
    /// [`MAX_LAGGED_ITERATIONS`], a factorisation of this step's matrix.
    fn solve_lagged(
        &mut self,
        ctx: &StepContext,
        rhs: &Vector<'p>,
        solution: &mut Vector<'p>,
        resolve: bool,
    ) -> Result<SolveStats> {
        self.ksp.set_initial_guess_nonzero(true)?;
        let now = RingState::new(ctx.point_positions(), self.contact_rows.iter().copied());
        let difference = self.factored_from.difference(&now, ctx.mesh.h);
        let try_lag = self.lag.begin_solve(resolve, difference);
        let current = self.step.matrix();
        let earlier = match &self.factored {
            Some(old) => Some(old),
            None if self.factor_flops().is_some() => Some(current),
            None => None,
        };
        let (stats, outcome) = match earlier {
            Some(old) if try_lag => {
                self.ksp.set_operators(current, old)?;
                self.ksp.set_reuse_preconditioner(true)?;
                match self.ksp_solve(rhs, solution) {
                    Err(PetscError::Diverged { .. }) => {
                        (self.solve_refactorised(rhs, solution)?, Outcome::LagFailed)
                    }
                    other => (other?, Outcome::Lagged),
                }
            }
            _ => (self.solve_refactorised(rhs, solution)?, Outcome::Fresh),
        };
        if outcome != Outcome::Lagged {
            self.factored_from = now;
        }
        self.lag.record(resolve, outcome, stats.iterations);
        tracing::debug!(
            resolve,
            ?outcome,
            iterations = stats.iterations,
            drift = difference.drift,
            contact_changes = difference.contact_changes,
            "coupled solve"
        );
        Ok(stats)
    }

    /// Factorise this step's matrix and solve. A numeric factorisation reuses the analysis of
    /// the pattern's first; if its solve fails (MUMPS's pivots can outgrow the workspace the
    /// analysis planned for other values), the step is factorised again from a new analysis.
    fn solve_refactorised(
        &mut self,
        rhs: &Vector<'p>,
        solution: &mut Vector<'p>,
    ) -> Result<SolveStats> {
        let reused = self.refactorise(false)?;
        match self.ksp_solve(rhs, solution) {
            Err(PetscError::Diverged { .. }) if reused => {
                self.refactorise(true)?;
                self.ksp_solve(rhs, solution)
            }
            other => other,
        }
    }

    /// Make this step's values the factorised ones: copied into the factorised matrix while
    /// the pattern is the same (a numeric factorisation only; returns true), else into a new
    /// matrix (a new analysis), as also when `new_analysis`. The fixed-order LDLᵀ reads them
    /// from this step's matrix itself.
    fn refactorise(&mut self, new_analysis: bool) -> Result<bool> {
        let m = self.step.matrix();
        let patterns = self.step.patterns;
        let reuse = !new_analysis && self.factored_pattern == patterns;
        self.factorisations += 1;
        self.ksp.set_reuse_preconditioner(false)?;
        if let Some(d) = self.direct.as_mut() {
            self.ksp.set_operators(m, m)?;
            d.factorise(m, patterns, new_analysis)?;
            self.factored_pattern = patterns;
            return Ok(reuse);
        }
        match &self.factored {
            Some(f) if reuse => f.copy_values_from(m)?,
            _ => {
                self.factored = None;
                self.factored = Some(m.duplicate()?);
                self.factored_pattern = patterns;
            }
        }
        let f = self.factored.as_ref().expect("set above");
        self.ksp.set_operators(f, f)?;
        Ok(reuse)
    }

    /// Flops of the last numeric factorisation, when `direct` made it.
    fn factor_flops(&self) -> Option<f64> {
        self.direct.as_ref().map(|d| d.flops).filter(|&f| f > 0.0)
    }
}

impl<'p> CoupledSolver<'p> for Monolithic<'p> {
    fn assemble(
        &mut self,
        petsc: &'p Petsc<'_>,
        ctx: &StepContext,
        contacts: &[ContactConstraint],
    ) -> Result<()> {
        self.step.update(petsc, &self.fluid, ctx, contacts)?;
        let slots = self.step.contact_slots().iter();
        self.contact_rows = slots.zip(contacts).map(|(&s, c)| (s, c.i, c.j)).collect();
        if !self.configured {
            self.configure(petsc, ctx.dofs)?;
        }
        // The lagged path sets its operators when it solves: handing the PC another matrix
        // object here would make it forget the analysis of the factorised one.
        if !self.lagged {
            self.ksp.replace_operator(self.step.matrix())?;
        }
        Ok(())
    }

    fn contact_slots(&self) -> &[usize] {
        self.step.contact_slots()
    }

    fn solve(
        &mut self,
        _petsc: &'p Petsc<'_>,
        ctx: &StepContext,
        rhs: &Vector<'p>,
        solution: &mut Vector<'p>,
        resolve: bool,
    ) -> Result<SolveStats> {
        match self.lagged {
            true => self.solve_lagged(ctx, rhs, solution, resolve),
            false => self.solve_fresh(rhs, solution),
        }
    }

    /// Forget the lag history and the reservation: the next step builds a new pattern and
    /// refactorises, as a run restarted from a checkpoint does.
    fn restart_point(&mut self) {
        self.lag.reset();
        self.step.forget_reservation();
    }

    fn stats(&self) -> SolverStats {
        SolverStats {
            factorisations: self.factorisations,
            patterns: self.step.patterns,
            fluid_orderings: self.direct.as_ref().map_or(0, |d| d.fluid_orderings),
            factor_flops: self.factor_flops(),
            ..SolverStats::default()
        }
    }
}

/// The LDLᵀ default (PC "cholesky") as the fixed-order driver (`direct`, the KSP's PC then a
/// shell); None for another PC type, which PETSc's MUMPS keeps.
fn fixed_order_factorisation<'p>(
    ksp: &Ksp<'p>,
    petsc: &'p Petsc<'_>,
    dofs: &StokesDofs,
    fluid_order: &FluidOrder,
) -> Result<Option<FixedOrderLdlt<'p>>> {
    if ksp.pc_type()? != "cholesky" {
        return Ok(None);
    }
    let (lo, hi) = dofs.my_range();
    let n = dofs.fluid_len() + dofs.particle_len();
    let rows = (n, dofs.fluid_len(), hi - lo);
    let direct = FixedOrderLdlt::new(petsc, PREFIX, rows, fluid_order.clone())?;
    ksp.use_shell_pc()?;
    Ok(Some(direct))
}
