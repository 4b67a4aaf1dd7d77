//! Distribution of a replicated mesh over ranks: cell ownership from the partition, node
//! ownership, PETSc's contiguous global numbering, and the rank-local (owned + ghost) node set.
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
}
