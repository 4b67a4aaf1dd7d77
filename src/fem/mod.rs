//! Finite elements: Q2 shape functions, Gauss quadrature, isoparametric geometry and pure
//! element kernels (no MPI, no PETSc, no allocation).
pub mod geometry;
pub mod poisson;
pub mod q2;
pub mod quadrature;
pub mod stokes;

pub use geometry::{map_point, Point};
pub use q2::NN;
