//! Owner of a PETSc `Vec`.
use super::context::Petsc;
use super::error::Result;
use super::sys;
use crate::petsc_call;
use mpi::raw::AsRaw;
use std::marker::PhantomData;

/// A PETSc vector; `VecDestroy` on drop. Lives no longer than the [`Petsc`] it came from.
pub struct Vector<'p> {
    pub(crate) raw: sys::Vec,
    _petsc: PhantomData<&'p ()>,
}

impl<'p> Vector<'p> {
    pub(crate) fn from_raw(raw: sys::Vec) -> Self {
        Vector {
            raw,
            _petsc: PhantomData,
        }
    }

    /// A distributed vector with `local` entries on this rank (contiguous ranges by rank).
    pub fn mpi(petsc: &'p Petsc<'_>, local: usize) -> Result<Self> {
        let mut raw = std::ptr::null_mut();
        petsc_call!(VecCreateMPI(
            petsc.world().as_raw(),
            local as sys::PetscInt,
            -1, // PETSC_DETERMINE
            &mut raw
        ))?;
        // Element loads use index -1 for eliminated (Dirichlet) entries.
        petsc_call!(VecSetOption(
            raw,
            sys::VecOption_VEC_IGNORE_NEGATIVE_INDICES,
            sys::PetscBool_PETSC_TRUE
        ))?;
        Ok(Self::from_raw(raw))
    }

    /// A sequential vector of length `n` on this rank only.
    pub fn seq(_petsc: &'p Petsc<'_>, n: usize) -> Result<Self> {
        let mut raw = std::ptr::null_mut();
        // SAFETY: RSMPI_COMM_SELF is a valid communicator after MPI initialisation.
        let comm = unsafe { sys::RSMPI_COMM_SELF };
        petsc_call!(VecCreateSeq(comm, n as sys::PetscInt, &mut raw))?;
        Ok(Self::from_raw(raw))
    }

    /// A new vector with the same layout, zeroed.
    pub fn duplicate(&self) -> Result<Vector<'p>> {
        let mut raw = std::ptr::null_mut();
        petsc_call!(VecDuplicate(self.raw, &mut raw))?;
        let v = Vector::from_raw(raw);
        v.set_all(0.0)?;
        Ok(v)
    }

    /// Set every entry to `value`.
    pub fn set_all(&self, value: f64) -> Result<()> {
        petsc_call!(VecSet(self.raw, value))
    }

    /// Global index range `[start, end)` owned by this rank.
    pub fn ownership(&self) -> Result<(usize, usize)> {
        let (mut a, mut b) = (0, 0);
        petsc_call!(VecGetOwnershipRange(self.raw, &mut a, &mut b))?;
        Ok((a as usize, b as usize))
    }

    /// Global length.
    pub fn global_len(&self) -> Result<usize> {
        let mut n = 0;
        petsc_call!(VecGetSize(self.raw, &mut n))?;
        Ok(n as usize)
    }

    /// Add `values` at global `indices` (any rank may contribute to any entry; call
    /// [`Vector::assemble`] afterwards).
    pub fn add_values(&self, indices: &[sys::PetscInt], values: &[f64]) -> Result<()> {
        debug_assert_eq!(indices.len(), values.len());
        petsc_call!(VecSetValues(
            self.raw,
            indices.len() as sys::PetscInt,
            indices.as_ptr(),
            values.as_ptr(),
            sys::InsertMode::ADD_VALUES
        ))
    }

    /// Finish communication of off-rank contributions.
    pub fn assemble(&self) -> Result<()> {
        petsc_call!(VecAssemblyBegin(self.raw))?;
        petsc_call!(VecAssemblyEnd(self.raw))
    }

    /// Read the locally owned entries.
    pub fn read<R>(&self, f: impl FnOnce(&[f64]) -> R) -> Result<R> {
        let (a, b) = self.ownership()?;
        let mut ptr: *const f64 = std::ptr::null();
        petsc_call!(VecGetArrayRead(self.raw, &mut ptr))?;
        // SAFETY: PETSc guarantees `b - a` valid entries until the matching restore.
        let r = f(unsafe { std::slice::from_raw_parts(ptr, b - a) });
        petsc_call!(VecRestoreArrayRead(self.raw, &mut ptr))?;
        Ok(r)
    }

    /// Write the locally owned entries.
    pub fn write<R>(&mut self, f: impl FnOnce(&mut [f64]) -> R) -> Result<R> {
        let (a, b) = self.ownership()?;
        let mut ptr: *mut f64 = std::ptr::null_mut();
        petsc_call!(VecGetArray(self.raw, &mut ptr))?;
        // SAFETY: as in `read`, with exclusive access through `&mut self`.
        let r = f(unsafe { std::slice::from_raw_parts_mut(ptr, b - a) });
        petsc_call!(VecRestoreArray(self.raw, &mut ptr))?;
        Ok(r)
    }

    /// The inner product xᵀ y with `y` (collective).
    pub fn dot(&self, y: &Vector<'p>) -> Result<f64> {
        let mut d = 0.0;
        petsc_call!(VecDot(self.raw, y.raw, &mut d))?;
        Ok(d)
    }

    /// self += a x.
    pub fn axpy(&mut self, a: f64, x: &Vector<'p>) -> Result<()> {
        petsc_call!(VecAXPY(self.raw, a, x.raw))
    }

    /// self = a self.
    pub fn scale(&mut self, a: f64) -> Result<()> {
        petsc_call!(VecScale(self.raw, a))
    }

    /// self = x (the same layout).
    pub fn copy_from(&mut self, x: &Vector<'p>) -> Result<()> {
        petsc_call!(VecCopy(x.raw, self.raw))
    }

    /// Euclidean norm.
    pub fn norm2(&self) -> Result<f64> {
        let mut n = 0.0;
        petsc_call!(VecNorm(self.raw, sys::NormType::NORM_2, &mut n))?;
        Ok(n)
    }
}

impl Drop for Vector<'_> {
    fn drop(&mut self) {
        // SAFETY: `raw` is owned; PETSc is still initialised (lifetime 'p).
        unsafe {
            sys::VecDestroy(&mut self.raw);
        }
    }
}
