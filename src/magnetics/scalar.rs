//! A distributed Q2 scalar diffusion problem -∇·(κ∇u) = f with u = g on fixed nodes: the
//! magnetostatic equation (eq. 9/31) in its general form, also used by the convergence tests.
//! Each rank assembles only its own cells, into an MPIAIJ matrix whose coordinate (COO) pattern
//! is fixed at set-up, and the solver's default preconditioner is two-level (`mesh::coarse`).
use super::guess::SolutionHistory;
use crate::fem::geometry::for_each_point;
use crate::fem::poisson::ElementSystem;
use crate::fem::{Point, NN};
use crate::mesh::coarse::{cell_interpolation, galerkin_block, VertexSpace, CORNERS};
use crate::mesh::{numbering::Distribution, Mesh};
use crate::petsc::{Gather, Ksp, KspDefaults, Matrix, Petsc, Result, SolveStats, Vector};

/// Coefficients of one assembly: κ and f at a point, and the quadrature sub-division per cell.
pub trait Coefficients {
    /// (κ(x), f(x)) at the quadrature point `p`.
    fn at(&self, p: &Point) -> (f64, f64);
    /// The same in the local cell `cell` (`dist.my_cells` order), for a κ that depends on the
    /// last solution there (a saturating material's secant permeability).
    fn at_cell(&self, _cell: usize, p: &Point) -> (f64, f64) {
        self.at(p)
    }
    /// An anisotropic κ at `p` in the local cell `cell`, where it replaces `at_cell`'s scalar
    /// (the smoothed interface of `Permeability::smoothed_reluctivity`); None: isotropic.
    fn tensor_at_cell(&self, _cell: usize, _p: &Point) -> Option<[[f64; 2]; 2]> {
        None
    }
    /// Sub-squares per direction for the cell with nodes `coords` (1 = plain 3×3 Gauss).
    fn subdivisions(&self, _coords: &[[f64; 2]; NN]) -> usize {
        1
    }
    /// True if in the cell with nodes `coords` κ takes the problem's background value, the
    /// same in every assembly, and f = 0: such a cell's element matrix, once computed, is
    /// kept while the cell stays in the background (the fluid cells away from the particles
    /// in the magnetic problem). False (the default) recomputes the cell every time.
    fn background(&self, _coords: &[[f64; 2]; NN]) -> bool {
        false
    }
}

/// Matrix, vectors and solver of one scalar problem on one distributed mesh.
pub struct ScalarSystem<'p> {
    matrix: Matrix<'p>,
    rhs: Vector<'p>,
    solution: Vector<'p>,
    ksp: Ksp<'p>,
    ghosts: Gather<'p>,
    fixed: Vec<bool>,
    /// PETSc indices of each local cell's nodes, cached for assembly.
    cell_rows: Vec<[i32; NN]>,
    /// This assembly's matrix values, [`CELL_SLOTS`] per local cell (`coordinate_pattern`).
    values: Vec<f64>,
    /// The coarse level of the two-level preconditioner, if it is the one in use.
    coarse: Option<CoarseLevel<'p>>,
    /// The earlier solutions the initial guess is projected on (`guess`).
    history: SolutionHistory<'p>,
    /// Per local cell: its slots hold a background element matrix (`Coefficients::background`)
    /// from an earlier assembly, valid while it stays in the background.
    kept: Vec<bool>,
}

/// Solutions the initial guess is projected on (`-{prefix}guess_history`, 0: the plain warm
/// start from the last solution). Two hold a rotating field's new direction and the linear
/// extrapolation of the particles' motion (iterations saved: docs/performance.md).
pub const GUESS_HISTORY: usize = 2;

/// The coarse (Q1) level of the two-level preconditioner: the interpolation P and the Galerkin
/// operator Pᵀ A P, assembled cell by cell beside A (`coarse::galerkin_block`) into a fixed
/// COO pattern. PCMG holds its own references; these owners release ours.
struct CoarseLevel<'p> {
    _interpolation: Matrix<'p>,
    matrix: Matrix<'p>,
    /// This assembly's values, [`CORNERS`]² per local cell.
    values: Vec<f64>,
}

/// Matrix entries per cell in the coordinate pattern: the 9×9 element block, then one
/// diagonal entry per node.
const CELL_SLOTS: usize = NN * NN + NN;

/// The matrix pattern as coordinate entries, [`CELL_SLOTS`] per cell: the element block with
/// every row and column of a fixed node (`fixed(petsc index)`) ignored (-1), then the diagonal
/// of each fixed node (its only entry: Dirichlet rows are eliminated symmetrically) or an
/// ignored slot. Assembly then writes each cell's values into its slots, with no search.
fn coordinate_pattern(cells: &[[i32; NN]], fixed: impl Fn(i32) -> bool) -> (Vec<i32>, Vec<i32>) {
    let mut rows = Vec::with_capacity(cells.len() * CELL_SLOTS);
    let mut cols = Vec::with_capacity(cells.len() * CELL_SLOTS);
    for cell in cells {
        let free = cell.map(|r| if fixed(r) { -1 } else { r });
        for &r in &free {
            rows.extend(std::iter::repeat_n(r, NN));
            cols.extend(free);
        }
        for &r in cell {
            let d = if fixed(r) { r } else { -1 };
            rows.push(d);
            cols.push(d);
        }
    }
    (rows, cols)
}

/// `len` zeros written now, at set-up: `vec![0.0; len]` maps zero pages lazily, and the
/// first assembly would then pay the page faults.
fn touched_zeros(len: usize) -> Vec<f64> {
    let mut v = Vec::with_capacity(len);
    v.resize(len, 0.0);
    v
}

/// The coarse pattern, [`CORNERS`]² entries per local cell of `dist`: the 4×4 block of its
/// corners' coarse indices in `space`, a coupling to a `fixed` corner ignored (-1) and a fixed
/// corner's diagonal kept, as in Pᵀ A P (`mesh::coarse`).
fn coarse_pattern(
    space: &VertexSpace,
    mesh: &Mesh,
    dist: &Distribution,
    fixed: &[bool],
) -> (Vec<i32>, Vec<i32>) {
    let mut rows = Vec::with_capacity(dist.my_cells.len() * CORNERS * CORNERS);
    let mut cols = Vec::with_capacity(dist.my_cells.len() * CORNERS * CORNERS);
    for &c in &dist.my_cells {
        let corners = &mesh.cells[c][..CORNERS];
        for &u in corners {
            for &v in corners {
                let kept = u == v || !(fixed[u] || fixed[v]);
                rows.push(if kept { space.coarse_of[u] } else { -1 });
                cols.push(if kept { space.coarse_of[v] } else { -1 });
            }
        }
    }
    (rows, cols)
}

impl<'p> CoarseLevel<'p> {
    /// Make `ksp`'s preconditioner two-level: the Q1 vertex space of the same mesh as the
    /// coarse level (`mesh::coarse`), solved by one BoomerAMG cycle, under the fine smoother.
    fn new(
        petsc: &'p Petsc<'_>,
        ksp: &Ksp<'p>,
        mesh: &Mesh,
        dist: &Distribution,
        fixed: &[bool],
    ) -> Result<Self> {
        let space = VertexSpace::new(mesh, dist);
        let rows = space.interpolation_rows(mesh, dist, fixed);
        let (d_nnz, o_nnz) = space.row_sparsity(dist.rank, &rows);
        let coarse_len = space.owned_len(dist.rank);
        let p = Matrix::aij_rect(petsc, dist.owned_len(), coarse_len, &d_nnz, &o_nnz)?;
        for (row, cols) in &rows {
            let (c, w): (Vec<i32>, Vec<f64>) = cols.iter().copied().unzip();
            p.add_block(&[*row], &c, &w)?;
        }
        p.assemble()?;
        let (i, j) = coarse_pattern(&space, mesh, dist, fixed);
        let matrix = Matrix::aij_coo(petsc, coarse_len, &i, &j)?;
        matrix.set_spd()?;
        ksp.set_two_level(&p, &matrix, "hypre")?;
        Ok(CoarseLevel {
            _interpolation: p,
            matrix,
            values: touched_zeros(i.len()),
        })
    }

    /// Assemble Pᵀ A P from the fine element matrices `fine` ([`CELL_SLOTS`] per local cell,
    /// the 9×9 block first, as `ScalarSystem::assemble` wrote them); the blocks of cells
    /// not `changed` since the last assembly are kept.
    fn assemble(
        &mut self,
        mesh: &Mesh,
        dist: &Distribution,
        fixed: &[bool],
        fine: &[f64],
        changed: &[bool],
    ) -> Result<()> {
        let cells = dist.my_cells.iter().zip(fine.chunks_exact(CELL_SLOTS));
        let slots = self.values.chunks_exact_mut(CORNERS * CORNERS);
        let cells = cells.zip(slots).zip(changed).filter(|(_, &ch)| ch);
        for (((&c, k), slot), _) in cells {
            let k: [[f64; NN]; NN] =
                std::array::from_fn(|a| std::array::from_fn(|b| k[a * NN + b]));
            let p = cell_interpolation(&mesh.cells[c].map(|n| fixed[n]));
            slot.copy_from_slice(galerkin_block(&k, &p).as_flattened());
        }
        self.matrix.set_values_coo(&self.values)
    }
}

impl<'p> ScalarSystem<'p> {
    /// Set up the pattern (`fixed` rows/columns eliminated) and a solver with options prefix
    /// `prefix` and `defaults`, overridable from the options database.
    pub fn new(
        petsc: &'p Petsc<'_>,
        mesh: &Mesh,
        dist: &Distribution,
        fixed: Vec<bool>,
        prefix: &str,
        defaults: &KspDefaults,
    ) -> Result<Self> {
        let cell_rows: Vec<[i32; NN]> = dist
            .my_cells
            .iter()
            .map(|&c| mesh.cells[c].map(|n| dist.petsc_of[n]))
            .collect();
        let (rows, cols) = coordinate_pattern(&cell_rows, |r| fixed[dist.natural_of[r as usize]]);
        // Values change every step (μ_r moves with the particles); the pattern never does.
        let matrix = Matrix::aij_coo(petsc, dist.owned_len(), &rows, &cols)?;
        // κ > 0 and the Dirichlet rows are eliminated symmetrically with a positive diagonal.
        matrix.set_spd()?;
        let rhs = Vector::mpi(petsc, dist.owned_len())?;
        let solution = rhs.duplicate()?;
        let ghosts = Gather::new(petsc, &solution, &dist.local_petsc_indices())?;
        if defaults.pc_type == "mg" {
            // Five Lanczos steps bound the smoother's spectrum as well as ten did (the same
            // iterations on the peer problem and at μ_r = 1000) for half the set-up.
            let steps = format!("-{prefix}mg_levels_ksp_chebyshev_esteig_steps");
            petsc.default_option(&steps, "5")?;
        }
        let ksp = Ksp::new(petsc, prefix, defaults)?;
        let coarse = match defaults.pc_type {
            "mg" => Some(CoarseLevel::new(petsc, &ksp, mesh, dist, &fixed)?),
            _ => None,
        };
        ksp.set_operator(&matrix)?;
        ksp.set_initial_guess_nonzero(true)?;
        let depth = petsc.option_real(&format!("-{prefix}guess_history"))?;
        let depth = depth.map_or(GUESS_HISTORY, |d| d.max(0.0) as usize);
        Ok(ScalarSystem {
            history: SolutionHistory::new(depth),
            values: touched_zeros(rows.len()),
            matrix,
            rhs,
            solution,
            ksp,
            ghosts,
            fixed,
            cell_rows,
            coarse,
            kept: vec![false; dist.my_cells.len()],
        })
    }

    /// Assemble K and F over this rank's cells with coefficients `coef` and Dirichlet data
    /// `g(x)` on the fixed nodes. A background cell (`Coefficients::background`) without
    /// fixed nodes keeps the element matrix it had, so after the first assembly only the
    /// cells the coefficients moved through and the wall cells (g may change) are
    /// recomputed: O(particle perimeters / h + wall cells) instead of O(cells).
    pub fn assemble(
        &mut self,
        mesh: &Mesh,
        dist: &Distribution,
        coef: &impl Coefficients,
        g: impl Fn([f64; 2]) -> f64,
    ) -> Result<()> {
        self.rhs.set_all(0.0)?;
        let mut changed = vec![false; dist.my_cells.len()];
        let slots = self.values.chunks_exact_mut(CELL_SLOTS);
        for ((lc, &c), slot) in dist.my_cells.iter().enumerate().zip(slots) {
            let nodes = mesh.cells[c];
            let coords = nodes.map(|n| mesh.nodes[n]);
            let fixed = nodes.map(|n| self.fixed[n]);
            let walled = fixed.iter().any(|&f| f);
            let background = coef.background(&coords);
            let kept = std::mem::replace(&mut self.kept[lc], background && !walled);
            if kept && self.kept[lc] {
                continue; // f = 0 here: nothing to add to F either
            }
            changed[lc] = true;
            let mut e = ElementSystem::zero();
            for_each_point(&coords, coef.subdivisions(&coords), |p| {
                let (kappa, f) = coef.at_cell(lc, p);
                match coef.tensor_at_cell(lc, p) {
                    Some(tensor) => e.add_tensor_diffusion(p, &tensor, f),
                    None => e.add_diffusion(p, kappa, f),
                }
            });
            if walled {
                let gv = std::array::from_fn(|a| if fixed[a] { g(coords[a]) } else { 0.0 });
                e.apply_dirichlet(&fixed, &gv);
            }
            // The slots of eliminated rows and columns are ignored (`coordinate_pattern`).
            slot[..NN * NN].copy_from_slice(e.k.as_flattened());
            for a in 0..NN {
                slot[NN * NN + a] = if fixed[a] { e.k[a][a] } else { 0.0 };
            }
            self.rhs.add_values(&self.cell_rows[lc], &e.f)?;
        }
        self.matrix.set_values_coo(&self.values)?;
        if let Some(coarse) = &mut self.coarse {
            coarse.assemble(mesh, dist, &self.fixed, &self.values, &changed)?;
        }
        self.rhs.assemble()
    }

    /// Solve (from the earlier solutions' best combination, `guess`) and refresh the ghost
    /// values.
    pub fn solve(&mut self) -> Result<SolveStats> {
        let basis = (self.history).guess(&self.matrix, &self.rhs, &mut self.solution)?;
        let stats = self.ksp.solve(&self.rhs, &mut self.solution)?;
        tracing::debug!(basis, iterations = stats.iterations, "scalar solve");
        self.ghosts.update(&self.solution)?;
        Ok(stats)
    }

    /// Replace the solution x by previous + ω (x − previous) and refresh the ghost values.
    pub fn relax(&mut self, previous: &Vector<'p>, omega: f64) -> Result<()> {
        self.solution.scale(omega)?;
        self.solution.axpy(1.0 - omega, previous)?;
        self.ghosts.update(&self.solution)
    }

    /// ‖K x − F‖ / ‖F‖ of the assembled system at the current solution x (collective).
    pub fn relative_residual(&self) -> Result<f64> {
        let mut r = self.rhs.duplicate()?;
        self.matrix.mult(&self.solution, &mut r)?;
        r.axpy(-1.0, &self.rhs)?;
        Ok(r.norm2()? / self.rhs.norm2()?.max(f64::MIN_POSITIVE))
    }

    /// Solution values at `dist.local_nodes` (owned and ghost), after [`ScalarSystem::solve`].
    pub fn local_values<R>(&self, f: impl FnOnce(&[f64]) -> R) -> Result<R> {
        self.ghosts.local.read(f)
    }

    /// The distributed solution vector (PETSc order), writable: the next solve starts from
    /// what the caller writes, so the earlier solutions are forgotten.
    pub fn solution_mut(&mut self) -> &mut Vector<'p> {
        self.history.clear();
        &mut self.solution
    }

    /// Write the owned solution entries with `f`, forget the earlier solutions and refresh
    /// the ghost values.
    pub fn set_solution(&mut self, f: impl FnOnce(&mut [f64])) -> Result<()> {
        self.history.clear();
        self.solution.write(f)?;
        self.ghosts.update(&self.solution)
    }

    /// The distributed solution vector (PETSc order).
    pub fn solution(&self) -> &Vector<'p> {
        &self.solution
    }

    /// The earlier solutions the next initial guess uses (`guess`), newest first.
    pub fn history(&self) -> &SolutionHistory<'p> {
        &self.history
    }

    /// The kept earlier solutions, writable (to restore them from a checkpoint).
    pub fn history_mut(&mut self) -> &mut SolutionHistory<'p> {
        &mut self.history
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two cells sharing an edge, nodes 0 and 3 of the first fixed: each cell's slots are its
    /// 9×9 block row by row (a fixed row or column ignored), then its nine diagonals (only the
    /// fixed nodes' kept), the order `assemble` writes the values in.
    #[test]
    fn coordinate_pattern_eliminates_fixed_rows_and_columns() {
        let cells = [
            [0, 1, 2, 3, 4, 5, 6, 7, 8],
            [1, 9, 10, 2, 11, 12, 13, 5, 14],
        ];
        let fixed = |r: i32| r == 0 || r == 3;
        let (rows, cols) = coordinate_pattern(&cells, fixed);
        assert_eq!(rows.len(), 2 * CELL_SLOTS);
        for (c, cell) in cells.iter().enumerate() {
            let free = cell.map(|r| if fixed(r) { -1 } else { r });
            let slot = |k: usize| (rows[c * CELL_SLOTS + k], cols[c * CELL_SLOTS + k]);
            for k in 0..NN * NN {
                assert_eq!(slot(k), (free[k / NN], free[k % NN]), "cell {c}, slot {k}");
            }
            for (a, &r) in cell.iter().enumerate() {
                let d = if fixed(r) { r } else { -1 };
                assert_eq!(slot(NN * NN + a), (d, d), "cell {c}, diagonal {a}");
            }
        }
        let kept = rows
            .iter()
            .zip(&cols)
            .filter(|(r, c)| **r >= 0 && **c >= 0)
            .count();
        assert_eq!(kept, 7 * 7 + 2 + 9 * 9);
    }
}
