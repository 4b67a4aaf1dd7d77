//! O-grid Q2 mesh of a disc (the cylindrical-cavity cases).
//!
//! A disc cannot be meshed by one structured block without degenerate cells at the centre, so
//! the O-grid uses five blocks: a central square `[-c, c]²` (`c = R/2`) of `m × m` cells, and
//! four curved blocks (east, north, west, south) of `m` tangential × `k` radial cells that
//! connect each side of the square to a quarter of the circle. With `m = n/2`, `k = n/4` the
//! cells are about `2R/n` wide everywhere (square: `2c/m`; radial: `(R - c)/k` on the axes).
//!
//! Shared nodes are merged topologically (no coordinate hashing): the curved blocks form one
//! closed ring of `4m` cells per radial layer, whose innermost ring of nodes *is* the square's
//! perimeter. Node order: square lattice (row by row, x fastest), then rings from the square
//! outwards, each ring counter-clockwise starting at the square's south-east corner. Cells:
//! square (row by row), then ring layers outwards, each counter-clockwise from the same place.

use super::{q2_cell, Mesh};
use std::f64::consts::FRAC_PI_4;

/// Q2 O-grid mesh of the disc of `radius` around `center` (lengths in the caller's unit) with
/// `n` elements across the diameter; `h = 2R/n`.
///
/// Curved-block nodes are placed by the linear transfinite blend
/// `x(s, t) = (1 - t)·(c, c·s) + t·R·(cos θ, sin θ)`, `θ = s·π/4`, `s ∈ [-1, 1]` tangential,
/// `t ∈ [0, 1]` radial (east block; the others are exact quarter turns of it), evaluated at the
/// Q2 node parameters. The geometry is therefore isoparametric: the wall nodes (`on_wall`) lie
/// exactly on the circle and the quadratic boundary approximates it with O(h^4) area error.
///
/// Counts (`m = n/2`, `k = n/4`): `(2m+1)² + 16mk = (n+1)² + 2n²` nodes, `m² + 4mk = 3n²/4`
/// cells, `(m+1)² + 4mk` vertex (pressure) nodes, `8m = 4n` wall nodes.
///
/// # Panics
/// If `n` is not a multiple of 4 or is below 8, or `radius` is not positive and finite (the
/// case validation guarantees none of these happens).
pub fn circle(center: [f64; 2], radius: f64, n: usize) -> Mesh {
    assert!(
        n >= 8 && n % 4 == 0,
        "circle: elements across the diameter must be a multiple of 4 and >= 8, got {n}"
    );
    assert!(
        radius.is_finite() && radius > 0.0 && center.iter().all(|v| v.is_finite()),
        "circle: need a finite centre and a positive finite radius, got {center:?}, {radius}"
    );
    let grid = OGrid { m: n / 2, k: n / 4 };
    let local = grid.local_nodes(radius);
    let nodes = local
        .iter()
        .map(|p| [center[0] + p[0], center[1] + p[1]])
        .collect();
    let mut on_wall = vec![false; grid.num_nodes()];
    let wall = grid.ring_node(2 * grid.k, 0);
    on_wall[wall..].fill(true);
    Mesh {
        nodes,
        cells: grid.cells(),
        on_wall,
        h: 2.0 * radius / n as f64,
    }
}

/// Block sizes and the (purely topological) node numbering of the O-grid; the fitted meshes'
/// generator (`fitted::layers`) numbers its two radial rings with it too.
pub(in crate::mesh) struct OGrid {
    /// Cells per side of the central square = tangential cells per curved block.
    pub m: usize,
    /// Radial cells per curved block.
    pub k: usize,
}

impl OGrid {
    /// Lattice nodes per side of the central square.
    pub fn side(&self) -> usize {
        2 * self.m + 1
    }

    /// Nodes per ring (each of the four blocks contributes `2m`; its last column is the next
    /// block's first).
    pub fn ring_len(&self) -> usize {
        8 * self.m
    }

    pub fn num_nodes(&self) -> usize {
        self.side() * self.side() + 2 * self.k * self.ring_len()
    }

    /// Appends the nodes of the central square `[-c, c]²` in node-index order (row by row, x
    /// fastest). `c·(i - m)/m` is exactly antisymmetric in `i`, so the square is exactly
    /// symmetric.
    pub fn push_square(&self, c: f64, out: &mut Vec<[f64; 2]>) {
        let m = self.m as f64;
        for j in 0..self.side() {
            let y = c * (j as f64 - m) / m;
            for i in 0..self.side() {
                out.push([c * (i as f64 - m) / m, y]);
            }
        }
    }

    /// Square lattice node `(i, j)`, `i` along x.
    fn core_node(&self, i: usize, j: usize) -> usize {
        j * self.side() + i
    }

    /// Node at ring position `p` (taken modulo the ring length, which closes the ring) and
    /// radial lattice index `r ∈ 0..=2k`; ring 0 is the square's perimeter.
    pub fn ring_node(&self, r: usize, p: usize) -> usize {
        let p = p % self.ring_len();
        if r > 0 {
            return self.side() * self.side() + (r - 1) * self.ring_len() + p;
        }
        let (top, a) = (2 * self.m, p % (2 * self.m));
        match p / (2 * self.m) {
            0 => self.core_node(top, a),       // east side, going north
            1 => self.core_node(top - a, top), // north side, going west
            2 => self.core_node(0, top - a),   // west side, going south
            _ => self.core_node(a, 0),         // south side, going east
        }
    }

    /// Node coordinates relative to the centre, in node-index order.
    fn local_nodes(&self, radius: f64) -> Vec<[f64; 2]> {
        let (m, c) = (self.m as f64, 0.5 * radius);
        let mut out = Vec::with_capacity(self.num_nodes());
        self.push_square(c, &mut out);
        // East-block end points (square edge, circle) per tangential lattice position.
        let ends: Vec<([f64; 2], [f64; 2])> = (0..2 * self.m)
            .map(|a| {
                let s = (a as f64 - m) / m;
                let (sin, cos) = (s * FRAC_PI_4).sin_cos();
                ([c, c * s], [radius * cos, radius * sin])
            })
            .collect();
        for r in 1..=2 * self.k {
            let t = r as f64 / (2 * self.k) as f64; // exactly 1 on the wall
            for b in 0..4 {
                for &(inner, outer) in &ends {
                    let p = [
                        (1.0 - t) * inner[0] + t * outer[0],
                        (1.0 - t) * inner[1] + t * outer[1],
                    ];
                    out.push(quarter_turns(p, b));
                }
            }
        }
        out
    }

    /// Cell connectivity: square first, then the ring layers.
    pub fn cells(&self) -> Vec<[usize; 9]> {
        let mut cells = Vec::with_capacity(self.m * self.m + 4 * self.m * self.k);
        for ej in 0..self.m {
            for ei in 0..self.m {
                // ξ along +x, η along +y.
                cells.push(q2_cell(|u, v| self.core_node(2 * ei + u, 2 * ej + v)));
            }
        }
        for er in 0..self.k {
            for ep in 0..4 * self.m {
                // ξ radially outwards, η tangentially counter-clockwise: ξ × η points out of
                // the plane, so the cell is counter-clockwise.
                cells.push(q2_cell(|u, v| self.ring_node(2 * er + u, 2 * ep + v)));
            }
        }
        cells
    }
}

/// Rotates `p` by `b` quarter turns counter-clockwise; exact (component swaps and negations),
/// so nodes on block interfaces agree bit for bit with their neighbours' construction.
pub(in crate::mesh) fn quarter_turns(p: [f64; 2], b: usize) -> [f64; 2] {
    match b % 4 {
        0 => p,
        1 => [-p[1], p[0]],
        2 => [-p[0], -p[1]],
        _ => [p[1], -p[0]],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::testkit::{area, assert_identical, assert_positive_jacobians, check_topology};
    use crate::mesh::NO_NEIGHBOUR;
    use std::collections::HashSet;
    use std::f64::consts::PI;

    const C: [f64; 2] = [0.4, -1.3];
    const R: f64 = 0.75;

    fn dist(p: [f64; 2]) -> f64 {
        (p[0] - C[0]).hypot(p[1] - C[1])
    }

    #[test]
    fn counts() {
        for n in [8, 12, 16, 40] {
            let (m, k) = (n / 2, n / 4);
            let mesh = circle(C, R, n);
            assert_eq!(mesh.num_cells(), m * m + 4 * m * k);
            assert_eq!(mesh.num_cells(), 3 * n * n / 4);
            assert_eq!(mesh.num_nodes(), (2 * m + 1).pow(2) + 4 * (2 * m) * (2 * k));
            assert_eq!(mesh.num_nodes(), (n + 1).pow(2) + 2 * n * n);
            let verts = mesh.vertex_mask().iter().filter(|&&b| b).count();
            assert_eq!(verts, (m + 1).pow(2) + 4 * m * k);
            assert_eq!(mesh.on_wall.iter().filter(|&&b| b).count(), 8 * m);
            assert!((mesh.h - 2.0 * R / n as f64).abs() < 1e-15);
        }
    }

    #[test]
    fn wall_nodes_exactly_on_circle_and_interior_strictly_inside() {
        for n in [8, 20, 64] {
            let mesh = circle(C, R, n);
            // Interior nodes are at least (1 - t)(R - c√2) inside, t = 1 - 1/(2k).
            let gap = 0.99 * (1.0 - 0.5 * 2f64.sqrt()) * R / (n / 2) as f64;
            for (p, &w) in mesh.nodes.iter().zip(&mesh.on_wall) {
                if w {
                    assert!((dist(*p) - R).abs() < 1e-12 * R, "wall node {p:?}");
                } else {
                    assert!(dist(*p) < R - gap, "interior node {p:?} too close to wall");
                }
            }
        }
    }

    #[test]
    fn area_converges_at_fourth_order() {
        let exact = PI * R * R;
        let errs: Vec<f64> = [8, 16, 32, 64]
            .iter()
            .map(|&n| (area(&circle(C, R, n)) - exact).abs() / exact)
            .collect();
        assert!(errs[0] < 1e-4, "coarse area error {}", errs[0]);
        for w in errs.windows(2) {
            assert!(
                w[0] / w[1] > 14.0,
                "error ratio {} (errors {errs:?})",
                w[0] / w[1]
            );
        }
    }

    #[test]
    fn topology_is_conforming() {
        for n in [8, 12, 24] {
            let (m, k) = (n / 2, n / 4);
            let mesh = circle(C, R, n);
            assert_eq!(check_topology(&mesh), 4 * m);
            let (_, adj) = mesh.dual_graph();
            assert_eq!(adj.len(), 4 * mesh.num_cells() - 4 * m);
            // Ring cells have 4 neighbours except on the wall; core corner cells have 4 too
            // (two square cells, two ring cells).
            let nbr = mesh.edge_neighbours();
            let boundary_cells = nbr.iter().filter(|l| l.contains(&NO_NEIGHBOUR)).count();
            assert_eq!(boundary_cells, 4 * m);
            assert!(nbr[..m * m].iter().all(|l| !l.contains(&NO_NEIGHBOUR)));
            assert_eq!(mesh.num_cells(), m * m + 4 * m * k);
        }
    }

    #[test]
    fn cells_are_counter_clockwise() {
        for n in [8, 12, 32] {
            assert_positive_jacobians(&circle(C, R, n));
        }
    }

    #[test]
    fn exactly_symmetric_under_quarter_turns() {
        let mesh = circle([0.0, 0.0], R, 16);
        // Adding 0.0 folds -0.0 into +0.0.
        let key = |p: [f64; 2]| [(p[0] + 0.0).to_bits(), (p[1] + 0.0).to_bits()];
        let set: HashSet<[u64; 2]> = mesh.nodes.iter().map(|&p| key(p)).collect();
        assert_eq!(set.len(), mesh.num_nodes(), "coincident nodes");
        for &p in &mesh.nodes {
            assert!(
                set.contains(&key(quarter_turns(p, 1))),
                "{p:?} has no image"
            );
        }
    }

    #[test]
    fn no_coincident_nodes() {
        let mesh = circle(C, R, 24);
        let mut pts: Vec<[f64; 2]> = mesh.nodes.clone();
        pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
        let tol = 1e-6 * mesh.h;
        for (i, p) in pts.iter().enumerate() {
            for q in pts[i + 1..].iter().take_while(|q| q[0] - p[0] < tol) {
                assert!((q[1] - p[1]).abs() >= tol, "nodes {p:?} and {q:?} coincide");
            }
        }
    }

    #[test]
    fn deterministic() {
        assert_identical(&circle(C, R, 20), &circle(C, R, 20));
    }

    #[test]
    #[should_panic(expected = "multiple of 4")]
    fn rejects_bad_n() {
        circle(C, R, 10);
    }

    #[test]
    #[should_panic(expected = "positive finite radius")]
    fn rejects_bad_radius() {
        circle(C, -1.0, 8);
    }
}
