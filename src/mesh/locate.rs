//! Point location: which cell contains x, and where in its reference square. A uniform bin
//! grid over cell bounding boxes makes each query O(1); the isoparametric inverse map decides.
use super::Mesh;
use crate::fem::geometry::inverse_map;

/// Bins of cells by bounding box.
#[derive(Debug, Clone)]
pub struct CellLocator {
    origin: [f64; 2],
    size: f64,
    dims: [usize; 2],
    start: Vec<usize>,
    items: Vec<usize>,
}

const TOL: f64 = 1e-10;

impl CellLocator {
    /// Bin every cell of `mesh` (bin side = `mesh.h`).
    pub fn new(mesh: &Mesh) -> CellLocator {
        let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
        for p in &mesh.nodes {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let size = mesh.h;
        let dims = [0, 1].map(|k| ((hi[k] - lo[k]) / size) as usize + 1);
        let mut loc = CellLocator {
            origin: lo,
            size,
            dims,
            start: vec![0; dims[0] * dims[1] + 1],
            items: Vec::new(),
        };
        let ranges: Vec<_> = mesh.cells.iter().map(|c| loc.bbox_bins(mesh, c)).collect();
        for r in &ranges {
            for j in r[1][0]..=r[1][1] {
                for i in r[0][0]..=r[0][1] {
                    loc.start[j * dims[0] + i + 1] += 1;
                }
            }
        }
        for b in 0..dims[0] * dims[1] {
            loc.start[b + 1] += loc.start[b];
        }
        loc.items = vec![0; loc.start[dims[0] * dims[1]]];
        let mut next = loc.start.clone();
        for (c, r) in ranges.iter().enumerate() {
            for j in r[1][0]..=r[1][1] {
                for i in r[0][0]..=r[0][1] {
                    let b = j * dims[0] + i;
                    loc.items[next[b]] = c;
                    next[b] += 1;
                }
            }
        }
        loc
    }

    fn bin(&self, v: f64, k: usize) -> usize {
        (((v - self.origin[k]) / self.size).floor().max(0.0) as usize).min(self.dims[k] - 1)
    }

    fn bbox_bins(&self, mesh: &Mesh, cell: &[usize; 9]) -> [[usize; 2]; 2] {
        std::array::from_fn(|k| {
            let (lo, hi) = cell.iter().fold((f64::MAX, f64::MIN), |(a, b), &n| {
                (a.min(mesh.nodes[n][k]), b.max(mesh.nodes[n][k]))
            });
            [self.bin(lo - TOL, k), self.bin(hi + TOL, k)]
        })
    }

    /// The cell containing `x` and its reference coordinates, or `None` outside the mesh.
    /// A point on a shared edge or node goes to the lowest-numbered cell containing it, so the
    /// answer does not depend on the partition.
    pub fn locate(&self, mesh: &Mesh, x: [f64; 2]) -> Option<(usize, [f64; 2])> {
        let b = self.bin(x[1], 1) * self.dims[0] + self.bin(x[0], 0);
        let mut best: Option<(usize, [f64; 2])> = None;
        for &c in &self.items[self.start[b]..self.start[b + 1]] {
            if best.is_some_and(|(bc, _)| bc < c) {
                continue;
            }
            let coords = mesh.cells[c].map(|n| mesh.nodes[n]);
            if let Some(xi) = inverse_map(&coords, x) {
                if xi[0].abs() <= 1.0 + TOL && xi[1].abs() <= 1.0 + TOL {
                    best = Some((c, xi.map(|v| v.clamp(-1.0, 1.0))));
                }
            }
        }
        best
    }

    /// Append to `out` every cell whose centre (node 8) lies within `r` of `x`. A cell spans
    /// several bins, so it may be appended more than once: callers sort and dedup.
    pub fn cells_near(&self, mesh: &Mesh, x: [f64; 2], r: f64, out: &mut Vec<usize>) {
        let (i0, i1) = (self.bin(x[0] - r, 0), self.bin(x[0] + r, 0));
        let (j0, j1) = (self.bin(x[1] - r, 1), self.bin(x[1] + r, 1));
        for j in j0..=j1 {
            for i in i0..=i1 {
                let b = j * self.dims[0] + i;
                for &c in &self.items[self.start[b]..self.start[b + 1]] {
                    let y = mesh.nodes[mesh.cells[c][8]];
                    if (y[0] - x[0]).powi(2) + (y[1] - x[1]).powi(2) <= r * r {
                        out.push(c);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::geometry::map_point;

    #[test]
    fn locates_points_on_rectangle_and_ogrid() {
        for mesh in [
            crate::mesh::rectangle([0.0, 2.0], [-1.0, 1.0], 10, 7),
            crate::mesh::circle([0.5, 0.5], 0.5, 16),
        ] {
            let loc = CellLocator::new(&mesh);
            for (c, cell) in mesh.cells.iter().enumerate().step_by(7) {
                let coords = cell.map(|n| mesh.nodes[n]);
                let xi = [0.37, -0.61];
                let x = map_point(&coords, xi, 1.0).x;
                let (found, fxi) = loc.locate(&mesh, x).expect("inside");
                assert_eq!(found, c);
                assert!((fxi[0] - xi[0]).abs() < 1e-10 && (fxi[1] - xi[1]).abs() < 1e-10);
            }
            assert!(loc.locate(&mesh, [10.0, 10.0]).is_none());
        }
    }

    #[test]
    fn cells_near_matches_a_scan_of_every_cell() {
        let mesh = crate::mesh::circle([0.5, 0.5], 0.5, 24);
        let loc = CellLocator::new(&mesh);
        for (x, r) in [([0.5, 0.5], 0.1), ([0.1, 0.45], 0.07), ([0.95, 0.5], 0.2)] {
            let mut near = Vec::new();
            loc.cells_near(&mesh, x, r, &mut near);
            near.sort_unstable();
            near.dedup();
            let scan: Vec<usize> = (0..mesh.cells.len())
                .filter(|&c| {
                    let y = mesh.nodes[mesh.cells[c][8]];
                    (y[0] - x[0]).hypot(y[1] - x[1]) <= r
                })
                .collect();
            assert!(!scan.is_empty());
            assert_eq!(near, scan, "x = {x:?}, r = {r}");
        }
    }

    #[test]
    fn locates_points_in_small_cells_near_edges() {
        // Cells of size 0.0125: Newton steps near |ξ| = 1 are dominated by round-off, so the
        // stopping test must be relative to the reference cell, not absolute in x.
        let mesh = crate::mesh::circle([0.5, 0.5], 0.5, 80);
        let loc = CellLocator::new(&mesh);
        for k in 0..200 {
            let phi = 2.0 * std::f64::consts::PI * k as f64 / 200.0 + 0.3;
            let x = [0.5 + 0.05 * phi.cos() - 0.1, 0.5 + 0.05 * phi.sin()];
            assert!(
                loc.locate(&mesh, x).is_some(),
                "point {k} {x:?} not located"
            );
        }
    }

    #[test]
    fn a_shared_node_goes_to_the_lowest_cell() {
        let mesh = crate::mesh::rectangle([0.0, 1.0], [0.0, 1.0], 4, 4);
        let loc = CellLocator::new(&mesh);
        // (0.5, 0.5) is a corner of cells 5, 6, 9, 10.
        let (c, _) = loc.locate(&mesh, [0.5, 0.5]).unwrap();
        assert_eq!(c, 5);
    }
}
