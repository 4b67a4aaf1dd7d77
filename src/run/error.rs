//! Run errors and the exit codes they map to: 0 success, 2 bad input (case file, command line,
//! PETSc options), 3 numerical failure (divergence, NaN), 4 stopped early on a signal or the
//! wall-clock limit with a checkpoint to restart from, 1 anything else.
use crate::case::CaseError;
use crate::output::OutputError;
use crate::petsc::PetscError;

/// Why a run stopped.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Case(#[from] CaseError),
    /// Bad command line or PETSc options.
    #[error("{0}")]
    Input(String),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error("{source} at step {step} (t = {time}); the steps written before it stay in the output directory")]
    Numerical {
        step: usize,
        time: f64,
        source: PetscError,
    },
    #[error(transparent)]
    Petsc(#[from] PetscError),
    /// A particle left the mesh (a numerical failure: the motion blew up or hit the wall).
    #[error("{message} at step {step} (t = {time}); the steps written before it stay in the output directory")]
    ParticleLeft {
        step: usize,
        time: f64,
        message: String,
    },
    /// Stopped at a step boundary on request (see `run::stop`), a checkpoint written.
    #[error("stopped after step {step} (t = {time}): {reason}; a checkpoint of step {step} is written: continue with `--restart`")]
    Stopped {
        step: usize,
        time: f64,
        reason: super::stop::StopReason,
    },
    /// The stop signal handlers could not be installed (see `run::stop`).
    #[error("cannot install the stop signal handlers: {0}")]
    Signals(std::io::Error),
    #[error(transparent)]
    Partition(#[from] crate::mesh::partition::PartitionError),
    /// The magnetic Picard iteration of saturating particles did not converge.
    #[error("{source} at step {step} (t = {time}); the steps written before it stay in the output directory")]
    Magnetic {
        step: usize,
        time: f64,
        source: crate::magnetics::picard::MagneticError,
    },
    /// The explicit time integration blew up (see `particles::stability`).
    #[error("unstable time integration at step {step} (t = {time}): {message}; the steps written before it stay in the output directory")]
    Unstable {
        step: usize,
        time: f64,
        message: String,
    },
}

impl RunError {
    /// Process exit code for this error.
    pub fn exit_code(&self) -> i32 {
        match self {
            RunError::Case(_) | RunError::Input(_) => 2,
            RunError::Output(OutputError::NotEmpty(_) | OutputError::Corrupt { .. }) => 2,
            RunError::Petsc(PetscError::Options { .. } | PetscError::InvalidOption { .. }) => 2,
            RunError::Numerical { .. }
            | RunError::ParticleLeft { .. }
            | RunError::Unstable { .. }
            | RunError::Magnetic { .. } => 3,
            RunError::Stopped { .. } => 4,
            _ => 1,
        }
    }

    /// True if every rank reaches this error together (so a normal shutdown is safe).
    pub fn is_collective(&self) -> bool {
        matches!(
            self,
            RunError::Case(_)
                | RunError::Input(_)
                | RunError::Numerical { .. }
                | RunError::ParticleLeft { .. }
                | RunError::Unstable { .. }
                | RunError::Magnetic { .. }
                | RunError::Stopped { .. }
                | RunError::Partition(_)
                | RunError::Petsc(PetscError::Options { .. } | PetscError::InvalidOption { .. })
                | RunError::Output(OutputError::NotEmpty(_) | OutputError::Corrupt { .. })
        )
    }

    /// True if the output directory stays: the steps before a numerical failure, or a
    /// stopped run to restart.
    pub fn keeps_output(&self) -> bool {
        matches!(self.exit_code(), 3 | 4)
    }

    /// Wrap a magnetic failure at `step`: a solver error as [`RunError::at_step`], a Picard
    /// iteration that did not converge as a numerical failure (exit 3).
    pub fn magnetic(
        e: crate::magnetics::picard::MagneticError,
        step: usize,
        time: f64,
    ) -> RunError {
        use crate::magnetics::picard::MagneticError;
        match e {
            MagneticError::Petsc(p) => RunError::at_step(p, step, time),
            e @ MagneticError::NotConverged { .. } => RunError::Magnetic {
                step,
                time,
                source: e,
            },
        }
    }

    /// Wrap a solver failure at `step`: divergence (or a failed MUMPS phase) becomes a numerical failure (exit 3).
    pub fn at_step(e: PetscError, step: usize, time: f64) -> RunError {
        match e {
            // MUMPS's errors are global (INFOG), so every rank stops here together.
            PetscError::Diverged { .. } | PetscError::Mumps { .. } => RunError::Numerical {
                step,
                time,
                source: e,
            },
            other => RunError::Petsc(other),
        }
    }
}
