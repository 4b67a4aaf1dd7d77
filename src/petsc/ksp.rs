//! Owner of a PETSc `KSP`: defaults in code, then `KSPSetFromOptions` under a per-problem prefix.
use super::context::Petsc;
use super::error::{PetscError, Result};
use super::matrix::Matrix;
use super::sys;
use super::vector::Vector;
use crate::petsc_call;
use mpi::raw::AsRaw;
use std::ffi::{CStr, CString};
use std::marker::PhantomData;

/// Outcome of one Krylov solve.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct SolveStats {
    /// Krylov iterations taken.
    pub iterations: i32,
    /// `KSPConvergedReason` (positive: converged).
    pub reason: i32,
}

/// Defaults a problem sets before the options database is consulted.
#[derive(Debug, Clone)]
pub struct KspDefaults {
    pub ksp_type: &'static str,
    pub pc_type: &'static str,
    pub rtol: f64,
    pub atol: f64,
    pub max_it: i32,
    /// Factorisation package for direct solves (e.g. "mumps"), if any.
    pub factor_solver: Option<&'static str>,
}

/// A linear solver; `KSPDestroy` on drop.
pub struct Ksp<'p> {
    raw: sys::KSP,
    comm: sys::MPI_Comm,
    prefix: String,
    _petsc: PhantomData<&'p ()>,
}

fn cstring(s: &str, what: &'static str) -> Result<CString> {
    CString::new(s).map_err(|_| PetscError::Nul(what))
}

/// Set the Krylov method and preconditioner types of a solver (ours, or a PCMG level's).
fn set_types(ksp: sys::KSP, ksp_type: &str, pc_type: &str) -> Result<()> {
    let k = cstring(ksp_type, "ksp type")?;
    petsc_call!(KSPSetType(ksp, k.as_ptr()))?;
    let mut pc = std::ptr::null_mut();
    petsc_call!(KSPGetPC(ksp, &mut pc))?;
    let p = cstring(pc_type, "pc type")?;
    petsc_call!(PCSetType(pc, p.as_ptr()))
}

impl<'p> Ksp<'p> {
    /// Create a solver with options prefix `prefix` (e.g. "magnetic_"), apply `defaults`, then
    /// let the options database (case file, then command line) override anything.
    pub fn new(petsc: &'p Petsc<'_>, prefix: &str, defaults: &KspDefaults) -> Result<Self> {
        Self::on(petsc.world().as_raw(), prefix, defaults)
    }

    /// As [`Ksp::new`], for a solver of this rank alone (sequential matrices and vectors).
    pub fn new_local(_petsc: &'p Petsc<'_>, prefix: &str, defaults: &KspDefaults) -> Result<Self> {
        // SAFETY: RSMPI_COMM_SELF is a valid communicator after MPI initialisation.
        Self::on(unsafe { sys::RSMPI_COMM_SELF }, prefix, defaults)
    }

    fn on(comm: sys::MPI_Comm, prefix: &str, defaults: &KspDefaults) -> Result<Self> {
        let mut raw = std::ptr::null_mut();
        petsc_call!(KSPCreate(comm, &mut raw))?;
        let ksp = Ksp {
            raw,
            comm,
            prefix: prefix.to_string(),
            _petsc: PhantomData,
        };
        let p = cstring(prefix, "options prefix")?;
        petsc_call!(KSPSetOptionsPrefix(ksp.raw, p.as_ptr()))?;
        set_types(ksp.raw, defaults.ksp_type, defaults.pc_type)?;
        petsc_call!(KSPSetTolerances(
            ksp.raw,
            defaults.rtol,
            defaults.atol,
            -2.0, // PETSC_DEFAULT divergence tolerance
            defaults.max_it
        ))?;
        if let Some(package) = defaults.factor_solver {
            let p = cstring(package, "factor package")?;
            petsc_call!(PCFactorSetMatSolverType(ksp.pc()?, p.as_ptr()))?;
        }
        Ok(ksp)
    }

    pub(crate) fn raw(&self) -> sys::KSP {
        self.raw
    }

    pub(crate) fn comm(&self) -> sys::MPI_Comm {
        self.comm
    }

    pub(crate) fn pc_raw(&self) -> Result<sys::PC> {
        self.pc()
    }

    /// The relative and absolute residual tolerances in effect (after the options).
    pub fn tolerances(&self) -> Result<(f64, f64)> {
        let (mut rtol, mut atol, mut dtol, mut max_it) = (0.0, 0.0, 0.0, 0);
        petsc_call!(KSPGetTolerances(
            self.raw,
            &mut rtol,
            &mut atol,
            &mut dtol,
            &mut max_it
        ))?;
        Ok((rtol, atol))
    }

    /// Converge on the unpreconditioned residual norm (before the options are read).
    pub fn set_unpreconditioned_norm(&self) -> Result<()> {
        petsc_call!(KSPSetNormType(
            self.raw,
            sys::KSPNormType_KSP_NORM_UNPRECONDITIONED
        ))
    }

    /// Change only the absolute residual tolerance.
    pub fn set_atol(&self, atol: f64) -> Result<()> {
        // PETSC_DEFAULT (-2) keeps the other tolerances as they are.
        petsc_call!(KSPSetTolerances(self.raw, -2.0, atol, -2.0, -2))
    }

    fn pc(&self) -> Result<sys::PC> {
        let mut pc = std::ptr::null_mut();
        petsc_call!(KSPGetPC(self.raw, &mut pc))?;
        Ok(pc)
    }

    /// Set the operator (also used to build the preconditioner), then read the options
    /// database so that `-<prefix>ksp_*` / `-<prefix>pc_*` override the defaults.
    pub fn set_operator(&self, a: &Matrix<'p>) -> Result<()> {
        self.replace_operator(a)?;
        self.configure()
    }

    /// Set a new operator without re-reading the options (later time steps).
    pub fn replace_operator(&self, a: &Matrix<'p>) -> Result<()> {
        petsc_call!(KSPSetOperators(self.raw, a.raw, a.raw))
    }

    /// Read the options database (`KSPSetFromOptions`). An unknown -<prefix>ksp_type or
    /// pc_type is rejected here and reported as bad input.
    pub fn configure(&self) -> Result<()> {
        petsc_call!(KSPSetFromOptions(self.raw)).map_err(|e| self.options_error(e))
    }

    /// Set the operator `a` and a different matrix `p` to build the preconditioner from.
    pub fn set_operators(&self, a: &Matrix<'p>, p: &Matrix<'p>) -> Result<()> {
        petsc_call!(KSPSetOperators(self.raw, a.raw, p.raw))
    }

    /// Keep the current preconditioner (e.g. a factorisation) even if its matrix changes.
    pub fn set_reuse_preconditioner(&self, yes: bool) -> Result<()> {
        let flag = match yes {
            true => sys::PetscBool_PETSC_TRUE,
            false => sys::PetscBool_PETSC_FALSE,
        };
        petsc_call!(KSPSetReusePreconditioner(self.raw, flag))
    }

    /// Precondition from the right, so the residual tested is the true one (before the
    /// options are read).
    pub fn set_right_preconditioning(&self) -> Result<()> {
        petsc_call!(KSPSetPCSide(self.raw, sys::PCSide_PC_RIGHT))
    }

    /// The Krylov method's type name (e.g. "gmres", "preonly").
    pub fn ksp_type(&self) -> Result<String> {
        let mut t: *const std::os::raw::c_char = std::ptr::null();
        petsc_call!(KSPGetType(self.raw, &mut t))?;
        if t.is_null() {
            return Ok(String::new());
        }
        // SAFETY: PETSc returns a NUL-terminated type name it owns.
        Ok(unsafe { CStr::from_ptr(t) }.to_string_lossy().into_owned())
    }

    /// The preconditioner's type name (e.g. "lu", "fieldsplit").
    pub fn pc_type(&self) -> Result<String> {
        let mut t: *const std::os::raw::c_char = std::ptr::null();
        petsc_call!(PCGetType(self.pc()?, &mut t))?;
        if t.is_null() {
            return Ok(String::new());
        }
        // SAFETY: PETSc returns a NUL-terminated type name it owns.
        Ok(unsafe { CStr::from_ptr(t) }.to_string_lossy().into_owned())
    }

    /// Replace the preconditioner by a PCSHELL (applied through `solve_preconditioned`).
    pub fn use_shell_pc(&self) -> Result<()> {
        let p = cstring("shell", "pc type")?;
        petsc_call!(PCSetType(self.pc()?, p.as_ptr()))
    }

    /// Precondition a fieldsplit's Schur complement with the assembled matrix `sp`
    /// (PC_FIELDSPLIT_SCHUR_PRE_USER); the PC keeps its own reference.
    pub fn set_schur_preconditioner(&self, sp: &Matrix<'p>) -> Result<()> {
        petsc_call!(PCFieldSplitSetSchurPre(
            self.pc()?,
            sys::PCFieldSplitSchurPreType_PC_FIELDSPLIT_SCHUR_PRE_USER,
            sp.raw
        ))
    }

    /// Define the fields of a PCFIELDSPLIT by index sets of global rows (no effect unless the
    /// preconditioner is a fieldsplit), each with a block size: e.g. 2 for interleaved
    /// velocity components, which BoomerAMG then coarsens as a system of two unknowns.
    pub fn set_blocked_fields(&self, fields: &[(&str, &[i32], i32)]) -> Result<()> {
        let pc = self.pc()?;
        for (name, rows, bs) in fields {
            let n = cstring(name, "field name")?;
            let mut is = std::ptr::null_mut();
            let world = self.comm;
            let copy = sys::PetscCopyMode::PETSC_COPY_VALUES;
            let len = rows.len() as sys::PetscInt;
            petsc_call!(ISCreateGeneral(world, len, rows.as_ptr(), copy, &mut is))?;
            let r = petsc_call!(ISSetBlockSize(is, *bs))
                .and_then(|_| petsc_call!(PCFieldSplitSetIS(pc, n.as_ptr(), is)));
            petsc_call!(ISDestroy(&mut is))?;
            r?;
        }
        Ok(())
    }

    /// Make the preconditioner a two-level multigrid (PCMG) with the interpolation `p` from
    /// the coarse space, the caller's coarse operator `coarse` (its Pᵀ A P, assembled beside A:
    /// PETSc's sparse triple product cost more than the whole solve's AMG set-up on 2 ranks;
    /// the coarse solver is set up again whenever `coarse` changes), `coarse_pc` as the coarse
    /// solver (one application, `-<prefix>mg_coarse_*`), and on the
    /// fine level Chebyshev-accelerated Jacobi sweeps (`-<prefix>mg_levels_*`). Chebyshev
    /// adapts to the largest eigenvalue of D⁻¹A, which grows with the coefficient contrast: a
    /// fixed Jacobi damping of 0.7 was 30 % faster at μ_r = 2 but made the V-cycle indefinite
    /// at μ_r = 1000. Call before the options are read, so they still override.
    pub fn set_two_level(
        &self,
        p: &Matrix<'p>,
        coarse: &Matrix<'p>,
        coarse_pc: &str,
    ) -> Result<()> {
        let pc = self.pc()?;
        let mg = cstring("mg", "pc type")?;
        petsc_call!(PCSetType(pc, mg.as_ptr()))?;
        petsc_call!(PCMGSetLevels(pc, 2, std::ptr::null_mut()))?;
        petsc_call!(PCMGSetInterpolation(pc, 1, p.raw))?;
        petsc_call!(PCMGSetGalerkin(
            pc,
            sys::PCMGGalerkinType_PC_MG_GALERKIN_NONE
        ))?;
        let mut smoother = std::ptr::null_mut();
        petsc_call!(PCMGGetSmoother(pc, 1, &mut smoother))?;
        set_types(smoother, "chebyshev", "jacobi")?;
        let mut coarse_ksp = std::ptr::null_mut();
        petsc_call!(PCMGGetCoarseSolve(pc, &mut coarse_ksp))?;
        petsc_call!(KSPSetOperators(coarse_ksp, coarse.raw, coarse.raw))?;
        set_types(coarse_ksp, "preonly", coarse_pc)
    }

    fn options_error(&self, e: PetscError) -> PetscError {
        match e {
            PetscError::Call { code, message, .. } => PetscError::Options {
                prefix: self.prefix.trim_end_matches('_').to_string(),
                code,
                message,
            },
            other => other,
        }
    }

    /// Use the incoming `x` as the initial guess (warm start).
    pub fn set_initial_guess_nonzero(&self, yes: bool) -> Result<()> {
        let flag = if yes {
            sys::PetscBool_PETSC_TRUE
        } else {
            sys::PetscBool_PETSC_FALSE
        };
        petsc_call!(KSPSetInitialGuessNonzero(self.raw, flag))
    }

    /// Solve A x = b. A non-converged solve is an error carrying PETSc's reason.
    pub fn solve(&self, b: &Vector<'p>, x: &mut Vector<'p>) -> Result<SolveStats> {
        petsc_call!(KSPSolve(self.raw, b.raw, x.raw))?;
        let mut reason = sys::KSPConvergedReason(0);
        petsc_call!(KSPGetConvergedReason(self.raw, &mut reason))?;
        let mut its = 0;
        petsc_call!(KSPGetIterationNumber(self.raw, &mut its))?;
        if reason.0 < 0 {
            return Err(PetscError::Diverged {
                prefix: self.prefix.trim_end_matches('_').to_string(),
                reason: self.reason_string()?,
                code: reason.0,
                iterations: its,
            });
        }
        Ok(SolveStats {
            iterations: its,
            reason: reason.0,
        })
    }

    fn reason_string(&self) -> Result<String> {
        let mut s: *const std::os::raw::c_char = std::ptr::null();
        petsc_call!(KSPGetConvergedReasonString(self.raw, &mut s))?;
        // SAFETY: PETSc returns a pointer to a static string.
        Ok(unsafe { CStr::from_ptr(s) }.to_string_lossy().into_owned())
    }
}

impl Drop for Ksp<'_> {
    fn drop(&mut self) {
        // SAFETY: `raw` is owned; PETSc outlives it by construction.
        unsafe {
            sys::KSPDestroy(&mut self.raw);
        }
    }
}
