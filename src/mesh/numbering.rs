//! Distribution of a replicated mesh over ranks: cell ownership from the partition, node
//! ownership, PETSc's contiguous global numbering, the rank-local (owned + ghost) node set, and
//! the exact sparsity of a rank's matrix rows.
use super::Mesh;

/// How the mesh is split among ranks. Every rank holds the same replicated arrays, so each can
/// number every node without communication; only assembled values travel.
#[derive(Debug, Clone)]
pub struct Distribution {
    /// This rank and the number of ranks.
    pub rank: i32,
    pub size: i32,
    /// Owning rank of every cell (the METIS partition).
    pub cell_owner: Vec<i32>,
    /// Owning rank of every node: the lowest rank among the cells that touch it.
    pub node_owner: Vec<i32>,
    /// Natural node index → PETSc global index (rank 0's nodes first, then rank 1's, ...).
    pub petsc_of: Vec<i32>,
    /// PETSc global index → natural node index.
    pub natural_of: Vec<usize>,
    /// First PETSc index owned by each rank, length size + 1.
    pub offsets: Vec<usize>,
    /// Cells this rank assembles.
    pub my_cells: Vec<usize>,
    /// Nodes touched by `my_cells` (owned and ghost), as natural indices in PETSc order.
    pub local_nodes: Vec<usize>,
    /// Connectivity of `my_cells` in indices into `local_nodes`.
    pub local_cells: Vec<[u32; 9]>,
}

impl Distribution {
    /// Distribute `mesh` for `rank` of `size` given the cell partition.
    pub fn new(mesh: &Mesh, cell_owner: Vec<i32>, rank: i32, size: i32) -> Distribution {
        let nn = mesh.num_nodes();
        let mut node_owner = vec![i32::MAX; nn];
        for (c, cell) in mesh.cells.iter().enumerate() {
            for &n in cell {
                node_owner[n] = node_owner[n].min(cell_owner[c]);
            }
        }
        let mut offsets = vec![0usize; size as usize + 1];
        for &o in &node_owner {
            offsets[o as usize + 1] += 1;
        }
        for r in 0..size as usize {
            offsets[r + 1] += offsets[r];
        }
        let mut next = offsets.clone();
        let mut petsc_of = vec![0i32; nn];
        let mut natural_of = vec![0usize; nn];
        for n in 0..nn {
            let o = node_owner[n] as usize;
            petsc_of[n] = next[o] as i32;
            natural_of[next[o]] = n;
            next[o] += 1;
        }
        let my_cells: Vec<usize> = (0..mesh.num_cells())
            .filter(|&c| cell_owner[c] == rank)
            .collect();
        let (local_nodes, local_cells) = local_connectivity(mesh, &my_cells, &petsc_of);
        Distribution {
            rank,
            size,
            cell_owner,
            node_owner,
            petsc_of,
            natural_of,
            offsets,
            my_cells,
            local_nodes,
            local_cells,
        }
    }

    /// Number of nodes this rank owns.
    pub fn owned_len(&self) -> usize {
        let r = self.rank as usize;
        self.offsets[r + 1] - self.offsets[r]
    }

    /// PETSc indices of `local_nodes` (for ghost gathers).
    pub fn local_petsc_indices(&self) -> Vec<i32> {
        self.local_nodes.iter().map(|&n| self.petsc_of[n]).collect()
    }

    /// Exact non-zeros per owned row of a nodal matrix (diagonal block, off-diagonal block).
    /// Rows and columns of `fixed` nodes are eliminated (a fixed row keeps only its diagonal).
    pub fn row_sparsity(&self, mesh: &Mesh, fixed: &[bool]) -> (Vec<i32>, Vec<i32>) {
        let (ptr, cells) = mesh.node_cells();
        let r = self.rank as usize;
        let (lo, hi) = (self.offsets[r], self.offsets[r + 1]);
        let mut d = vec![0i32; hi - lo];
        let mut o = vec![0i32; hi - lo];
        let mut cols: Vec<usize> = Vec::with_capacity(64);
        for g in lo..hi {
            let n = self.natural_of[g];
            if fixed[n] {
                d[g - lo] = 1;
                continue;
            }
            cols.clear();
            for &c in &cells[ptr[n]..ptr[n + 1]] {
                cols.extend(mesh.cells[c].iter().filter(|&&m| !fixed[m]));
            }
            cols.sort_unstable();
            cols.dedup();
            for &m in &cols {
                let pm = self.petsc_of[m] as usize;
                if (lo..hi).contains(&pm) {
                    d[g - lo] += 1;
                } else {
                    o[g - lo] += 1;
                }
            }
        }
        (d, o)
    }
}

/// Local node list (natural ids, sorted by PETSc index) and local connectivity of `cells`.
fn local_connectivity(
    mesh: &Mesh,
    cells: &[usize],
    petsc_of: &[i32],
) -> (Vec<usize>, Vec<[u32; 9]>) {
    let mut nodes: Vec<usize> = cells.iter().flat_map(|&c| mesh.cells[c]).collect();
    nodes.sort_unstable_by_key(|&n| petsc_of[n]);
    nodes.dedup();
    let mut local_of = vec![u32::MAX; mesh.num_nodes()];
    for (l, &n) in nodes.iter().enumerate() {
        local_of[n] = l as u32;
    }
    let conn = cells
        .iter()
        .map(|&c| mesh.cells[c].map(|n| local_of[n]))
        .collect();
    (nodes, conn)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::partition::partition_cells;

    #[test]
    fn numbering_is_a_permutation_with_contiguous_ranges() {
        let mesh = crate::mesh::rectangle([0.0, 2.0], [0.0, 1.0], 12, 7);
        let part = partition_cells(&mesh, 3).unwrap();
        let mut owned_total = 0;
        for rank in 0..3 {
            let d = Distribution::new(&mesh, part.clone(), rank, 3);
            owned_total += d.owned_len();
            for (n, &p) in d.petsc_of.iter().enumerate() {
                assert_eq!(d.natural_of[p as usize], n);
                let o = d.node_owner[n] as usize;
                assert!((d.offsets[o]..d.offsets[o + 1]).contains(&(p as usize)));
            }
            // Every owned node is touched by one of this rank's cells.
            let local: std::collections::HashSet<_> = d.local_nodes.iter().collect();
            for g in d.offsets[rank as usize]..d.offsets[rank as usize + 1] {
                assert!(local.contains(&d.natural_of[g]));
            }
        }
        assert_eq!(owned_total, mesh.num_nodes());
    }

    #[test]
    fn sparsity_counts_match_a_direct_count() {
        // One rank, nothing fixed: an interior Q2 corner node couples to 25 nodes, a mid-edge
        // node to 15, a centre node to 9.
        let mesh = crate::mesh::rectangle([0.0, 1.0], [0.0, 1.0], 4, 4);
        let d = Distribution::new(&mesh, vec![0; mesh.num_cells()], 0, 1);
        let (dn, on) = d.row_sparsity(&mesh, &vec![false; mesh.num_nodes()]);
        let at = |n: usize| dn[d.petsc_of[n] as usize];
        let row = 9; // lattice row width 2*4+1
        assert_eq!(at(2 * row + 2), 25);
        assert_eq!(at(2 * row + 1), 15);
        assert_eq!(at(row + 1), 9);
        assert!(on.iter().all(|&x| x == 0));
        let total: i32 = dn.iter().sum();
        assert!(total > 0);
    }
}
