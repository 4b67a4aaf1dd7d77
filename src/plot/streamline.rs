//! Streamlines: curves tangent to a velocity field, traced from seed points with the
//! midpoint rule (RK2) in arc length, so that slow regions do not stall the tracer. A line
//! stops where the field is undefined (outside the mesh), vanishes, closes on itself (the
//! rigid rotation inside a particle), reaches the maximum number of steps, or where the
//! caller's `keep` test says so: with an [`Occupancy`] grid, lines stop on meeting another
//! line or coming back to themselves, which spaces them roughly evenly (a simplified
//! Jobard–Lefer placement) instead of piling up in recirculation zones.

/// A streamline tracer over `velocity` (`None`: no field at that point).
pub struct Tracer<F> {
    pub velocity: F,
    /// Arc-length step.
    pub step: f64,
    /// Maximum steps in each direction from the seed.
    pub max_steps: usize,
    /// Speeds at or below this count as zero.
    pub min_speed: f64,
}

impl<F: Fn([f64; 2]) -> Option<[f64; 2]>> Tracer<F> {
    /// The unit tangent at `p`, pointing along the flow (`sign` = 1) or against it (-1).
    fn tangent(&self, p: [f64; 2], sign: f64) -> Option<[f64; 2]> {
        let u = (self.velocity)(p)?;
        let speed = u[0].hypot(u[1]);
        (speed > self.min_speed).then(|| [sign * u[0] / speed, sign * u[1] / speed])
    }

    /// The points from `seed` (excluded) one way along the flow; every point has a field and
    /// was accepted by `keep(point, signed arc length from the seed)`.
    fn one_way(
        &self,
        seed: [f64; 2],
        sign: f64,
        keep: &mut impl FnMut([f64; 2], f64) -> bool,
    ) -> Vec<[f64; 2]> {
        let h = self.step;
        let mut points = Vec::new();
        let (mut p, Some(mut k1)) = (seed, self.tangent(seed, sign)) else {
            return points;
        };
        for k in 0..self.max_steps {
            let mid = [p[0] + 0.5 * h * k1[0], p[1] + 0.5 * h * k1[1]];
            let Some(k2) = self.tangent(mid, sign) else {
                break;
            };
            let next = [p[0] + h * k2[0], p[1] + h * k2[1]];
            let Some(k_next) = self.tangent(next, sign) else {
                break;
            };
            if k > 4 && (next[0] - seed[0]).hypot(next[1] - seed[1]) < h {
                points.push(seed); // closed orbit
                break;
            }
            if !keep(next, sign * h * (k + 1) as f64) {
                break;
            }
            (p, k1) = (next, k_next);
            points.push(p);
        }
        points
    }

    /// The streamline through `seed`, ordered along the flow, keeping only points that
    /// `keep(point, signed arc length from the seed)` accepts (the backward half is traced
    /// first); a single point if the field is zero or undefined at the seed.
    pub fn trace(
        &self,
        seed: [f64; 2],
        mut keep: impl FnMut([f64; 2], f64) -> bool,
    ) -> Vec<[f64; 2]> {
        let mut line = self.one_way(seed, -1.0, &mut keep);
        let closed = line.last() == Some(&seed);
        line.reverse();
        if closed {
            return line; // the backward orbit already is the whole line
        }
        line.push(seed);
        line.extend(self.one_way(seed, 1.0, &mut keep));
        line
    }
}

/// A coarse grid of square tiles over a box, each claimed by the first streamline through it.
pub struct Occupancy {
    origin: [f64; 2],
    tile: f64,
    n: [usize; 2],
    /// Per tile: the line that claimed it and that line's arc length there.
    owner: Vec<Option<(usize, f64)>>,
}

impl Occupancy {
    /// Tiles of side `tile` over `x` × `y`.
    pub fn new(x: [f64; 2], y: [f64; 2], tile: f64) -> Occupancy {
        let n = [
            ((x[1] - x[0]) / tile).ceil().max(1.0) as usize,
            ((y[1] - y[0]) / tile).ceil().max(1.0) as usize,
        ];
        Occupancy {
            origin: [x[0], y[0]],
            tile,
            n,
            owner: vec![None; n[0] * n[1]],
        }
    }

    fn index(&self, p: [f64; 2]) -> Option<usize> {
        let i = ((p[0] - self.origin[0]) / self.tile).floor();
        let j = ((p[1] - self.origin[1]) / self.tile).floor();
        let inside = i >= 0.0 && j >= 0.0 && (i as usize) < self.n[0] && (j as usize) < self.n[1];
        inside.then(|| j as usize * self.n[0] + i as usize)
    }

    /// True if no line has claimed the tile of `p` (points outside the box are free).
    pub fn is_free(&self, p: [f64; 2]) -> bool {
        self.index(p).is_none_or(|k| self.owner[k].is_none())
    }

    /// Claim the tile of `p` for `line` at arc length `s`: false if another line holds it, or
    /// this line held it at an arc length more than three tiles away (it came back).
    pub fn claim(&mut self, p: [f64; 2], line: usize, s: f64) -> bool {
        let Some(k) = self.index(p) else {
            return true;
        };
        match self.owner[k] {
            None => {
                self.owner[k] = Some((line, s));
                true
            }
            Some((owner, s0)) => owner == line && (s - s0).abs() <= 3.0 * self.tile,
        }
    }
}

/// An n × n lattice of seeds at the centres of equal tiles of the box `x` × `y`.
pub fn seeds(x: [f64; 2], y: [f64; 2], n: usize) -> Vec<[f64; 2]> {
    let at = |r: [f64; 2], k: usize| r[0] + (k as f64 + 0.5) * (r[1] - r[0]) / n as f64;
    (0..n)
        .flat_map(|j| (0..n).map(move |i| [at(x, i), at(y, j)]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn in_unit_box(p: [f64; 2]) -> bool {
        (0.0..=1.0).contains(&p[0]) && (0.0..=1.0).contains(&p[1])
    }

    #[test]
    fn a_uniform_field_gives_a_straight_line_across_the_box() {
        let tracer = Tracer {
            velocity: |p: [f64; 2]| in_unit_box(p).then_some([2.0, 1.0]),
            step: 0.01,
            max_steps: 1000,
            min_speed: 1e-12,
        };
        let line = tracer.trace([0.5, 0.5], |_, _| true);
        assert!(line.len() > 100);
        let dir = [2.0 / 5f64.sqrt(), 1.0 / 5f64.sqrt()];
        for p in &line {
            let cross = (p[0] - 0.5) * dir[1] - (p[1] - 0.5) * dir[0];
            assert!(cross.abs() < 1e-12, "{p:?} off the line");
            assert!(in_unit_box(*p));
        }
        // ordered along the flow, from near the left wall to near the right wall
        assert!(line.windows(2).all(|w| w[1][0] > w[0][0]));
        assert!(line[0][0] < 0.02 && line.last().unwrap()[0] > 0.98);
    }

    #[test]
    fn a_rigid_rotation_closes_on_itself() {
        let tracer = Tracer {
            velocity: |p: [f64; 2]| Some([-p[1], p[0]]),
            step: 0.01,
            max_steps: 10_000,
            min_speed: 1e-12,
        };
        let line = tracer.trace([0.5, 0.0], |_, _| true);
        let circumference = std::f64::consts::PI;
        assert!(
            (line.len() as f64 - circumference / 0.01).abs() < 3.0,
            "{}",
            line.len()
        );
        for p in &line {
            assert!((p[0].hypot(p[1]) - 0.5).abs() < 1e-4, "{p:?}");
        }
    }

    #[test]
    fn a_zero_field_gives_the_seed_alone() {
        let tracer = Tracer {
            velocity: |_: [f64; 2]| Some([0.0, 0.0]),
            step: 0.1,
            max_steps: 10,
            min_speed: 1e-12,
        };
        assert_eq!(tracer.trace([1.0, 2.0], |_, _| true), vec![[1.0, 2.0]]);
    }

    #[test]
    fn a_line_stops_at_another_lines_tiles() {
        let tracer = Tracer {
            velocity: |p: [f64; 2]| in_unit_box(p).then_some([1.0, 0.0]),
            step: 0.01,
            max_steps: 1000,
            min_speed: 1e-12,
        };
        let mut occ = Occupancy::new([0.0, 1.0], [0.0, 1.0], 0.1);
        // a vertical wall of tiles claimed by line 0 at x in [0.5, 0.6)
        for j in 0..10 {
            assert!(occ.claim([0.55, 0.05 + 0.1 * j as f64], 0, 0.0));
        }
        assert!(!occ.is_free([0.52, 0.31]) && occ.is_free([0.45, 0.31]));
        let line = tracer.trace([0.2, 0.3], |p, s| occ.claim(p, 1, s));
        let last = line.last().unwrap();
        assert!(last[0] < 0.5 && last[0] > 0.48, "{last:?}");
        assert!(line[0][0] < 0.02, "the backward half reaches the wall");
    }

    #[test]
    fn a_line_that_comes_back_to_its_own_tile_stops() {
        let mut occ = Occupancy::new([0.0, 1.0], [0.0, 1.0], 0.1);
        assert!(occ.claim([0.15, 0.15], 3, 0.0));
        assert!(
            occ.claim([0.19, 0.15], 3, 0.04),
            "still on its way through the tile"
        );
        assert!(!occ.claim([0.11, 0.11], 3, 2.0), "back after a loop");
        assert!(!occ.claim([0.12, 0.12], 4, 0.0), "another line");
        assert!(occ.claim([5.0, 5.0], 4, 0.0), "outside the box: no claim");
    }

    #[test]
    fn seeds_tile_the_box() {
        let s = seeds([0.0, 2.0], [0.0, 1.0], 2);
        assert_eq!(s, vec![[0.5, 0.25], [1.5, 0.25], [0.5, 0.75], [1.5, 0.75]]);
    }
}
