//! Stokes flow with rigid inertialess particles (paper §2.3, §3.2): Taylor–Hood Q2/Q1 on the
//! fixed mesh, fictitious domain with rigid-ring multipliers, Maxwell-stress forcing.
pub mod contact_rows;
pub mod coupled;
pub mod diagnostics;
pub mod direct;
pub mod dofs;
pub mod fluid;
pub mod lag;
pub mod load;
pub mod ordering;
pub mod post;
pub mod reserved;
pub mod ring_ops;
pub mod ring_patch;
pub mod ring_precond;
pub mod ring_schur;
pub mod schur;
pub mod traction;

pub use coupled::StokesSystem;
pub use dofs::StokesDofs;
