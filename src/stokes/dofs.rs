//! Global numbering of the coupled Stokes system. Each rank owns, contiguously, the two
//! velocity components of its nodes, then the pressures of its Q1 vertices. The rigid-ring
//! unknowns (multipliers λ_k, U_i, ω_i) of all particles follow on the last rank: their count
//! is fixed for a run, so the layout never changes while the particles move.
use crate::mesh::{numbering::Distribution, Mesh};

/// Index layout of the coupled system on every rank (replicated).
#[derive(Debug, Clone)]
pub struct StokesDofs {
    /// Natural node → global indices of (u_x, u_y).
    pub vel: Vec<[i32; 2]>,
    /// Natural node → global pressure index, or -1 for a non-vertex node.
    pub pres: Vec<i32>,
    /// First fluid row of each rank, length size + 1 (the last entry is the fluid total).
    pub fluid_offsets: Vec<usize>,
    /// Velocity nodes with no-slip (wall) values, eliminated.
    pub wall: Vec<bool>,
    /// The pressure pinned to zero (the pressure is defined up to a constant with no-slip
    /// walls); reported pressures are shifted to zero mean over the fluid afterwards.
    pub pinned: i32,
    /// Nodes owned by each rank (velocity pairs come first in each rank's fluid range).
    pub owned_nodes: Vec<usize>,
    /// Rigid-ring unknowns per particle: offsets into the particle block, length N + 1.
    pub particle_offsets: Vec<usize>,
    /// This rank and the rank count.
    pub rank: usize,
    pub size: usize,
}

impl StokesDofs {
    /// Number the system for `mesh` distributed as `dist`, with `points[i]` collocation
    /// points on particle i.
    pub fn new(mesh: &Mesh, dist: &Distribution, points: &[usize]) -> StokesDofs {
        let size = dist.size as usize;
        let vertex = mesh.vertex_mask();
        let mut counts = vec![0usize; size];
        for n in 0..mesh.num_nodes() {
            counts[dist.node_owner[n] as usize] += 2 + vertex[n] as usize;
        }
        let mut fluid_offsets = vec![0usize; size + 1];
        for r in 0..size {
            fluid_offsets[r + 1] = fluid_offsets[r] + counts[r];
        }
        let mut vel = vec![[0i32; 2]; mesh.num_nodes()];
        let mut pres = vec![-1i32; mesh.num_nodes()];
        for r in 0..size {
            let owned = &dist.natural_of[dist.offsets[r]..dist.offsets[r + 1]];
            let mut next = fluid_offsets[r];
            for &n in owned {
                vel[n] = [next as i32, next as i32 + 1];
                next += 2;
            }
            for &n in owned.iter().filter(|&&n| vertex[n]) {
                pres[n] = next as i32;
                next += 1;
            }
        }
        let pinned = (0..mesh.num_nodes())
            .find(|&n| vertex[n])
            .map(|n| pres[n])
            .unwrap_or(-1);
        let mut particle_offsets = vec![0usize];
        for &np in points {
            particle_offsets.push(particle_offsets.last().unwrap() + 2 * np + 3);
        }
        StokesDofs {
            vel,
            pres,
            fluid_offsets,
            wall: mesh.on_wall.clone(),
            pinned,
            owned_nodes: (0..size)
                .map(|r| dist.offsets[r + 1] - dist.offsets[r])
                .collect(),
            particle_offsets,
            rank: dist.rank as usize,
            size,
        }
    }

    /// Total fluid unknowns (velocity + pressure).
    pub fn fluid_len(&self) -> usize {
        self.fluid_offsets[self.size]
    }

    /// Total rigid-ring unknowns.
    pub fn particle_len(&self) -> usize {
        *self.particle_offsets.last().unwrap()
    }

    /// Global index of particle i's first unknown (λ_0x).
    pub fn particle_base(&self, i: usize) -> usize {
        self.fluid_len() + self.particle_offsets[i]
    }

    /// Global index of (U_x, U_y, ω) of particle i.
    pub fn rigid(&self, i: usize) -> [i32; 3] {
        let b = (self.fluid_len() + self.particle_offsets[i + 1] - 3) as i32;
        [b, b + 1, b + 2]
    }

    /// Global index of (λ_kx, λ_ky) of point k of particle i.
    pub fn multiplier(&self, i: usize, k: usize) -> [i32; 2] {
        let b = (self.particle_base(i) + 2 * k) as i32;
        [b, b + 1]
    }

    /// This rank's rows `[start, end)` of the coupled system.
    pub fn my_range(&self) -> (usize, usize) {
        let start = self.fluid_offsets[self.rank];
        let mut end = self.fluid_offsets[self.rank + 1];
        if self.rank + 1 == self.size {
            end += self.particle_len();
        }
        (start, end)
    }

    /// This rank's fluid rows.
    pub fn my_fluid_range(&self) -> (usize, usize) {
        (
            self.fluid_offsets[self.rank],
            self.fluid_offsets[self.rank + 1],
        )
    }

    /// True if fluid index `g` is a pressure (pressures follow each rank's velocity pairs).
    pub fn is_pressure(&self, g: usize) -> bool {
        let r = self.fluid_offsets.partition_point(|&s| s <= g) - 1;
        g < self.fluid_len() && g >= self.fluid_offsets[r] + 2 * self.owned_nodes[r]
    }

    /// True if global index `g` is owned by this rank.
    pub fn is_mine(&self, g: usize) -> bool {
        let (a, b) = self.my_range();
        (a..b).contains(&g)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::partition::partition_cells;

    #[test]
    fn numbering_covers_every_unknown_once() {
        let mesh = crate::mesh::rectangle([0.0, 1.0], [0.0, 1.0], 6, 5);
        let part = partition_cells(&mesh, 3).unwrap();
        let d = StokesDofs::new(&mesh, &Distribution::new(&mesh, part, 2, 3), &[10, 12]);
        let mut seen = vec![false; d.fluid_len() + d.particle_len()];
        for n in 0..mesh.num_nodes() {
            for g in d.vel[n] {
                assert!(!seen[g as usize]);
                seen[g as usize] = true;
            }
            if d.pres[n] >= 0 {
                assert!(!seen[d.pres[n] as usize]);
                seen[d.pres[n] as usize] = true;
            }
        }
        for g in d.fluid_len()..seen.len() {
            seen[g] = true;
        }
        assert!(seen.iter().all(|&s| s));
        assert_eq!(d.particle_len(), 2 * 10 + 3 + 2 * 12 + 3);
        assert_eq!(d.rigid(1)[2] as usize, d.fluid_len() + d.particle_len() - 1);
        assert_eq!(d.my_range().1, d.fluid_len() + d.particle_len());
        let nv = mesh.vertex_mask().iter().filter(|&&v| v).count();
        assert_eq!(d.fluid_len(), 2 * mesh.num_nodes() + nv);
    }
}
