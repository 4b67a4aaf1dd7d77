//! Owner of a PETSc `Mat`: MPI AIJ with exact preallocation, or with a fixed coordinate (COO)
//! pattern whose values are replaced all at once.
use super::context::Petsc;
use super::error::Result;
use super::sys;
use super::vector::Vector;
use crate::petsc_call;
use mpi::raw::AsRaw;
use std::marker::PhantomData;

/// A distributed sparse matrix; `MatDestroy` on drop.
pub struct Matrix<'p> {
    pub(crate) raw: sys::Mat,
    /// Number of coordinate entries of a matrix made by [`Matrix::aij_coo`] (None otherwise).
    coo_len: Option<usize>,
    _petsc: PhantomData<&'p ()>,
}

impl<'p> Matrix<'p> {
    /// Square MPIAIJ matrix with `local` rows on this rank and the exact number of non-zeros
    /// per local row in the diagonal (`d_nnz`) and off-diagonal (`o_nnz`) blocks. Any insertion
    /// outside that pattern is an error, so the preallocation is verified on every run.
    pub fn aij(petsc: &'p Petsc<'_>, local: usize, d_nnz: &[i32], o_nnz: &[i32]) -> Result<Self> {
        Self::aij_rect(petsc, local, local, d_nnz, o_nnz)
    }

    /// Rectangular MPIAIJ matrix: `rows` × `cols` local sizes.
    pub fn aij_rect(
        petsc: &'p Petsc<'_>,
        rows: usize,
        cols: usize,
        d_nnz: &[i32],
        o_nnz: &[i32],
    ) -> Result<Self> {
        assert_eq!(d_nnz.len(), rows);
        assert_eq!(o_nnz.len(), rows);
        let mut raw = std::ptr::null_mut();
        petsc_call!(MatCreateAIJ(
            petsc.world().as_raw(),
            rows as sys::PetscInt,
            cols as sys::PetscInt,
            -1,
            -1,
            0,
            d_nnz.as_ptr(),
            0,
            o_nnz.as_ptr(),
            &mut raw
        ))?;
        let m = Matrix {
            raw,
            coo_len: None,
            _petsc: PhantomData,
        };
        m.set_option(sys::MatOption_MAT_NEW_NONZERO_ALLOCATION_ERR, true)?;
        // Eliminated Dirichlet couplings arrive as exact zeros in element blocks; they are
        // outside the preallocated pattern and must not be stored.
        m.set_option(sys::MatOption_MAT_IGNORE_ZERO_ENTRIES, true)?;
        Ok(m)
    }

    /// Square MPIAIJ matrix with `local` rows whose pattern is given once in coordinate form:
    /// the entries (`rows[k]`, `cols[k]`) in global indices, repeated entries summed, negative
    /// indices ignored, rows of other ranks sent to them. [`Matrix::set_values_coo`] then
    /// replaces every value at once in that order, with no search per entry.
    pub fn aij_coo(petsc: &'p Petsc<'_>, local: usize, rows: &[i32], cols: &[i32]) -> Result<Self> {
        assert_eq!(rows.len(), cols.len());
        let mut raw = std::ptr::null_mut();
        petsc_call!(MatCreate(petsc.world().as_raw(), &mut raw))?;
        let m = Matrix {
            raw,
            coo_len: Some(rows.len()),
            _petsc: PhantomData,
        };
        let n = local as sys::PetscInt;
        petsc_call!(MatSetSizes(m.raw, n, n, -1, -1))?;
        let aij = c"aij";
        petsc_call!(MatSetType(m.raw, aij.as_ptr()))?;
        // PETSc may reorder the index arrays it is given: pass copies.
        let (mut i, mut j) = (rows.to_vec(), cols.to_vec());
        let count = rows.len() as sys::PetscCount;
        petsc_call!(MatSetPreallocationCOO(
            m.raw,
            count,
            i.as_mut_ptr(),
            j.as_mut_ptr()
        ))?;
        Ok(m)
    }

    /// Replace all values of a matrix made by [`Matrix::aij_coo`]: `values[k]` belongs to its
    /// k-th coordinate entry (ignored ones included). Assembles the matrix. Panics on another
    /// kind of matrix or a wrong number of values (PETSc would read past the slice).
    pub fn set_values_coo(&self, values: &[f64]) -> Result<()> {
        assert_eq!(
            self.coo_len,
            Some(values.len()),
            "one value per coordinate entry"
        );
        petsc_call!(MatSetValuesCOO(
            self.raw,
            values.as_ptr(),
            sys::InsertMode::INSERT_VALUES
        ))
    }

    /// Sequential AIJ matrix of this rank alone (`n` × `n`) from compressed rows: `ptr`
    /// (n + 1 offsets), sorted `cols` and `vals` per row. Used for small local problems.
    pub fn seq_csr(
        _petsc: &'p Petsc<'_>,
        ptr: &[usize],
        cols: &[i32],
        vals: &[f64],
    ) -> Result<Self> {
        let n = ptr.len() - 1;
        let nnz: Vec<sys::PetscInt> = ptr.windows(2).map(|w| (w[1] - w[0]) as i32).collect();
        let mut raw = std::ptr::null_mut();
        // SAFETY: RSMPI_COMM_SELF is a valid communicator after MPI initialisation.
        let comm = unsafe { sys::RSMPI_COMM_SELF };
        let ni = n as sys::PetscInt;
        petsc_call!(MatCreateSeqAIJ(comm, ni, ni, 0, nnz.as_ptr(), &mut raw))?;
        let m = Matrix {
            raw,
            coo_len: None,
            _petsc: PhantomData,
        };
        for r in 0..n {
            let (a, b) = (ptr[r], ptr[r + 1]);
            petsc_call!(MatSetValues(
                m.raw,
                1,
                &(r as sys::PetscInt),
                (b - a) as sys::PetscInt,
                cols[a..b].as_ptr(),
                vals[a..b].as_ptr(),
                sys::InsertMode::INSERT_VALUES
            ))?;
        }
        m.assemble()?;
        Ok(m)
    }

    /// Add a dense block `values` (row-major, rows × cols) at global `rows`, `cols`.
    pub fn add_block(
        &self,
        rows: &[sys::PetscInt],
        cols: &[sys::PetscInt],
        values: &[f64],
    ) -> Result<()> {
        self.values(rows, cols, values, sys::InsertMode::ADD_VALUES)
    }

    /// Set a dense block `values` (row-major, rows × cols) at global `rows`, `cols`,
    /// replacing what is there (only rows of this rank: nothing is communicated).
    pub fn set_block(
        &self,
        rows: &[sys::PetscInt],
        cols: &[sys::PetscInt],
        values: &[f64],
    ) -> Result<()> {
        self.values(rows, cols, values, sys::InsertMode::INSERT_VALUES)
    }

    fn values(
        &self,
        rows: &[sys::PetscInt],
        cols: &[sys::PetscInt],
        values: &[f64],
        mode: sys::InsertMode,
    ) -> Result<()> {
        debug_assert_eq!(rows.len() * cols.len(), values.len());
        petsc_call!(MatSetValues(
            self.raw,
            rows.len() as sys::PetscInt,
            rows.as_ptr(),
            cols.len() as sys::PetscInt,
            cols.as_ptr(),
            values.as_ptr(),
            mode
        ))
    }

    /// Flush added values before values are set (PETSc does not mix the two modes).
    pub fn flush(&self) -> Result<()> {
        let f = sys::MatAssemblyType::MAT_FLUSH_ASSEMBLY;
        petsc_call!(MatAssemblyBegin(self.raw, f))?;
        petsc_call!(MatAssemblyEnd(self.raw, f))
    }

    /// Store exact zeros that are set (off the diagonal too), for a pattern reserved ahead of
    /// its values ([`Matrix::aij`] ignores them).
    pub fn keep_zero_entries(&self) -> Result<()> {
        self.set_option(sys::MatOption_MAT_IGNORE_ZERO_ENTRIES, false)
    }

    /// Freeze the pattern: after the next assembly, a value outside it is an error instead of
    /// a silent new non-zero (which would force a new symbolic factorisation).
    pub fn freeze_pattern(&self) -> Result<()> {
        self.set_option(sys::MatOption_MAT_NEW_NONZERO_LOCATION_ERR, true)
    }

    /// A new matrix with the same pattern and values.
    pub fn duplicate(&self) -> Result<Matrix<'p>> {
        let mut raw = std::ptr::null_mut();
        let copy = sys::MatDuplicateOption_MAT_COPY_VALUES;
        petsc_call!(MatDuplicate(self.raw, copy, &mut raw))?;
        Ok(Matrix {
            raw,
            coo_len: None,
            _petsc: PhantomData,
        })
    }

    /// Copy the values of `src`, which has the same pattern, into this matrix (the matrix
    /// stays the same PETSc object, so a factorisation of it is redone numerically only).
    pub fn copy_values_from(&self, src: &Matrix<'p>) -> Result<()> {
        let same = sys::MatStructure_SAME_NONZERO_PATTERN;
        petsc_call!(MatCopy(src.raw, self.raw, same))
    }

    /// Finish assembly (communicates off-rank contributions).
    pub fn assemble(&self) -> Result<()> {
        let f = sys::MatAssemblyType::MAT_FINAL_ASSEMBLY;
        petsc_call!(MatAssemblyBegin(self.raw, f))?;
        petsc_call!(MatAssemblyEnd(self.raw, f))
    }

    /// Mark the matrix symmetric (lets CG/ICC/AMG use it).
    pub fn set_symmetric(&self) -> Result<()> {
        self.set_option(sys::MatOption_MAT_SYMMETRIC, true)
    }

    /// Declare the matrix symmetric positive definite for its whole life: every assembly keeps
    /// the property (PETSc then estimates Chebyshev bounds by Lanczos rather than Arnoldi).
    pub fn set_spd(&self) -> Result<()> {
        self.set_symmetric()?;
        self.set_option(sys::MatOption_MAT_SPD, true)?;
        self.set_option(sys::MatOption_MAT_SPD_ETERNAL, true)
    }

    fn set_option(&self, option: sys::MatOption, on: bool) -> Result<()> {
        let flag = match on {
            true => sys::PetscBool_PETSC_TRUE,
            false => sys::PetscBool_PETSC_FALSE,
        };
        petsc_call!(MatSetOption(self.raw, option, flag))
    }

    /// Visit this rank's rows: `f(global row, global columns, values)`.
    pub fn for_each_row(&self, f: impl FnMut(usize, &[i32], &[f64])) -> Result<()> {
        self.for_each_row_from(0, f)
    }

    /// Visit this rank's rows from global row `first` on, as [`Matrix::for_each_row`].
    pub fn for_each_row_from(
        &self,
        first: usize,
        mut f: impl FnMut(usize, &[i32], &[f64]),
    ) -> Result<()> {
        let (mut lo, mut hi) = (0, 0);
        petsc_call!(MatGetOwnershipRange(self.raw, &mut lo, &mut hi))?;
        for row in lo.max(first as sys::PetscInt)..hi {
            let mut n = 0;
            let mut cols: *const sys::PetscInt = std::ptr::null();
            let mut vals: *const f64 = std::ptr::null();
            petsc_call!(MatGetRow(self.raw, row, &mut n, &mut cols, &mut vals))?;
            // SAFETY: PETSc returns `n` valid entries until MatRestoreRow.
            let (c, v) = unsafe {
                (
                    std::slice::from_raw_parts(cols, n as usize),
                    std::slice::from_raw_parts(vals, n as usize),
                )
            };
            f(row as usize, c, v);
            petsc_call!(MatRestoreRow(self.raw, row, &mut n, &mut cols, &mut vals))?;
        }
        Ok(())
    }

    /// The diagonal, in a vector laid out like the rows.
    pub fn diagonal(&self, petsc: &'p Petsc<'_>) -> Result<Vector<'p>> {
        let (mut lo, mut hi) = (0, 0);
        petsc_call!(MatGetOwnershipRange(self.raw, &mut lo, &mut hi))?;
        let v = Vector::mpi(petsc, (hi - lo) as usize)?;
        petsc_call!(MatGetDiagonal(self.raw, v.raw))?;
        Ok(v)
    }

    /// y = A x.
    pub fn mult(&self, x: &Vector<'p>, y: &mut Vector<'p>) -> Result<()> {
        petsc_call!(MatMult(self.raw, x.raw, y.raw))
    }
}

impl Drop for Matrix<'_> {
    fn drop(&mut self) {
        // SAFETY: `raw` is owned; PETSc outlives it by construction.
        unsafe {
            sys::MatDestroy(&mut self.raw);
        }
    }
}
