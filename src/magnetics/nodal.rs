//! Nodal B for output. B = curl A is discontinuous between cells (and physically across the
//! particle boundary), so nodal values are recovered by averaging: at each node, the
//! area-weighted mean over the cells containing it of curl A evaluated at that node.
use super::field::flux_density;
use crate::fem::geometry::{for_each_point, map_point};
use crate::fem::{q2, NN};
use crate::mesh::{numbering::Distribution, Mesh};
use crate::petsc::{Petsc, Result, Vector};

/// Distributed sums (Σ area·Bx, Σ area·By, Σ area) per node, interleaved (block size 3).
pub fn nodal_flux_density_sums<'p>(
    petsc: &'p Petsc<'_>,
    mesh: &Mesh,
    dist: &Distribution,
    local_a: &[f64],
) -> Result<Vector<'p>> {
    let sums = Vector::mpi(petsc, 3 * dist.owned_len())?;
    let mut idx = [0i32; 3 * NN];
    let mut val = [0.0; 3 * NN];
    for (lc, &c) in dist.my_cells.iter().enumerate() {
        let coords = mesh.cells[c].map(|n| mesh.nodes[n]);
        let a = dist.local_cells[lc].map(|l| local_a[l as usize]);
        let mut area = 0.0;
        for_each_point(&coords, 1, |p| area += p.wdet);
        for (k, &xi) in q2::NODES.iter().enumerate() {
            let b = flux_density(&map_point(&coords, xi, 1.0), &a);
            let row = 3 * dist.petsc_of[mesh.cells[c][k]];
            idx[3 * k..3 * k + 3].copy_from_slice(&[row, row + 1, row + 2]);
            val[3 * k..3 * k + 3].copy_from_slice(&[area * b[0], area * b[1], area]);
        }
        sums.add_values(&idx, &val)?;
    }
    sums.assemble()?;
    Ok(sums)
}

/// Divide gathered sums (natural order, block 3) into nodal B (N×2, row-major).
pub fn finish_nodal_flux_density(sums: &[f64]) -> Vec<f64> {
    sums.chunks(3)
        .flat_map(|s| [s[0] / s[2], s[1] / s[2]])
        .collect()
}
