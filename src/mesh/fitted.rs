//! Boundary-fitted Q2 meshes of a cavity with one circular particle at its centre: the
//! reference meshes of the single-particle verification problem (Kang et al. 2008, §4.1,
//! Fig. 3a, "Mbf1"), where "the particle boundary coincides with internal boundaries of the
//! elements". Regular-mesh (fictitious-domain) results converge towards solutions on these
//! meshes, so they must resolve the interface exactly: the pressure and the tangential magnetic
//! field jump across it, and the rigid-body constraint is collocated at its nodes.
//!
//! * [`fitted_square`]: the square cavity `[c-L, c+L]²`;
//! * [`fitted_circle`]: its circular twin, the disc `|x - c| ≤ R`.
//!
//! Both consist of three layers of structured blocks, all sharing the O-grid topology of
//! [`super::ogrid`], and differ only in the outer curve of the third layer:
//!
//! 1. particle core: the square `[-a/2, a/2]²` of `m × m` cells (`m = n/2`);
//! 2. inner ring: four curved blocks of `m` tangential × `k1 = n/4` radial cells from the
//!    core's sides to the particle boundary `r = a`;
//! 3. outer ring: four blocks of `m` tangential × `k2` radial cells from the circle to the
//!    cavity wall (the square's sides, or the circle `r = R`), radially stretched (geometric
//!    growth, see [`outer_layers`]) so the fluid next to the particle is as fine as the
//!    particle surface while the far field stays coarse.
//!
//! Layers 2 and 3 together are one closed ring of `4m` cells per radial layer, so shared
//! nodes are merged topologically exactly as in the O-grid (no coordinate hashing). Node
//! order: core lattice (row by row, x fastest), then the `2(k1 + k2)` rings of `8m` nodes from
//! the core outwards, each counter-clockwise from the block's south-east corner (angle -π/4).
//! Cells: core row by row, then ring layers outwards, each counter-clockwise from the same
//! place, so the particle's cells come first. Layers 1 and 2 (nodes, cells and their numbers)
//! are the same for both cavities.

use super::Mesh;
use layers::Wall;
use std::f64::consts::PI;

#[path = "fitted_layers.rs"]
mod layers;

/// Largest ratio between the radial sizes of neighbouring outer-ring cells (dimensionless).
/// A mild, fixed growth keeps neighbouring cells of similar size, so the stretching does not
/// degrade the Q2 approximation order, while the fluid far from the particle stays coarse.
pub const MAX_GROWTH: f64 = 1.15;

/// A Q2 mesh of a cavity (square or disc around `c`) whose element edges follow the circle
/// `|x - c| = a` (the particle boundary), with the particle interior meshed too (for the
/// magnetic problem, where the particle has its own permeability, eq. 6).
#[derive(Debug, Clone, PartialEq)]
pub struct FittedMesh {
    /// The mesh: `on_wall` = nodes on the cavity wall; `h` = largest element width.
    pub mesh: Mesh,
    /// Nodes exactly on the particle boundary `|x - c| = a`, counter-clockwise starting at
    /// angle 0 (the node at `(c_x + a, c_y)`), each once: the collocation points of §4.1.
    pub boundary_nodes: Vec<usize>,
    /// Per cell: true if the cell lies inside the particle (`|x - c| ≤ a`).
    pub inside: Vec<bool>,
}

/// Boundary-fitted Q2 mesh of the cavity `[c-L, c+L]²` (`c = center`, `L = half_width`) around
/// a particle of `radius` `a` (lengths in the caller's unit) with `n` elements across the
/// particle diameter.
///
/// Curved-block nodes are placed by linear transfinite blends evaluated at the Q2 node
/// parameters (isoparametric geometry, so the particle boundary is approximated with O(h^4)
/// area error). East block, `s ∈ [-1, 1]` tangential, `θ = s·π/4`, `t ∈ [0, 1]` radial:
/// inner ring `x = (1 - t)·(a/2, a/2·s) + t·a·(cos θ, sin θ)`, `t` uniform;
/// outer ring `x = (1 - t)·a·(cos θ, sin θ) + t·(L, L·s)`, `t` stretched geometrically with
/// mid-edge nodes at the parametric midpoint of their cell. The other blocks are exact quarter
/// turns. Boundary nodes are therefore exactly on the circle (to round-off) and wall nodes
/// exactly on the square.
///
/// Counts (`m = n/2`, `k1 = n/4`, `k2` from [`outer_layers`]): `(2m+1)² + 16m(k1+k2)` nodes,
/// `m² + 4m(k1+k2)` cells of which `m² + 4m·k1 = 3n²/4` inside, `8m = 4n` boundary nodes and
/// `8m` wall nodes.
///
/// # Panics
/// If `n` is not a multiple of 4 or is below 8, or unless `0 < radius < half_width / 2` with
/// finite centre and lengths.
pub fn fitted_square(center: [f64; 2], half_width: f64, radius: f64, n: usize) -> FittedMesh {
    check_args("fitted_square", "half_width", center, half_width, radius, n);
    layers::build(center, radius, n, Wall::Square(half_width))
}

/// Boundary-fitted Q2 mesh of the disc |x - c| ≤ R with a particle |x - c| ≤ a at its centre:
/// the same core square + inner ring as [`fitted_square`], but the outer layer maps the
/// particle circle r = a onto the cavity circle r = R (polar annulus sectors, radial spacing
/// geometric exactly as in the square variant: first radial cell ≈ π a / (2m) wide, smallest
/// k2 with growth factor ≤ [`MAX_GROWTH`], mid-edge nodes at the parametric midpoint).
///
/// `c = center`, `R = cavity_radius`, `a = radius` (lengths in the caller's unit), `n`
/// elements across the particle diameter. East block of the outer ring (notation of
/// [`fitted_square`]): `x = ((1 - t)·a + t·R)·(cos θ, sin θ)`, with the same stretched `t`, so
/// every ring of outer nodes is a circle and the radial spacing is the same on every ray;
/// `(k2, q) = outer_layers(R, a, n)`. Wall nodes (`on_wall`) lie exactly on `r = R` (to
/// round-off) and the quadratic wall approximates it with O(h^4) area error; `boundary_nodes`,
/// `inside` and `h` (largest element width) are as for [`fitted_square`], and so are the
/// counts, with this `k2`.
///
/// # Panics
/// If `n` is not a multiple of 4 or is below 8, or unless `0 < radius < cavity_radius / 2`
/// with finite centre and lengths.
pub fn fitted_circle(center: [f64; 2], cavity_radius: f64, radius: f64, n: usize) -> FittedMesh {
    check_args(
        "fitted_circle",
        "cavity_radius",
        center,
        cavity_radius,
        radius,
        n,
    );
    layers::build(center, radius, n, Wall::Circle(cavity_radius))
}

/// Radial cell count `k2` of the outer ring and its geometric growth factor `q` for a particle
/// of `radius` `a` with `n` elements across the diameter, in a cavity whose wall is `extent`
/// from the centre along the axes: the half-width `L` of [`fitted_square`] or the radius `R`
/// of [`fitted_circle`].
///
/// The first cell next to the particle is as wide radially as the tangential spacing there
/// (`δ = π a / (2m)`, `m = n/2`), so the cells touching the interface are nearly square; the
/// sizes `δ, δq, δq², …` must add up to the distance `extent - a` on the east block's axis.
/// `k2` is the smallest count whose `q` (solved from `δ (1 + q + … + q^(k2-1)) = extent - a`)
/// is at most [`MAX_GROWTH`].
///
/// # Panics
/// Unless `0 < radius < extent / 2` with `n` as for [`fitted_square`].
pub fn outer_layers(extent: f64, radius: f64, n: usize) -> (usize, f64) {
    check_args("outer_layers", "extent", [0.0; 2], extent, radius, n);
    let first = PI * radius / n as f64; // π a / (2m)
    let ratio = (extent - radius) / first; // > 8/π since a < extent/2 and n ≥ 8
                                           // One cell (k2 = 1) cannot match both δ and extent - a; q falls monotonically with k2 and
                                           // is below 1 once k2 ≥ ratio, so the search ends.
    (2..)
        .map(|k| (k, layers::growth_for(k, ratio)))
        .find(|&(_, q)| q <= MAX_GROWTH)
        .expect("outer_layers: the growth factor falls below 1 for large counts")
}

/// Shared argument validation; `name` is the caller and `wall` the name of its `extent`.
fn check_args(name: &str, wall: &str, center: [f64; 2], extent: f64, radius: f64, n: usize) {
    assert!(
        n >= 8 && n % 4 == 0,
        "{name}: elements across the diameter must be a multiple of 4 and >= 8, got {n}"
    );
    assert!(
        center.iter().all(|v| v.is_finite())
            && extent.is_finite()
            && radius > 0.0
            && radius < 0.5 * extent,
        "{name}: need a finite centre and 0 < radius < {wall} / 2, \
         got {center:?}, radius {radius}, {wall} {extent}"
    );
}

#[cfg(test)]
mod tests {
    use super::layers::growth_for;
    use super::*;
    use crate::fem::geometry::map_point;
    use crate::mesh::locate::CellLocator;
    use crate::mesh::ogrid::quarter_turns;
    use crate::mesh::testkit::{
        area, assert_identical, assert_positive_jacobians, check_topology, det_j, gauss3,
    };
    use crate::mesh::NO_NEIGHBOUR;
    use std::collections::HashSet;

    const C: [f64; 2] = [0.4, -1.3];
    /// Half-width of the square cavity.
    const L: f64 = 10.0;
    /// Radius of the circular cavity.
    const R: f64 = 7.0;
    const A: f64 = 2.0;

    fn square(n: usize) -> FittedMesh {
        fitted_square(C, L, A, n)
    }

    fn disc(n: usize) -> FittedMesh {
        fitted_circle(C, R, A, n)
    }

    /// Both cavities around the test particle: (name, generator, wall extent `L` or `R`).
    type Cavity = (&'static str, fn(usize) -> FittedMesh, f64);
    const CAVITIES: [Cavity; 2] = [("square", square, L), ("circle", disc, R)];

    fn dist(p: [f64; 2]) -> f64 {
        (p[0] - C[0]).hypot(p[1] - C[1])
    }

    fn count(flags: &[bool]) -> usize {
        flags.iter().filter(|&&b| b).count()
    }

    #[test]
    fn counts() {
        for (name, gen, extent) in CAVITIES {
            for n in [8, 12, 16, 40] {
                let (m, k1) = (n / 2, n / 4);
                let (k2, _) = outer_layers(extent, A, n);
                let f = gen(n);
                let mesh = &f.mesh;
                assert_eq!(mesh.num_nodes(), (2 * m + 1).pow(2) + 16 * m * (k1 + k2));
                assert_eq!(mesh.num_nodes(), (n + 1).pow(2) + 2 * n * n + 8 * n * k2);
                assert_eq!(mesh.num_cells(), m * m + 4 * m * (k1 + k2), "{name}");
                assert_eq!(mesh.num_cells(), 3 * n * n / 4 + 2 * n * k2);
                assert_eq!(f.inside.len(), mesh.num_cells());
                assert_eq!(count(&f.inside), 3 * n * n / 4);
                assert_eq!(
                    count(&mesh.vertex_mask()),
                    (m + 1).pow(2) + 4 * m * (k1 + k2)
                );
                assert_eq!(count(&mesh.on_wall), 8 * m);
                assert_eq!(f.boundary_nodes.len(), 8 * m);
            }
        }
    }

    #[test]
    fn cells_are_counter_clockwise() {
        for (_, gen, _) in CAVITIES {
            for n in [8, 12, 32] {
                assert_positive_jacobians(&gen(n).mesh);
            }
        }
        // Extremes: a particle almost half the cavity, and a tiny one (strong stretching).
        for a in [0.499, 1e-3] {
            assert_positive_jacobians(&fitted_square(C, L, a * L, 8).mesh);
            assert_positive_jacobians(&fitted_circle(C, R, a * R, 8).mesh);
        }
    }

    #[test]
    fn total_area_is_the_square() {
        for n in [8, 20, 64] {
            let got = area(&square(n).mesh);
            let exact = (2.0 * L) * (2.0 * L);
            assert!((got - exact).abs() < 1e-10 * exact, "n = {n}: area {got}");
        }
    }

    /// Relative errors against `exact` for n = 8, 16, 32, 64, asserting O(h^4) convergence.
    fn assert_fourth_order(measure: impl Fn(usize) -> f64, exact: f64, coarse: f64) {
        let errs: Vec<f64> = [8, 16, 32, 64]
            .iter()
            .map(|&n| (measure(n) - exact).abs() / exact)
            .collect();
        assert!(errs[0] < coarse, "coarse error {}", errs[0]);
        for w in errs.windows(2) {
            assert!(
                w[0] / w[1] > 12.0,
                "error ratio {} (errors {errs:?})",
                w[0] / w[1]
            );
        }
    }

    #[test]
    fn circle_total_area_converges_at_fourth_order() {
        assert_fourth_order(|n| area(&disc(n).mesh), PI * R * R, 1e-3);
    }

    /// Exact (3×3 Gauss) area of the Q2 geometry of the `inside` cells.
    fn inside_area(f: &FittedMesh) -> f64 {
        let g = gauss3();
        let mut sum = 0.0;
        for c in (0..f.mesh.num_cells()).filter(|&c| f.inside[c]) {
            for &(xi, wx) in &g {
                for &(eta, wy) in &g {
                    sum += wx * wy * det_j(&f.mesh, c, xi, eta);
                }
            }
        }
        sum
    }

    #[test]
    fn particle_area_converges_at_fourth_order() {
        for (_, gen, _) in CAVITIES {
            assert_fourth_order(|n| inside_area(&gen(n)), PI * A * A, 1e-4);
        }
    }

    #[test]
    fn boundary_nodes_on_circle_in_increasing_angle() {
        for (name, gen, _) in CAVITIES {
            for n in [8, 20, 64] {
                let f = gen(n);
                let first = f.mesh.nodes[f.boundary_nodes[0]];
                assert_eq!(first, [C[0] + A, C[1]], "{name}: first node not at angle 0");
                let mut last = -1.0;
                for &v in &f.boundary_nodes {
                    let p = f.mesh.nodes[v];
                    assert!((dist(p) - A).abs() < 1e-12 * A, "node {v} at {p:?}");
                    let phi = (p[1] - C[1]).atan2(p[0] - C[0]).rem_euclid(2.0 * PI);
                    assert!(phi > last, "{name}: angle {phi} after {last}");
                    last = phi;
                }
                assert!(last < 2.0 * PI);
            }
        }
    }

    #[test]
    fn boundary_nodes_are_the_interface() {
        for (name, gen, _) in CAVITIES {
            let f = gen(12);
            let (off, list) = f.mesh.node_cells();
            let shared: HashSet<usize> = (0..f.mesh.num_nodes())
                .filter(|&v| {
                    let cs = &list[off[v]..off[v + 1]];
                    cs.iter().any(|&c| f.inside[c]) && cs.iter().any(|&c| !f.inside[c])
                })
                .collect();
            let listed: HashSet<usize> = f.boundary_nodes.iter().copied().collect();
            assert_eq!(
                listed.len(),
                f.boundary_nodes.len(),
                "{name}: repeated node"
            );
            assert_eq!(shared, listed, "{name}");
            // Inside cells have all their nodes in the closed disc, outside cells outside it.
            for (cell, &ins) in f.mesh.cells.iter().zip(&f.inside) {
                for &v in cell {
                    let r = dist(f.mesh.nodes[v]);
                    assert!(if ins {
                        r <= A * (1.0 + 1e-12)
                    } else {
                        r >= A * (1.0 - 1e-12)
                    });
                }
            }
        }
    }

    #[test]
    fn wall_nodes_exactly_on_square() {
        let f = square(16);
        let (x0, x1, y0, y1) = (C[0] - L, C[0] + L, C[1] - L, C[1] + L);
        for (p, &w) in f.mesh.nodes.iter().zip(&f.mesh.on_wall) {
            let on_side = p[0] == x0 || p[0] == x1 || p[1] == y0 || p[1] == y1;
            let within = (x0..=x1).contains(&p[0]) && (y0..=y1).contains(&p[1]);
            assert!(within, "node {p:?} outside the cavity");
            assert_eq!(w, on_side, "node {p:?}: on_wall {w}");
        }
    }

    #[test]
    fn circle_wall_nodes_on_cavity_circle_and_outer_rings_are_circles() {
        for n in [8, 16, 40] {
            let f = disc(n);
            for (p, &w) in f.mesh.nodes.iter().zip(&f.mesh.on_wall) {
                let r = dist(*p);
                assert!(r <= R * (1.0 + 1e-12), "node {p:?} outside the cavity");
                assert_eq!(w, (r - R).abs() <= 1e-12 * R, "node {p:?}: on_wall {w}");
            }
            // Polar annulus sectors: every outer-ring lattice ring (from the particle
            // boundary, ring index 2·k1, to the wall) is a circle.
            let (k2, _) = outer_layers(R, A, n);
            let (core, ring) = ((n + 1).pow(2), 4 * n);
            for r in n / 2..=n / 2 + 2 * k2 {
                let nodes = &f.mesh.nodes[core + (r - 1) * ring..][..ring];
                let rho = dist(nodes[0]);
                for &p in nodes {
                    assert!((dist(p) - rho).abs() < 1e-12 * R, "ring {r}: {p:?}");
                }
            }
        }
    }

    #[test]
    fn topology_is_conforming() {
        for (name, gen, _) in CAVITIES {
            for n in [8, 12, 24] {
                let m = n / 2;
                let f = gen(n);
                // check_topology asserts every interior edge is shared by exactly two cells.
                assert_eq!(check_topology(&f.mesh), 4 * m, "{name}");
                let nbr = f.mesh.edge_neighbours();
                let boundary_cells = nbr.iter().filter(|l| l.contains(&NO_NEIGHBOUR)).count();
                assert_eq!(boundary_cells, 4 * m);
                // Exactly 4m edges separate particle cells from fluid cells.
                let interface: usize = nbr
                    .iter()
                    .enumerate()
                    .filter(|&(c, _)| f.inside[c])
                    .map(|(_, l)| {
                        l.iter()
                            .filter(|&&o| o != NO_NEIGHBOUR && !f.inside[o])
                            .count()
                    })
                    .sum();
                assert_eq!(interface, 4 * m, "{name}");
            }
        }
    }

    #[test]
    fn growth_factor_is_the_smallest_admissible() {
        for (extent, a) in [(L, A), (R, A), (5.0, 1.0)] {
            for n in [8, 16, 32, 64] {
                let (k2, q) = outer_layers(extent, a, n);
                let ratio = (extent - a) * n as f64 / (PI * a);
                assert!(q <= MAX_GROWTH && q > 1.0, "n = {n}: q = {q}");
                assert!(
                    growth_for(k2 - 1, ratio) > MAX_GROWTH,
                    "n = {n}: k2 = {k2} not minimal"
                );
                let sum: f64 = (0..k2).map(|i| q.powi(i as i32)).sum();
                assert!((sum - ratio).abs() < 1e-12 * ratio);
            }
        }
    }

    /// Mesh nodes on the positive x axis outside the particle, sorted by x.
    fn east_axis(f: &FittedMesh) -> Vec<f64> {
        let mut xs: Vec<f64> = f
            .mesh
            .nodes
            .iter()
            .filter(|p| p[1] == C[1] && p[0] >= C[0] + A)
            .map(|p| p[0])
            .collect();
        xs.sort_by(f64::total_cmp);
        xs
    }

    #[test]
    fn radial_spacing_is_geometric_with_midpoint_mid_nodes() {
        for (name, gen, extent) in CAVITIES {
            for n in [8, 32] {
                let f = gen(n);
                let (k2, q) = outer_layers(extent, A, n);
                let xs = east_axis(&f);
                assert_eq!(xs.len(), 2 * k2 + 1, "{name}");
                assert_eq!((xs[0], xs[2 * k2]), (C[0] + A, C[0] + extent));
                let widths: Vec<f64> = xs.windows(3).step_by(2).map(|w| w[2] - w[0]).collect();
                let first = PI * A / n as f64;
                assert!(
                    (widths[0] - first).abs() < 1e-12 * extent,
                    "{name}: first width {}",
                    widths[0]
                );
                for (j, w) in widths.windows(2).enumerate() {
                    assert!(
                        (w[1] / w[0] - q).abs() < 1e-9,
                        "{name}, cell {j}: ratio {}",
                        w[1] / w[0]
                    );
                }
                for w in xs.windows(3).step_by(2) {
                    assert!((w[1] - 0.5 * (w[0] + w[2])).abs() < 1e-12 * extent);
                }
            }
        }
    }

    #[test]
    fn every_cell_centre_is_located_in_its_cell() {
        for (name, gen, extent) in CAVITIES {
            for n in [8, 16] {
                let f = gen(n);
                let loc = CellLocator::new(&f.mesh);
                for (c, cell) in f.mesh.cells.iter().enumerate() {
                    let coords = cell.map(|v| f.mesh.nodes[v]);
                    let x = map_point(&coords, [0.0, 0.0], 1.0).x;
                    let (found, xi) = loc.locate(&f.mesh, x).expect("centre not located");
                    assert_eq!(found, c, "{name}: centre {x:?}");
                    assert!(xi[0].abs() < 1e-10 && xi[1].abs() < 1e-10);
                }
                let outside = [C[0] + 1.01 * extent, C[1]];
                assert!(loc.locate(&f.mesh, outside).is_none(), "{name}");
            }
        }
    }

    #[test]
    fn h_is_the_largest_edge() {
        // m = 8: the square's wall edges are 2L/m long, the circle's chords 2R sin(π/(4m)).
        let walls = [2.0 * L / 8.0, 2.0 * R * (PI / 32.0).sin()];
        for ((name, gen, extent), wall_edge) in CAVITIES.into_iter().zip(walls) {
            let f = gen(16);
            let mut longest = 0.0f64;
            for cell in &f.mesh.cells {
                for [a, _, b] in crate::mesh::EDGES {
                    let (p, q) = (f.mesh.nodes[cell[a]], f.mesh.nodes[cell[b]]);
                    longest = longest.max((p[0] - q[0]).hypot(p[1] - q[1]));
                }
            }
            // Every chord is bounded by h; h exceeds the longest chord only by edge curvature.
            assert!(longest <= f.mesh.h && f.mesh.h < 1.01 * longest, "{name}");
            assert!(
                f.mesh.h >= wall_edge * (1.0 - 1e-12) && f.mesh.h < extent,
                "{name}: h = {}",
                f.mesh.h
            );
        }
    }

    #[test]
    fn exactly_symmetric_under_quarter_turns() {
        for f in [
            fitted_square([0.0; 2], L, A, 16),
            fitted_circle([0.0; 2], R, A, 16),
        ] {
            // Adding 0.0 folds -0.0 into +0.0.
            let key = |p: [f64; 2]| [(p[0] + 0.0).to_bits(), (p[1] + 0.0).to_bits()];
            let set: HashSet<[u64; 2]> = f.mesh.nodes.iter().map(|&p| key(p)).collect();
            assert_eq!(set.len(), f.mesh.num_nodes(), "coincident nodes");
            for &p in &f.mesh.nodes {
                assert!(
                    set.contains(&key(quarter_turns(p, 1))),
                    "{p:?} has no image"
                );
            }
        }
    }

    #[test]
    fn no_coincident_nodes() {
        for (_, gen, _) in CAVITIES {
            let mut pts = gen(24).mesh.nodes;
            pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
            let tol = 1e-3 * PI * A / 24.0;
            for (i, p) in pts.iter().enumerate() {
                for q in pts[i + 1..].iter().take_while(|q| q[0] - p[0] < tol) {
                    assert!((q[1] - p[1]).abs() >= tol, "nodes {p:?} and {q:?} coincide");
                }
            }
        }
    }

    #[test]
    fn circle_shares_core_and_inner_ring_with_square() {
        for n in [8, 20] {
            let (s, c) = (square(n), disc(n));
            assert_ne!(outer_layers(L, A, n).0, outer_layers(R, A, n).0);
            // Core lattice plus the 2·k1 inner rings of 4n nodes; 3n²/4 particle cells.
            let nodes = (n + 1).pow(2) + (n / 2) * 4 * n;
            let cells = 3 * n * n / 4;
            let (a, b) = (&s.mesh, &c.mesh);
            for (p, q) in a.nodes[..nodes].iter().zip(&b.nodes[..nodes]) {
                assert_eq!(p.map(f64::to_bits), q.map(f64::to_bits));
            }
            assert_eq!(a.cells[..cells], b.cells[..cells]);
            assert_eq!(s.boundary_nodes, c.boundary_nodes);
            assert_eq!(s.inside[..cells], c.inside[..cells]);
        }
    }

    #[test]
    fn deterministic() {
        for (_, gen, extent) in CAVITIES {
            let (a, b) = (gen(20), gen(20));
            assert_identical(&a.mesh, &b.mesh);
            assert_eq!(a.boundary_nodes, b.boundary_nodes);
            assert_eq!(a.inside, b.inside);
            assert_eq!(
                outer_layers(extent, A, 20).1.to_bits(),
                outer_layers(extent, A, 20).1.to_bits()
            );
        }
    }

    #[test]
    #[should_panic(expected = "multiple of 4")]
    fn rejects_bad_n() {
        fitted_square(C, L, A, 10);
    }

    #[test]
    #[should_panic(expected = "multiple of 4")]
    fn rejects_small_n() {
        fitted_square(C, L, A, 4);
    }

    #[test]
    #[should_panic(expected = "0 < radius < half_width / 2")]
    fn rejects_particle_too_large() {
        fitted_square(C, L, 0.5 * L, 8);
    }

    #[test]
    #[should_panic(expected = "0 < radius < half_width / 2")]
    fn rejects_non_positive_radius() {
        fitted_square(C, L, 0.0, 8);
    }

    #[test]
    #[should_panic(expected = "fitted_circle: elements across the diameter must be a multiple")]
    fn circle_rejects_bad_n() {
        fitted_circle(C, R, A, 14);
    }

    #[test]
    #[should_panic(
        expected = "fitted_circle: need a finite centre and 0 < radius < cavity_radius / 2"
    )]
    fn circle_rejects_particle_too_large() {
        fitted_circle(C, R, 0.5 * R, 8);
    }

    #[test]
    #[should_panic(expected = "0 < radius < cavity_radius / 2")]
    fn circle_rejects_non_finite_cavity() {
        fitted_circle(C, f64::INFINITY, A, 8);
    }
}
