//! Reading the particle block of a coupled solution (rigid motions, multipliers, contact
//! forces: all on the last rank) onto every rank, where the replicated particle state lives.
use super::dofs::StokesDofs;
use crate::particles::motion::RigidVelocity;
use crate::petsc::{Petsc, Result, Vector};
use mpi::traits::*;

/// The entries `idx` of the particle block of `solution`, read on the last rank and
/// broadcast to every rank (collective).
pub fn particle_values(
    petsc: &Petsc,
    dofs: &StokesDofs,
    solution: &Vector,
    idx: &[i32],
) -> Result<Vec<f64>> {
    let mut out = vec![0.0; idx.len()];
    let last = dofs.size - 1;
    if dofs.rank == last {
        let (lo, _) = dofs.my_range();
        solution.read(|v| {
            for (o, &g) in out.iter_mut().zip(idx) {
                *o = v[g as usize - lo];
            }
        })?;
    }
    petsc
        .world()
        .process_at_rank(last as i32)
        .broadcast_into(&mut out[..]);
    Ok(out)
}

/// (U_x, U_y, ω) of each of the `n` particles, on every rank (collective).
pub fn rigid_velocities(
    petsc: &Petsc,
    dofs: &StokesDofs,
    solution: &Vector,
    n: usize,
) -> Result<Vec<RigidVelocity>> {
    let idx: Vec<i32> = (0..n).flat_map(|i| dofs.rigid(i)).collect();
    let flat = particle_values(petsc, dofs, solution, &idx)?;
    Ok(flat.chunks(3).map(|c| [c[0], c[1], c[2]]).collect())
}
