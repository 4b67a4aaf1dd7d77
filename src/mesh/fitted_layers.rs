//! Shared generator of the boundary-fitted meshes in [`super`]: block sizes (core square,
//! inner ring, outer ring, numbered as one O-grid, [`OGrid`]), node placement by linear
//! transfinite blends, the outer ring's geometric radial stretching, and the assembly of a
//! [`FittedMesh`]. The square and the circular cavity differ only in the outer curve of the
//! outer ring, [`Wall`].

use super::{outer_layers, FittedMesh};
use crate::mesh::ogrid::{quarter_turns, OGrid};
use crate::mesh::{Mesh, EDGES};
use std::f64::consts::FRAC_PI_4;

/// The cavity wall, centred on the particle (lengths in the caller's unit). It is given by the
/// outer curve of the east block (`|θ| ≤ π/4`); the other three blocks are exact quarter turns.
#[derive(Debug, Clone, Copy)]
pub(super) enum Wall {
    /// The square `[-L, L]²` of half-width `L`.
    Square(f64),
    /// The circle `r = R`.
    Circle(f64),
}

impl Wall {
    /// Distance from the centre to the wall along the axes (`L` or `R`): the radial extent of
    /// the outer ring on the east block's axis, from which [`outer_layers`] sizes it.
    fn extent(self) -> f64 {
        match self {
            Wall::Square(half_width) => half_width,
            Wall::Circle(radius) => radius,
        }
    }

    /// East-block wall point at tangential parameter `s ∈ [-1, 1]`, given the unit vector
    /// `(cos θ, sin θ)` at `θ = s·π/4` of the particle point it is joined to: `(L, L·s)` on the
    /// square, `R·(cos θ, sin θ)` on the circle (so the outer ring is polar annulus sectors).
    fn east_point(self, s: f64, unit: [f64; 2]) -> [f64; 2] {
        match self {
            Wall::Square(half_width) => [half_width, half_width * s],
            Wall::Circle(radius) => [radius * unit[0], radius * unit[1]],
        }
    }
}

/// Builds the fitted mesh of a particle of `radius` at `center` with `n` elements across its
/// diameter inside `wall` (arguments already validated by the caller).
pub(super) fn build(center: [f64; 2], radius: f64, n: usize, wall: Wall) -> FittedMesh {
    let (k2, growth) = outer_layers(wall.extent(), radius, n);
    let grid = Grid::new(n / 2, n / 4, k2);
    let blocks = Blocks {
        core: 0.5 * radius,
        radius,
        wall,
        outer_t: outer_params(k2, growth),
    };
    let nodes: Vec<[f64; 2]> = grid
        .local_nodes(&blocks)
        .iter()
        .map(|p| [center[0] + p[0], center[1] + p[1]])
        .collect();
    let topology = &grid.topology;
    let cells = topology.cells();
    let mut on_wall = vec![false; topology.num_nodes()];
    on_wall[topology.ring_node(grid.rings(), 0)..].fill(true);
    let mut inside = vec![false; cells.len()];
    inside[..grid.inside_cells()].fill(true);
    let boundary_nodes = (0..topology.ring_len())
        .map(|j| topology.ring_node(2 * grid.k1, topology.m + j))
        .collect();
    let h = largest_width(&nodes, &cells);
    FittedMesh {
        mesh: Mesh {
            nodes,
            cells,
            on_wall,
            h,
        },
        boundary_nodes,
        inside,
    }
}

/// The `q > 0` with `1 + q + … + q^(k-1) = ratio` (`k ≥ 2`, `ratio > 1`), by bisection: the
/// series is increasing in `q`, and bisection (unlike the closed form) has no `q = 1`
/// singularity and is bitwise reproducible. Returns the upper end of the final bracket.
pub(super) fn growth_for(k: usize, ratio: f64) -> f64 {
    let series = |q: f64| (0..k).fold(0.0, |s, _| s * q + 1.0);
    // series(0) = 1 < ratio, series(ratio) ≥ 1 + ratio > ratio.
    let (mut lo, mut hi) = (0.0, ratio);
    loop {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            return hi;
        }
        if series(mid) < ratio {
            lo = mid;
        } else {
            hi = mid;
        }
    }
}

/// Outer-ring radial parameter `t ∈ [0, 1]` per radial lattice index `0..=2·k2`: cell `j`
/// spans the partial sums `S_j / S_k2` of `q^i` (so it is `q` times as wide as cell `j - 1`),
/// and its mid-edge nodes sit at the parametric midpoint of the cell, which keeps the map
/// linear in `t` within each cell (undistorted Q2 cells). `t` is exactly 0 and 1 at the ends.
fn outer_params(k2: usize, growth: f64) -> Vec<f64> {
    let mut partial = Vec::with_capacity(k2 + 1);
    let (mut sum, mut width) = (0.0, 1.0);
    partial.push(sum);
    for _ in 0..k2 {
        sum += width;
        width *= growth;
        partial.push(sum);
    }
    let corners: Vec<f64> = partial.iter().map(|s| s / sum).collect();
    let mut t = Vec::with_capacity(2 * k2 + 1);
    for w in corners.windows(2) {
        t.push(w[0]);
        t.push(0.5 * (w[0] + w[1]));
    }
    t.push(1.0);
    t
}

/// Largest element width (same unit as the nodes): the longest cell edge, each measured along
/// the polyline corner–midpoint–corner (≥ the chord, ≈ the arc for curved edges), so `h`
/// bounds every cell as [`Mesh::h`] requires. These are outer cells at the wall.
fn largest_width(nodes: &[[f64; 2]], cells: &[[usize; 9]]) -> f64 {
    let dist = |p: usize, q: usize| {
        let (a, b) = (nodes[p], nodes[q]);
        (a[0] - b[0]).hypot(a[1] - b[1])
    };
    cells
        .iter()
        .flat_map(|c| EDGES.map(|[a, m, b]| dist(c[a], c[m]) + dist(c[m], c[b])))
        .fold(0.0, f64::max)
}

/// Block sizes, numbered as an O-grid of `k1 + k2` radial cells per curved block.
struct Grid {
    /// The O-grid numbering; `topology.m` cells per side of the core square = tangential cells
    /// per curved block.
    topology: OGrid,
    /// Radial cells of the inner ring (inside the particle).
    k1: usize,
}

impl Grid {
    fn new(m: usize, k1: usize, k2: usize) -> Self {
        Grid {
            topology: OGrid { m, k: k1 + k2 },
            k1,
        }
    }

    /// Radial lattice index of the wall (rings `1..=rings()` follow the core).
    fn rings(&self) -> usize {
        2 * self.topology.k
    }

    /// Cells of layers 1 and 2 (they come first in cell order).
    fn inside_cells(&self) -> usize {
        let m = self.topology.m;
        m * m + 4 * m * self.k1
    }

    /// Node coordinates relative to the centre, in node-index order.
    fn local_nodes(&self, blocks: &Blocks) -> Vec<[f64; 2]> {
        let topology = &self.topology;
        let (m, c) = (topology.m as f64, blocks.core);
        let mut out = Vec::with_capacity(topology.num_nodes());
        topology.push_square(c, &mut out);
        for r in 1..=self.rings() {
            for b in 0..4 {
                for a in 0..2 * topology.m {
                    let s = (a as f64 - m) / m;
                    out.push(quarter_turns(blocks.east_point(self, r, s), b));
                }
            }
        }
        out
    }
}

/// Geometry of the east blocks (lengths in the caller's unit).
struct Blocks {
    /// Half-width of the core square, `a/2`.
    core: f64,
    /// Particle radius `a`.
    radius: f64,
    /// Outer curve of the outer ring.
    wall: Wall,
    /// Outer-ring radial parameter per radial lattice index (see [`outer_params`]).
    outer_t: Vec<f64>,
}

impl Blocks {
    /// East-block point at radial lattice index `r ∈ 1..=rings` and tangential `s ∈ [-1, 1]`.
    /// Both blends are linear in `t` with positive Jacobian. Square wall (`a < L/√2`): at
    /// `t = 0` the outer ring's `det = L cos θ + L s sin θ - a ≥ L/√2 - a`, at `t = 1` it is
    /// `L (L - a cos θ)`, and the determinant is linear in `t` in between. Circular wall: the
    /// map is polar, `ρ(t)·(cos θ, sin θ)` with `ρ = (1 - t) a + t R`, so `det ∝ ρ (R - a) > 0`.
    fn east_point(&self, grid: &Grid, r: usize, s: f64) -> [f64; 2] {
        let (sin, cos) = (s * FRAC_PI_4).sin_cos();
        let arc = [self.radius * cos, self.radius * sin];
        let (t, inner, outer) = if r <= 2 * grid.k1 {
            // Exactly 1 on the particle boundary.
            let t = r as f64 / (2 * grid.k1) as f64;
            (t, [self.core, self.core * s], arc)
        } else {
            let t = self.outer_t[r - 2 * grid.k1];
            (t, arc, self.wall.east_point(s, [cos, sin]))
        };
        [
            (1.0 - t) * inner[0] + t * outer[0],
            (1.0 - t) * inner[1] + t * outer[1],
        ]
    }
}
