//! magsim: a distributed-memory finite-element solver for flows with suspended paramagnetic
//! particles, after Kang, Hulsen, den Toonder, Anderson & Meijer, J. Comput. Phys. 227 (2008).
//!
//! The tree reads like a run of the method:
//! scene ([`case`]) → mesh and partition ([`mesh`]) → element kernels ([`fem`]) → per step,
//! magnetostatics ([`magnetics`]) → Maxwell-stress forces and particle state ([`particles`]) →
//! coupled Stokes solve ([`stokes`]: its discretisation and its solvers) → motion, orchestrated
//! by [`run`] → output ([`output`], [`plot`]). The unsafe calls live in [`petsc`] (PETSc and
//! MUMPS) and [`ffi`] (METIS, MPI_Abort, signals); [`phases`] times the steps.

// Element kernels index fixed-size arrays by node number; that reads like the mathematics.
#![allow(clippy::needless_range_loop)]
// `petsc_call!` (used only inside `petsc`) wraps the raw FFI call.
#![allow(clippy::macro_metavars_in_unsafe)]

pub mod case;
pub mod fem;
pub mod ffi;
pub mod magnetics;
pub mod mesh;
pub mod output;
pub mod particles;
pub mod petsc;
pub mod phases;
pub mod plot;
pub mod run;
pub mod stokes;
