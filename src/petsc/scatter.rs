//! Gathers of distributed vectors: ghost values for a rank's own elements, and everything to
//! rank 0 for output. Both are PETSc `VecScatter`s over index sets.
use super::context::Petsc;
use super::error::Result;
use super::sys;
use super::vector::Vector;
use crate::petsc_call;
use std::marker::PhantomData;

/// A prepared scatter from a distributed vector into a sequential one; reusable every step.
pub struct Gather<'p> {
    raw: sys::VecScatter,
    /// Sequential destination, in the order of the requested indices.
    pub local: Vector<'p>,
    _petsc: PhantomData<&'p ()>,
}

impl<'p> Gather<'p> {
    /// Gather the entries with PETSc global `indices` of `from` into `self.local` (same order).
    pub fn new(petsc: &'p Petsc<'_>, from: &Vector<'p>, indices: &[sys::PetscInt]) -> Result<Self> {
        let local = Vector::seq(petsc, indices.len())?;
        let n = indices.len() as sys::PetscInt;
        let (mut is_from, mut is_to) = (std::ptr::null_mut(), std::ptr::null_mut());
        // SAFETY: RSMPI_COMM_SELF is valid after MPI init; PETSc copies the indices.
        let self_comm = unsafe { sys::RSMPI_COMM_SELF };
        let copy = sys::PetscCopyMode::PETSC_COPY_VALUES;
        petsc_call!(ISCreateGeneral(
            self_comm,
            n,
            indices.as_ptr(),
            copy,
            &mut is_from
        ))?;
        petsc_call!(ISCreateStride(self_comm, n, 0, 1, &mut is_to))?;
        let mut raw = std::ptr::null_mut();
        let made = petsc_call!(VecScatterCreate(
            from.raw, is_from, local.raw, is_to, &mut raw
        ));
        petsc_call!(ISDestroy(&mut is_from))?;
        petsc_call!(ISDestroy(&mut is_to))?;
        made?;
        Ok(Gather {
            raw,
            local,
            _petsc: PhantomData,
        })
    }

    /// Refresh `self.local` from `from`.
    pub fn update(&mut self, from: &Vector<'p>) -> Result<()> {
        let (ins, fwd) = (
            sys::InsertMode::INSERT_VALUES,
            sys::ScatterMode::SCATTER_FORWARD,
        );
        petsc_call!(VecScatterBegin(
            self.raw,
            from.raw,
            self.local.raw,
            ins,
            fwd
        ))?;
        petsc_call!(VecScatterEnd(self.raw, from.raw, self.local.raw, ins, fwd))
    }
}

impl Drop for Gather<'_> {
    fn drop(&mut self) {
        // SAFETY: `raw` is owned; PETSc outlives it by construction.
        unsafe {
            sys::VecScatterDestroy(&mut self.raw);
        }
    }
}
