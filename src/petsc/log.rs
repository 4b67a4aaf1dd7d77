//! PETSc log stages, so `-log_view` shows where a time step spends its time.
use super::error::Result;
use super::sys;
use crate::petsc_call;
use std::ffi::CString;

/// A registered log stage.
#[derive(Debug, Clone, Copy)]
pub struct Stage(sys::PetscLogStage);

impl Stage {
    /// Register a stage named `name` (call once per run, on every rank).
    pub fn register(name: &str) -> Result<Stage> {
        let c = CString::new(name).map_err(|_| super::PetscError::Nul("stage name"))?;
        let mut s = 0;
        petsc_call!(PetscLogStageRegister(c.as_ptr(), &mut s))?;
        Ok(Stage(s))
    }

    /// Enter the stage until the guard drops.
    pub fn enter(self) -> Result<StageGuard> {
        petsc_call!(PetscLogStagePush(self.0))?;
        Ok(StageGuard)
    }
}

/// Pops the current log stage on drop.
pub struct StageGuard;

impl Drop for StageGuard {
    fn drop(&mut self) {
        // SAFETY: paired with the push in `Stage::enter`.
        unsafe {
            sys::PetscLogStagePop();
        }
    }
}
