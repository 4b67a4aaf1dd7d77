//! magsim: a distributed-memory finite-element solver for flows with suspended paramagnetic
//! particles, after Kang, Hulsen, den Toonder, Anderson & Meijer, J. Comput. Phys. 227 (2008).
//!
//! The tree reads like one time step of the method:
//! scene ([`case`]) → mesh and partition ([`mesh`]) → element kernels ([`fem`]) → PETSc
//! ([`petsc`]) → magnetostatics ([`magnetics`]) → output ([`output`]).

// Element kernels index fixed-size arrays by node number; that reads like the mathematics.
#![allow(clippy::needless_range_loop)]
// `petsc_call!` (used only inside `petsc`, the one unsafe layer) wraps the raw FFI call.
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
