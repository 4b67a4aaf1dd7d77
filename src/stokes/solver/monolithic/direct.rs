//! The coupled system's factorisation: MUMPS's LDLᵀ (`petsc::mumps`) in the pivot order of
//! `ordering` — the fluid unknowns nested-dissected once per run, the particle unknowns
//! slotted in at each new pattern — as the preconditioner (a PCSHELL) of the coupled FGMRES.
//!
//! Each new matrix pattern is analysed once; later factorisations of the same pattern are
//! numeric only (the pivots of new values can outgrow the workspace the analysis planned:
//! `Ldlt::factorise` then grows it and tries again).
use super::ordering::{nested_dissection, with_extras};
use crate::petsc::mumps::{Ldlt, Triples};
use crate::petsc::shell::LinearMap;
use crate::petsc::{Matrix, Petsc, PetscError, Result};
use crate::stokes::solver::FluidOrder;
use mpi::datatype::{Partition, PartitionMut};
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;

/// LDLᵀ of the coupled matrix in a fixed fluid order; applies its inverse.
pub struct FixedOrderLdlt<'p> {
    ldlt: Ldlt<'p>,
    world: &'p SimpleCommunicator,
    /// Rows of the whole system and of its fluid part (the leading rows).
    n: usize,
    fluid: usize,
    /// Rows owned by each rank (contiguous, in rank order) and their offsets.
    counts: Vec<i32>,
    displs: Vec<i32>,
    /// Rank 0: the place of each fluid unknown in the nested-dissection order (computed at
    /// the run's first analysis).
    fluid_order: FluidOrder,
    /// The pattern (`StepMatrix::patterns`) the analysis is for.
    pattern: Option<usize>,
    /// How many of this rank's triples (the leading ones) come from fluid rows, once known.
    /// A fluid row's lower triangle holds fluid columns only (its ring and contact couplings
    /// lie right of the diagonal), and the fluid operator never changes: those triples are
    /// read once per run, and each new pattern or value set rereads only the particle rows.
    fluid_triples: Option<usize>,
    /// Rank 0: the whole right-hand side, then the solution.
    host: Vec<f64>,
    /// Flops of the last numeric factorisation (RINFOG(3)).
    pub flops: f64,
    /// Nested dissections of the fluid this solver computed (0 when the run had one).
    pub fluid_orderings: usize,
}

/// This rank's `local` entries gathered on rank 0 in rank order (empty elsewhere).
fn gather_to_root<T: Equivalence + Copy + Default>(w: &SimpleCommunicator, local: &[T]) -> Vec<T> {
    let root = w.process_at_rank(0);
    let n = local.len() as i32;
    if w.rank() != 0 {
        root.gather_into(&n);
        root.gather_varcount_into(local);
        return Vec::new();
    }
    let mut counts = vec![0i32; w.size() as usize];
    root.gather_into_root(&n, &mut counts[..]);
    let displs: Vec<i32> = offsets(&counts);
    let mut all = vec![T::default(); counts.iter().sum::<i32>() as usize];
    let mut part = PartitionMut::new(&mut all[..], counts, &displs[..]);
    root.gather_varcount_into_root(local, &mut part);
    all
}

/// Exclusive prefix sums.
fn offsets(counts: &[i32]) -> Vec<i32> {
    counts
        .iter()
        .scan(0, |acc, &c| {
            let d = *acc;
            *acc += c;
            Some(d)
        })
        .collect()
}

impl<'p> FixedOrderLdlt<'p> {
    /// A solver for an `n`-row system whose first `fluid` rows are the fluid, with this
    /// rank owning `local` rows; MUMPS controls from the options under `prefix`; the fluid's
    /// order from `fluid_order` once the run has one.
    pub fn new(
        petsc: &'p Petsc<'_>,
        prefix: &str,
        (n, fluid, local): (usize, usize, usize),
        fluid_order: FluidOrder,
    ) -> Result<Self> {
        let world = petsc.world();
        let mut counts = vec![0i32; world.size() as usize];
        world.all_gather_into(&(local as i32), &mut counts[..]);
        Ok(FixedOrderLdlt {
            ldlt: Ldlt::new(petsc, prefix)?,
            world,
            n,
            fluid,
            displs: offsets(&counts),
            counts,
            fluid_order,
            pattern: None,
            fluid_triples: None,
            host: Vec::new(),
            flops: 0.0,
            fluid_orderings: 0,
        })
    }

    /// Factorise `m`, whose pattern is number `pattern`: numerically only if that pattern is
    /// analysed already (unless `new_analysis`).
    pub fn factorise(&mut self, m: &Matrix, pattern: usize, new_analysis: bool) -> Result<()> {
        let start = std::time::Instant::now();
        let analyse = new_analysis || self.pattern != Some(pattern);
        match analyse {
            false => self.read_values(m)?,
            true => self.analyse(m, pattern)?, // reads the values too
        }
        let prepared = start.elapsed().as_secs_f64();
        self.flops = self.ldlt.factorise()?;
        tracing::debug!(
            analyse,
            prepare_s = prepared,
            numeric_s = start.elapsed().as_secs_f64() - prepared,
            gflop = self.flops * 1e-9,
            "coupled LDLᵀ"
        );
        Ok(())
    }

    /// Analyse the pattern of `m` in the fixed fluid order with the particle unknowns
    /// inserted (`ordering::with_extras`).
    fn analyse(&mut self, m: &Matrix, pattern: usize) -> Result<()> {
        self.pattern = None;
        let want_fluid = self.fluid_order.get().is_none();
        let rows = self.read_triples(m, want_fluid)?;
        if let Some((deg, adj)) = rows.fluid_graph {
            let start = std::time::Instant::now();
            self.fluid_order.set(self.order_fluid(&deg, &adj)?);
            self.fluid_orderings += 1;
            let unknowns = self.fluid;
            let ordering_s = start.elapsed().as_secs_f64();
            tracing::debug!(unknowns, ordering_s, "nested dissection of the fluid");
        }
        let deg = gather_to_root(self.world, &rows.extra_deg);
        let adj = gather_to_root(self.world, &rows.extra_adj);
        let position = match (self.world.rank(), self.fluid_order.get()) {
            (0, Some(fluid)) => {
                let mut neighbours = Vec::with_capacity(deg.len());
                let mut at = 0;
                for &d in &deg {
                    neighbours.push(adj[at..at + d as usize].to_vec());
                    at += d as usize;
                }
                Some(with_extras(fluid, &neighbours))
            }
            _ => None,
        };
        let start = std::time::Instant::now();
        self.ldlt
            .analyse(self.n, rows.triples, position.as_deref())?;
        let mumps_analysis_s = start.elapsed().as_secs_f64();
        tracing::debug!(mumps_analysis_s, "pattern analysed");
        self.pattern = Some(pattern);
        Ok(())
    }

    /// This rank's lower-triangle triples of `m` (1-based), the particle rows' neighbours and,
    /// if `want_fluid`, the fluid graph. The fluid rows' triples are kept from the last
    /// analysis when there was one (`fluid_triples`).
    fn read_triples(&mut self, m: &Matrix, want_fluid: bool) -> Result<RowsRead> {
        let nf = self.fluid;
        let Triples {
            mut rows,
            mut cols,
            mut values,
        } = match self.fluid_triples {
            Some(k) if !want_fluid => {
                let mut t = self.ldlt.take_triples();
                t.rows.truncate(k);
                t.cols.truncate(k);
                t.values.truncate(k);
                t
            }
            _ => Triples::default(),
        };
        let first = if rows.is_empty() { 0 } else { nf };
        let (mut fluid_deg, mut fluid_adj) = (Vec::new(), Vec::new());
        let (mut extra_deg, mut extra_adj) = (Vec::new(), Vec::new());
        let mut fluid_triples = None;
        m.for_each_row_from(first, |row, cs, vs| {
            if row >= nf && fluid_triples.is_none() {
                fluid_triples = Some(rows.len());
            }
            for (&c, &v) in cs.iter().zip(vs).filter(|(&c, _)| c as usize <= row) {
                rows.push(row as i32 + 1);
                cols.push(c + 1);
                values.push(v);
            }
            if row >= nf {
                extra_deg.push(cs.len() as i32);
                extra_adj.extend_from_slice(cs);
            } else if want_fluid {
                let before = fluid_adj.len();
                let fluid_cols = cs
                    .iter()
                    .filter(|&&c| (c as usize) < nf && c as usize != row);
                fluid_adj.extend(fluid_cols);
                fluid_deg.push((fluid_adj.len() - before) as i32);
            }
        })?;
        // A rank without particle rows holds fluid triples only.
        self.fluid_triples = Some(fluid_triples.unwrap_or(rows.len()));
        Ok(RowsRead {
            triples: Triples { rows, cols, values },
            extra_deg,
            extra_adj,
            fluid_graph: want_fluid.then_some((fluid_deg, fluid_adj)),
        })
    }

    /// The nested-dissection order of the fluid graph (this rank's rows: `deg` neighbours
    /// each, listed in `adj`), computed on rank 0 (empty elsewhere). A METIS failure is
    /// broadcast, so every rank returns it (collective).
    fn order_fluid(&self, deg: &[i32], adj: &[i32]) -> Result<Vec<usize>> {
        // Rows arrive in rank order, which is row order.
        let deg = gather_to_root(self.world, deg);
        let adj = gather_to_root(self.world, adj);
        let mut order = Ok(Vec::new());
        if self.world.rank() == 0 {
            let mut xadj = Vec::with_capacity(deg.len() + 1);
            xadj.push(0);
            for d in &deg {
                xadj.push(xadj.last().unwrap() + d);
            }
            order = nested_dissection(&xadj, &adj);
        }
        let mut code = order.as_ref().map_or_else(|e| e.code, |_| 0);
        self.world.process_at_rank(0).broadcast_into(&mut code);
        match (order, code) {
            (Ok(o), 0) => Ok(o),
            _ => Err(PetscError::Call {
                code,
                call: "METIS_NodeND",
                message: format!("METIS failed to order the {} fluid unknowns", self.fluid),
            }),
        }
    }

    /// Copy `m`'s values into the analysed triples (the same lower-triangle entries in the
    /// same order: the pattern is unchanged). Only the particle rows' values change; the
    /// fluid rows' stay as the analysis read them.
    fn read_values(&mut self, m: &Matrix) -> Result<()> {
        let first = self.fluid_triples.expect("read_values after an analysis");
        let values = self.ldlt.values_mut();
        let mut k = first;
        m.for_each_row_from(self.fluid, |row, cs, vs| {
            for (_, &v) in cs.iter().zip(vs).filter(|(&c, _)| c as usize <= row) {
                values[k] = v;
                k += 1;
            }
        })?;
        assert_eq!(
            k,
            values.len(),
            "the matrix changed pattern without a new analysis"
        );
        Ok(())
    }
}

/// What `FixedOrderLdlt::read_triples` read from a matrix.
struct RowsRead {
    /// This rank's lower-triangle triples (1-based rows, columns; values).
    triples: Triples,
    /// Per particle row of this rank: its entry count, and all their columns.
    extra_deg: Vec<i32>,
    extra_adj: Vec<i32>,
    /// The fluid graph (degrees, neighbours) of this rank's fluid rows, if asked for.
    fluid_graph: Option<(Vec<i32>, Vec<i32>)>,
}

impl LinearMap for FixedOrderLdlt<'_> {
    /// y = (LDLᵀ)⁻¹ x: gather x on rank 0, solve there and on the MUMPS ranks, scatter back.
    fn apply(&mut self, x: &[f64], y: &mut [f64]) -> Result<()> {
        let root = self.world.process_at_rank(0);
        if self.world.rank() == 0 {
            self.host.resize(self.n, 0.0);
            let mut part =
                PartitionMut::new(&mut self.host[..], &self.counts[..], &self.displs[..]);
            root.gather_varcount_into_root(x, &mut part);
            self.ldlt.solve(&mut self.host)?;
            let part = Partition::new(&self.host[..], &self.counts[..], &self.displs[..]);
            root.scatter_varcount_into_root(&part, y);
        } else {
            root.gather_varcount_into(x);
            self.ldlt.solve(&mut [])?;
            root.scatter_varcount_into(y);
        }
        Ok(())
    }
}
