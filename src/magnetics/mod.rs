//! Magnetostatics (paper §2.2, §3.1): -∇·((1/μ_r)∇A) = 0 for the z vector potential with Q2
//! elements, μ_r from the signed distance to the particles (eqs. 6–7), Dirichlet A on the wall
//! (eq. 15 or 38); B = curl A, H = B/μ and the Maxwell stress (eq. 16).
pub mod field;
pub mod force;
pub mod guess;
pub mod law;
pub mod multipole;
pub mod near_contact;
pub mod nodal;
pub mod permeability;
pub mod picard;
pub mod problem;
pub mod scalar;
pub mod sources;
pub mod wall;

pub use problem::{Magnetostatics, RootGather};
pub use wall::WallPotential;
