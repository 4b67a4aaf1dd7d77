//! The discretisation of the coupled Stokes problem (eqs. 33–35): everything that does not
//! depend on how the system is solved.
pub mod boundary;
pub mod contact_rows;
pub mod context;
pub mod diagnostics;
pub mod dofs;
pub mod fluid;
pub mod gradient;
pub mod load;
pub mod post;
pub mod pressure_mass;
pub mod readout;
pub mod ring;
pub mod sides;
pub mod spread;
pub mod traction;
