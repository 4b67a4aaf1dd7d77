//! Stokes flow with rigid inertialess particles (paper §2.3, §3.2): Taylor–Hood Q2/Q1 on the
//! fixed mesh, fictitious domain with rigid-ring multipliers, Maxwell-stress forcing.
//!
//! Two jobs, two halves:
//! - [`discrete`]: the discretisation — DOF layout, the fixed fluid blocks, the loads, the
//!   rigid-ring and contact rows, and what is computed from a solution (tractions, nodal
//!   fields, diagnostics);
//! - [`solver`]: how the coupled system of one step is solved, one strategy per module behind
//!   the [`solver::CoupledSolver`] trait.
//!
//! [`flow::StokesFlow`] joins them for the time loop: it loads the right-hand side, solves
//! (again while the hard contacts' active set changes) and reads the rigid velocities.
pub mod discrete;
pub mod flow;
pub mod solver;

pub use discrete::context::StepContext;
pub use discrete::dofs::StokesDofs;
pub use flow::StokesFlow;
