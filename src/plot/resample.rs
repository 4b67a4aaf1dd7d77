//! Nodal Q2 data resampled onto a regular grid, and bilinear interpolation on that grid.
//!
//! A [`Sampler`] finds, once per mesh, the cell and reference point of every grid point
//! (each cell visits only the grid points in its bounding box, so the cost is O(cells + grid
//! points)); [`Sampler::sample`] then evaluates any nodal field there with the Q2 shape
//! functions. Grid points outside the mesh are NaN. [`Grid::bilinear`] interpolates between
//! grid points, so a field that is linear in x and y is reproduced exactly everywhere.
use crate::fem::geometry::inverse_map;
use crate::fem::q2::{self, NN};

/// Grid points x_i = x0 + i dx (i < nx), y_j = y0 + j dy (j < ny); j = 0 is the bottom row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridSpec {
    pub x0: f64,
    pub y0: f64,
    pub dx: f64,
    pub dy: f64,
    pub nx: usize,
    pub ny: usize,
}

impl GridSpec {
    /// Coordinates of grid point (i, j).
    pub fn point(&self, i: usize, j: usize) -> [f64; 2] {
        [self.x0 + i as f64 * self.dx, self.y0 + j as f64 * self.dy]
    }

    /// Grid indices [lo, hi] (inclusive, clamped) of the points with lo_c ≤ c ≤ hi_c along one
    /// axis; `None` if there are none.
    fn span(start: f64, step: f64, n: usize, lo: f64, hi: f64) -> Option<(usize, usize)> {
        let a = ((lo - start) / step).ceil().max(0.0);
        let b = ((hi - start) / step).floor().min(n as f64 - 1.0);
        (a <= b).then_some((a as usize, b as usize))
    }
}

/// Where one grid point lies in the mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Hit {
    cell: u32,
    xi: [f64; 2],
}

/// The cell and reference coordinates of every grid point of a [`GridSpec`].
#[derive(Debug, Clone)]
pub struct Sampler {
    pub spec: GridSpec,
    hits: Vec<Option<Hit>>,
}

/// A scalar on the grid points, row-major from the bottom row; NaN outside the mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    pub spec: GridSpec,
    pub values: Vec<f64>,
}

/// Tolerance on |ξ| ≤ 1 for a point on a cell's edge.
const EDGE_TOL: f64 = 1e-9;

fn cell_coords(nodes: &[[f64; 2]], cell: &[usize; NN]) -> [[f64; 2]; NN] {
    std::array::from_fn(|a| nodes[cell[a]])
}

/// The cell's bounding box, padded by 1/8 of its size: a quadratic edge through three nodes
/// bulges at most that far beyond them.
fn padded_box(coords: &[[f64; 2]; NN]) -> [[f64; 2]; 2] {
    let mut b = [[f64::INFINITY; 2], [f64::NEG_INFINITY; 2]];
    for c in coords {
        for k in 0..2 {
            b[0][k] = b[0][k].min(c[k]);
            b[1][k] = b[1][k].max(c[k]);
        }
    }
    for k in 0..2 {
        let pad = 0.125 * (b[1][k] - b[0][k]);
        b[0][k] -= pad;
        b[1][k] += pad;
    }
    b
}

impl Sampler {
    /// Locate every grid point of `spec` in the mesh (`nodes`, Quadrilateral_9 `cells`).
    pub fn new(nodes: &[[f64; 2]], cells: &[[usize; NN]], spec: GridSpec) -> Sampler {
        let mut hits = vec![None; spec.nx * spec.ny];
        for (e, cell) in cells.iter().enumerate() {
            let coords = cell_coords(nodes, cell);
            let b = padded_box(&coords);
            if !b.iter().flatten().all(|c| c.is_finite()) {
                continue; // a cell with a non-finite node covers no grid point
            }
            let Some((i0, i1)) = GridSpec::span(spec.x0, spec.dx, spec.nx, b[0][0], b[1][0]) else {
                continue;
            };
            let Some((j0, j1)) = GridSpec::span(spec.y0, spec.dy, spec.ny, b[0][1], b[1][1]) else {
                continue;
            };
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let slot = &mut hits[j * spec.nx + i];
                    if slot.is_some() {
                        continue; // on an edge shared with a cell already visited
                    }
                    let inside = |xi: &[f64; 2]| xi.iter().all(|c| c.abs() <= 1.0 + EDGE_TOL);
                    if let Some(xi) = inverse_map(&coords, spec.point(i, j)).filter(inside) {
                        *slot = Some(Hit { cell: e as u32, xi });
                    }
                }
            }
        }
        Sampler { spec, hits }
    }

    /// The nodal field `values` (one per node of `cells`) at every grid point.
    pub fn sample(&self, cells: &[[usize; NN]], values: &[f64]) -> Grid {
        let values = self
            .hits
            .iter()
            .map(|hit| match hit {
                Some(h) => {
                    let (n, _) = q2::shape(h.xi);
                    let cell = &cells[h.cell as usize];
                    (0..NN).map(|a| n[a] * values[cell[a]]).sum()
                }
                None => f64::NAN,
            })
            .collect();
        Grid {
            spec: self.spec,
            values,
        }
    }

    /// Number of grid points inside the mesh.
    #[cfg(test)]
    pub fn covered(&self) -> usize {
        self.hits.iter().filter(|h| h.is_some()).count()
    }
}

impl Grid {
    /// The value at grid point (i, j).
    pub fn at(&self, i: usize, j: usize) -> f64 {
        self.values[j * self.spec.nx + i]
    }

    /// Pointwise `f(self, other)` of two grids on the same spec.
    pub fn zip_with(&self, other: &Grid, f: impl Fn(f64, f64) -> f64) -> Grid {
        let values = self
            .values
            .iter()
            .zip(&other.values)
            .map(|(&a, &b)| f(a, b))
            .collect();
        Grid {
            spec: self.spec,
            values,
        }
    }

    /// Bilinear interpolation at `p`; `None` outside the grid or next to a point outside the
    /// mesh.
    pub fn bilinear(&self, p: [f64; 2]) -> Option<f64> {
        let s = &self.spec;
        if s.nx < 2 || s.ny < 2 {
            return None;
        }
        let fx = (p[0] - s.x0) / s.dx;
        let fy = (p[1] - s.y0) / s.dy;
        let (mx, my) = ((s.nx - 1) as f64, (s.ny - 1) as f64);
        if !(0.0..=mx).contains(&fx) || !(0.0..=my).contains(&fy) {
            return None;
        }
        let i = (fx.floor() as usize).min(s.nx - 2);
        let j = (fy.floor() as usize).min(s.ny - 2);
        let (tx, ty) = (fx - i as f64, fy - j as f64);
        let v = (1.0 - tx) * (1.0 - ty) * self.at(i, j)
            + tx * (1.0 - ty) * self.at(i + 1, j)
            + (1.0 - tx) * ty * self.at(i, j + 1)
            + tx * ty * self.at(i + 1, j + 1);
        v.is_finite().then_some(v)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A structured mesh of nx × ny Q9 cells on [x0, x1] × [y0, y1], with the interior
    /// vertex rows and columns shifted by `warp` × the cell size (straight-sided cells of
    /// different shapes), numbered row by row on the (2nx + 1) × (2ny + 1) node lattice.
    pub(crate) fn q9_mesh(
        nx: usize,
        ny: usize,
        x: [f64; 2],
        y: [f64; 2],
        warp: f64,
    ) -> (Vec<[f64; 2]>, Vec<[usize; NN]>) {
        let (mx, my) = (2 * nx + 1, 2 * ny + 1);
        let (hx, hy) = ((x[1] - x[0]) / nx as f64, (y[1] - y[0]) / ny as f64);
        let mut nodes = Vec::with_capacity(mx * my);
        for j in 0..my {
            for i in 0..mx {
                nodes.push([
                    lattice(i, nx, hx, x[0], warp),
                    lattice(j, ny, hy, y[0], warp),
                ]);
            }
        }
        let id = |i: usize, j: usize| j * mx + i;
        let mut cells = Vec::with_capacity(nx * ny);
        for cj in 0..ny {
            for ci in 0..nx {
                let (i, j) = (2 * ci, 2 * cj);
                cells.push([
                    id(i, j),
                    id(i + 2, j),
                    id(i + 2, j + 2),
                    id(i, j + 2),
                    id(i + 1, j),
                    id(i + 2, j + 1),
                    id(i + 1, j + 2),
                    id(i, j + 1),
                    id(i + 1, j + 1),
                ]);
            }
        }
        (nodes, cells)
    }

    /// Coordinate of lattice line k (even: vertex line k/2, shifted by ±warp·h alternately
    /// except on the boundary; odd: half-way between its vertex lines).
    fn lattice(k: usize, n: usize, h: f64, origin: f64, warp: f64) -> f64 {
        let vertex = |v: usize| {
            let sign = if v % 2 == 0 { 1.0 } else { -1.0 };
            let shift = if v == 0 || v == n {
                0.0
            } else {
                sign * warp * h
            };
            origin + v as f64 * h + shift
        };
        if k % 2 == 1 {
            0.5 * (vertex(k / 2) + vertex(k / 2 + 1))
        } else {
            vertex(k / 2)
        }
    }

    fn linear(p: [f64; 2]) -> f64 {
        1.5 + 2.0 * p[0] - 3.0 * p[1]
    }

    #[test]
    fn a_linear_field_is_resampled_and_interpolated_exactly() {
        let (nodes, cells) = q9_mesh(3, 2, [0.0, 3.0], [-1.0, 1.0], 0.2);
        let values: Vec<f64> = nodes.iter().map(|&p| linear(p)).collect();
        let spec = GridSpec {
            x0: 0.0,
            y0: -1.0,
            dx: 3.0 / 40.0,
            dy: 2.0 / 25.0,
            nx: 41,
            ny: 26,
        };
        let sampler = Sampler::new(&nodes, &cells, spec);
        assert_eq!(
            sampler.covered(),
            41 * 26,
            "every grid point lies in the mesh"
        );
        let grid = sampler.sample(&cells, &values);
        for j in 0..spec.ny {
            for i in 0..spec.nx {
                assert!((grid.at(i, j) - linear(spec.point(i, j))).abs() < 1e-12);
            }
        }
        for k in 0..200 {
            let p = [
                3.0 * ((k * 37 % 101) as f64 / 100.0),
                -1.0 + 2.0 * ((k * 53 % 97) as f64 / 96.0),
            ];
            let v = grid.bilinear(p).expect("inside");
            assert!((v - linear(p)).abs() < 1e-12, "{p:?}: {v}");
        }
    }

    #[test]
    fn points_outside_the_mesh_are_nan_and_not_interpolated() {
        let (nodes, cells) = q9_mesh(2, 2, [0.0, 1.0], [0.0, 1.0], 0.0);
        let values = vec![1.0; nodes.len()];
        let spec = GridSpec {
            x0: -0.5,
            y0: 0.0,
            dx: 0.1,
            dy: 0.1,
            nx: 21,
            ny: 11,
        };
        let grid = Sampler::new(&nodes, &cells, spec).sample(&cells, &values);
        assert!(grid.at(0, 0).is_nan() && grid.at(4, 5).is_nan());
        assert_eq!(grid.at(5, 5), 1.0);
        assert_eq!(grid.at(15, 10), 1.0);
        assert!(grid.at(16, 10).is_nan());
        assert_eq!(grid.bilinear([0.5, 0.5]), Some(1.0));
        assert_eq!(
            grid.bilinear([-0.05, 0.5]),
            None,
            "next to a point outside the mesh"
        );
        assert_eq!(grid.bilinear([0.5, 1.5]), None, "outside the grid");
    }
}
