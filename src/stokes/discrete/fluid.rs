//! The fixed fluid blocks of the Stokes system, [A Bᵀ; B 0] (eqs. 33–34 without the
//! particles): assembled once per run, since the mesh never moves. Prescribed velocity rows
//! and the pinned pressure are eliminated symmetrically (their rows keep a positive
//! diagonal), and a non-zero prescribed velocity g moves to the right-hand side as the
//! lifting -K_{:,D} g, fixed for the run too.
use super::dofs::StokesDofs;
use crate::fem::geometry::for_each_point;
use crate::fem::stokes::{StokesElement, NP, NU};
use crate::mesh::{numbering::Distribution, Mesh};
use crate::petsc::{Matrix, Petsc, Result, Vector};

/// Unknowns per element: 18 velocities, 4 pressures.
const NE: usize = NU + NP;

/// Global indices of a cell's 22 unknowns and a flag per unknown for "eliminated" (no-slip
/// velocity, pinned pressure).
fn cell_indices(dofs: &StokesDofs, c: usize, cell: &[usize; 9]) -> ([i32; NE], [bool; NE]) {
    let mut idx = [0i32; NE];
    let mut fixed = [false; NE];
    for a in 0..9 {
        for k in 0..2 {
            idx[2 * a + k] = dofs.vel[cell[a]][k];
            fixed[2 * a + k] = dofs.boundary.prescribed[cell[a]];
        }
    }
    for (q, g) in dofs.cell_pressure(c, cell).into_iter().enumerate() {
        idx[NU + q] = g;
        fixed[NU + q] = dofs.is_pinned(g);
    }
    (idx, fixed)
}

/// Split sorted column indices into (in this rank's rows, elsewhere) counts.
fn count_split(cols: &[i32], mine: std::ops::Range<usize>) -> (i32, i32) {
    let d = cols
        .iter()
        .filter(|&&g| mine.contains(&(g as usize)))
        .count();
    (d as i32, (cols.len() - d) as i32)
}

/// Exact non-zeros per owned fluid row (diagonal block = this rank's rows of the coupled
/// system, off-diagonal = the rest). Velocity rows couple to the free velocities and
/// pressures of every cell around their node; a pressure row to the free velocities of the
/// cells that use it, plus its own (zero) diagonal, which PETSc stores.
fn fluid_sparsity(mesh: &Mesh, dist: &Distribution, dofs: &StokesDofs) -> (Vec<i32>, Vec<i32>) {
    let (lo, hi) = dofs.my_fluid_range();
    let (mine_lo, mine_hi) = dofs.my_range();
    let (ptr, cells) = mesh.node_cells();
    let mut d = vec![0i32; hi - lo];
    let mut o = vec![0i32; hi - lo];
    let mut cols: Vec<i32> = Vec::with_capacity(128);
    let r = dist.rank as usize;
    for &n in &dist.natural_of[dist.offsets[r]..dist.offsets[r + 1]] {
        let around = &cells[ptr[n]..ptr[n + 1]];
        let collect = |cols: &mut Vec<i32>, pressure: Option<i32>| {
            cols.clear();
            for &c in around {
                let (idx, fixed) = cell_indices(dofs, c, &mesh.cells[c]);
                if let Some(g) = pressure {
                    if !idx[NU..].contains(&g) {
                        continue;
                    }
                    cols.extend((0..NU).filter(|&j| !fixed[j]).map(|j| idx[j]));
                    cols.push(g);
                } else {
                    cols.extend((0..NE).filter(|&j| !fixed[j]).map(|j| idx[j]));
                }
            }
            cols.sort_unstable();
            cols.dedup();
        };
        collect(&mut cols, None);
        let vel_counts = if dofs.boundary.prescribed[n] {
            (1, 0)
        } else {
            count_split(&cols, mine_lo..mine_hi)
        };
        for k in 0..2 {
            let row = dofs.vel[n][k] as usize - lo;
            (d[row], o[row]) = vel_counts;
        }
        for g in [dofs.pres[n], dofs.pres_inside[n]]
            .into_iter()
            .filter(|&g| g >= 0)
        {
            let row = g as usize - lo;
            (d[row], o[row]) = if dofs.is_pinned(g) {
                (1, 0)
            } else {
                collect(&mut cols, Some(g));
                count_split(&cols, mine_lo..mine_hi)
            };
        }
    }
    (d, o)
}

/// The assembled fluid operator and the pressure mass matrix (for Schur preconditioning).
pub struct FluidBlocks<'p> {
    /// [A Bᵀ; B 0] on the fluid unknowns, laid out as the coupled system's fluid rows.
    pub operator: Matrix<'p>,
}

impl<'p> FluidBlocks<'p> {
    /// Integrate and assemble the fixed blocks with viscosity `eta` (once per run).
    pub fn assemble(
        petsc: &'p Petsc<'_>,
        mesh: &Mesh,
        dist: &Distribution,
        dofs: &StokesDofs,
        eta: f64,
    ) -> Result<Self> {
        let (d, o) = fluid_sparsity(mesh, dist, dofs);
        let (lo, hi) = dofs.my_fluid_range();
        let operator = Matrix::aij(petsc, hi - lo, &d, &o)?;
        let mut block = [[0.0; NE]; NE];
        for &c in &dist.my_cells {
            let e = element(mesh, dofs, c, eta);
            let (idx, fixed) = cell_indices(dofs, c, &mesh.cells[c]);
            fill_block(&mut block, &e, &fixed);
            operator.add_block(&idx, &idx, block.as_flattened())?;
        }
        operator.assemble()?;
        Ok(FluidBlocks { operator })
    }
}

/// The element blocks of cell `c` in the boundary's viscous form.
pub(super) fn element(mesh: &Mesh, dofs: &StokesDofs, c: usize, eta: f64) -> StokesElement {
    let coords = mesh.cells[c].map(|n| mesh.nodes[n]);
    let mut e = StokesElement::zero();
    for_each_point(&coords, 1, |p| e.add_point(p, eta, dofs.boundary.form));
    e
}

/// The lifting of the prescribed velocity g into the coupled right-hand side layout of
/// `like`: -K_{i,D} g on the free rows i, and diag(K)_i g_i on the prescribed rows (their
/// diagonal is the sum of the elements' A_ii, see `fill_block`), so the solve returns g
/// there. None if every prescribed velocity is zero. Collective.
pub fn boundary_lift<'p>(
    mesh: &Mesh,
    dist: &Distribution,
    dofs: &StokesDofs,
    eta: f64,
    like: &Vector<'p>,
) -> Result<Option<Vector<'p>>> {
    let b = &dofs.boundary;
    if !b.is_inhomogeneous() {
        return Ok(None);
    }
    let lift = like.duplicate()?;
    lift.set_all(0.0)?;
    for &c in &dist.my_cells {
        let cell = mesh.cells[c];
        if cell
            .iter()
            .all(|&n| !b.prescribed[n] || b.value[n] == [0.0; 2])
        {
            continue;
        }
        let e = element(mesh, dofs, c, eta);
        let (idx, fixed) = cell_indices(dofs, c, &cell);
        let g: [f64; NU] = std::array::from_fn(|j| match fixed[j] {
            true => b.value[cell[j / 2]][j % 2],
            false => 0.0,
        });
        let mut f = [0.0; NE];
        for i in 0..NE {
            f[i] = match (fixed[i], i < NU) {
                (true, true) => e.a[i][i] * g[i],
                (true, false) => 0.0,
                (false, true) => -(0..NU).map(|j| e.a[i][j] * g[j]).sum::<f64>(),
                (false, false) => -(0..NU).map(|j| e.b[i - NU][j] * g[j]).sum::<f64>(),
            };
        }
        lift.add_values(&idx, &f)?;
    }
    lift.assemble()?;
    Ok(Some(lift))
}

/// Dense [A Bᵀ; B 0] of one cell with eliminated unknowns: their rows and columns zeroed,
/// a positive diagonal kept (A_ii for velocity, M_p,ii for the pinned pressure).
fn fill_block(block: &mut [[f64; NE]; NE], e: &StokesElement, fixed: &[bool; NE]) {
    for i in 0..NE {
        for j in 0..NE {
            block[i][j] = match (i < NU, j < NU) {
                (true, true) => e.a[i][j],
                (true, false) => e.b[j - NU][i],
                (false, true) => e.b[i - NU][j],
                (false, false) => 0.0,
            };
            if (fixed[i] || fixed[j]) && i != j {
                block[i][j] = 0.0;
            }
        }
        if fixed[i] && i >= NU {
            block[i][i] = e.mp[i - NU][i - NU];
        }
    }
}
