//! Hydrodynamic force and torque on each particle from the weak residual of the momentum
//! equation over the same cut-off ψ_i as the magnetic force (`magnetics::force`):
//! F_h = -∫ (2η D(u) - p I) : ∇(ψ_i w), w = e_x, e_y, e_z × (x - X_i) (η∇u for 2ηD(u) in
//! the gradient form, see `fem::stokes::ViscousForm`).
//! Testing eq. (33) with v = ψ_i w shows F_h + F_mag + F_ext = 0 to solver tolerance (the ring
//! term gives -Σλ = F_ext): the discrete statement that the drag balances the magnetic force.
use super::dofs::StokesDofs;
use super::gradient::{cell_velocity, velocity_gradient};
use crate::fem::geometry::for_each_point;
use crate::fem::q2::shape_q1;
use crate::fem::stokes::ViscousForm;
use crate::magnetics::field::all_sum;
use crate::magnetics::force::{for_each_cutoff_cell, rigid_test_gradients};
use crate::magnetics::permeability::Permeability;
use crate::mesh::{numbering::Distribution, Mesh};
use crate::petsc::{Gather, Petsc, Result, Vector};

/// Pressure at the four corners of every cell of this rank.
pub struct PressureGhosts<'p> {
    gather: Gather<'p>,
}

impl<'p> PressureGhosts<'p> {
    /// Prepare the gather (collective).
    pub fn new(
        petsc: &'p Petsc<'_>,
        mesh: &Mesh,
        dist: &Distribution,
        dofs: &StokesDofs,
        like: &Vector<'p>,
    ) -> Result<Self> {
        let idx: Vec<i32> = dist
            .my_cells
            .iter()
            .flat_map(|&c| dofs.cell_pressure(c, &mesh.cells[c]))
            .collect();
        Ok(PressureGhosts {
            gather: Gather::new(petsc, like, &idx)?,
        })
    }
}

impl PressureGhosts<'_> {
    /// The corner pressures of the last update, four per local cell.
    pub fn read<R>(&self, f: impl FnOnce(&[f64]) -> R) -> Result<R> {
        self.gather.local.read(f)
    }
}

/// (F_x, F_y, τ) of the fluid on every particle (collective). `u_local` holds (u_x, u_y) at
/// `dist.local_nodes`.
#[allow(clippy::too_many_arguments)]
pub fn hydrodynamic_forces<'p, C: mpi::topology::Communicator>(
    mesh: &Mesh,
    dist: &Distribution,
    u_local: &[f64],
    pressure: &mut PressureGhosts<'p>,
    solution: &Vector<'p>,
    perm: &Permeability,
    (eta, form): (f64, ViscousForm),
    comm: &C,
) -> Result<Vec<[f64; 3]>> {
    pressure.gather.update(solution)?;
    let disks = perm.disks;
    let mut sums = vec![0.0; 3 * disks.len()];
    pressure.gather.local.read(|pc| {
        for_each_cutoff_cell(mesh, dist, perm, |lc, coords, i, psi| {
            let uc = cell_velocity(u_local, &dist.local_cells[lc]);
            let p4 = &pc[4 * lc..4 * lc + 4];
            let xc = disks[i].center;
            for_each_point(coords, 1, |q| {
                let g = velocity_gradient(q, &uc);
                // The viscous stress of the fixed blocks' form: 2ηD(u), or η∇u.
                let d = match form {
                    ViscousForm::Symmetric => [
                        [g[0][0], 0.5 * (g[0][1] + g[1][0])],
                        [0.5 * (g[0][1] + g[1][0]), g[1][1]],
                    ],
                    ViscousForm::Gradient => [
                        [0.5 * g[0][0], 0.5 * g[0][1]],
                        [0.5 * g[1][0], 0.5 * g[1][1]],
                    ],
                };
                let n1 = shape_q1(q.xi);
                let p: f64 = (0..4).map(|k| n1[k] * p4[k]).sum();
                for (slot, gv) in rigid_test_gradients(q, coords, psi, xc).iter().enumerate() {
                    let mut s = 0.0; // (2η D - p I) : ∇v
                    for a in 0..2 {
                        for b in 0..2 {
                            let sigma = 2.0 * eta * d[a][b] - if a == b { p } else { 0.0 };
                            s += sigma * gv[a][b];
                        }
                    }
                    sums[3 * i + slot] -= q.wdet * s;
                }
            });
        });
    })?;
    all_sum(comm, &mut sums);
    Ok(sums.chunks(3).map(|s| [s[0], s[1], s[2]]).collect())
}
