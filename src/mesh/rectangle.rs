//! Uniform Q2 mesh of an axis-aligned rectangle (channel and box cases).

use super::{q2_cell, Mesh};

/// Uniform `nx × ny` Q2 mesh of `[x[0], x[1]] × [y[0], y[1]]` (lengths in the caller's unit).
///
/// The `(2nx+1) × (2ny+1)` lattice nodes are numbered row by row, x fastest; cells likewise.
/// Every node on the four sides is flagged `on_wall`. `h = max(dx, dy)` with `dx`, `dy` the
/// element sizes, the conservative choice for anisotropic cells.
///
/// # Panics
/// If `nx` or `ny` is zero or an extent is empty, inverted or not finite (the case validation
/// guarantees none of these happens).
pub fn rectangle(x: [f64; 2], y: [f64; 2], nx: usize, ny: usize) -> Mesh {
    assert!(
        nx >= 1 && ny >= 1,
        "rectangle: need at least one element per direction, got {nx} × {ny}"
    );
    let valid = |r: [f64; 2]| r[0].is_finite() && r[1].is_finite() && r[1] > r[0];
    assert!(
        valid(x) && valid(y),
        "rectangle: extent must be finite and increasing, got x = {x:?}, y = {y:?}"
    );
    let (px, py) = (2 * nx + 1, 2 * ny + 1);
    let mut nodes = Vec::with_capacity(px * py);
    let mut on_wall = Vec::with_capacity(px * py);
    for j in 0..py {
        let yj = lerp(y, j, 2 * ny);
        for i in 0..px {
            nodes.push([lerp(x, i, 2 * nx), yj]);
            on_wall.push(i == 0 || j == 0 || i == px - 1 || j == py - 1);
        }
    }
    let mut cells = Vec::with_capacity(nx * ny);
    for ey in 0..ny {
        for ex in 0..nx {
            // ξ along +x, η along +y: counter-clockwise.
            cells.push(q2_cell(|u, v| (2 * ey + v) * px + 2 * ex + u));
        }
    }
    let dx = (x[1] - x[0]) / nx as f64;
    let dy = (y[1] - y[0]) / ny as f64;
    Mesh {
        nodes,
        cells,
        on_wall,
        h: dx.max(dy),
    }
}

/// Point `i` of `n` equal steps across `range`; the end points are reproduced exactly, so
/// walls sit exactly on the requested coordinates.
fn lerp(range: [f64; 2], i: usize, n: usize) -> f64 {
    let t = i as f64 / n as f64;
    (1.0 - t) * range[0] + t * range[1]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::testkit::{area, assert_identical, assert_positive_jacobians, check_topology};

    const X: [f64; 2] = [-0.3, 1.7];
    const Y: [f64; 2] = [0.25, 1.0];

    #[test]
    fn counts() {
        for (nx, ny) in [(1, 1), (3, 2), (7, 5), (16, 16)] {
            let m = rectangle(X, Y, nx, ny);
            assert_eq!(m.num_nodes(), (2 * nx + 1) * (2 * ny + 1));
            assert_eq!(m.num_cells(), nx * ny);
            assert_eq!(m.on_wall.len(), m.num_nodes());
            let verts = m.vertex_mask().iter().filter(|&&b| b).count();
            assert_eq!(verts, (nx + 1) * (ny + 1));
            let walls = m.on_wall.iter().filter(|&&b| b).count();
            assert_eq!(walls, 2 * (2 * nx + 1) + 2 * (2 * ny - 1));
        }
    }

    #[test]
    fn lattice_coordinates_and_h() {
        let (nx, ny) = (5, 3);
        let m = rectangle(X, Y, nx, ny);
        let (dx, dy) = ((X[1] - X[0]) / 10.0, (Y[1] - Y[0]) / 6.0);
        for (v, p) in m.nodes.iter().enumerate() {
            let (i, j) = (v % (2 * nx + 1), v / (2 * nx + 1));
            assert!((p[0] - (X[0] + i as f64 * dx)).abs() < 1e-14);
            assert!((p[1] - (Y[0] + j as f64 * dy)).abs() < 1e-14);
        }
        assert_eq!(m.nodes[0], [X[0], Y[0]]);
        assert_eq!(*m.nodes.last().unwrap(), [X[1], Y[1]]);
        assert!((m.h - 0.4).abs() < 1e-15);
        // Mid-edge and centre nodes sit at the exact midpoints (affine cells).
        for cell in &m.cells {
            for (mid, a, b) in [(4, 0, 1), (5, 1, 2), (6, 2, 3), (7, 3, 0), (8, 0, 2)] {
                let (pa, pb, pm) = (m.nodes[cell[a]], m.nodes[cell[b]], m.nodes[cell[mid]]);
                for d in 0..2 {
                    assert!((0.5 * (pa[d] + pb[d]) - pm[d]).abs() < 1e-14);
                }
            }
        }
    }

    #[test]
    fn wall_flags_are_exactly_the_sides() {
        let m = rectangle(X, Y, 4, 3);
        for (p, &w) in m.nodes.iter().zip(&m.on_wall) {
            let side = p[0] == X[0] || p[0] == X[1] || p[1] == Y[0] || p[1] == Y[1];
            assert_eq!(side, w, "node {p:?}");
        }
    }

    #[test]
    fn area_is_exact() {
        for (nx, ny) in [(1, 1), (4, 3), (13, 9)] {
            let a = area(&rectangle(X, Y, nx, ny));
            let exact = (X[1] - X[0]) * (Y[1] - Y[0]);
            assert!(
                (a - exact).abs() < 1e-12 * exact,
                "{nx}×{ny}: {a} vs {exact}"
            );
        }
    }

    #[test]
    fn topology_is_conforming() {
        for (nx, ny) in [(1, 1), (1, 4), (5, 3), (8, 8)] {
            let m = rectangle(X, Y, nx, ny);
            assert_eq!(check_topology(&m), 2 * nx + 2 * ny);
            let (xadj, adj) = m.dual_graph();
            assert_eq!(xadj.len(), nx * ny + 1);
            // Each interior edge appears twice: 4 per cell minus the boundary edges.
            assert_eq!(adj.len(), 4 * nx * ny - (2 * nx + 2 * ny));
        }
    }

    #[test]
    fn cells_are_counter_clockwise() {
        assert_positive_jacobians(&rectangle(X, Y, 6, 4));
    }

    #[test]
    fn deterministic() {
        assert_identical(&rectangle(X, Y, 9, 7), &rectangle(X, Y, 9, 7));
    }

    #[test]
    #[should_panic(expected = "at least one element")]
    fn rejects_zero_elements() {
        rectangle(X, Y, 0, 3);
    }

    #[test]
    #[should_panic(expected = "finite and increasing")]
    fn rejects_inverted_extent() {
        rectangle([1.0, 0.0], Y, 2, 2);
    }
}
