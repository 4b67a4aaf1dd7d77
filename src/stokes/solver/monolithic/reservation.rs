//! The reserved pattern of the coupled matrix: where the rigid-ring and contact couplings may
//! lie while the particles move a little, so that the matrix keeps one sparsity pattern over
//! many steps and each step only refactorises it numerically.
//!
//! A collocation point x_k couples its multipliers to the velocity nodes of the cell holding
//! it (eq. 35), and that cell changes as the ring moves. The reservation gives each point the
//! nodes of a block of cells around one corner of its cell (2 × 2 cells), so the point may
//! move between those cells without a new pattern. A point that left its block (it moved at
//! least half a cell) gets 2 × 3 cells, placed towards where it is heading. Larger blocks hold
//! a pattern longer but make every numeric factorisation dearer.
//!
//! A contact slot is reserved for one pair (or particle and wall); the pairs stay reserved
//! after their contact opens, since a pair that touched tends to touch again. When a point
//! leaves its block or a new pair touches, the caller builds a new reservation.
use crate::mesh::Mesh;
use crate::particles::rigid_ring::RingPoint;
use crate::particles::unilateral::ContactConstraint;
use std::collections::HashMap;

pub use crate::stokes::discrete::contact_rows::Pair;

/// The reserved couplings of every ring point and contact slot.
#[derive(Debug, Clone)]
pub struct Reservation {
    /// Per ring point (in the order of the points): its position when reserved.
    positions: Vec<[f64; 2]>,
    /// Per ring point: the cells it may lie in.
    cells: Vec<Vec<usize>>,
    /// Per ring point: the velocity nodes its multipliers may couple to (sorted, no wall
    /// nodes).
    pub nodes: Vec<Vec<usize>>,
    /// Per contact slot: the pair whose contact it holds, if any.
    pairs: Vec<Option<Pair>>,
    /// The slot of each reserved pair (the inverse of `pairs`: no search per contact).
    slot_of: HashMap<Pair, usize>,
}

/// Node → cells incidence of a mesh (see [`Mesh::node_cells`]), kept for reservations.
pub struct CellBlocks {
    offsets: Vec<usize>,
    list: Vec<usize>,
}

impl CellBlocks {
    pub fn new(mesh: &Mesh) -> Self {
        let (offsets, list) = mesh.node_cells();
        CellBlocks { offsets, list }
    }

    /// The cells around the `corners` corners of the point's cell nearest to `target`,
    /// sorted: 2 × 2 cells for one corner on a regular mesh, 2 × 3 for two.
    fn around(&self, mesh: &Mesh, p: &RingPoint, target: [f64; 2], corners: usize) -> Vec<usize> {
        let d2 = |v: &usize| {
            let x = mesh.nodes[*v];
            (x[0] - target[0]).powi(2) + (x[1] - target[1]).powi(2)
        };
        let mut near: [usize; 4] = mesh.cells[p.cell][..4].try_into().expect("four corners");
        near.sort_by(|a, b| d2(a).total_cmp(&d2(b)));
        let mut cells: Vec<usize> = near[..corners]
            .iter()
            .flat_map(|&v| &self.list[self.offsets[v]..self.offsets[v + 1]])
            .copied()
            .collect();
        cells.sort_unstable();
        cells.dedup();
        cells
    }
}

/// The position Σ N_a x_a of a ring point (the element map at its reference coordinates).
fn position(mesh: &Mesh, p: &RingPoint) -> [f64; 2] {
    let mut x = [0.0; 2];
    for (&n, &w) in mesh.cells[p.cell].iter().zip(&p.n) {
        x[0] += w * mesh.nodes[n][0];
        x[1] += w * mesh.nodes[n][1];
    }
    x
}

impl Reservation {
    /// Reserve for each of the `points` the cells around a corner of its cell, and `slots`
    /// contact slots: first for the pairs of `contacts`, then for the pairs of the `previous`
    /// reservation not among them, as long as slots remain.
    ///
    /// The corner is the one nearest to where the point is heading: its position plus half
    /// its displacement since the `previous` reservation (the point left that block, and is
    /// expected to move as far again), so the block covers the way ahead. Without a previous
    /// reservation, the nearest corner: the point then moves at least half a cell before it
    /// leaves.
    pub fn new(
        mesh: &Mesh,
        blocks: &CellBlocks,
        wall: &[bool],
        points: &[RingPoint],
        contacts: &[ContactConstraint],
        slots: usize,
        previous: Option<&Reservation>,
    ) -> Self {
        let positions: Vec<[f64; 2]> = points.iter().map(|p| position(mesh, p)).collect();
        let before = previous
            .map(|r| &r.positions[..])
            .filter(|b| b.len() == positions.len());
        let cells: Vec<Vec<usize>> = points
            .iter()
            .zip(&positions)
            .enumerate()
            .map(|(k, (p, x))| {
                let ahead = before.map_or([0.0; 2], |b| [x[0] - b[k][0], x[1] - b[k][1]]);
                let target = [x[0] + 0.5 * ahead[0], x[1] + 0.5 * ahead[1]];
                // A point that left its block (moved over half a cell) gets the wider one.
                let fast = ahead[0].hypot(ahead[1]) > 0.5 * mesh.h;
                blocks.around(mesh, p, target, if fast { 2 } else { 1 })
            })
            .collect();
        let nodes = cells
            .iter()
            .map(|block| {
                let mut n: Vec<usize> = block
                    .iter()
                    .flat_map(|&c| mesh.cells[c])
                    .filter(|&n| !wall[n])
                    .collect();
                n.sort_unstable();
                n.dedup();
                n
            })
            .collect();
        let mut pairs: Vec<Option<Pair>> = Vec::with_capacity(slots);
        let mut slot_of = HashMap::new();
        let current = contacts.iter().map(|c| (c.i, c.j));
        let keep = previous.map_or(&[][..], |r| &r.pairs[..]);
        for pair in current.chain(keep.iter().flatten().copied()) {
            if pairs.len() < slots && !slot_of.contains_key(&pair) {
                slot_of.insert(pair, pairs.len());
                pairs.push(Some(pair));
            }
        }
        pairs.resize(slots, None);
        Reservation {
            positions,
            cells,
            nodes,
            pairs,
            slot_of,
        }
    }

    /// Whether every point lies in its reserved block (the same points, in the same order).
    pub fn holds_points(&self, points: &[RingPoint]) -> bool {
        points.len() == self.cells.len()
            && points
                .iter()
                .zip(&self.cells)
                .all(|(p, block)| block.binary_search(&p.cell).is_ok())
    }

    /// Per contact slot: the pair it is reserved for, if any.
    pub fn pairs(&self) -> &[Option<Pair>] {
        &self.pairs
    }

    /// The slot reserved for each contact's pair, or None if a pair has no slot.
    pub fn slots_of(&self, contacts: &[ContactConstraint]) -> Option<Vec<usize>> {
        contacts
            .iter()
            .map(|c| self.slot_of.get(&(c.i, c.j)).copied())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ring point in `cell` at its local node `at` (N = 1 there).
    fn point(cell: usize, at: usize) -> RingPoint {
        let mut n = [0.0; 9];
        n[at] = 1.0;
        RingPoint {
            particle: 0,
            k: 0,
            cell,
            n,
            r: [0.0; 2],
            active: true,
        }
    }

    fn contact(i: usize, j: Option<usize>) -> ContactConstraint {
        ContactConstraint {
            i,
            j,
            n: [1.0, 0.0],
            rate: 0.0,
        }
    }

    /// On a 4 × 4 lattice (cells numbered row by row) a point reserves the 2 × 2 cells around
    /// the corner of its cell nearest to it, without wall nodes; it may then move within them.
    #[test]
    fn points_reserve_the_cells_around_their_nearest_corner() {
        let mesh = crate::mesh::rectangle([0.0, 1.0], [0.0, 1.0], 4, 4);
        let blocks = CellBlocks::new(&mesh);
        let none = vec![false; mesh.num_nodes()];
        let reserve = |p: RingPoint, wall: &[bool]| {
            Reservation::new(&mesh, &blocks, wall, &[p], &[], 0, None)
        };
        // Cell (1, 1) at its corners (0.25, 0.25) and (0.5, 0.5).
        let r = reserve(point(5, 0), &none);
        assert_eq!(r.cells[0], vec![0, 1, 4, 5]);
        assert_eq!(r.nodes[0].len(), 25);
        assert!(r.holds_points(&[point(4, 8)]) && !r.holds_points(&[point(6, 8)]));
        assert_eq!(reserve(point(5, 2), &none).cells[0], vec![5, 6, 9, 10]);
        // The corner cell at the domain corner: one cell, 9 nodes less the 5 on the walls.
        let r = reserve(point(0, 0), &mesh.on_wall);
        assert_eq!((r.cells[0].clone(), r.nodes[0].len()), (vec![0], 4));
    }

    /// A point that moved a cell to the right since the previous reservation gets the 2 × 3
    /// cells ahead of it: around the two right-hand corners of its new cell.
    #[test]
    fn moving_points_reserve_ahead() {
        let mesh = crate::mesh::rectangle([0.0, 1.0], [0.0, 1.0], 4, 4);
        let blocks = CellBlocks::new(&mesh);
        let none = vec![false; mesh.num_nodes()];
        let before = Reservation::new(&mesh, &blocks, &none, &[point(5, 8)], &[], 0, None);
        let now = [point(6, 8)];
        let r = Reservation::new(&mesh, &blocks, &none, &now, &[], 0, Some(&before));
        assert_eq!(r.cells[0], vec![2, 3, 6, 7, 10, 11]);
    }

    /// Slots go to the current contacts first, then to the kept pairs, without repeats; a
    /// contact whose pair has no slot makes the reservation fail.
    #[test]
    fn contact_slots_keep_earlier_pairs() {
        let mesh = crate::mesh::rectangle([0.0, 1.0], [0.0, 1.0], 2, 2);
        let blocks = CellBlocks::new(&mesh);
        let before = [contact(0, Some(1)), contact(2, None), contact(3, Some(4))];
        let earlier = Reservation::new(&mesh, &blocks, &mesh.on_wall, &[], &before, 3, None);
        let now = [contact(1, Some(2)), contact(0, Some(1))];
        let r = Reservation::new(&mesh, &blocks, &mesh.on_wall, &[], &now, 3, Some(&earlier));
        let expect = [Some((1, Some(2))), Some((0, Some(1))), Some((2, None))];
        assert_eq!(r.pairs, expect);
        assert_eq!(
            r.slots_of(&[contact(2, None), contact(1, Some(2))]),
            Some(vec![2, 0])
        );
        assert_eq!(r.slots_of(&[contact(3, Some(4))]), None);
    }
}
