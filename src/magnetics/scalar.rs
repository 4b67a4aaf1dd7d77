//! A distributed Q2 scalar diffusion problem -∇·(κ∇u) = f with u = g on fixed nodes: the
//! magnetostatic equation (eq. 9/31) in its general form, also used by the convergence tests.
//! Each rank assembles only its own cells into an MPIAIJ matrix with exact preallocation.
use crate::fem::geometry::for_each_point;
use crate::fem::poisson::ElementSystem;
use crate::fem::{Point, NN};
use crate::mesh::{coarse::VertexSpace, numbering::Distribution, Mesh};
use crate::petsc::{Gather, Ksp, KspDefaults, Matrix, Petsc, Result, SolveStats, Vector};

/// Coefficients of one assembly: κ and f at a point, and the quadrature sub-division per cell.
pub trait Coefficients {
    /// (κ(x), f(x)) at the quadrature point `p`.
    fn at(&self, p: &Point) -> (f64, f64);
    /// Sub-squares per direction for the cell with nodes `coords` (1 = plain 3×3 Gauss).
    fn subdivisions(&self, _coords: &[[f64; 2]; NN]) -> usize {
        1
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
    /// Q2 ← Q1 interpolation of the two-level preconditioner (held for the solver's life).
    _interpolation: Option<Matrix<'p>>,
}

/// Make `ksp`'s preconditioner two-level: the Q1 vertex space of the same mesh as the coarse
/// level (`mesh::coarse`), solved by one BoomerAMG cycle, under the fine-level smoother.
fn two_level<'p>(
    petsc: &'p Petsc<'_>,
    ksp: &Ksp<'p>,
    mesh: &Mesh,
    dist: &Distribution,
    fixed: &[bool],
) -> Result<Matrix<'p>> {
    let space = VertexSpace::new(mesh, dist);
    let rows = space.interpolation_rows(mesh, dist, fixed);
    let (d_nnz, o_nnz) = space.row_sparsity(dist.rank, &rows);
    let p = Matrix::aij_rect(
        petsc,
        dist.owned_len(),
        space.owned_len(dist.rank),
        &d_nnz,
        &o_nnz,
    )?;
    for (row, cols) in &rows {
        let (c, w): (Vec<i32>, Vec<f64>) = cols.iter().copied().unzip();
        p.add_block(&[*row], &c, &w)?;
    }
    p.assemble()?;
    ksp.set_two_level(&p, "hypre")?;
    Ok(p)
}

impl<'p> ScalarSystem<'p> {
    /// Set up the pattern (exact preallocation, `fixed` rows/columns eliminated) and a solver
    /// with options prefix `prefix` and `defaults`, overridable from the options database.
    pub fn new(
        petsc: &'p Petsc<'_>,
        mesh: &Mesh,
        dist: &Distribution,
        fixed: Vec<bool>,
        prefix: &str,
        defaults: &KspDefaults,
    ) -> Result<Self> {
        let (d_nnz, o_nnz) = dist.row_sparsity(mesh, &fixed);
        let matrix = Matrix::aij(petsc, dist.owned_len(), &d_nnz, &o_nnz)?;
        matrix.set_symmetric()?;
        // Values change every step (μ_r moves with the particles); the pattern must not.
        matrix.keep_zero_entries()?;
        let rhs = Vector::mpi(petsc, dist.owned_len())?;
        let solution = rhs.duplicate()?;
        let ghosts = Gather::new(petsc, &solution, &dist.local_petsc_indices())?;
        let ksp = Ksp::new(petsc, prefix, defaults)?;
        let interpolation = match defaults.pc_type {
            "mg" => Some(two_level(petsc, &ksp, mesh, dist, &fixed)?),
            _ => None,
        };
        ksp.set_operator(&matrix)?;
        ksp.set_initial_guess_nonzero(true)?;
        let cell_rows = dist
            .my_cells
            .iter()
            .map(|&c| mesh.cells[c].map(|n| dist.petsc_of[n]))
            .collect();
        Ok(ScalarSystem {
            matrix,
            rhs,
            solution,
            ksp,
            ghosts,
            fixed,
            cell_rows,
            _interpolation: interpolation,
        })
    }

    /// Assemble K and F over this rank's cells with coefficients `coef` and Dirichlet data
    /// `g(x)` on the fixed nodes.
    pub fn assemble(
        &mut self,
        mesh: &Mesh,
        dist: &Distribution,
        coef: &impl Coefficients,
        g: impl Fn([f64; 2]) -> f64,
    ) -> Result<()> {
        self.matrix.zero()?;
        self.rhs.set_all(0.0)?;
        for (lc, &c) in dist.my_cells.iter().enumerate() {
            let nodes = mesh.cells[c];
            let coords = nodes.map(|n| mesh.nodes[n]);
            let mut e = ElementSystem::zero();
            for_each_point(&coords, coef.subdivisions(&coords), |p| {
                let (kappa, f) = coef.at(p);
                e.add_diffusion(p, kappa, f);
            });
            let fixed = nodes.map(|n| self.fixed[n]);
            if fixed.iter().any(|&f| f) {
                let gv = std::array::from_fn(|a| if fixed[a] { g(coords[a]) } else { 0.0 });
                e.apply_dirichlet(&fixed, &gv);
            }
            let rows = &self.cell_rows[lc];
            // Eliminated rows and columns are skipped by PETSc through index -1; a fixed row
            // gets only its diagonal, added on its own.
            let free = std::array::from_fn::<i32, NN, _>(|a| if fixed[a] { -1 } else { rows[a] });
            self.matrix.add_block(&free, &free, e.k.as_flattened())?;
            for a in (0..NN).filter(|&a| fixed[a]) {
                self.matrix
                    .add_block(&rows[a..=a], &rows[a..=a], &[e.k[a][a]])?;
            }
            self.rhs.add_values(rows, &e.f)?;
        }
        self.matrix.assemble()?;
        self.rhs.assemble()
    }

    /// Solve (warm-started from the previous solution) and refresh the ghost values.
    pub fn solve(&mut self) -> Result<SolveStats> {
        let stats = self.ksp.solve(&self.rhs, &mut self.solution)?;
        self.ghosts.update(&self.solution)?;
        Ok(stats)
    }

    /// Solution values at `dist.local_nodes` (owned and ghost), after [`ScalarSystem::solve`].
    pub fn local_values<R>(&self, f: impl FnOnce(&[f64]) -> R) -> Result<R> {
        self.ghosts.local.read(f)
    }

    /// The distributed solution vector (PETSc order), writable.
    pub fn solution_mut(&mut self) -> &mut Vector<'p> {
        &mut self.solution
    }

    /// The distributed solution vector (PETSc order).
    pub fn solution(&self) -> &Vector<'p> {
        &self.solution
    }
}
