//! The Q1 space on the corners of a Q2 mesh, the coarse level of the magnetic problem's
//! two-level (p-multigrid) preconditioner: its distributed numbering and the rows of the
//! Q2 ← Q1 interpolation.
//!
//! A bilinear function in reference coordinates is reproduced exactly by the nine-node element,
//! so the interpolation is the Q2 nodal value of the Q1 function: 1 at a corner, the mean of
//! the two ends at a mid-edge node, the mean of the four corners at the centre. The coarse
//! space has a quarter of the unknowns and a 9-point instead of a 25-point stencil, which is
//! where algebraic multigrid is cheap; the fine level only needs a smoother.
use super::{numbering::Distribution, Mesh};
use crate::fem::NN;

/// Corners of the Q2 cell that a local node interpolates from (`[a, b]` for the mid-edge nodes
/// 4–7 in the order of [`Mesh::cells`]).
const EDGE_ENDS: [[usize; 2]; 4] = [[0, 1], [1, 2], [2, 3], [3, 0]];

/// Corners of a cell: the Q1 (coarse) nodes.
pub const CORNERS: usize = 4;

/// The Q2 ← Q1 interpolation inside one cell: `p[a][v]` is the weight of corner `v` in local
/// node `a`, given which of the cell's nodes are `fixed` (Dirichlet). A vertex keeps itself; a
/// fixed mid-edge or centre node gets no parents and a free one drops its fixed parents (see
/// [`VertexSpace::interpolation_rows`], which assembles these rows).
pub fn cell_interpolation(fixed: &[bool; NN]) -> [[f64; CORNERS]; NN] {
    let mut p = [[0.0; CORNERS]; NN];
    for (a, row) in p.iter_mut().enumerate() {
        let parents: &[usize] = match a {
            0..=3 => &[a],
            4..=7 => &EDGE_ENDS[a - 4],
            _ => &[0, 1, 2, 3],
        };
        let weight = 1.0 / parents.len() as f64;
        for &v in parents {
            if a < CORNERS || !(fixed[a] || fixed[v]) {
                row[v] = weight;
            }
        }
    }
    p
}

/// The cell's share pᵀ K p of the Galerkin coarse operator Pᵀ A P, from its element matrix
/// `k` (Dirichlet rows and columns already eliminated, diagonal kept) and its interpolation
/// `p` ([`cell_interpolation`]). Summed over cells this is Pᵀ A P exactly, because P is the
/// same local rule in every cell that shares a node, so the coarse operator is assembled
/// beside the fine one and needs no sparse matrix product.
pub fn galerkin_block(k: &[[f64; NN]; NN], p: &[[f64; CORNERS]; NN]) -> [[f64; CORNERS]; CORNERS] {
    // A column of p has at most four non-zeros (the corner, its two edges, the centre): visit
    // only those, which halves the work of the dense product.
    let mut support = [[(0usize, 0.0f64); 4]; CORNERS];
    let mut len = [0usize; CORNERS];
    for (b, p_b) in p.iter().enumerate() {
        for (v, &w) in p_b.iter().enumerate() {
            if w != 0.0 {
                support[v][len[v]] = (b, w);
                len[v] += 1;
            }
        }
    }
    let mut kp = [[0.0; CORNERS]; NN];
    for (kp_a, k_a) in kp.iter_mut().zip(k) {
        for v in 0..CORNERS {
            kp_a[v] = support[v][..len[v]].iter().map(|&(b, w)| w * k_a[b]).sum();
        }
    }
    let mut c = [[0.0; CORNERS]; CORNERS];
    for (u, c_u) in c.iter_mut().enumerate() {
        for (v, c_uv) in c_u.iter_mut().enumerate() {
            *c_uv = support[u][..len[u]]
                .iter()
                .map(|&(a, w)| w * kp[a][v])
                .sum();
        }
    }
    c
}

/// One row of the interpolation: a fine (Q2) PETSc row and its coarse (Q1) columns and weights.
pub type InterpolationRow = (i32, Vec<(i32, f64)>);

/// The corner (vertex) nodes numbered as a distributed Q1 space, each owned by the rank that
/// owns it as a Q2 node, in the Q2 PETSc order (so the coarse ranges are contiguous too).
#[derive(Debug, Clone)]
pub struct VertexSpace {
    /// Coarse PETSc index of each node (natural order); -1 for mid-edge and centre nodes.
    pub coarse_of: Vec<i32>,
    /// First coarse index owned by each rank, length size + 1.
    pub offsets: Vec<usize>,
}

impl VertexSpace {
    /// Number the vertices of `mesh` distributed as `dist`.
    pub fn new(mesh: &Mesh, dist: &Distribution) -> VertexSpace {
        let vertex = mesh.vertex_mask();
        let mut coarse_of = vec![-1i32; mesh.num_nodes()];
        let mut offsets = vec![0usize; dist.size as usize + 1];
        // Fine PETSc ranges are contiguous per rank, so numbering the vertices in fine PETSc
        // order makes the coarse ranges contiguous with the same owners.
        let mut next = 0i32;
        for &n in &dist.natural_of {
            if vertex[n] {
                coarse_of[n] = next;
                offsets[dist.node_owner[n] as usize + 1] += 1;
                next += 1;
            }
        }
        for r in 0..dist.size as usize {
            offsets[r + 1] += offsets[r];
        }
        VertexSpace { coarse_of, offsets }
    }

    /// Coarse unknowns owned by `rank`.
    pub fn owned_len(&self, rank: i32) -> usize {
        self.offsets[rank as usize + 1] - self.offsets[rank as usize]
    }

    /// Interpolation rows of the fine nodes `dist`'s rank owns, in PETSc row order.
    ///
    /// Dirichlet (`fixed`) nodes are eliminated in the fine matrix, so the coarse correction
    /// must not move them: a fixed mid-edge node gets an empty row, a free node drops its fixed
    /// parents (homogeneous Dirichlet data for the error), and a fixed vertex keeps only itself.
    /// The Galerkin coarse operator Pᵀ A P then decouples the fixed vertices with A's diagonal.
    pub fn interpolation_rows(
        &self,
        mesh: &Mesh,
        dist: &Distribution,
        fixed: &[bool],
    ) -> Vec<InterpolationRow> {
        let lo = dist.offsets[dist.rank as usize];
        let mut rows: Vec<Option<Vec<(i32, f64)>>> = vec![None; dist.owned_len()];
        for &c in &dist.my_cells {
            let cell = &mesh.cells[c];
            let p = cell_interpolation(&cell.map(|n| fixed[n]));
            for (a, &n) in cell.iter().enumerate() {
                let Some(slot) = (dist.petsc_of[n] as usize)
                    .checked_sub(lo)
                    .and_then(|l| rows.get_mut(l))
                else {
                    continue;
                };
                if slot.is_none() {
                    let parents = (0..CORNERS).filter(|&v| p[a][v] != 0.0);
                    let row = parents.map(|v| (self.coarse_of[cell[v]], p[a][v]));
                    *slot = Some(row.collect());
                }
            }
        }
        rows.into_iter()
            .enumerate()
            .map(|(l, r)| {
                (
                    (lo + l) as i32,
                    r.expect("every owned node is in a local cell"),
                )
            })
            .collect()
    }

    /// Non-zeros per row of `rows` in the coarse columns this rank owns and in the others.
    pub fn row_sparsity(&self, rank: i32, rows: &[InterpolationRow]) -> (Vec<i32>, Vec<i32>) {
        let own = self.offsets[rank as usize] as i32..self.offsets[rank as usize + 1] as i32;
        rows.iter()
            .map(|(_, cols)| {
                let d = cols.iter().filter(|(c, _)| own.contains(c)).count() as i32;
                (d, cols.len() as i32 - d)
            })
            .unzip()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::partition::partition_cells;
    use nalgebra::DMatrix;

    /// Interpolated vertex values of a bilinear function equal it at every Q2 node of an
    /// affine mesh, on every rank of a 3-way partition; the coarse numbering is a permutation
    /// with contiguous ranges.
    #[test]
    fn interpolation_reproduces_bilinear_functions() {
        let mesh = crate::mesh::rectangle([0.0, 2.0], [0.0, 1.0], 6, 5);
        let part = partition_cells(&mesh, 3).unwrap();
        let f = |x: [f64; 2]| 1.0 + 2.0 * x[0] - 3.0 * x[1] + 0.5 * x[0] * x[1];
        let none = vec![false; mesh.num_nodes()];
        let mut seen = 0;
        for rank in 0..3 {
            let dist = Distribution::new(&mesh, part.clone(), rank, 3);
            let space = VertexSpace::new(&mesh, &dist);
            assert_eq!(space.offsets[3], 7 * 6);
            let mut value_of = vec![0.0; 7 * 6];
            for (n, &c) in space.coarse_of.iter().enumerate() {
                if c >= 0 {
                    value_of[c as usize] = f(mesh.nodes[n]);
                }
            }
            let rows = space.interpolation_rows(&mesh, &dist, &none);
            assert_eq!(rows.len(), dist.owned_len());
            for (g, cols) in &rows {
                let v: f64 = cols.iter().map(|&(c, w)| w * value_of[c as usize]).sum();
                let x = mesh.nodes[dist.natural_of[*g as usize]];
                assert!((v - f(x)).abs() < 1e-13, "node {x:?}: {v} against {}", f(x));
            }
            let (d, o) = space.row_sparsity(rank, &rows);
            let total: i32 = d.iter().chain(&o).sum();
            assert_eq!(
                total as usize,
                rows.iter().map(|r| r.1.len()).sum::<usize>()
            );
            seen += space.owned_len(rank);
        }
        assert_eq!(seen, 42);
    }

    /// Fixed nodes: a fixed mid-edge node has no coarse parents, a free node none that is
    /// fixed, a fixed vertex only itself.
    #[test]
    fn fixed_nodes_are_not_moved_by_the_coarse_correction() {
        let mesh = crate::mesh::rectangle([0.0, 1.0], [0.0, 1.0], 3, 3);
        let dist = Distribution::new(&mesh, vec![0; mesh.num_cells()], 0, 1);
        let space = VertexSpace::new(&mesh, &dist);
        let fixed = &mesh.on_wall;
        for (g, cols) in space.interpolation_rows(&mesh, &dist, fixed) {
            let n = dist.natural_of[g as usize];
            let vertex = space.coarse_of[n] >= 0;
            match (fixed[n], vertex) {
                (true, true) => assert_eq!(cols, vec![(space.coarse_of[n], 1.0)]),
                (true, false) => assert!(cols.is_empty()),
                (false, _) => {
                    for (c, _) in cols {
                        let v = space.coarse_of.iter().position(|&x| x == c).unwrap();
                        assert!(!fixed[v], "free node {n} interpolates from fixed {v}");
                    }
                }
            }
        }
    }

    /// Element matrix of -Δ on `cell` of `mesh`, with its `fixed` nodes eliminated.
    fn laplace_element(mesh: &Mesh, cell: usize, fixed: &[bool]) -> [[f64; NN]; NN] {
        use crate::fem::{geometry::for_each_point, poisson::ElementSystem};
        let nodes = mesh.cells[cell];
        let coords = nodes.map(|n| mesh.nodes[n]);
        let mut e = ElementSystem::zero();
        for_each_point(&coords, 1, |p| e.add_diffusion(p, 1.0, 0.0));
        e.apply_dirichlet(&nodes.map(|n| fixed[n]), &[0.0; NN]);
        e.k
    }

    /// On a square the Galerkin block of the Q2 Laplacian is the bilinear element's stiffness:
    /// 2/3 on the diagonal, -1/6 along an edge, -1/3 across the diagonal.
    #[test]
    fn galerkin_block_of_the_laplacian_is_the_bilinear_stiffness() {
        let mesh = crate::mesh::rectangle([0.0, 0.5], [0.0, 0.5], 1, 1);
        let k = laplace_element(&mesh, 0, &[false; NN]);
        let c = galerkin_block(&k, &cell_interpolation(&[false; NN]));
        for (u, row) in c.iter().enumerate() {
            for (v, &value) in row.iter().enumerate() {
                let exact = match (v + CORNERS - u) % CORNERS {
                    0 => 2.0 / 3.0,
                    2 => -1.0 / 3.0,
                    _ => -1.0 / 6.0,
                };
                assert!((value - exact).abs() < 1e-14, "({u}, {v}): {value}");
            }
        }
    }

    /// Summed over the cells, the Galerkin blocks equal Pᵀ A P of the assembled matrices
    /// (dense here), with Dirichlet nodes on the wall eliminated as in the magnetic problem.
    #[test]
    fn summed_galerkin_blocks_are_the_triple_product() {
        let mesh = crate::mesh::rectangle([0.0, 1.0], [0.0, 2.0], 3, 4);
        let dist = Distribution::new(&mesh, vec![0; mesh.num_cells()], 0, 1);
        let space = VertexSpace::new(&mesh, &dist);
        let fixed = &mesh.on_wall;
        let (nf, nc) = (mesh.num_nodes(), space.offsets[1]);
        let mut a = DMatrix::<f64>::zeros(nf, nf);
        let mut direct = DMatrix::<f64>::zeros(nc, nc);
        for (c, cell) in mesh.cells.iter().enumerate() {
            let k = laplace_element(&mesh, c, fixed);
            let rows = cell.map(|n| dist.petsc_of[n] as usize);
            for (x, &r) in rows.iter().enumerate() {
                for (y, &s) in rows.iter().enumerate() {
                    a[(r, s)] += k[x][y];
                }
            }
            let block = galerkin_block(&k, &cell_interpolation(&cell.map(|n| fixed[n])));
            let vertex = cell.map(|n| space.coarse_of[n]);
            for u in 0..CORNERS {
                for v in 0..CORNERS {
                    // The assembly ignores fixed rows and columns except their diagonal.
                    if u == v || !(fixed[cell[u]] || fixed[cell[v]]) {
                        direct[(vertex[u] as usize, vertex[v] as usize)] += block[u][v];
                    } else {
                        assert_eq!(block[u][v], 0.0, "fixed coupling in cell {c}");
                    }
                }
            }
        }
        let mut p = DMatrix::<f64>::zeros(nf, nc);
        for (row, cols) in space.interpolation_rows(&mesh, &dist, fixed) {
            for (col, w) in cols {
                p[(row as usize, col as usize)] = w;
            }
        }
        let triple = p.transpose() * a * p;
        let err = (&triple - &direct).amax();
        assert!(err < 1e-13 * triple.amax(), "max difference {err:e}");
    }
}
