//! Uniform bin grid over disk centres. A query "disks whose boundary may lie within `reach` of
//! x" visits only the bins overlapping the query box, so a field evaluation at every quadrature
//! point costs O(points) rather than O(points × particles).
use super::Disk;

/// Disks sorted into square bins of side `cell` (≥ the largest diameter).
#[derive(Debug, Clone)]
pub struct DiskBins {
    origin: [f64; 2],
    cell: f64,
    dims: [usize; 2],
    /// CSR: disks of bin b are `items[start[b]..start[b+1]]`.
    start: Vec<usize>,
    items: Vec<usize>,
    max_radius: f64,
}

impl DiskBins {
    /// Bin `disks`; the grid covers their bounding box.
    pub fn new(disks: &[Disk]) -> DiskBins {
        let max_radius = disks.iter().map(|d| d.radius).fold(0.0, f64::max);
        let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
        for d in disks {
            for k in 0..2 {
                lo[k] = lo[k].min(d.center[k]);
                hi[k] = hi[k].max(d.center[k]);
            }
        }
        if disks.is_empty() {
            lo = [0.0; 2];
            hi = [0.0; 2];
        }
        let cell = (2.0 * max_radius).max(f64::MIN_POSITIVE);
        let dims = [0, 1].map(|k| (((hi[k] - lo[k]) / cell) as usize + 1).min(1 << 12));
        let cell = cell.max((hi[0] - lo[0]).max(hi[1] - lo[1]) / (1 << 12) as f64);
        let mut bins = DiskBins {
            origin: lo,
            cell,
            dims,
            start: vec![0; dims[0] * dims[1] + 1],
            items: vec![0; disks.len()],
            max_radius,
        };
        let keys: Vec<usize> = disks.iter().map(|d| bins.key(d.center)).collect();
        for &k in &keys {
            bins.start[k + 1] += 1;
        }
        for b in 0..dims[0] * dims[1] {
            bins.start[b + 1] += bins.start[b];
        }
        let mut next = bins.start.clone();
        for (i, &k) in keys.iter().enumerate() {
            bins.items[next[k]] = i;
            next[k] += 1;
        }
        bins
    }

    fn coord(&self, x: f64, k: usize) -> isize {
        ((x - self.origin[k]) / self.cell).floor() as isize
    }

    fn key(&self, x: [f64; 2]) -> usize {
        let i = self.coord(x[0], 0).clamp(0, self.dims[0] as isize - 1) as usize;
        let j = self.coord(x[1], 1).clamp(0, self.dims[1] as isize - 1) as usize;
        j * self.dims[0] + i
    }

    /// Call `f(i)` for every disk i whose centre lies within `reach + max radius` of `x` in each
    /// coordinate (a superset of the disks whose boundary is within `reach` of x).
    pub fn for_each_near(&self, x: [f64; 2], reach: f64, mut f: impl FnMut(usize)) {
        if self.items.is_empty() {
            return;
        }
        let r = reach + self.max_radius;
        let clamp = |v: isize, k: usize| v.clamp(0, self.dims[k] as isize - 1) as usize;
        let (i0, i1) = (self.coord(x[0] - r, 0), self.coord(x[0] + r, 0));
        let (j0, j1) = (self.coord(x[1] - r, 1), self.coord(x[1] + r, 1));
        if i1 < 0 || j1 < 0 || i0 >= self.dims[0] as isize || j0 >= self.dims[1] as isize {
            return;
        }
        for j in clamp(j0, 1)..=clamp(j1, 1) {
            for i in clamp(i0, 0)..=clamp(i1, 0) {
                let b = j * self.dims[0] + i;
                self.items[self.start[b]..self.start[b + 1]]
                    .iter()
                    .for_each(|&d| f(d));
            }
        }
    }

    /// Eq. (7) restricted to disks near `x`: the smallest |x - X_i| - R_i over disks within
    /// `reach` and the disk attaining it, or `(f64::INFINITY, None)` when none is that close.
    /// Exact whenever the true signed distance is below `reach`.
    pub fn signed_distance(&self, disks: &[Disk], x: [f64; 2], reach: f64) -> (f64, Option<usize>) {
        let mut best = (f64::INFINITY, None);
        self.for_each_near(x, reach, |i| {
            let d = disks[i].signed_distance(x);
            if d < best.0 {
                best = (d, Some(i));
            }
        });
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn signed_distance_matches_brute_force() {
        let mut s = 7u64;
        let disks: Vec<Disk> = (0..300)
            .map(|_| Disk {
                center: [lcg(&mut s) * 10.0, lcg(&mut s) * 5.0],
                radius: 0.02 + 0.08 * lcg(&mut s),
                mu_r: 2.0,
                law: crate::particles::Law::Linear,
            })
            .collect();
        let bins = DiskBins::new(&disks);
        for _ in 0..2000 {
            let x = [lcg(&mut s) * 12.0 - 1.0, lcg(&mut s) * 7.0 - 1.0];
            let brute = disks
                .iter()
                .map(|d| d.signed_distance(x))
                .fold(f64::INFINITY, f64::min);
            let (fast, _) = bins.signed_distance(&disks, x, 0.3);
            if brute < 0.3 {
                assert_eq!(fast, brute);
            } else {
                assert!(fast >= 0.3 || fast == brute);
            }
        }
    }
}
