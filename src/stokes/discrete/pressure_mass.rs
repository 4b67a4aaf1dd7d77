//! The scaled pressure mass matrix -M_p/η, spectrally equivalent to the Schur complement
//! B A⁻¹ Bᵀ of the fluid operator (the standard Stokes result): the pressure block of the
//! iterative fluid solve's preconditioner (`solver::ring_schur::fluid`).
use super::dofs::StokesDofs;
use crate::fem::geometry::for_each_point;
use crate::fem::stokes::{StokesElement, NP};
use crate::mesh::{numbering::Distribution, Mesh};
use crate::petsc::{Matrix, Petsc, Result};
use std::collections::HashMap;

/// Numbering of the pressures alone (the "p" field of the fluid operator K = [A Bᵀ; B 0]):
/// each rank's own pressures, in rank order.
#[derive(Debug, Clone)]
pub struct PressureLayout {
    /// First pressure index of each rank, length size + 1.
    offsets: Vec<usize>,
    /// First pressure (coupled numbering) of each rank.
    p_first: Vec<usize>,
}

impl PressureLayout {
    pub fn new(dofs: &StokesDofs) -> Self {
        let mut offsets = vec![0usize; dofs.size + 1];
        let mut p_first = vec![0usize; dofs.size];
        for r in 0..dofs.size {
            p_first[r] = dofs.fluid_offsets[r] + 2 * dofs.owned_nodes[r];
            offsets[r + 1] = offsets[r] + dofs.fluid_offsets[r + 1] - p_first[r];
        }
        PressureLayout { offsets, p_first }
    }

    /// Index of the pressure `g` of the coupled numbering.
    pub fn index(&self, dofs: &StokesDofs, g: i32) -> i32 {
        let g = g as usize;
        let r = dofs.fluid_offsets.partition_point(|&s| s <= g) - 1;
        (self.offsets[r] + g - self.p_first[r]) as i32
    }

    /// Local size on `rank`.
    pub fn local_len(&self, rank: usize) -> usize {
        self.offsets[rank + 1] - self.offsets[rank]
    }
}

/// The scaled pressure mass matrix -M_p/η in `layout` (assembled once per run).
pub fn pressure_mass<'p>(
    petsc: &'p Petsc<'_>,
    mesh: &Mesh,
    dist: &Distribution,
    dofs: &StokesDofs,
    layout: &PressureLayout,
    eta: f64,
) -> Result<Matrix<'p>> {
    let local = layout.local_len(dofs.rank);
    let (lo, hi) = (layout.offsets[dofs.rank], layout.offsets[dofs.rank + 1]);
    // Pattern: pressures of the cells sharing a vertex (at most 9 for Q1, doubled at a split).
    let (ptr, cells) = mesh.node_cells();
    let mut rows: HashMap<i32, Vec<i32>> = HashMap::new();
    let r = dist.rank as usize;
    for &n in &dist.natural_of[dist.offsets[r]..dist.offsets[r + 1]] {
        for &c in &cells[ptr[n]..ptr[n + 1]] {
            let ps = dofs.cell_pressure(c, &mesh.cells[c]);
            for &g in ps
                .iter()
                .filter(|&&g| dofs.pres[n] == g || dofs.pres_inside[n] == g)
            {
                let cols = rows.entry(layout.index(dofs, g)).or_default();
                cols.extend(ps.iter().map(|&h| layout.index(dofs, h)));
            }
        }
    }
    let (mut d, mut o) = (vec![0i32; local], vec![0i32; local]);
    for (row, cols) in rows.iter_mut() {
        cols.sort_unstable();
        cols.dedup();
        let nd = cols
            .iter()
            .filter(|&&c| (lo..hi).contains(&(c as usize)))
            .count();
        d[*row as usize - lo] = nd as i32;
        o[*row as usize - lo] = (cols.len() - nd) as i32;
    }
    let m = Matrix::aij(petsc, local, &d, &o)?;
    for &c in &dist.my_cells {
        let cell = mesh.cells[c];
        let coords = cell.map(|n| mesh.nodes[n]);
        let mut e = StokesElement::zero();
        for_each_point(&coords, 1, |p| e.add_point(p, eta, dofs.boundary.form));
        let ps = dofs.cell_pressure(c, &cell);
        let idx = ps.map(|g| layout.index(dofs, g));
        let mut block = [[0.0; NP]; NP];
        for i in 0..NP {
            for j in 0..NP {
                // Pinned pressures keep their (positive) diagonal, as in the operator.
                block[i][j] = match (dofs.is_pinned(ps[i]), dofs.is_pinned(ps[j])) {
                    (false, false) => -e.mp[i][j],
                    _ if i == j => e.mp[i][i],
                    _ => 0.0,
                };
            }
        }
        m.add_block(&idx, &idx, block.as_flattened())?;
    }
    m.assemble()?;
    Ok(m)
}
