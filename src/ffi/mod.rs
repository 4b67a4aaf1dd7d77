//! The unsafe calls outside PETSc, each behind a safe function: METIS's nested dissection,
//! MPI's abort, and a signal handler that only stores to atomics. (PETSc and MUMPS have
//! their own layer, [`crate::petsc`].)
pub mod metis;
pub mod mpi_abort;
pub mod signal;
