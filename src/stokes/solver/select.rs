//! The strategy a run uses, and the MUMPS defaults every strategy's factorisations share.
use super::{monolithic, ring_schur, CoupledSolver, Method, SolverSetup};
use crate::mesh::{numbering::Distribution, Mesh};
use crate::petsc::{Petsc, Result};
use crate::stokes::discrete::fluid::FluidBlocks;
use crate::stokes::StokesDofs;

/// The solver of `setup.method` for the fixed fluid blocks `fluid` (collective).
pub fn build<'p>(
    petsc: &'p Petsc<'_>,
    mesh: &Mesh,
    dist: &Distribution,
    dofs: &StokesDofs,
    fluid: FluidBlocks<'p>,
    setup: &SolverSetup,
) -> Result<Box<dyn CoupledSolver<'p> + 'p>> {
    mumps_defaults(petsc)?;
    Ok(match setup.method {
        Method::Monolithic => Box::new(monolithic::Monolithic::new(
            petsc, mesh, dofs, fluid, setup,
        )?),
        Method::RingSchur => Box::new(ring_schur::RingSchur::new(
            petsc, mesh, dist, dofs, fluid, setup,
        )?),
    })
}

/// Default MUMPS controls of every factorisation of the Stokes problem (coupled system,
/// ring-Schur fluid factor, patches), under the user's options.
fn mumps_defaults(petsc: &Petsc<'_>) -> Result<()> {
    // The ring-Schur fluid factor is made once and solved with every CG iteration: METIS
    // gives it fewer entries than AMF, so each triangular solve reads less.
    let fluid_prefix = ring_schur::fluid::FLUID_PREFIX;
    petsc.default_option(&format!("-{fluid_prefix}mat_mumps_icntl_7"), "5")?;
    // No matching-based scaling (ICNTL(6)) or compressed ordering (ICNTL(12)): on these
    // saddle-point LDLᵀs they slow the analysis without helping the pivots. ICNTL(14): room
    // for the 2×2 and delayed pivots of the LDLᵀ beyond the analysis's estimate.
    let patch = ring_schur::patch::PATCH_PREFIX;
    for prefix in [monolithic::PREFIX, ring_schur::fluid::FLUID_PREFIX, patch] {
        petsc.default_option(&format!("-{prefix}mat_mumps_icntl_6"), "0")?;
        petsc.default_option(&format!("-{prefix}mat_mumps_icntl_12"), "1")?;
        petsc.default_option(&format!("-{prefix}mat_mumps_icntl_14"), "100")?;
    }
    Ok(())
}
