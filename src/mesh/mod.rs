//! Structured nine-node (Q2) quadrilateral meshes.
//!
//! magsim discretises the Stokes flow with Taylor–Hood Q2/Q1 elements: velocity lives on all
//! nine nodes of every cell, pressure on the cell corners only (see [`Mesh::vertex_mask`]).
//! Geometry is isoparametric, so curved walls are represented by the same quadratic map as the
//! velocity, which keeps the geometric error (O(h^4) in area) below the discretisation error.
//!
//! Meshes are small compared with the solver state (≈ 1M nodes at most), so every rank builds
//! the same [`Mesh`] deterministically; generation order is the "natural" global order that
//! [`partition`] and [`numbering`] start from.
//!
//! * [`rectangle()`]: uniform lattice on an axis-aligned rectangle.
//! * [`circle()`]: O-grid (square core plus four curved blocks) on a disc.
//! * [`topology`]: derived connectivity (dual graph, node→cell incidence, boundary edges).

pub mod coarse;
pub mod fitted;
pub mod locate;
pub mod numbering;
pub mod ogrid;
pub mod partition;
pub mod rectangle;
pub mod topology;

pub use ogrid::circle;
pub use rectangle::rectangle;
pub use topology::{EDGES, NO_NEIGHBOUR};

/// A Q2 mesh held identically on every rank (generation order = "natural" global order).
///
/// Lengths (coordinates and `h`) are in whatever unit the caller passed to the generator.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    /// Node coordinates `[x, y]`.
    pub nodes: Vec<[f64; 2]>,
    /// Node indices per cell in XDMF `Quadrilateral_9` / VTK biquadratic order:
    /// 0..3 corners counter-clockwise (reference (-1,-1), (1,-1), (1,1), (-1,1)),
    /// 4 mid(0,1), 5 mid(1,2), 6 mid(2,3), 7 mid(3,0), 8 centre.
    pub cells: Vec<[usize; 9]>,
    /// Per node: lies on the outer boundary (no-slip / Dirichlet nodes).
    pub on_wall: Vec<bool>,
    /// Characteristic element size (same length unit as `nodes`): the largest element width,
    /// so that it bounds every cell for mesh-dependent parameters and CFL-type estimates.
    pub h: f64,
}

impl Mesh {
    /// Number of nodes (Q2 velocity degrees of freedom per component).
    pub fn num_nodes(&self) -> usize {
        self.nodes.len()
    }

    /// Number of cells.
    pub fn num_cells(&self) -> usize {
        self.cells.len()
    }
}

/// Lattice offsets `[ξ-step, η-step]` (0, 1 or 2 half-cells) of the nine local nodes of a cell
/// inside its 3×3 block of lattice nodes, in the VTK biquadratic order documented on
/// [`Mesh::cells`]. Generators only have to map lattice positions to node indices.
pub(crate) const Q2_LATTICE: [[usize; 2]; 9] = [
    [0, 0],
    [2, 0],
    [2, 2],
    [0, 2],
    [1, 0],
    [2, 1],
    [1, 2],
    [0, 1],
    [1, 1],
];

/// Builds one cell from `node(u, v)`, the global index of the lattice node `u` half-cells along
/// the local ξ axis and `v` along η from the cell's first corner. The caller picks ξ, η so that
/// ξ × η points out of the plane (counter-clockwise cell).
pub(crate) fn q2_cell(node: impl Fn(usize, usize) -> usize) -> [usize; 9] {
    Q2_LATTICE.map(|[u, v]| node(u, v))
}

/// Test helpers shared by the generator tests: an independent Q2 isoparametric map (shape
/// function derivatives, Jacobian, 3×3 Gauss area) and a topological consistency check that
/// does not reuse the code under test.
#[cfg(test)]
pub(crate) mod testkit {
    use super::{Mesh, EDGES};
    use std::collections::HashMap;

    /// Reference coordinates of the nine local nodes.
    pub use crate::fem::q2::NODES as REF;

    /// 1D quadratic Lagrange basis on the nodes -1, 0, 1: values and derivatives at `t`.
    fn lagrange(t: f64) -> ([f64; 3], [f64; 3]) {
        let v = [0.5 * t * (t - 1.0), 1.0 - t * t, 0.5 * t * (t + 1.0)];
        let d = [t - 0.5, -2.0 * t, t + 0.5];
        (v, d)
    }

    /// Index of a reference coordinate -1, 0, 1 in the 1D basis.
    fn slot(r: f64) -> usize {
        (r + 1.0).round() as usize
    }

    /// Q2 shape function values and reference gradients at `(xi, eta)`.
    pub fn shape(xi: f64, eta: f64) -> ([f64; 9], [[f64; 2]; 9]) {
        let (lx, dx) = lagrange(xi);
        let (ly, dy) = lagrange(eta);
        let mut n = [0.0; 9];
        let mut g = [[0.0; 2]; 9];
        for (a, r) in REF.iter().enumerate() {
            let (i, j) = (slot(r[0]), slot(r[1]));
            n[a] = lx[i] * ly[j];
            g[a] = [dx[i] * ly[j], lx[i] * dy[j]];
        }
        (n, g)
    }

    /// Determinant of the Q2 isoparametric Jacobian of `cell` at `(xi, eta)`.
    pub fn det_j(mesh: &Mesh, cell: usize, xi: f64, eta: f64) -> f64 {
        let (_, g) = shape(xi, eta);
        let mut j = [[0.0; 2]; 2];
        for (a, &n) in mesh.cells[cell].iter().enumerate() {
            let p = mesh.nodes[n];
            for d in 0..2 {
                j[d][0] += p[d] * g[a][0];
                j[d][1] += p[d] * g[a][1];
            }
        }
        j[0][0] * j[1][1] - j[0][1] * j[1][0]
    }

    /// 3-point Gauss–Legendre rule on [-1, 1] as (point, weight).
    pub fn gauss3() -> [(f64, f64); 3] {
        let p = (0.6f64).sqrt();
        [(-p, 5.0 / 9.0), (0.0, 8.0 / 9.0), (p, 5.0 / 9.0)]
    }

    /// Total area of the Q2 geometry. det J is at most cubic per direction, so 3×3 Gauss is
    /// exact: this is the exact area enclosed by the piecewise-quadratic boundary.
    pub fn area(mesh: &Mesh) -> f64 {
        let g = gauss3();
        let mut sum = 0.0;
        for c in 0..mesh.num_cells() {
            for &(xi, wx) in &g {
                for &(eta, wy) in &g {
                    sum += wx * wy * det_j(mesh, c, xi, eta);
                }
            }
        }
        sum
    }

    /// Asserts every cell is counter-clockwise: bilinear corner Jacobian (cross product of the
    /// two edges leaving each corner) and the Q2 Jacobian at the nine nodes and 3×3 Gauss points.
    pub fn assert_positive_jacobians(mesh: &Mesh) {
        let g = gauss3();
        for (c, cell) in mesh.cells.iter().enumerate() {
            for i in 0..4 {
                let p = mesh.nodes[cell[i]];
                let a = mesh.nodes[cell[(i + 1) % 4]];
                let b = mesh.nodes[cell[(i + 3) % 4]];
                let cross = (a[0] - p[0]) * (b[1] - p[1]) - (a[1] - p[1]) * (b[0] - p[0]);
                assert!(
                    cross > 0.0,
                    "cell {c}: bilinear Jacobian {cross} at corner {i}"
                );
            }
            for r in REF {
                let d = det_j(mesh, c, r[0], r[1]);
                assert!(d > 0.0, "cell {c}: Q2 Jacobian {d} at node {r:?}");
            }
            for &(xi, _) in &g {
                for &(eta, _) in &g {
                    let d = det_j(mesh, c, xi, eta);
                    assert!(d > 0.0, "cell {c}: Q2 Jacobian {d} at Gauss ({xi}, {eta})");
                }
            }
        }
    }

    /// One cell's use of an undirected edge: (cell, midpoint node, traversed low → high).
    type EdgeUse = (usize, usize, bool);

    /// Checks connectivity independently of `topology` (edges keyed by their corner pair) and
    /// compares it with `node_cells`, `dual_graph`, `boundary_edges` and `on_wall`.
    /// Returns the number of boundary edges.
    pub fn check_topology(mesh: &Mesh) -> usize {
        let (nn, nc) = (mesh.num_nodes(), mesh.num_cells());
        assert_eq!(mesh.on_wall.len(), nn);
        check_node_cells(mesh);
        let mut edges: HashMap<(usize, usize), Vec<EdgeUse>> = HashMap::new();
        for (c, cell) in mesh.cells.iter().enumerate() {
            for [a, m, b] in EDGES {
                let (a, b) = (cell[a], cell[b]);
                let key = (a.min(b), a.max(b));
                edges.entry(key).or_default().push((c, cell[m], a < b));
            }
        }
        let (off, list) = mesh.node_cells();
        let mut nbrs = vec![Vec::new(); nc];
        let mut wall = vec![false; nn];
        let mut boundary = 0;
        for (&(a, b), users) in &edges {
            let mut cs: Vec<usize> = users.iter().map(|u| u.0).collect();
            cs.sort_unstable();
            let mid = users[0].1;
            // The midpoint node belongs to exactly the cells sharing this edge.
            assert_eq!(&list[off[mid]..off[mid + 1]], &cs[..], "edge ({a},{b})");
            match users[..] {
                [_] => {
                    boundary += 1;
                    for v in [a, mid, b] {
                        wall[v] = true;
                    }
                }
                [(c0, m0, f0), (c1, m1, f1)] => {
                    assert_eq!(m0, m1, "edge ({a},{b}) has two midpoints");
                    assert_ne!(
                        f0, f1,
                        "cells {c0},{c1} traverse edge in the same direction"
                    );
                    nbrs[c0].push(c1);
                    nbrs[c1].push(c0);
                }
                _ => panic!("edge ({a},{b}) shared by {} cells", users.len()),
            }
        }
        assert_eq!(wall, mesh.on_wall, "on_wall != nodes on boundary edges");
        assert_eq!(mesh.boundary_edges().len(), boundary);
        check_dual_graph(mesh, &mut nbrs);
        boundary
    }

    /// node_cells lists, for every node, exactly the cells containing it, sorted.
    fn check_node_cells(mesh: &Mesh) {
        let (off, list) = mesh.node_cells();
        assert_eq!(off.len(), mesh.num_nodes() + 1);
        assert_eq!(off[0], 0);
        assert_eq!(list.len(), 9 * mesh.num_cells());
        assert_eq!(*off.last().unwrap(), list.len());
        for v in 0..mesh.num_nodes() {
            let cs = &list[off[v]..off[v + 1]];
            assert!(!cs.is_empty(), "node {v} belongs to no cell");
            assert!(cs.windows(2).all(|w| w[0] < w[1]), "node {v}: {cs:?}");
            for &c in cs {
                assert!(mesh.cells[c].contains(&v));
            }
        }
        for cell in &mesh.cells {
            let mut s = cell.to_vec();
            s.sort_unstable();
            s.dedup();
            assert_eq!(s.len(), 9, "repeated node in cell {cell:?}");
        }
    }

    /// dual_graph equals the expected symmetric adjacency `nbrs`.
    fn check_dual_graph(mesh: &Mesh, nbrs: &mut [Vec<usize>]) {
        let (xadj, adj) = mesh.dual_graph();
        assert_eq!(xadj.len(), mesh.num_cells() + 1);
        assert_eq!(xadj[0], 0);
        assert_eq!(*xadj.last().unwrap() as usize, adj.len());
        for (c, want) in nbrs.iter_mut().enumerate() {
            want.sort_unstable();
            let got: Vec<usize> = adj[xadj[c] as usize..xadj[c + 1] as usize]
                .iter()
                .map(|&j| j as usize)
                .collect();
            assert_eq!(&got, want, "dual graph of cell {c}");
        }
    }

    /// Bitwise equality (f64 `==` would hide differing NaN payloads and signed zeros).
    pub fn assert_identical(a: &Mesh, b: &Mesh) {
        assert_eq!(a.cells, b.cells);
        assert_eq!(a.on_wall, b.on_wall);
        assert_eq!(a.h.to_bits(), b.h.to_bits());
        assert_eq!(a.nodes.len(), b.nodes.len());
        for (p, q) in a.nodes.iter().zip(&b.nodes) {
            assert_eq!(p.map(f64::to_bits), q.map(f64::to_bits));
        }
    }

    #[test]
    fn shape_functions_are_interpolatory_and_exact_on_reference_cell() {
        for (a, r) in REF.iter().enumerate() {
            let (n, g) = shape(r[0], r[1]);
            for (b, nb) in n.iter().enumerate() {
                assert!((nb - f64::from(u8::from(a == b))).abs() < 1e-15);
            }
            let gs = g.iter().fold([0.0; 2], |s, x| [s[0] + x[0], s[1] + x[1]]);
            assert!(gs[0].abs() < 1e-14 && gs[1].abs() < 1e-14);
        }
        let mesh = Mesh {
            nodes: REF.to_vec(),
            cells: vec![std::array::from_fn(|i| i)],
            on_wall: vec![true; 9],
            h: 2.0,
        };
        assert!((det_j(&mesh, 0, 0.3, -0.7) - 1.0).abs() < 1e-15);
        assert!((area(&mesh) - 4.0).abs() < 1e-14);
    }
}
