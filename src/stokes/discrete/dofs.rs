//! Global numbering of the coupled Stokes system. Each rank owns, contiguously, the two
//! velocity components of its nodes, then the pressures of its Q1 vertices. The rigid-ring
//! unknowns (multipliers λ_k, U_i, ω_i) of all particles follow on the last rank: their count
//! is fixed for a run, so the layout never changes while the particles move.
//!
//! On the boundary-fitted reference mesh the pressure may jump across the particle boundary
//! (the paper uses a discontinuous pressure there, §4.1): each Q1 vertex on the boundary then
//! carries a second pressure used by the cells inside the particle, and the interior pressure,
//! fixed only up to a constant by the rigid boundary, is pinned too.
use super::boundary::FlowBoundary;
use crate::mesh::{numbering::Distribution, Mesh};

/// Where the pressure may be discontinuous: the cells inside the particle and the mesh nodes
/// on its boundary (boundary-fitted reference only).
#[derive(Debug, Clone, Copy)]
pub struct PressureSplit<'a> {
    pub inside: &'a [bool],
    pub boundary_nodes: &'a [usize],
}

/// Index layout of the coupled system on every rank (replicated).
#[derive(Debug, Clone)]
pub struct StokesDofs {
    /// Natural node → global indices of (u_x, u_y).
    pub vel: Vec<[i32; 2]>,
    /// Natural node → global pressure index, or -1 for a non-vertex node.
    pub pres: Vec<i32>,
    /// Natural node → the second pressure of a split vertex (used by inside cells), or -1.
    pub pres_inside: Vec<i32>,
    /// Per cell: it lies inside a split particle (uses `pres_inside` where set).
    pub inside: Vec<bool>,
    /// First fluid row of each rank, length size + 1 (the last entry is the fluid total).
    pub fluid_offsets: Vec<usize>,
    /// The velocity boundary condition: prescribed nodes are eliminated.
    pub boundary: FlowBoundary,
    /// The pressures pinned to zero (the pressure is defined up to a constant when the
    /// velocity is prescribed on the whole boundary, and inside a split particle up to
    /// another); reported pressures are then shifted to zero mean over the fluid. None with
    /// an outflow, whose do-nothing condition fixes the pressure.
    pub pinned: Vec<i32>,
    /// Nodes owned by each rank (velocity pairs come first in each rank's fluid range).
    pub owned_nodes: Vec<usize>,
    /// Rigid-ring unknowns per particle: offsets into the particle block, length N + 1.
    pub particle_offsets: Vec<usize>,
    /// Contact-force unknowns after the rigid-ring block (see `stokes::contact_rows`): a
    /// fixed number of slots, so the layout stays fixed while contacts open and close.
    pub contact_slots: usize,
    /// This rank and the rank count.
    pub rank: usize,
    pub size: usize,
}

impl StokesDofs {
    /// Number the system for `mesh` distributed as `dist`, with `points[i]` collocation
    /// points on particle i, the velocity `boundary`, and optionally a pressure split at a
    /// fitted particle boundary.
    pub fn new(
        mesh: &Mesh,
        dist: &Distribution,
        points: &[usize],
        boundary: FlowBoundary,
        split: Option<PressureSplit>,
    ) -> StokesDofs {
        let size = dist.size as usize;
        let nn = mesh.num_nodes();
        let vertex = mesh.vertex_mask();
        let mut twin = vec![false; nn];
        if let Some(sp) = split {
            sp.boundary_nodes.iter().for_each(|&n| twin[n] = vertex[n]);
        }
        let mut counts = vec![0usize; size];
        for n in 0..nn {
            counts[dist.node_owner[n] as usize] += 2 + vertex[n] as usize + twin[n] as usize;
        }
        let mut fluid_offsets = vec![0usize; size + 1];
        for r in 0..size {
            fluid_offsets[r + 1] = fluid_offsets[r] + counts[r];
        }
        let mut vel = vec![[0i32; 2]; nn];
        let mut pres = vec![-1i32; nn];
        let mut pres_inside = vec![-1i32; nn];
        for r in 0..size {
            let owned = &dist.natural_of[dist.offsets[r]..dist.offsets[r + 1]];
            let mut next = fluid_offsets[r] as i32;
            for &n in owned {
                vel[n] = [next, next + 1];
                next += 2;
            }
            for &n in owned.iter().filter(|&&n| vertex[n]) {
                pres[n] = next;
                next += 1;
            }
            for &n in owned.iter().filter(|&&n| twin[n]) {
                pres_inside[n] = next;
                next += 1;
            }
        }
        let inside = split.map_or(vec![false; mesh.num_cells()], |sp| sp.inside.to_vec());
        let pinned = pinned_pressures(mesh, &vertex, &pres, &inside, boundary.pin_pressure);
        let mut particle_offsets = vec![0usize];
        for &np in points {
            particle_offsets.push(particle_offsets.last().unwrap() + 2 * np + 3);
        }
        StokesDofs {
            vel,
            pres,
            pres_inside,
            inside,
            fluid_offsets,
            boundary,
            pinned,
            owned_nodes: (0..size)
                .map(|r| dist.offsets[r + 1] - dist.offsets[r])
                .collect(),
            particle_offsets,
            contact_slots: 0,
            rank: dist.rank as usize,
            size,
        }
    }

    /// Global pressure indices of a cell's four Q1 corners.
    pub fn cell_pressure(&self, c: usize, cell: &[usize; 9]) -> [i32; 4] {
        std::array::from_fn(|q| {
            let n = cell[q];
            if self.inside[c] && self.pres_inside[n] >= 0 {
                self.pres_inside[n]
            } else {
                self.pres[n]
            }
        })
    }

    /// This rank's fluid rows split into velocities and pressures (the fields of a
    /// PCFIELDSPLIT), in increasing order.
    pub fn my_velocity_pressure_rows(&self) -> (Vec<i32>, Vec<i32>) {
        let (lo, hi) = self.my_fluid_range();
        let (p, u) = (lo as i32..hi as i32).partition(|&g| self.is_pressure(g as usize));
        (u, p)
    }

    /// True if pressure `g` is pinned.
    pub fn is_pinned(&self, g: i32) -> bool {
        self.pinned.contains(&g)
    }

    /// Total fluid unknowns (velocity + pressure).
    pub fn fluid_len(&self) -> usize {
        self.fluid_offsets[self.size]
    }

    /// Total particle unknowns: the rigid-ring block plus the contact slots.
    pub fn particle_len(&self) -> usize {
        self.ring_len() + self.contact_slots
    }

    /// Rigid-ring unknowns (λ_k, U_i, ω_i of every particle).
    pub fn ring_len(&self) -> usize {
        *self.particle_offsets.last().unwrap()
    }

    /// Reserve `n` contact slots (last rank).
    pub fn with_contact_slots(mut self, n: usize) -> Self {
        self.contact_slots = n;
        self
    }

    /// Global index of contact slot `s`.
    pub fn contact(&self, s: usize) -> i32 {
        (self.fluid_len() + self.ring_len() + s) as i32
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

/// One pressure per connected pressure region: the first vertex of an outside cell (unless an
/// outflow fixes the fluid's pressure, `outside` false), and with a split, the first vertex
/// of an inside cell that is not on the boundary.
fn pinned_pressures(
    mesh: &Mesh,
    vertex: &[bool],
    pres: &[i32],
    inside: &[bool],
    outside: bool,
) -> Vec<i32> {
    let first = |want_inside: bool| {
        mesh.cells
            .iter()
            .zip(inside)
            .filter(|(_, &i)| i == want_inside)
            .flat_map(|(c, _)| c[..4].iter().copied())
            .find(|&n| vertex[n])
            .map(|n| pres[n])
    };
    let mut pinned: Vec<i32> = first(false).into_iter().filter(|_| outside).collect();
    if inside.iter().any(|&i| i) {
        // Core cells come first in a fitted mesh: their first corner is an interior vertex.
        pinned.extend(first(true));
    }
    pinned
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::partition::partition_cells;

    #[test]
    fn numbering_covers_every_unknown_once() {
        let mesh = crate::mesh::rectangle([0.0, 1.0], [0.0, 1.0], 6, 5);
        let part = partition_cells(&mesh, 3).unwrap();
        let d = StokesDofs::new(
            &mesh,
            &Distribution::new(&mesh, part, 2, 3),
            &[10, 12],
            FlowBoundary::no_slip(&mesh),
            None,
        );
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
