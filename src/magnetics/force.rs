//! Magnetic force and torque on each particle from the Maxwell stress (eq. 16), as the
//! surface integrals F = ∮ T·n, τ = ∮ r × (T·n) over a contour in the fluid around the
//! particle, written as volume integrals with a cut-off ψ_i (1 on and near particle i, 0 away):
//! F_j = -∫ T : ∇(ψ_i e_j),  τ = -∫ T : ∇(ψ_i e_z × (x - X_i)).
//! ψ_i is the Q2 interpolant of the indicator of the nodes within `reach` of particle i that
//! are closer to it than to any other particle, so ∇ψ_i lives only in fluid cells where T is
//! smooth and T is never differentiated.
use super::field::{all_sum, flux_density};
use super::permeability::Permeability;
use crate::fem::geometry::for_each_point;
use crate::fem::{Point, NN};
use crate::mesh::{numbering::Distribution, Mesh};
use crate::particles::Disk;

/// Nodal value of ψ_i: 1 if the node's nearest particle is i and it lies within `reach`.
pub fn cutoff(perm: &Permeability, i: usize, x: [f64; 2], reach: f64) -> f64 {
    match perm.bins.signed_distance(perm.disks, x, reach) {
        (phi, Some(j)) if j == i && phi <= reach => 1.0,
        _ => 0.0,
    }
}

/// ψ_i at the nodes of `cell`. ψ_i vanishes on the wall: with ψ_i = 1 there the volume
/// integral would drop the wall part of the contour (∮_wall ψ T·n), which near a wall is most
/// of the force (measured: a particle 1 a from the wall, F_y = 14.9 against a drag of 0.23).
pub fn cell_cutoff(
    mesh: &Mesh,
    perm: &Permeability,
    i: usize,
    cell: &[usize; NN],
    reach: f64,
) -> [f64; NN] {
    std::array::from_fn(|k| match mesh.on_wall[cell[k]] {
        true => 0.0,
        false => cutoff(perm, i, mesh.nodes[cell[k]], reach),
    })
}

/// ∇v at `p` for the three cut-off rigid motions v = I_h(ψ w), w = e_x, e_y, e_z × (x - X):
/// nodal values ψ_k w(x_k), so v is in the Q2 velocity space and both the magnetic force here
/// and the hydrodynamic residual (`stokes::traction`) test eq. (33) with the same functions.
/// Entry [slot][a][b] = ∂v_a/∂x_b.
pub fn rigid_test_gradients(
    p: &Point,
    coords: &[[f64; 2]; NN],
    psi: &[f64; NN],
    xc: [f64; 2],
) -> [[[f64; 2]; 2]; 3] {
    let mut gv = [[[0.0; 2]; 2]; 3];
    for k in 0..NN {
        let r = [coords[k][0] - xc[0], coords[k][1] - xc[1]];
        for (slot, w) in [[1.0, 0.0], [0.0, 1.0], [-r[1], r[0]]].iter().enumerate() {
            for a in 0..2 {
                for b in 0..2 {
                    gv[slot][a][b] += psi[k] * w[a] * p.grad[k][b];
                }
            }
        }
    }
    gv
}

/// Call `f(lc, coords, i, psi)` for every local cell `lc` (node coordinates `coords`) and
/// particle i whose cut-off ψ_i (nodal values `psi`, reach 2.5 h) varies in the cell: the
/// cells where ∇ψ_i ≠ 0, the only ones the volume form of a contour integral visits.
pub fn for_each_cutoff_cell(
    mesh: &Mesh,
    dist: &Distribution,
    perm: &Permeability,
    mut f: impl FnMut(usize, &[[f64; 2]; NN], usize, &[f64; NN]),
) {
    let reach = 2.5 * mesh.h;
    let mut near = Vec::new();
    for (lc, &c) in dist.my_cells.iter().enumerate() {
        let cell = mesh.cells[c];
        let coords = cell.map(|n| mesh.nodes[n]);
        near.clear();
        perm.bins
            .for_each_near(coords[8], reach + 1.5 * mesh.h, |i| near.push(i));
        for &i in &near {
            let psi = cell_cutoff(mesh, perm, i, &cell, reach);
            if psi.iter().any(|&v| v != psi[0]) {
                f(lc, &coords, i, &psi);
            }
        }
    }
}

/// (F_x, F_y, τ) on every particle (collective: summed over ranks). `local_a` holds A at
/// `dist.local_nodes`; `mu0` is the fluid permeability; `sub` the cut-cell sub-division.
#[allow(clippy::too_many_arguments)]
pub fn magnetic_forces<C: mpi::topology::Communicator>(
    mesh: &Mesh,
    dist: &Distribution,
    local_a: &[f64],
    perm: &Permeability,
    mu0: f64,
    sub: usize,
    comm: &C,
) -> Vec<[f64; 3]> {
    let disks: &[Disk] = perm.disks;
    let mut sums = vec![0.0; 3 * disks.len()];
    for_each_cutoff_cell(mesh, dist, perm, |lc, coords, i, psi| {
        let a = dist.local_cells[lc].map(|l| local_a[l as usize]);
        let xc = disks[i].center;
        for_each_point(coords, perm.subdivisions(coords, sub), |p| {
            let t = perm.stress(p.x, flux_density(p, &a), mu0);
            for (slot, gv) in rigid_test_gradients(p, coords, psi, xc).iter().enumerate() {
                let tg: f64 = (0..4).map(|m| t[m / 2][m % 2] * gv[m / 2][m % 2]).sum();
                sums[3 * i + slot] -= p.wdet * tg; // -T : ∇v
            }
        });
    });
    all_sum(comm, &mut sums);
    sums.chunks(3).map(|s| [s[0], s[1], s[2]]).collect()
}
