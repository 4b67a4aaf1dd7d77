//! The fixed fluid blocks of the Stokes system, [A Bᵀ; B 0] (eqs. 33–34 without the
//! particles): assembled once per run, since the mesh never moves. No-slip velocity rows and
//! the pinned pressure are eliminated symmetrically (their rows keep a positive diagonal).
use super::dofs::StokesDofs;
use crate::fem::geometry::for_each_point;
use crate::fem::stokes::{StokesElement, NP, NU};
use crate::mesh::{numbering::Distribution, Mesh};
use crate::petsc::{Matrix, Petsc, Result};

/// Unknowns per element: 18 velocities, 4 pressures.
const NE: usize = NU + NP;

/// Global indices of a cell's 22 unknowns, with -1 for eliminated ones (PETSc skips them)
/// and a flag per unknown for "eliminated".
fn cell_indices(dofs: &StokesDofs, cell: &[usize; 9]) -> ([i32; NE], [bool; NE]) {
    let mut idx = [0i32; NE];
    let mut fixed = [false; NE];
    for a in 0..9 {
        for c in 0..2 {
            idx[2 * a + c] = dofs.vel[cell[a]][c];
            fixed[2 * a + c] = dofs.wall[cell[a]];
        }
    }
    for q in 0..NP {
        idx[NU + q] = dofs.pres[cell[q]];
        fixed[NU + q] = dofs.pres[cell[q]] == dofs.pinned;
    }
    (idx, fixed)
}

/// Exact non-zeros per owned fluid row (diagonal block = this rank's rows of the coupled
/// system, off-diagonal = the rest).
fn fluid_sparsity(mesh: &Mesh, dist: &Distribution, dofs: &StokesDofs) -> (Vec<i32>, Vec<i32>) {
    let (lo, hi) = dofs.my_fluid_range();
    let (mine_lo, mine_hi) = dofs.my_range();
    let (ptr, cells) = mesh.node_cells();
    let mut d = vec![0i32; hi - lo];
    let mut o = vec![0i32; hi - lo];
    let mut cols: Vec<i32> = Vec::with_capacity(128);
    let r = dist.rank as usize;
    for &n in &dist.natural_of[dist.offsets[r]..dist.offsets[r + 1]] {
        cols.clear();
        for &c in &cells[ptr[n]..ptr[n + 1]] {
            let (idx, fixed) = cell_indices(dofs, &mesh.cells[c]);
            cols.extend((0..NE).filter(|&j| !fixed[j]).map(|j| idx[j]));
        }
        cols.sort_unstable();
        cols.dedup();
        let (nd, no) = cols.iter().fold((0, 0), |(a, b), &g| {
            if (mine_lo..mine_hi).contains(&(g as usize)) {
                (a + 1, b)
            } else {
                (a, b + 1)
            }
        });
        let vel_fixed = dofs.wall[n];
        let p_fixed = dofs.pres[n] == dofs.pinned;
        // Velocity rows couple to free velocities and pressures; a pressure row only to
        // velocities (its pressure-pressure block is zero).
        let nvel_cols = cols
            .iter()
            .filter(|&&g| !dofs.is_pressure(g as usize))
            .count() as i32;
        let nvel_d = cols
            .iter()
            .filter(|&&g| {
                !dofs.is_pressure(g as usize) && (mine_lo..mine_hi).contains(&(g as usize))
            })
            .count() as i32;
        for c in 0..2 {
            let row = dofs.vel[n][c] as usize - lo;
            (d[row], o[row]) = if vel_fixed { (1, 0) } else { (nd, no) };
        }
        if dofs.pres[n] >= 0 {
            let row = dofs.pres[n] as usize - lo;
            // PETSc stores the (zero) pressure diagonal: ADD of an exact zero is ignored only
            // off the diagonal.
            (d[row], o[row]) = if p_fixed {
                (1, 0)
            } else {
                (nvel_d + 1, nvel_cols - nvel_d)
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
            let cell = mesh.cells[c];
            let coords = cell.map(|n| mesh.nodes[n]);
            let mut e = StokesElement::zero();
            for_each_point(&coords, 1, |p| e.add_point(p, eta));
            let (idx, fixed) = cell_indices(dofs, &cell);
            fill_block(&mut block, &e, &fixed);
            operator.add_block(&idx, &idx, block.as_flattened())?;
        }
        operator.assemble()?;
        Ok(FluidBlocks { operator })
    }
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
