//! Near-contact magnetic forces: within a cluster of particles whose gaps are below a few
//! element lengths, the Maxwell-stress forces of the mesh (`magnetics::force`) are replaced by
//! the exact multipole solution of the cylinders in the applied field (`magnetics::multipole`),
//! keeping the mesh's total force and torque on the cluster.
//!
//! Why: the field in a gap narrower than about two element lengths is not resolved, and the
//! force the mesh gives a close pair depends on where the pair sits on the grid (measured:
//! docs/verification.md, "Near-contact forces"). A chain held together by such forces breaks
//! where the grid happens to weaken a contact. Only the split inside a cluster is wrong: the
//! cluster's total force and torque are tested by cut-offs whose gradients lie in resolved
//! fluid cells around the whole cluster (the sum of the members' ψ_i, eq. 16), so they are
//! kept. The mesh's residual, total minus the multipole total (walls, field gradients,
//! particles beyond the multipole's reach), is spread as a rigid load: ΔF/n on every member
//! plus the forces (ΔT/J) e_z × (X_i - X_C), J = Σ|X_i - X_C|², that carry the residual torque
//! ΔT. Isolated particles keep the mesh's force, so cases without close pairs are unchanged,
//! and the correction's reach shrinks with h: under refinement the method is the paper's.
use super::multipole::{cylinder_forces, Cylinder, MultipoleOptions};
use super::WallPotential;
use crate::particles::contact::{cluster_labels, for_each_close_pair};
use crate::particles::{Disk, DiskBins};

/// Gap, in element lengths, below which two particles' magnetic forces come from the
/// multipole solution by default (the mesh's pair force is within 1.5 % from 3.4 h on).
pub const DEFAULT_RANGE_IN_H: f64 = 3.0;

/// Gap, in largest radii, up to which neighbours enter each other's multipole solve (the
/// force between line dipoles falls as d⁻³: at 4 a it is 3 % of a touching pair's).
const INTERACTION_GAP_IN_RADII: f64 = 4.0;

/// The near-contact replacement for one run.
#[derive(Debug, Clone)]
pub struct NearContact {
    /// Gap below which two particles belong to one cluster [length].
    pub range: f64,
    wall: WallPotential,
    mu0: f64,
    options: MultipoleOptions,
}

/// What one replacement did (for `run.json` and the logs).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct NearContactStats {
    /// Particles in clusters of two or more.
    pub clustered: usize,
    /// Cylinders in the multipole solve (the clustered ones and their neighbours).
    pub solved: usize,
    pub sweeps: usize,
}

impl NearContact {
    pub fn new(range: f64, wall: WallPotential, mu0: f64) -> Self {
        NearContact {
            range,
            wall,
            mu0,
            options: MultipoleOptions::default(),
        }
    }

    /// Replace the mesh's forces (F_x, F_y, τ) in `forces` within every cluster at time `t`.
    pub fn replace(
        &self,
        disks: &[Disk],
        bins: &DiskBins,
        forces: &mut [[f64; 3]],
        t: f64,
    ) -> NearContactStats {
        let labels = cluster_labels(disks, bins, self.range);
        let mut size = vec![0usize; disks.len()];
        for &l in &labels {
            size[l] += 1;
        }
        let clustered: Vec<bool> = labels.iter().map(|&l| size[l] > 1).collect();
        let mut stats = NearContactStats {
            clustered: clustered.iter().filter(|&&c| c).count(),
            ..Default::default()
        };
        if stats.clustered == 0 {
            return stats;
        }
        let (members, exact, sweeps) = self.multipole(disks, bins, &clustered, t);
        stats.solved = members.len();
        stats.sweeps = sweeps;
        let local = local_index(&members, disks.len());
        let mut groups: Vec<Vec<usize>> = vec![Vec::new(); disks.len()];
        for i in (0..disks.len()).filter(|&i| clustered[i]) {
            groups[labels[i]].push(i);
        }
        for group in groups.iter().filter(|g| !g.is_empty()) {
            let f: Vec<[f64; 2]> = group.iter().map(|&i| exact[local[i]]).collect();
            spread_residual(disks, group, &f, forces);
        }
        stats
    }

    /// Multipole forces on the clustered particles and every neighbour within the interaction
    /// gap (returned as the global indices solved, their forces, the sweeps).
    fn multipole(
        &self,
        disks: &[Disk],
        bins: &DiskBins,
        clustered: &[bool],
        t: f64,
    ) -> (Vec<usize>, Vec<[f64; 2]>, usize) {
        let a_max = disks.iter().map(|d| d.radius).fold(0.0, f64::max);
        let reach = INTERACTION_GAP_IN_RADII * a_max;
        let mut pairs = Vec::new();
        let mut involved = clustered.to_vec();
        for_each_close_pair(disks, bins, reach, |i, j, _, _| {
            if clustered[i] || clustered[j] {
                involved[i] = true;
                involved[j] = true;
                pairs.push((i, j));
            }
        });
        let members: Vec<usize> = (0..disks.len()).filter(|&i| involved[i]).collect();
        let local = local_index(&members, disks.len());
        let cyl: Vec<Cylinder> = members
            .iter()
            .map(|&i| Cylinder {
                center: disks[i].center,
                radius: disks[i].radius,
                mu_r: disks[i].mu_r,
            })
            .collect();
        let pairs: Vec<(usize, usize)> = pairs.iter().map(|&(i, j)| (local[i], local[j])).collect();
        let (f, sweeps) = cylinder_forces(
            &cyl,
            &pairs,
            &self.wall.applied(t, self.mu0),
            self.mu0,
            &self.options,
        );
        (members, f, sweeps)
    }
}

/// Position of each of `n` particles in `members` (usize::MAX if absent).
fn local_index(members: &[usize], n: usize) -> Vec<usize> {
    let mut local = vec![usize::MAX; n];
    for (k, &i) in members.iter().enumerate() {
        local[i] = k;
    }
    local
}

/// Within one cluster (`group`, ≥ 2 particles): forces = the multipole forces `exact` plus the
/// mesh's residual total force and torque about the centroid, spread rigidly; no torque on the
/// members themselves (a linear isotropic disk carries none, M × B = 0).
fn spread_residual(disks: &[Disk], group: &[usize], exact: &[[f64; 2]], forces: &mut [[f64; 3]]) {
    let n = group.len() as f64;
    let mut xc = [0.0; 2];
    for &i in group {
        xc[0] += disks[i].center[0] / n;
        xc[1] += disks[i].center[1] / n;
    }
    let arm = |i: usize| [disks[i].center[0] - xc[0], disks[i].center[1] - xc[1]];
    let (mut df, mut dt, mut j) = ([0.0; 2], 0.0, 0.0);
    for (k, &i) in group.iter().enumerate() {
        let (r, m, e) = (arm(i), forces[i], exact[k]);
        df[0] += m[0] - e[0];
        df[1] += m[1] - e[1];
        dt += m[2] + r[0] * (m[1] - e[1]) - r[1] * (m[0] - e[0]);
        j += r[0] * r[0] + r[1] * r[1];
    }
    for (k, &i) in group.iter().enumerate() {
        let r = arm(i);
        let w = if j > 0.0 { dt / j } else { 0.0 };
        forces[i] = [
            exact[k][0] + df[0] / n - w * r[1],
            exact[k][1] + df[1] / n + w * r[0],
            0.0,
        ];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn disk(x: f64, y: f64) -> Disk {
        Disk {
            center: [x, y],
            radius: 0.025,
            mu_r: 2.0,
            law: crate::particles::Law::Linear,
        }
    }

    #[test]
    fn residual_keeps_the_cluster_totals_and_isolated_particles_keep_the_mesh_force() {
        let disks = [
            disk(0.3, 0.5),
            disk(0.351, 0.52),
            disk(0.4, 0.545),
            disk(0.8, 0.2),
        ];
        let bins = DiskBins::new(&disks);
        let mesh = [
            [1.0, -2.0, 0.3],
            [0.5, 0.7, -0.1],
            [-0.2, 0.4, 0.05],
            [0.9, 0.1, 0.2],
        ];
        let mut f = mesh;
        let nc = NearContact::new(0.01, WallPotential::uniform([3.0, 1.0]), 1.0);
        let s = nc.replace(&disks, &bins, &mut f, 0.0);
        assert_eq!((s.clustered, s.solved), (3, 3));
        assert_eq!(f[3], mesh[3]);
        let total = |g: &[[f64; 3]]| {
            let xc = [(0.3 + 0.351 + 0.4) / 3.0, (0.5 + 0.52 + 0.545) / 3.0];
            (0..3).fold([0.0; 3], |acc, i| {
                let r = [disks[i].center[0] - xc[0], disks[i].center[1] - xc[1]];
                [
                    acc[0] + g[i][0],
                    acc[1] + g[i][1],
                    acc[2] + g[i][2] + r[0] * g[i][1] - r[1] * g[i][0],
                ]
            })
        };
        let (want, got) = (total(&mesh), total(&f));
        for c in 0..3 {
            assert!((want[c] - got[c]).abs() < 1e-12, "{c}: {want:?} {got:?}");
        }
        // The split differs from the mesh's: the multipole pair force now acts inside.
        assert!((f[0][0] - mesh[0][0]).abs() > 1e-3);
    }

    #[test]
    fn in_a_uniform_field_a_force_free_cluster_gets_the_exact_pair_forces() {
        // Mesh forces with zero totals: the replacement is the multipole solution itself.
        let disks = [disk(0.5, 0.5), disk(0.554, 0.5)];
        let bins = DiskBins::new(&disks);
        let mut f = [[0.1, 0.0, 0.0], [-0.1, 0.0, 0.0]];
        let nc = NearContact::new(0.01, WallPotential::uniform([1.0, 0.0]), 1.0);
        nc.replace(&disks, &bins, &mut f, 0.0);
        // Exact force of a pair at gap 0.16 a along H = 1 (a = 0.025): 4.80e-3 (attracting).
        assert!(
            (f[1][0] + 4.80e-3).abs() < 0.02e-3 && f[1][1].abs() < 1e-15,
            "{f:?}"
        );
        assert!((f[0][0] + f[1][0]).abs() < 1e-15);
    }
}
