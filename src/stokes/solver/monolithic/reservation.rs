//! The reserved pattern of the coupled matrix: where the rigid-ring and contact couplings may
//! lie while the particles move, so that the matrix keeps one sparsity pattern over many steps
//! and each step only refactorises it numerically.
//!
//! A collocation point x_k couples its multipliers to the velocity nodes of the cell holding
//! it (eq. 35), and that cell changes as the ring moves. The reservation gives each point the
//! nodes of the cells around one corner of its cell (2 × 2 cells), and, for a point that
//! moves, the cells along the way it is expected to go in the next `steps` steps (its
//! displacement per step since the previous reservation), up to `MAX_PATH` element lengths.
//! A fast point then holds its block about as many steps as a slow one. Larger blocks make
//! every numeric factorisation dearer; a new pattern costs an analysis and a copy of the
//! fluid rows.
//!
//! A contact slot is reserved for one pair (or particle and wall); the pairs stay reserved
//! after their contact opens, since a pair that touched tends to touch again. When a point
//! leaves its block or a new pair touches, the caller builds a new reservation.
use crate::mesh::{locate::CellLocator, Mesh};
use crate::particles::rigid_ring::RingPoint;
use crate::particles::unilateral::ContactConstraint;
use std::collections::HashMap;

pub use crate::stokes::discrete::contact_rows::Pair;

/// The reserved couplings of every ring point and contact slot.
#[derive(Debug, Clone)]
pub struct Reservation {
    /// Per ring point (in the order of the points): its position when reserved.
    positions: Vec<[f64; 2]>,
    /// The points' positions at the last update that moved them, and how many updates moved
    /// them since the reservation (the steps it held).
    last: Vec<[f64; 2]>,
    moves: usize,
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
    locator: CellLocator,
}

impl CellBlocks {
    pub fn new(mesh: &Mesh) -> Self {
        let (offsets, list) = mesh.node_cells();
        let locator = CellLocator::new(mesh);
        CellBlocks {
            offsets,
            list,
            locator,
        }
    }

    /// The cells around the corner of `cell` nearest to `target`.
    fn around(&self, mesh: &Mesh, cell: usize, target: [f64; 2], out: &mut Vec<usize>) {
        let d2 = |v: usize| {
            let x = mesh.nodes[v];
            (x[0] - target[0]).powi(2) + (x[1] - target[1]).powi(2)
        };
        let corners = &mesh.cells[cell][..4];
        let v = *corners
            .iter()
            .min_by(|a, b| d2(**a).total_cmp(&d2(**b)))
            .expect("four corners");
        out.extend_from_slice(&self.list[self.offsets[v]..self.offsets[v + 1]]);
    }

    /// The cells a point at `x` in `cell` may reach when it moves by `path`: around the corner
    /// nearest to `x`, and around the nearest corner at every half element length along the
    /// way (sorted). A sample outside the mesh ends the way.
    fn along(&self, mesh: &Mesh, cell: usize, x: [f64; 2], path: [f64; 2]) -> Vec<usize> {
        let mut cells = Vec::new();
        self.around(mesh, cell, x, &mut cells);
        let samples = (2.0 * path[0].hypot(path[1]) / mesh.h).ceil() as usize;
        for i in 1..=samples {
            let t = i as f64 / samples as f64;
            let y = [x[0] + t * path[0], x[1] + t * path[1]];
            match self.locator.locate(mesh, y) {
                Some((c, _)) => self.around(mesh, c, y, &mut cells),
                None => break,
            }
        }
        cells.sort_unstable();
        cells.dedup();
        cells
    }
}

/// The default of `-stokes_reserve_steps`.
pub const RESERVE_STEPS: usize = 10;

/// The longest way ahead a point reserves, in element lengths: the last speed is only an
/// estimate (a point turns, a contact stops it), and every reserved cell makes each numeric
/// factorisation dearer.
pub const MAX_PATH: f64 = 3.0;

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
    /// Reserve for each of the `points` the cells around a corner of its cell and along its
    /// way in the next `steps` steps, and `slots` contact slots: first for the pairs of
    /// `contacts`, then for the pairs of the `previous` reservation not among them, as long
    /// as slots remain.
    ///
    /// A point's way is its displacement since the `previous` reservation per step that
    /// reservation held, times `steps`, at most [`MAX_PATH`] element lengths. Without a
    /// previous reservation (or with other points), only the cells around the nearest corner:
    /// the point then moves at least half a cell before it leaves them.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        mesh: &Mesh,
        blocks: &CellBlocks,
        wall: &[bool],
        points: &[RingPoint],
        contacts: &[ContactConstraint],
        slots: usize,
        steps: usize,
        previous: Option<&Reservation>,
    ) -> Self {
        let positions: Vec<[f64; 2]> = points.iter().map(|p| position(mesh, p)).collect();
        let before = previous.filter(|r| r.positions.len() == positions.len());
        let longest = MAX_PATH * mesh.h;
        let cells: Vec<Vec<usize>> = points
            .iter()
            .zip(&positions)
            .enumerate()
            .map(|(k, (p, x))| {
                let way = before.map_or([0.0; 2], |r| {
                    let per = steps as f64 / r.moves.max(1) as f64;
                    [
                        (x[0] - r.positions[k][0]) * per,
                        (x[1] - r.positions[k][1]) * per,
                    ]
                });
                let scale = (longest / way[0].hypot(way[1])).min(1.0);
                blocks.along(mesh, p.cell, *x, [way[0] * scale, way[1] * scale])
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
            last: positions.clone(),
            moves: 0,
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

    /// Count an update of the held reservation whose points moved since the last one (a new
    /// step; a re-solve within a step does not move them).
    pub fn note_update(&mut self, mesh: &Mesh, points: &[RingPoint]) {
        let now: Vec<[f64; 2]> = points.iter().map(|p| position(mesh, p)).collect();
        if now != self.last {
            self.last = now;
            self.moves += 1;
        }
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

    /// The ring point at `x` (its cell and shape values, as the ring builds them).
    fn point_at(mesh: &Mesh, x: [f64; 2]) -> RingPoint {
        let (cell, xi) = CellLocator::new(mesh).locate(mesh, x).expect("inside");
        let coords = mesh.cells[cell].map(|n| mesh.nodes[n]);
        RingPoint {
            n: crate::fem::geometry::map_point(&coords, xi, 1.0).n,
            ..point(cell, 0)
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
            Reservation::new(&mesh, &blocks, wall, &[p], &[], 0, 10, None)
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

    /// A point that moved 0.1 to the right in the 2 steps the previous reservation held
    /// reserves its way in the next `steps` steps: 0.2 for 4 steps (around the corners
    /// nearest to x, x + 0.1 and x + 0.2), capped at 3 element lengths for 100 steps.
    #[test]
    fn moving_points_reserve_their_way() {
        let mesh = crate::mesh::rectangle([0.0, 2.0], [0.0, 1.0], 8, 4);
        let blocks = CellBlocks::new(&mesh);
        let none = vec![false; mesh.num_nodes()];
        let new = |p: &[RingPoint], steps, before: Option<&Reservation>| {
            Reservation::new(&mesh, &blocks, &none, p, &[], 0, steps, before)
        };
        let mut before = new(&[point_at(&mesh, [0.2, 0.3])], 4, None);
        before.note_update(&mesh, &[point_at(&mesh, [0.25, 0.3])]);
        before.note_update(&mesh, &[point_at(&mesh, [0.25, 0.3])]); // a re-solve: not a step
        let now = [point_at(&mesh, [0.3, 0.3])];
        before.note_update(&mesh, &now);
        assert_eq!(before.moves, 2);
        // Corners (0.25, 0.25), (0.5, 0.25) twice: cells 0, 1, 8, 9 and 1, 2, 9, 10.
        assert_eq!(
            new(&now, 4, Some(&before)).cells[0],
            vec![0, 1, 2, 8, 9, 10]
        );
        // At most 0.75 ahead: corners up to (1.0, 0.25), cells 0 to 4 in both rows.
        let far = new(&now, 100, Some(&before)).cells[0].clone();
        assert_eq!(far, vec![0, 1, 2, 3, 4, 8, 9, 10, 11, 12]);
        // A point that did not move keeps the 2 × 2 block.
        assert_eq!(
            new(&now, 4, Some(&new(&now, 4, None))).cells[0],
            vec![0, 1, 8, 9]
        );
    }

    /// Slots go to the current contacts first, then to the kept pairs, without repeats; a
    /// contact whose pair has no slot makes the reservation fail.
    #[test]
    fn contact_slots_keep_earlier_pairs() {
        let mesh = crate::mesh::rectangle([0.0, 1.0], [0.0, 1.0], 2, 2);
        let blocks = CellBlocks::new(&mesh);
        let before = [contact(0, Some(1)), contact(2, None), contact(3, Some(4))];
        let earlier = Reservation::new(&mesh, &blocks, &mesh.on_wall, &[], &before, 3, 0, None);
        let now = [contact(1, Some(2)), contact(0, Some(1))];
        let r = Reservation::new(
            &mesh,
            &blocks,
            &mesh.on_wall,
            &[],
            &now,
            3,
            0,
            Some(&earlier),
        );
        let expect = [Some((1, Some(2))), Some((0, Some(1))), Some((2, None))];
        assert_eq!(r.pairs, expect);
        assert_eq!(
            r.slots_of(&[contact(2, None), contact(1, Some(2))]),
            Some(vec![2, 0])
        );
        assert_eq!(r.slots_of(&[contact(3, Some(4))]), None);
    }
}
