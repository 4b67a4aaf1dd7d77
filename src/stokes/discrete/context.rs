//! One time step's scene as every Stokes operation sees it: the fixed mesh and its partition,
//! this step's particles and collocation points, and the unknowns' layout. Built once per step
//! by the time loop and passed by reference, instead of threading its parts one by one.
use super::dofs::StokesDofs;
use crate::magnetics::permeability::Permeability;
use crate::mesh::{locate::CellLocator, numbering::Distribution, Mesh};
use crate::particles::rigid_ring::RingPoint;
use crate::particles::{Disk, DiskBins};

/// What one coupled solve needs besides the solver.
#[derive(Clone, Copy)]
pub struct StepContext<'a> {
    pub mesh: &'a Mesh,
    pub dist: &'a Distribution,
    pub locator: &'a CellLocator,
    pub dofs: &'a StokesDofs,
    pub disks: &'a [Disk],
    /// This step's bins of `disks`.
    pub bins: &'a DiskBins,
    /// This step's collocation points (eq. 35), particle by particle.
    pub points: &'a [RingPoint],
}

impl<'a> StepContext<'a> {
    /// The position x_k = X_i + r_k of collocation point `j` [length].
    pub fn point_position(&self, j: usize) -> [f64; 2] {
        let p = &self.points[j];
        let c = self.disks[p.particle].center;
        [c[0] + p.r[0], c[1] + p.r[1]]
    }

    /// The collocation points' positions, in ring order (the same on every rank: particle
    /// data is replicated).
    pub fn point_positions(&self) -> Vec<[f64; 2]> {
        (0..self.points.len())
            .map(|j| self.point_position(j))
            .collect()
    }

    /// μ(x) of this step's particles (from the signed distance, paper §3.1).
    pub fn permeability(&self) -> Permeability<'a> {
        Permeability {
            disks: self.disks,
            bins: self.bins,
        }
    }

    /// Whether this rank holds the particle unknowns (the last rank does).
    pub fn is_last_rank(&self) -> bool {
        self.dofs.rank + 1 == self.dofs.size
    }
}
