//! The pieces of the rigid-ring constraint (eq. 35) that the Schur-complement solver applies
//! without assembling them, in the compact multiplier numbering λ[2j + c] of point j of the
//! step's point list:
//!
//! - C: Q2 point evaluation of the velocity at the collocation points, and its transpose Cᵀ
//!   (a point force spread onto the nodes of the containing cell);
//! - G: the rigid motion W = (U_i, ω_i) ↦ U_i + ω_i × r_k at each point, whose transpose
//!   sums the point forces to a particle's force and torque (eqs. 29–30);
//! - P = I - G (GᵀG)⁻¹ Gᵀ, the orthogonal projection onto multipliers with zero net force
//!   and torque on every particle.
//!
//! Inactive points (near contact, see `rigid_ring`) take no part: their multiplier is zero.
use super::dofs::StokesDofs;
use crate::particles::rigid_ring::RingPoint;

/// Add `scale`·Cᵀλ to this rank's fluid rows `out` (first fluid row `flo`).
pub fn spread(
    dofs: &StokesDofs,
    cells: &[[usize; 9]],
    points: &[RingPoint],
    lambda: &[f64],
    scale: f64,
    out: &mut [f64],
) {
    let flo = dofs.my_fluid_range().0;
    for (j, p) in points.iter().enumerate().filter(|(_, p)| p.active) {
        for (a, &n) in cells[p.cell].iter().enumerate() {
            if dofs.boundary.prescribed[n] || p.n[a] == 0.0 {
                continue;
            }
            for c in 0..2 {
                let row = dofs.vel[n][c] as usize;
                if dofs.is_mine(row) {
                    out[row - flo] += scale * p.n[a] * lambda[2 * j + c];
                }
            }
        }
    }
}

/// This rank's share of C z (the sum over ranks of these partial sums is C z): each
/// velocity node is owned by exactly one rank, which adds its term.
pub fn sample(
    dofs: &StokesDofs,
    cells: &[[usize; 9]],
    points: &[RingPoint],
    z: &[f64],
) -> Vec<f64> {
    let flo = dofs.my_fluid_range().0;
    let mut out = vec![0.0; 2 * points.len()];
    for (j, p) in points.iter().enumerate().filter(|(_, p)| p.active) {
        for (a, &n) in cells[p.cell].iter().enumerate() {
            if dofs.boundary.prescribed[n] {
                continue;
            }
            for c in 0..2 {
                let row = dofs.vel[n][c] as usize;
                if dofs.is_mine(row) {
                    out[2 * j + c] += p.n[a] * z[row - flo];
                }
            }
        }
    }
    out
}

/// Per active point, the part of its velocity that the prescribed boundary velocity g gives:
/// Σ N_a(x_k) g_a over the prescribed nodes of its cell, which C leaves out (zero unless a
/// point's cell touches a moving wall or an inflow).
pub fn prescribed_at_points(
    dofs: &StokesDofs,
    cells: &[[usize; 9]],
    points: &[RingPoint],
) -> Vec<f64> {
    let b = &dofs.boundary;
    let mut out = vec![0.0; 2 * points.len()];
    for (j, p) in points.iter().enumerate().filter(|(_, p)| p.active) {
        for (a, &n) in cells[p.cell].iter().enumerate() {
            if b.prescribed[n] {
                out[2 * j] += p.n[a] * b.value[n][0];
                out[2 * j + 1] += p.n[a] * b.value[n][1];
            }
        }
    }
    out
}

/// Rigid motions of the particles at their active points and the projection P.
#[derive(Debug, Clone)]
pub struct RigidProjector {
    /// Per particle: its active points (indices into the point list).
    members: Vec<Vec<usize>>,
    /// Per particle: GᵀG and its inverse, 3×3.
    gram: Vec<[[f64; 3]; 3]>,
    gram_inv: Vec<[[f64; 3]; 3]>,
    /// Lever arms r_k per point.
    lever: Vec<[f64; 2]>,
    active: Vec<bool>,
}

impl RigidProjector {
    /// For `n` particles and this step's points.
    pub fn new(n: usize, points: &[RingPoint]) -> Self {
        let mut members = vec![Vec::new(); n];
        for (j, p) in points.iter().enumerate().filter(|(_, p)| p.active) {
            members[p.particle].push(j);
        }
        let lever: Vec<[f64; 2]> = points.iter().map(|p| p.r).collect();
        let gram: Vec<[[f64; 3]; 3]> = members
            .iter()
            .map(|m| {
                let (mut sx, mut sy, mut srr) = (0.0, 0.0, 0.0);
                for &j in m {
                    let r = lever[j];
                    sx += r[0];
                    sy += r[1];
                    srr += r[0] * r[0] + r[1] * r[1];
                }
                // Columns of G: (1,0), (0,1), (-r_y, r_x) at every point.
                let k = m.len() as f64;
                [[k, 0.0, -sy], [0.0, k, sx], [-sy, sx, srr]]
            })
            .collect();
        RigidProjector {
            members,
            gram_inv: gram.iter().map(|g| invert3(*g)).collect(),
            gram,
            lever,
            active: points.iter().map(|p| p.active).collect(),
        }
    }

    /// Gᵀλ of particle i: (Σλ_x, Σλ_y, Σ r × λ) [force, force, torque].
    pub fn force_torque(&self, i: usize, lambda: &[f64]) -> [f64; 3] {
        let mut f = [0.0; 3];
        for &j in &self.members[i] {
            let (lx, ly) = (lambda[2 * j], lambda[2 * j + 1]);
            let r = self.lever[j];
            f[0] += lx;
            f[1] += ly;
            f[2] += r[0] * ly - r[1] * lx;
        }
        f
    }

    /// Add G w_i to λ at particle i's points.
    pub fn add_motion(&self, i: usize, w: [f64; 3], lambda: &mut [f64]) {
        for &j in &self.members[i] {
            let r = self.lever[j];
            lambda[2 * j] += w[0] - w[2] * r[1];
            lambda[2 * j + 1] += w[1] + w[2] * r[0];
        }
    }

    /// The rigid motion W_i = (GᵀG)⁻¹Gᵀ s closest to the point velocities `s` (least squares).
    pub fn fit_motion(&self, i: usize, s: &[f64]) -> [f64; 3] {
        mul3(&self.gram_inv[i], self.force_torque(i, s))
    }

    /// λ ← λ - G (GᵀG)⁻¹ (Gᵀλ - target_i) for every particle: afterwards Gᵀλ = target.
    /// With a zero target this is P; inactive entries are set to zero.
    pub fn impose(&self, lambda: &mut [f64], target: &[[f64; 3]]) {
        for (j, &a) in self.active.iter().enumerate() {
            if !a {
                lambda[2 * j] = 0.0;
                lambda[2 * j + 1] = 0.0;
            }
        }
        for i in 0..self.members.len() {
            if self.members[i].is_empty() {
                continue;
            }
            let ft = self.force_torque(i, lambda);
            let excess = [0, 1, 2].map(|c| target[i][c] - ft[c]);
            self.add_motion(i, mul3(&self.gram_inv[i], excess), lambda);
        }
    }

    /// λ ← Pλ.
    pub fn project(&self, lambda: &mut [f64]) {
        self.impose(lambda, &vec![[0.0; 3]; self.members.len()]);
    }

    /// Is point j active.
    pub fn is_active(&self, j: usize) -> bool {
        self.active[j]
    }

    /// GᵀG of particle i (3×3; zero for a particle without active points).
    pub fn gram(&self, i: usize) -> [[f64; 3]; 3] {
        self.gram[i]
    }

    /// Points (active or not).
    pub fn points(&self) -> usize {
        self.active.len()
    }

    /// Particles (as the projector was built for).
    pub fn particles(&self) -> usize {
        self.members.len()
    }
}

fn mul3(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
}

/// Inverse of a symmetric positive definite 3×3 matrix (cofactors).
fn invert3(m: [[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let c = |r: usize, s: usize| {
        let (r1, r2) = ((r + 1) % 3, (r + 2) % 3);
        let (s1, s2) = ((s + 1) % 3, (s + 2) % 3);
        m[r1][s1] * m[r2][s2] - m[r1][s2] * m[r2][s1]
    };
    let det = m[0][0] * c(0, 0) + m[0][1] * c(0, 1) + m[0][2] * c(0, 2);
    let mut inv = [[0.0; 3]; 3];
    for (r, row) in inv.iter_mut().enumerate() {
        for (s, v) in row.iter_mut().enumerate() {
            *v = c(s, r) / det;
        }
    }
    inv
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ring(n: usize, centre: [f64; 2], a: f64, particle: usize) -> Vec<RingPoint> {
        (0..n)
            .map(|k| {
                let t = (k as f64 + 0.5) * std::f64::consts::TAU / n as f64;
                let r = [a * t.cos(), a * t.sin()];
                let _ = centre;
                RingPoint {
                    particle,
                    k,
                    cell: 0,
                    n: [0.0; 9],
                    r,
                    active: k != 3,
                }
            })
            .collect()
    }

    #[test]
    fn impose_reaches_the_target_and_project_is_idempotent() {
        let mut pts = ring(12, [0.0; 2], 0.7, 0);
        pts.extend(ring(9, [1.0; 2], 0.3, 1));
        let proj = RigidProjector::new(2, &pts);
        let mut lam: Vec<f64> = (0..2 * pts.len())
            .map(|i| (i as f64 * 0.37).sin())
            .collect();
        let target = [[0.5, -1.0, 0.25], [2.0, 0.0, -0.1]];
        proj.impose(&mut lam, &target);
        for i in 0..2 {
            let ft = proj.force_torque(i, &lam);
            for c in 0..3 {
                assert!(
                    (ft[c] - target[i][c]).abs() < 1e-13,
                    "{ft:?} vs {:?}",
                    target[i]
                );
            }
        }
        assert_eq!(
            (lam[6], lam[7]),
            (0.0, 0.0),
            "inactive point 3 carries no force"
        );
        let mut p1 = lam.clone();
        proj.project(&mut p1);
        let mut p2 = p1.clone();
        proj.project(&mut p2);
        let diff = p1
            .iter()
            .zip(&p2)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(diff < 1e-14, "P² = P: {diff}");
    }

    #[test]
    fn fit_motion_recovers_a_rigid_velocity() {
        let pts = ring(16, [0.0; 2], 0.5, 0);
        let proj = RigidProjector::new(1, &pts);
        let w = [0.3, -0.2, 1.7];
        let mut s = vec![0.0; 2 * pts.len()];
        proj.add_motion(0, w, &mut s);
        let fit = proj.fit_motion(0, &s);
        for c in 0..3 {
            assert!((fit[c] - w[c]).abs() < 1e-13, "{fit:?}");
        }
    }
}
