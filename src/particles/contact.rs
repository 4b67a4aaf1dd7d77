//! Short-range repulsion between particles and with the wall, after Glowinski, Pan, Hesla,
//! Joseph & Périaux (J. Comput. Phys. 169, 2001): for a gap g below the range ρ the pair is
//! pushed apart along the line of centres with F = F0 ((ρ - g)/ρ)² (the same law with ρ and F0
//! for the wall, gap measured to the wall). The resolved hydrodynamics cannot see gaps below the
//! mesh size and the magnetic attraction grows sharply at contact; this force, applied as an
//! external load in the force balance (eq. 29), keeps particles apart. A final projection after
//! each step removes any overlap the explicit time integration could still produce, so the
//! minimum gap never goes negative; the run counts how often it acted.
use super::walls::Walls;
use super::{Disk, DiskBins};

/// Range ρ [length] and strength F0 [force per unit length] of the repulsion.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactModel {
    pub range: f64,
    pub strength: f64,
}

/// Visit every pair (i, j), i < j, whose gap is below `reach`, with the gap and the unit
/// vector from j to i. Binned: O(N) for particles of similar size.
pub fn for_each_close_pair(
    disks: &[Disk],
    bins: &DiskBins,
    reach: f64,
    mut f: impl FnMut(usize, usize, f64, [f64; 2]),
) {
    for (i, a) in disks.iter().enumerate() {
        bins.for_each_near(a.center, reach + a.radius, |j| {
            if j <= i {
                return;
            }
            let b = &disks[j];
            let r = [a.center[0] - b.center[0], a.center[1] - b.center[1]];
            let d = r[0].hypot(r[1]);
            let gap = d - a.radius - b.radius;
            if gap < reach && d > 0.0 {
                f(i, j, gap, [r[0] / d, r[1] / d]);
            }
        });
    }
}

impl ContactModel {
    /// Repulsive force on every particle, (F_x, F_y, 0).
    pub fn forces(&self, disks: &[Disk], bins: &DiskBins, walls: &Walls) -> Vec<[f64; 3]> {
        let law = |g: f64| self.strength * ((self.range - g.max(0.0)) / self.range).powi(2);
        let mut f = vec![[0.0; 3]; disks.len()];
        for_each_close_pair(disks, bins, self.range, |i, j, gap, n| {
            let m = law(gap);
            for k in 0..2 {
                f[i][k] += m * n[k];
                f[j][k] -= m * n[k];
            }
        });
        for (i, d) in disks.iter().enumerate() {
            let (gap, n) = walls.gap(d);
            if gap < self.range {
                let m = law(gap);
                f[i][0] -= m * n[0];
                f[i][1] -= m * n[1];
            }
        }
        f
    }
}

/// Smallest gap between two particles or a particle and the wall.
pub fn min_gap(disks: &[Disk], bins: &DiskBins, walls: &Walls, reach: f64) -> f64 {
    let mut g = disks
        .iter()
        .map(|d| walls.gap(d).0)
        .fold(f64::INFINITY, f64::min);
    for_each_close_pair(disks, bins, reach, |_, _, gap, _| g = g.min(gap));
    g
}

/// Gaps within this fraction of `min_gap` below it are left alone by [`remove_overlaps`]: a
/// hard contact lands its pair on g* only up to round-off, and pushing every such pair by a
/// fixed amount injected a partition-dependent displacement of 2.5e-14 into about 37 pairs
/// per step of the chain (which pairs depends on the last bits of the solve), the seed of the
/// difference between runs on 1 and 2 ranks.
pub const PROJECTION_TOLERANCE: f64 = 1e-9;

/// Push pairs closer than `min_gap` apart (half each, along the line of centres) and particles
/// closer than `min_gap` to the wall back inside, sweeping until none is (at most 200 sweeps);
/// returns the number of corrections. Each pair is moved 1 % past `min_gap`, so sweeps
/// terminate. Deficits below [`PROJECTION_TOLERANCE`] `min_gap` are not corrected, so a
/// positive `min_gap` still keeps every gap positive.
pub fn remove_overlaps(disks: &mut [Disk], walls: &Walls, min_gap: f64) -> usize {
    let mut corrections = 0;
    let floor = min_gap * (1.0 - PROJECTION_TOLERANCE);
    for _ in 0..200 {
        let bins = DiskBins::new(disks);
        let mut moves = vec![[0.0; 2]; disks.len()];
        let mut any = false;
        let tiny = 1e-12 * disks.iter().map(|d| d.radius).fold(0.0, f64::max);
        for_each_close_pair(disks, &bins, floor, |i, j, gap, n| {
            // Half the deficit each, 1 % more, and at least `tiny` so that a round-off overlap
            // (below one ulp of the coordinates) is resolved too.
            let push = (0.505 * (min_gap - gap)).max(tiny);
            for k in 0..2 {
                moves[i][k] += push * n[k];
                moves[j][k] -= push * n[k];
            }
            any = true;
            corrections += 1;
        });
        for (i, d) in disks.iter().enumerate() {
            let (gap, n) = walls.gap(d);
            if gap < floor {
                moves[i][0] += 1.01 * (gap - min_gap) * n[0];
                moves[i][1] += 1.01 * (gap - min_gap) * n[1];
                any = true;
                corrections += 1;
            }
        }
        for (d, m) in disks.iter_mut().zip(&moves) {
            d.center[0] += m[0];
            d.center[1] += m[1];
        }
        if !any {
            break;
        }
    }
    corrections
}

/// Number of chains: connected groups of particles whose gaps are below `contact`.
pub fn count_chains(disks: &[Disk], bins: &DiskBins, contact: f64) -> usize {
    let labels = cluster_labels(disks, bins, contact);
    labels.iter().enumerate().filter(|&(i, &l)| l == i).count()
}

/// Label of each particle's cluster: the smallest index among the particles it reaches
/// through gaps below `contact` (union–find over the binned close pairs, O(N)).
pub fn cluster_labels(disks: &[Disk], bins: &DiskBins, contact: f64) -> Vec<usize> {
    let mut groups = super::groups::Groups::new(disks.len());
    for_each_close_pair(disks, bins, contact, |i, j, _, _| groups.join(i, j));
    groups.labels()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A disk of radius 0.1 at (x, y) (shared by the contact unit tests).
    pub(crate) fn disk(x: f64, y: f64) -> Disk {
        Disk {
            center: [x, y],
            radius: 0.1,
            mu_r: 2.0,
            law: crate::particles::Law::Linear,
        }
    }
    pub(crate) const DOMAIN: Walls = Walls::closed(crate::case::Domain::Rectangle {
        x: [0.0, 2.0],
        y: [0.0, 1.0],
    });

    #[test]
    fn repulsion_follows_the_glowinski_law_and_balances() {
        let model = ContactModel {
            range: 0.02,
            strength: 3.0,
        };
        let disks = [disk(0.5, 0.5), disk(0.71, 0.5), disk(1.5, 0.5)];
        let bins = DiskBins::new(&disks);
        let f = model.forces(&disks, &bins, &DOMAIN);
        // Gap 0.01 = ρ/2: F = F0 / 4, equal and opposite along x.
        assert!((f[0][0] + 0.75).abs() < 1e-12 && (f[1][0] - 0.75).abs() < 1e-12);
        assert_eq!(f[2], [0.0; 3]);
        let wall = [disk(0.105, 0.5)];
        let fw = model.forces(&wall, &DiskBins::new(&wall), &DOMAIN);
        assert!(
            (fw[0][0] - 3.0 * 0.75f64.powi(2)).abs() < 1e-12,
            "pushed away from x = 0"
        );
    }

    /// A pair round-off put a hair below g* stays where it is (bit for bit); one 1e-6 g* below
    /// is pushed to g* or beyond; the wall likewise.
    #[test]
    fn projection_ignores_round_off_deficits_only() {
        let g = 0.02;
        let hair = [disk(0.5, 0.5), disk(0.7 + g * (1.0 - 1e-12), 0.5)];
        let mut moved = hair.to_vec();
        assert_eq!(remove_overlaps(&mut moved, &DOMAIN, g), 0);
        assert_eq!(moved[1].center, hair[1].center);
        let mut short = vec![disk(0.5, 0.5), disk(0.7 + g * (1.0 - 1e-6), 0.5)];
        assert_eq!(remove_overlaps(&mut short, &DOMAIN, g), 1);
        let gap = short[1].center[0] - short[0].center[0] - 0.2;
        assert!(gap >= g && gap < g * (1.0 + 1e-7), "gap {gap}");
        let near = disk(0.1 + g * (1.0 - 1e-12), 0.5);
        let mut wall = vec![near];
        assert_eq!(remove_overlaps(&mut wall, &DOMAIN, g), 0);
        assert_eq!(wall[0].center, near.center);
        let mut wall = vec![disk(0.1 + g * (1.0 - 1e-6), 0.5)];
        assert_eq!(remove_overlaps(&mut wall, &DOMAIN, g), 1);
        assert!(
            wall[0].center[0] - 0.1 >= g,
            "wall gap {}",
            wall[0].center[0] - 0.1
        );
    }

    #[test]
    fn overlaps_are_removed_and_chains_counted() {
        let mut disks = vec![
            disk(0.5, 0.5),
            disk(0.69, 0.5),
            disk(0.88, 0.5),
            disk(1.5, 0.5),
            disk(1.95, 0.2),
        ];
        let n = remove_overlaps(&mut disks, &DOMAIN, 0.0);
        assert!(n > 0);
        let bins = DiskBins::new(&disks);
        assert!(min_gap(&disks, &bins, &DOMAIN, 0.1) >= -1e-12);
        assert_eq!(count_chains(&disks, &bins, 0.01), 3); // [0,1,2], [3], [4]
    }
}
