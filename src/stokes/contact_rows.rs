//! The contact-force rows of the coupled system (see `particles::unilateral`). Slot s holds
//! the normal force μ_s of one active contact between particles i and j (unit normal n from
//! j to i); unused slots are identity rows with μ_s = 0. With W = (U, ω) per particle:
//!
//! ```text
//! μ_s row:          -n·U_i + n·U_j = -s_c          (the prescribed separation rate)
//! U_i, U_j rows:    … - μ_s n      … + μ_s n       (the force ±μ_s n in eq. 29)
//! ```
//!
//! which keeps the matrix symmetric like the rigid-ring block. All on the last rank.
use super::dofs::StokesDofs;
use crate::particles::unilateral::ContactConstraint;
use crate::petsc::{Matrix, Petsc, Result, Vector};

/// Extra diagonal-block non-zeros of the last rank's rows `lo..` for `contacts`.
pub fn add_contact_sparsity(
    d: &mut [i32],
    lo: usize,
    dofs: &StokesDofs,
    contacts: &[ContactConstraint],
) {
    for s in 0..dofs.contact_slots {
        d[dofs.contact(s) as usize - lo] += 5; // four rigid couplings and the diagonal
    }
    for c in contacts {
        for p in std::iter::once(c.i).chain(c.j) {
            let w = dofs.rigid(p);
            d[w[0] as usize - lo] += 1;
            d[w[1] as usize - lo] += 1;
        }
    }
}

/// Insert the contact rows and columns (last rank; nothing elsewhere). More contacts than
/// slots is a caller error.
pub fn add_contact_rows(
    m: &Matrix,
    dofs: &StokesDofs,
    contacts: &[ContactConstraint],
) -> Result<()> {
    if dofs.rank + 1 != dofs.size {
        return Ok(());
    }
    assert!(
        contacts.len() <= dofs.contact_slots,
        "contact slots exhausted"
    );
    for s in 0..dofs.contact_slots {
        let mu = dofs.contact(s);
        let Some(c) = contacts.get(s) else {
            m.add_block(&[mu], &[mu], &[1.0])?;
            continue;
        };
        m.add_block(&[mu], &[mu], &[0.0])?;
        for (p, sign) in std::iter::once((c.i, -1.0)).chain(c.j.map(|j| (j, 1.0))) {
            let w = dofs.rigid(p);
            let coef = [sign * c.n[0], sign * c.n[1]];
            m.add_block(&[mu], &w[..2], &coef)?;
            m.add_block(&w[..2], &[mu], &coef)?;
        }
    }
    Ok(())
}

/// Set each slot's row of the assembled `rhs` to -s_c (0 for an unused slot). Collective:
/// only the last rank holds slots, but every rank opens and restores the array, so that
/// every rank's copy of the vector's state changes and none reuses a cached norm (a stale
/// cached ‖b‖ on the other ranks had GMRES take different branches on each, and hang).
pub fn set_contact_rhs(
    rhs: &mut Vector,
    dofs: &StokesDofs,
    contacts: &[ContactConstraint],
) -> Result<()> {
    let last = dofs.rank + 1 == dofs.size;
    let (lo, _) = dofs.my_range();
    rhs.write(|v| {
        for s in (0..dofs.contact_slots).filter(|_| last) {
            v[dofs.contact(s) as usize - lo] = contacts.get(s).map_or(0.0, |c| -c.rate);
        }
    })
}

/// The solved normal forces μ of the first `n` slots, on every rank (collective).
pub fn contact_forces(
    petsc: &Petsc,
    dofs: &StokesDofs,
    solution: &Vector,
    n: usize,
) -> Result<Vec<f64>> {
    let idx: Vec<i32> = (0..n).map(|s| dofs.contact(s)).collect();
    super::coupled::particle_values(petsc, dofs, solution, &idx)
}
