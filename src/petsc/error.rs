//! Every `PetscErrorCode` becomes a typed [`PetscError`].
use super::sys;
use std::ffi::CStr;

/// A failed PETSc call, or a solve that did not converge.
#[derive(Debug, thiserror::Error)]
pub enum PetscError {
    /// A PETSc routine returned a non-zero error code.
    #[error("PETSc error {code} in {call}: {message}")]
    Call {
        code: i32,
        call: &'static str,
        message: String,
    },
    /// A Krylov solve stopped without converging (`KSPConvergedReason` < 0).
    #[error("{prefix} solve diverged: {reason} (KSPConvergedReason {code}) after {iterations} iterations")]
    Diverged {
        prefix: String,
        reason: String,
        code: i32,
        iterations: i32,
    },
    /// The options database held an option PETSc rejected while configuring a solver.
    #[error("invalid PETSc options for the {prefix} solver (-{prefix}_*): {message} (error {code}); fix: check `solver.{prefix}` in the case file and the options after `--`")]
    Options {
        prefix: String,
        code: i32,
        message: String,
    },
    /// One of magsim's own solver options (`stokes::solver::options`) is out of range.
    #[error("invalid solver option {name}: {message}; fix: change it after `--` or in the case's [solver] table (`magsim-mpi check --explain` lists the options)")]
    InvalidOption { name: &'static str, message: String },
    /// MUMPS, called directly (`petsc::mumps`), reported an error (INFOG(1) < 0).
    #[error("MUMPS {phase} failed: INFOG(1) = {infog1}, INFOG(2) = {infog2} (see \"Error diagnostics\" in the MUMPS manual; -9: raise -stokes_mat_mumps_icntl_14, -10: the matrix is singular)")]
    Mumps {
        phase: &'static str,
        infog1: i32,
        infog2: i32,
    },
    /// A string handed to PETSc contained an interior NUL byte.
    #[error("invalid string for PETSc ({0}): contains a NUL byte")]
    Nul(&'static str),
}

/// Result of a PETSc operation.
pub type Result<T> = std::result::Result<T, PetscError>;

/// Turn a PETSc return code into a `Result`, naming the routine that failed.
pub fn check(code: sys::PetscErrorCode, call: &'static str) -> Result<()> {
    if code == 0 {
        return Ok(());
    }
    let mut text: *const std::os::raw::c_char = std::ptr::null();
    let mut specific: *mut std::os::raw::c_char = std::ptr::null_mut();
    // SAFETY: PetscErrorMessage writes pointers to PETSc-owned strings: the generic text of
    // the code and the specific message of the most recent error.
    let message = unsafe {
        if sys::PetscErrorMessage(code, &mut text, &mut specific) == 0 {
            let generic = if text.is_null() {
                "unknown error".to_string()
            } else {
                CStr::from_ptr(text).to_string_lossy().into_owned()
            };
            match specific.is_null() {
                false if *specific != 0 => format!(
                    "{generic}: {}",
                    CStr::from_ptr(specific).to_string_lossy().trim()
                ),
                _ => generic,
            }
        } else {
            "unknown error".to_string()
        }
    };
    Err(PetscError::Call {
        code,
        call,
        message,
    })
}

/// Call a PETSc routine and convert its error code: `call!(KSPSolve(ksp, b, x))`.
#[macro_export]
macro_rules! petsc_call {
    ($f:ident ( $($arg:expr),* $(,)? )) => {
        $crate::petsc::error::check(
            // SAFETY: arguments are live PETSc handles owned by the caller's wrappers.
            unsafe { $crate::petsc::sys::$f($($arg),*) },
            stringify!($f),
        )
    };
}
