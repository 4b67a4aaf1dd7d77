//! Matrix-free operators and preconditioners: a Rust [`LinearMap`] behind a PETSc MATSHELL
//! (operator) and PCSHELL (preconditioner), so that KSP's Krylov methods, monitors and
//! options work on operators that are never assembled (e.g. a Schur complement).
use super::error::{PetscError, Result};
use super::ksp::{Ksp, SolveStats};
use super::sys;
use super::vector::Vector;
use crate::petsc_call;
use std::ffi::c_void;

/// y = M x on this rank's entries of distributed vectors. Called collectively on every rank.
pub trait LinearMap {
    fn apply(&mut self, x: &[f64], y: &mut [f64]) -> Result<()>;
}

/// What a shell callback sees: the map and the first error it raised.
struct Slot<'a> {
    map: &'a mut dyn LinearMap,
    error: Option<PetscError>,
}

/// PETSC_ERR_USER: what a callback returns after storing its Rust error in the slot.
const ERR_USER: sys::PetscErrorCode = 83;

/// Run the slot's map on the local arrays of `x` and `y`.
///
/// # Safety
/// `ctx` must point to a live `Slot` and `x`, `y` be valid vectors of equal local size.
unsafe fn apply_slot(ctx: *mut c_void, x: sys::Vec, y: sys::Vec) -> sys::PetscErrorCode {
    let slot = &mut *(ctx as *mut Slot);
    let mut n: sys::PetscInt = 0;
    let mut xp: *const f64 = std::ptr::null();
    let mut yp: *mut f64 = std::ptr::null_mut();
    let code = sys::VecGetLocalSize(x, &mut n);
    if code != 0 {
        return code;
    }
    if sys::VecGetArrayRead(x, &mut xp) != 0 || sys::VecGetArray(y, &mut yp) != 0 {
        return ERR_USER;
    }
    let n = n as usize;
    let xs: &[f64] = if n == 0 {
        &[]
    } else {
        std::slice::from_raw_parts(xp, n)
    };
    let ys: &mut [f64] = if n == 0 {
        &mut []
    } else {
        std::slice::from_raw_parts_mut(yp, n)
    };
    let result = slot.map.apply(xs, ys);
    sys::VecRestoreArrayRead(x, &mut xp);
    sys::VecRestoreArray(y, &mut yp);
    match result {
        Ok(()) => 0,
        Err(e) => {
            slot.error.get_or_insert(e);
            ERR_USER
        }
    }
}

unsafe extern "C" fn shell_mult(a: sys::Mat, x: sys::Vec, y: sys::Vec) -> sys::PetscErrorCode {
    let mut ctx: *mut c_void = std::ptr::null_mut();
    let code = sys::MatShellGetContext(a, &mut ctx as *mut *mut c_void as *mut c_void);
    if code != 0 {
        return code;
    }
    apply_slot(ctx, x, y)
}

unsafe extern "C" fn shell_apply(pc: sys::PC, x: sys::Vec, y: sys::Vec) -> sys::PetscErrorCode {
    let mut ctx: *mut c_void = std::ptr::null_mut();
    let code = sys::PCShellGetContext(pc, &mut ctx as *mut *mut c_void as *mut c_void);
    if code != 0 {
        return code;
    }
    apply_slot(ctx, x, y)
}

impl<'p> Ksp<'p> {
    /// Solve `op` x = b without assembling `op`; `pc` is the preconditioner when the KSP's PC
    /// type is "shell" (the options database may choose another, e.g. "none"). `local` is
    /// this rank's share of x. A failure inside `op` or `pc` is returned as that error.
    pub fn solve_matrix_free(
        &self,
        local: usize,
        op: &mut dyn LinearMap,
        pc: &mut dyn LinearMap,
        b: &Vector<'p>,
        x: &mut Vector<'p>,
    ) -> Result<SolveStats> {
        let mut op_slot = Slot {
            map: op,
            error: None,
        };
        let mut shell: sys::Mat = std::ptr::null_mut();
        let n = local as sys::PetscInt;
        let ctx = &mut op_slot as *mut Slot as *mut c_void;
        petsc_call!(MatCreateShell(self.comm(), n, n, -1, -1, ctx, &mut shell))?;
        // SAFETY: PETSc stores the pointer and casts it back to this exact signature.
        let mult: unsafe extern "C" fn() = unsafe {
            std::mem::transmute::<
                unsafe extern "C" fn(sys::Mat, sys::Vec, sys::Vec) -> sys::PetscErrorCode,
                unsafe extern "C" fn(),
            >(shell_mult)
        };
        let result = (|| {
            petsc_call!(MatShellSetOperation(
                shell,
                sys::MatOperation_MATOP_MULT,
                Some(mult)
            ))?;
            petsc_call!(KSPSetOperators(self.raw(), shell, shell))?;
            match self.pc_type()? == "shell" {
                true => self.solve_preconditioned(pc, b, x),
                false => self.solve(b, x),
            }
        })();
        // The KSP keeps a reference to the shell; it is replaced on the next solve.
        petsc_call!(MatDestroy(&mut shell))?;
        match op_slot.error.take() {
            Some(e) => Err(e),
            None => result,
        }
    }

    /// Solve with the KSP's own operators and `pc` as its preconditioner (its PC type must be
    /// "shell"). A failure inside `pc` is returned as that error.
    pub fn solve_preconditioned(
        &self,
        pc: &mut dyn LinearMap,
        b: &Vector<'p>,
        x: &mut Vector<'p>,
    ) -> Result<SolveStats> {
        let mut slot = Slot {
            map: pc,
            error: None,
        };
        let pc = self.pc_raw()?;
        let pctx = &mut slot as *mut Slot as *mut c_void;
        let result = petsc_call!(PCShellSetContext(pc, pctx))
            .and_then(|_| petsc_call!(PCShellSetApply(pc, Some(shell_apply))))
            .and_then(|_| self.solve(b, x));
        // The slot dies here: leave no pointer to it in the PC.
        petsc_call!(PCShellSetContext(pc, std::ptr::null_mut()))?;
        match slot.error.take() {
            Some(e) => Err(e),
            None => result,
        }
    }
}
