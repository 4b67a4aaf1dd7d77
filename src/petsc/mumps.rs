//! Owner of a MUMPS LDLᵀ instance (`dmumps_c`, SYM = 2: symmetric indefinite), driven
//! directly instead of through PETSc's PCCHOLESKY for the one thing PETSc's interface cannot
//! do with a distributed matrix: factorise in a pivot order the caller gives (ICNTL(7) = 1,
//! PERM_IN). The matrix comes as this rank's triples of the lower triangle (ICNTL(18) = 3);
//! right-hand side and solution are centralised on rank 0 (ICNTL(20) = ICNTL(21) = 0).
//!
//! Its controls follow PETSc's option names under the owner's prefix, so
//! `-stokes_mat_mumps_icntl_14 200` or `-stokes_mat_mumps_cntl_1 0.1` act on it as they would
//! on PETSc's MUMPS; `-stokes_mat_mumps_icntl_7 2` lets MUMPS order (AMF) instead.
use super::context::Petsc;
use super::error::{PetscError, Result};
use super::sys;
use mpi::raw::AsRaw;
use mpi::topology::{Communicator, SimpleCommunicator};
use std::marker::PhantomData;

/// MUMPS job codes.
const JOB_INIT: i32 = -1;
const JOB_END: i32 = -2;
const JOB_ANALYSE: i32 = 1;
const JOB_FACTORISE: i32 = 2;
const JOB_SOLVE: i32 = 3;

/// This rank's share of a matrix as coordinate triples (1-based rows and columns, values).
#[derive(Debug, Default)]
pub struct Triples {
    pub rows: Vec<i32>,
    pub cols: Vec<i32>,
    pub values: Vec<f64>,
}

/// A distributed MUMPS LDLᵀ; `JOB = -2` (free) on drop.
pub struct Ldlt<'p> {
    /// Boxed: the instance keeps its place in memory between calls.
    id: Box<sys::DMUMPS_STRUC_C>,
    /// The arrays MUMPS reads through `id` (kept alive and unmoved while it may).
    rows: Vec<i32>,
    cols: Vec<i32>,
    values: Vec<f64>,
    perm: Vec<i32>,
    /// The user asked for MUMPS's own ordering (`icntl_7` other than 1).
    own_ordering: bool,
    analysed: bool,
    /// JOB_INIT succeeded (so JOB_END is due).
    initialised: bool,
    /// MUMPS's own communicator (a duplicate of PETSc's world, as PETSc gives its MUMPS, so
    /// that its messages never meet ours); freed after JOB_END.
    _comm: SimpleCommunicator,
    _petsc: PhantomData<&'p ()>,
}

/// MUMPS errors that more working space can cure (INFOG(1); the manual's -8, -9: integer or
/// real workspace too small for the pivots the factorisation met; -11, -12, -14, -15: the
/// same for later phases and the front stacks).
const WORKSPACE_ERRORS: [i32; 6] = [-8, -9, -11, -12, -14, -15];

/// 1-based access to MUMPS's control and information arrays, as its manual numbers them.
macro_rules! icntl {
    ($id:expr, $i:expr) => {
        $id.icntl[$i - 1]
    };
}

impl<'p> Ldlt<'p> {
    /// A new instance on PETSc's world with the controls of `prefix` (e.g. "stokes_") applied
    /// over ours: no output (ICNTL(3) = 0, ICNTL(4) = 0), a given pivot order, no scaling
    /// (ICNTL(6) = 0) and no compressed ordering (ICNTL(12) = 1), 100 % extra workspace
    /// (ICNTL(14)); see `stokes::solver::select` for why.
    pub fn new(petsc: &'p Petsc<'_>, prefix: &str) -> Result<Self> {
        // SAFETY: DMUMPS_STRUC_C is plain data (integers, reals, null pointers) for which all
        // zeros is the state JOB_INIT expects; MPI is initialised (we hold a Petsc).
        let mut id: Box<sys::DMUMPS_STRUC_C> = Box::new(unsafe { std::mem::zeroed() });
        let comm = petsc.world().duplicate();
        id.comm_fortran = unsafe { sys::MPI_Comm_c2f(comm.as_raw()) };
        id.par = 1; // the host works too
        id.sym = 2;
        id.job = JOB_INIT;
        let mut ldlt = Ldlt {
            id,
            rows: Vec::new(),
            cols: Vec::new(),
            values: Vec::new(),
            perm: Vec::new(),
            own_ordering: false,
            analysed: false,
            initialised: false,
            _comm: comm,
            _petsc: PhantomData,
        };
        ldlt.call("initialisation")?;
        ldlt.initialised = true;
        for (i, v) in [(3, 0), (4, 0), (6, 0), (7, 1), (12, 1), (14, 100)] {
            icntl!(ldlt.id, i) = v;
        }
        for (i, v) in [(18, 3), (20, 0), (21, 0)] {
            icntl!(ldlt.id, i) = v;
        }
        ldlt.apply_options(petsc, prefix)?;
        ldlt.own_ordering = icntl!(ldlt.id, 7) != 1;
        Ok(ldlt)
    }

    /// `-{prefix}mat_mumps_icntl_<i>` and `-{prefix}mat_mumps_cntl_<i>` from the options
    /// database; the input and output layout (ICNTL(18), (20), (21)) is ours to keep.
    fn apply_options(&mut self, petsc: &Petsc, prefix: &str) -> Result<()> {
        let (icntls, cntls) = (self.id.icntl.len(), self.id.cntl.len());
        for i in (1..=icntls).filter(|i| ![18, 20, 21].contains(i)) {
            if let Some(v) = petsc.option_real(&format!("-{prefix}mat_mumps_icntl_{i}"))? {
                icntl!(self.id, i) = v as i32;
            }
        }
        for i in 1..=cntls {
            if let Some(v) = petsc.option_real(&format!("-{prefix}mat_mumps_cntl_{i}"))? {
                self.id.cntl[i - 1] = v;
            }
        }
        Ok(())
    }

    /// Run `self.id.job`; a negative INFOG(1) (the same on every rank) is an error.
    fn call(&mut self, phase: &'static str) -> Result<()> {
        // SAFETY: `id` was initialised by JOB_INIT (or is being), and every pointer in it
        // refers to one of our vectors, alive and unmoved until the next call.
        unsafe { sys::dmumps_c(&mut *self.id) };
        match self.id.infog[0] {
            code if code < 0 => Err(PetscError::Mumps {
                phase,
                infog1: code,
                infog2: self.id.infog[1],
            }),
            _ => Ok(()),
        }
    }

    /// Analyse the pattern of `rows`, `cols` (this rank's lower-triangle triples, 1-based) of
    /// an `n` × `n` matrix with `values` (read by the analysis only if the options ask for
    /// scaling or a compressed ordering). `position` (rank 0 only; ignored elsewhere) is
    /// each unknown's 0-based place in the pivot order, unless the options chose MUMPS's own.
    pub fn analyse(
        &mut self,
        n: usize,
        triples: Triples,
        position: Option<&[usize]>,
    ) -> Result<()> {
        let Triples { rows, cols, values } = triples;
        assert!(rows.len() == cols.len() && rows.len() == values.len());
        self.rows = rows;
        self.cols = cols;
        self.values = values;
        self.id.n = n as i32;
        self.id.nnz_loc = self.rows.len() as i64;
        self.id.irn_loc = self.rows.as_mut_ptr();
        self.id.jcn_loc = self.cols.as_mut_ptr();
        self.id.a_loc = self.values.as_mut_ptr();
        self.perm.clear();
        if let (Some(p), false) = (position, self.own_ordering) {
            self.perm = p.iter().map(|&q| q as i32 + 1).collect();
            self.id.perm_in = self.perm.as_mut_ptr();
        }
        self.id.job = JOB_ANALYSE;
        self.analysed = false;
        self.call("analysis")?;
        self.analysed = true;
        Ok(())
    }

    /// Take back the triples of the last analysis (to extend them for the next one); the
    /// instance needs a new `analyse` before it factorises again.
    pub fn take_triples(&mut self) -> Triples {
        self.analysed = false;
        self.id.irn_loc = std::ptr::null_mut();
        self.id.jcn_loc = std::ptr::null_mut();
        self.id.a_loc = std::ptr::null_mut();
        Triples {
            rows: std::mem::take(&mut self.rows),
            cols: std::mem::take(&mut self.cols),
            values: std::mem::take(&mut self.values),
        }
    }

    /// The values of the analysed triples, in their order, to be filled before `factorise`.
    pub fn values_mut(&mut self) -> &mut [f64] {
        &mut self.values
    }

    /// Numeric factorisation of the values set through `values_mut`. Returns the flops it
    /// took (RINFOG(3), summed over the ranks). Out of working space (the pivots the values
    /// need can outgrow what the analysis planned), it retries with twice the extra space
    /// (ICNTL(14)), twice at most.
    pub fn factorise(&mut self) -> Result<f64> {
        assert!(self.analysed, "factorise before analyse");
        self.id.a_loc = self.values.as_mut_ptr();
        for attempt in 0.. {
            self.id.job = JOB_FACTORISE;
            match self.call("numeric factorisation") {
                Err(PetscError::Mumps { infog1, .. })
                    if attempt < 2 && WORKSPACE_ERRORS.contains(&infog1) =>
                {
                    icntl!(self.id, 14) = 2 * icntl!(self.id, 14).max(20);
                    tracing::debug!(
                        infog1,
                        icntl14 = icntl!(self.id, 14),
                        "MUMPS workspace grown"
                    );
                }
                other => return other.map(|_| self.id.rinfog[2]),
            }
        }
        unreachable!("the loop returns")
    }

    /// Solve in place: on rank 0 `rhs` holds the whole right-hand side and receives the
    /// solution; other ranks pass an empty slice (collective).
    pub fn solve(&mut self, rhs: &mut [f64]) -> Result<()> {
        self.id.nrhs = 1;
        self.id.lrhs = self.id.n;
        self.id.rhs = if rhs.is_empty() {
            std::ptr::null_mut()
        } else {
            rhs.as_mut_ptr()
        };
        self.id.job = JOB_SOLVE;
        let r = self.call("solve");
        self.id.rhs = std::ptr::null_mut();
        r
    }
}

impl Drop for Ldlt<'_> {
    fn drop(&mut self) {
        if !self.initialised {
            return;
        }
        self.id.job = JOB_END;
        // SAFETY: the instance was initialised in `new`; freeing it is collective, and every
        // rank drops its solver at the same point of the run.
        unsafe { sys::dmumps_c(&mut *self.id) };
    }
}
