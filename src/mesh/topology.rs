//! Connectivity derived from [`Mesh::cells`]: pressure (Q1) vertex mask, node→cell incidence,
//! edge neighbours, the METIS dual graph and boundary edges.
//!
//! In a conforming Q2 mesh every edge carries its own midpoint node, so the midpoint node
//! identifies the edge. That lets all edge queries run in O(cells) with one flat array indexed
//! by node, no hashing and no sorting of corner pairs.

use super::Mesh;

/// Local node indices `[start corner, midpoint, end corner]` of the four cell edges, in
/// counter-clockwise order (edge `e` has midpoint node `4 + e`).
pub const EDGES: [[usize; 3]; 4] = [[0, 4, 1], [1, 5, 2], [2, 6, 3], [3, 7, 0]];

/// Marker in [`Mesh::edge_neighbours`] for an edge on the outer boundary.
pub const NO_NEIGHBOUR: usize = usize::MAX;

impl Mesh {
    /// Q1 pressure sub-mesh: per node, true if it is a corner (vertex) node of some cell.
    pub fn vertex_mask(&self) -> Vec<bool> {
        let mut mask = vec![false; self.num_nodes()];
        for cell in &self.cells {
            for &v in &cell[..4] {
                mask[v] = true;
            }
        }
        mask
    }

    /// Node → cells incidence in CSR form: the cells containing node `v` are
    /// `cells[offsets[v]..offsets[v + 1]]`, sorted ascending (`offsets.len() == num_nodes + 1`).
    /// Used for assembly colouring, nodal averaging and particle location.
    pub fn node_cells(&self) -> (Vec<usize>, Vec<usize>) {
        let mut offsets = vec![0usize; self.num_nodes() + 1];
        for cell in &self.cells {
            for &v in cell {
                offsets[v + 1] += 1;
            }
        }
        for v in 0..self.num_nodes() {
            offsets[v + 1] += offsets[v];
        }
        // Filling in cell order keeps every node's list sorted.
        let mut next = offsets[..self.num_nodes()].to_vec();
        let mut list = vec![0usize; offsets[self.num_nodes()]];
        for (c, cell) in self.cells.iter().enumerate() {
            for &v in cell {
                list[next[v]] = c;
                next[v] += 1;
            }
        }
        (offsets, list)
    }

    /// Per cell and local edge `e` (see [`EDGES`]): the cell across that edge, or
    /// [`NO_NEIGHBOUR`] on the outer boundary.
    ///
    /// # Panics
    /// If a midpoint node is shared by more than two cells (non-conforming mesh).
    pub fn edge_neighbours(&self) -> Vec<[usize; 4]> {
        // first[m] = 4 * cell + edge of the first cell seen with midpoint node m.
        let mut first = vec![NO_NEIGHBOUR; self.num_nodes()];
        let mut nbr = vec![[NO_NEIGHBOUR; 4]; self.num_cells()];
        for (c, cell) in self.cells.iter().enumerate() {
            for e in 0..4 {
                let m = cell[4 + e];
                if first[m] == NO_NEIGHBOUR {
                    first[m] = 4 * c + e;
                    continue;
                }
                let (o, oe) = (first[m] / 4, first[m] % 4);
                assert!(
                    nbr[o][oe] == NO_NEIGHBOUR,
                    "mesh: midpoint node {m} shared by more than two cells (non-conforming)"
                );
                nbr[o][oe] = c;
                nbr[c][e] = o;
            }
        }
        nbr
    }

    /// Element dual graph in CSR (METIS `xadj`, `adjncy`, `idx_t = i32`): cells are adjacent
    /// when they share an edge (not merely a corner), which is what the velocity coupling
    /// across a partition cut is dominated by. Neighbour lists are sorted ascending.
    ///
    /// # Panics
    /// If the graph does not fit METIS's 32-bit indices.
    pub fn dual_graph(&self) -> (Vec<i32>, Vec<i32>) {
        let to_idx =
            |i: usize| i32::try_from(i).expect("mesh: dual graph too large for 32-bit METIS");
        let nbr = self.edge_neighbours();
        let mut xadj = Vec::with_capacity(nbr.len() + 1);
        let mut adjncy = Vec::with_capacity(4 * nbr.len());
        xadj.push(0);
        for mut list in nbr {
            list.sort_unstable(); // NO_NEIGHBOUR (usize::MAX) sorts last
            for &j in list.iter().take_while(|&&j| j != NO_NEIGHBOUR) {
                adjncy.push(to_idx(j));
            }
            xadj.push(to_idx(adjncy.len()));
        }
        (xadj, adjncy)
    }

    /// Boundary edges as `[start corner, midpoint, end corner]` node triples, oriented so the
    /// domain lies to the left (counter-clockwise around the outer boundary), in cell order.
    /// Used for boundary integrals (traction, magnetic flux) and for output of the wall.
    pub fn boundary_edges(&self) -> Vec<[usize; 3]> {
        let nbr = self.edge_neighbours();
        let mut out = Vec::new();
        for (cell, list) in self.cells.iter().zip(&nbr) {
            for (e, &[a, m, b]) in EDGES.iter().enumerate() {
                if list[e] == NO_NEIGHBOUR {
                    out.push([cell[a], cell[m], cell[b]]);
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two unit cells side by side: [0,1]×[0,1] and [1,2]×[0,1], lattice 5 × 3, x fastest.
    fn two_cells() -> Mesh {
        let mut nodes = Vec::new();
        for j in 0..3 {
            for i in 0..5 {
                nodes.push([0.5 * i as f64, 0.5 * j as f64]);
            }
        }
        let cell = |i0: usize| {
            let n = |u: usize, v: usize| v * 5 + i0 + u;
            [
                n(0, 0),
                n(2, 0),
                n(2, 2),
                n(0, 2),
                n(1, 0),
                n(2, 1),
                n(1, 2),
                n(0, 1),
                n(1, 1),
            ]
        };
        let on_wall = (0..15).map(|v| !(6..=8).contains(&v)).collect();
        Mesh {
            nodes,
            cells: vec![cell(0), cell(2)],
            on_wall,
            h: 1.0,
        }
    }

    #[test]
    fn two_cells_share_one_edge() {
        let m = two_cells();
        assert_eq!(m.dual_graph(), (vec![0, 1, 2], vec![1, 0]));
        assert_eq!(
            m.edge_neighbours(),
            vec![
                [NO_NEIGHBOUR, 1, NO_NEIGHBOUR, NO_NEIGHBOUR],
                [NO_NEIGHBOUR, NO_NEIGHBOUR, NO_NEIGHBOUR, 0]
            ]
        );
        assert_eq!(m.boundary_edges().len(), 6);
        assert!(m.boundary_edges().contains(&[0, 1, 2]));
        assert!(!m.boundary_edges().iter().any(|e| e[1] == 7));
        assert_eq!(crate::mesh::testkit::check_topology(&m), 6);
    }

    #[test]
    fn two_cells_incidence_and_vertices() {
        let m = two_cells();
        let (off, list) = m.node_cells();
        let of = |v: usize| &list[off[v]..off[v + 1]];
        assert_eq!(of(0), &[0]);
        assert_eq!(of(2), &[0, 1]);
        assert_eq!(of(7), &[0, 1]);
        assert_eq!(of(8), &[1]);
        let mask = m.vertex_mask();
        let verts: Vec<usize> = (0..15).filter(|&v| mask[v]).collect();
        assert_eq!(verts, vec![0, 2, 4, 10, 12, 14]);
    }

    #[test]
    #[should_panic(expected = "non-conforming")]
    fn three_cells_on_one_midpoint_panics() {
        let mut m = two_cells();
        let c = m.cells[1];
        m.cells.push(c);
        m.edge_neighbours();
    }
}
