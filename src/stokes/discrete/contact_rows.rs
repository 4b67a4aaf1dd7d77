//! The contact-force rows of the coupled system (see `particles::unilateral`). Slot s holds
//! the normal force μ_s of one active contact between particles i and j (unit normal n from
//! j to i); unused slots are identity rows with μ_s = 0. With W = (U, ω) per particle:
//!
//! ```text
//! μ_s row:          -n·U_i + n·U_j = -s_c          (the prescribed separation rate)
//! U_i, U_j rows:    … - μ_s n      … + μ_s n       (the force ±μ_s n in eq. 29)
//! ```
//!
//! which keeps the matrix symmetric like the rigid-ring block. All on the last rank. Each
//! slot is reserved for one pair (`solver::monolithic::reservation`), so a contact keeps its slot while the matrix
//! keeps its pattern (a new pattern may assign the slots anew).
use super::dofs::StokesDofs;
use crate::particles::unilateral::ContactConstraint;
use crate::petsc::{Matrix, Petsc, Result, Vector};

/// A contact pair: particle i and particle j (None: the wall).
pub type Pair = (usize, Option<usize>);

/// This step's active contacts and the slot of the coupled system that holds each.
#[derive(Debug, Clone, Copy)]
pub struct SlottedContacts<'a> {
    pub contacts: &'a [ContactConstraint],
    /// `slots[c]`: the slot of contact c.
    pub slots: &'a [usize],
}

/// Extra diagonal-block non-zeros of the last rank's rows `lo..` for the contact slots
/// reserved for `pairs` (`solver::monolithic::reservation`).
pub fn add_contact_sparsity(d: &mut [i32], lo: usize, dofs: &StokesDofs, pairs: &[Option<Pair>]) {
    for s in 0..dofs.contact_slots {
        d[dofs.contact(s) as usize - lo] += 5; // four rigid couplings and the diagonal
    }
    for &(i, j) in pairs.iter().flatten() {
        for p in std::iter::once(i).chain(j) {
            let w = dofs.rigid(p);
            d[w[0] as usize - lo] += 1;
            d[w[1] as usize - lo] += 1;
        }
    }
}

/// Set the contact rows and columns (last rank; nothing elsewhere): each active contact in
/// its slot, which is reserved for its pair. Every reserved entry is written, zero where no
/// contact is active, so the values replace the last step's in the same pattern.
pub fn set_contact_rows(
    m: &Matrix,
    dofs: &StokesDofs,
    pairs: &[Option<Pair>],
    active: SlottedContacts,
) -> Result<()> {
    if dofs.rank + 1 != dofs.size {
        return Ok(());
    }
    let mut held = vec![None; pairs.len()];
    for (c, &s) in active.contacts.iter().zip(active.slots) {
        held[s] = Some(*c);
    }
    for ((s, pair), active) in pairs.iter().enumerate().zip(held) {
        let mu = dofs.contact(s);
        m.set_block(&[mu], &[mu], &[if active.is_some() { 0.0 } else { 1.0 }])?;
        let Some((i, j)) = *pair else { continue };
        for (p, sign) in std::iter::once((i, -1.0)).chain(j.map(|j| (j, 1.0))) {
            let w = dofs.rigid(p);
            let coef = active.map_or([0.0; 2], |c| [sign * c.n[0], sign * c.n[1]]);
            m.set_block(&[mu], &w[..2], &coef)?;
            m.set_block(&w[..2], &[mu], &coef)?;
        }
    }
    Ok(())
}

/// Set each slot's row of the assembled `rhs` to -s_c of the contact it holds, 0 for an unused
/// slot. Collective: only the last rank holds slots, but every
/// rank opens and restores the array, so that every rank's copy of the vector's state changes
/// and none reuses a cached norm (a stale cached ‖b‖ on the other ranks had GMRES take
/// different branches on each, and hang).
pub fn set_contact_rhs(rhs: &mut Vector, dofs: &StokesDofs, active: SlottedContacts) -> Result<()> {
    let last = dofs.rank + 1 == dofs.size;
    let (lo, _) = dofs.my_range();
    rhs.write(|v| {
        for s in (0..dofs.contact_slots).filter(|_| last) {
            v[dofs.contact(s) as usize - lo] = 0.0;
        }
        for (c, &s) in active.contacts.iter().zip(active.slots).filter(|_| last) {
            v[dofs.contact(s) as usize - lo] = -c.rate;
        }
    })
}

/// The solved normal forces μ of the contacts in `slots`, on every rank (collective).
pub fn contact_forces(
    petsc: &Petsc,
    dofs: &StokesDofs,
    solution: &Vector,
    slots: &[usize],
) -> Result<Vec<f64>> {
    let idx: Vec<i32> = slots.iter().map(|&s| dofs.contact(s)).collect();
    super::readout::particle_values(petsc, dofs, solution, &idx)
}
