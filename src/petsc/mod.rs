//! PETSc: the generated `sys` bindings (the one unsafe layer) and safe owners whose `Drop`
//! calls the matching `*Destroy`. Every error code becomes a [`PetscError`].
pub mod context;
pub mod error;
pub mod ksp;
pub mod log;
pub mod matrix;
pub mod mumps;
pub mod scatter;
pub mod shell;
pub mod sys;
pub mod vector;

pub use context::{prefix_options, Petsc};
pub use error::{PetscError, Result};
pub use ksp::{Ksp, KspDefaults, SolveStats};
pub use matrix::Matrix;
pub use scatter::Gather;
pub use vector::Vector;
