//! The constraint space of the ring-Schur iteration with hard contacts: z = (λ, μ), the ring
//! multipliers of every point and the normal force μ_s of every active contact.
//!
//! With W the rigid motions, G the rigid-ring map and H the contacts' separation rates
//! (H W)_s = n_s·(U_i − U_j) (`discrete::contact_rows`), the reduced coupled system is
//!
//! ```text
//! [S 0] [λ]   [G ]        [C K⁻¹ f]
//! [0 0] [μ] + [H ] W   =  [ rate  ],      B z = Gᵀλ + Hᵀμ = −F_ext,
//! ```
//!
//! the same saddle form as without contacts, with B = [Gᵀ Hᵀ] in place of Gᵀ. CG runs on the
//! null space of B, with P_B = I − Bᵀ(BBᵀ)⁻¹B. BBᵀ = GᵀG + HᵀH is block diagonal over the
//! groups of particles that the active contacts connect, and each block is factorised here.
use crate::particles::groups::Groups;
use crate::particles::unilateral::ContactConstraint;
use crate::stokes::discrete::ring::RigidProjector;

/// P_B for this step's points and active contacts.
pub struct ConstraintSpace {
    rigid: RigidProjector,
    /// Multipliers λ (2 per point); the contact forces follow.
    lambda_len: usize,
    contacts: Vec<ContactConstraint>,
    /// Particles connected by contacts, each with the Cholesky factor of its BBᵀ block.
    groups: Vec<Group>,
}

struct Group {
    particles: Vec<usize>,
    /// Lower-triangular factor of the group's BBᵀ (row-major, 3k × 3k), and its vanishing
    /// pivots.
    chol: Vec<f64>,
    zero: Vec<bool>,
}

impl ConstraintSpace {
    /// For `rigid`'s particles and points (`lambda_len` = 2 × points) and the active contacts.
    pub fn new(rigid: RigidProjector, lambda_len: usize, contacts: &[ContactConstraint]) -> Self {
        let mut groups = Groups::new(rigid.particles());
        groups.join_pairs(contacts.iter().map(|c| (c.i, c.j)));
        let mut space = ConstraintSpace {
            rigid,
            lambda_len,
            contacts: contacts.to_vec(),
            groups: Vec::new(),
        };
        for particles in groups.members() {
            let (chol, zero) = cholesky(space.block(&particles));
            space.groups.push(Group {
                particles,
                chol,
                zero,
            });
        }
        space
    }

    /// Length of z: multipliers, then contact forces.
    pub fn len(&self) -> usize {
        self.lambda_len + self.contacts.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn rigid(&self) -> &RigidProjector {
        &self.rigid
    }

    /// BBᵀ restricted to `particles` (dense, 3k × 3k).
    fn block(&self, particles: &[usize]) -> Vec<f64> {
        let k = 3 * particles.len();
        let at = |i: usize| particles.iter().position(|&p| p == i);
        let mut m = vec![0.0; k * k];
        for (q, &i) in particles.iter().enumerate() {
            let g = self.rigid.gram(i);
            for (r, row) in g.iter().enumerate() {
                for (s, v) in row.iter().enumerate() {
                    m[(3 * q + r) * k + 3 * q + s] += v;
                }
            }
        }
        for c in &self.contacts {
            let Some(qi) = at(c.i) else { continue };
            let ends = [(Some(qi), 1.0), (c.j.and_then(at), -1.0)];
            for (a, sa) in ends.iter().filter_map(|(q, s)| q.map(|q| (q, *s))) {
                for (b, sb) in ends.iter().filter_map(|(q, s)| q.map(|q| (q, *s))) {
                    for r in 0..2 {
                        for s in 0..2 {
                            m[(3 * a + r) * k + 3 * b + s] += sa * sb * c.n[r] * c.n[s];
                        }
                    }
                }
            }
        }
        m
    }

    /// B z per particle: Gᵀλ + Hᵀμ (force x, force y, torque).
    fn apply_b(&self, z: &[f64]) -> Vec<[f64; 3]> {
        let mut out: Vec<[f64; 3]> = (0..self.rigid.particles())
            .map(|i| self.rigid.force_torque(i, z))
            .collect();
        for (s, c) in self.contacts.iter().enumerate() {
            let mu = z[self.lambda_len + s];
            for (p, sign) in std::iter::once((c.i, 1.0)).chain(c.j.map(|j| (j, -1.0))) {
                out[p][0] += sign * mu * c.n[0];
                out[p][1] += sign * mu * c.n[1];
            }
        }
        out
    }

    /// z ← z + Bᵀ(BBᵀ)⁻¹(target − B z), inactive multipliers zero: afterwards B z = target.
    /// With a zero target this is P_B.
    pub fn impose(&self, z: &mut [f64], target: &[[f64; 3]]) {
        for j in (0..self.lambda_len / 2).filter(|&j| !self.rigid.is_active(j)) {
            z[2 * j] = 0.0;
            z[2 * j + 1] = 0.0;
        }
        let bz = &self.apply_b(z);
        let mut w = vec![[0.0; 3]; bz.len()];
        for g in &self.groups {
            let mut e: Vec<f64> = g
                .particles
                .iter()
                .flat_map(|&i| (0..3).map(move |c| target[i][c] - bz[i][c]))
                .collect();
            solve_cholesky(&g.chol, &g.zero, &mut e);
            for (q, &i) in g.particles.iter().enumerate() {
                w[i] = [e[3 * q], e[3 * q + 1], e[3 * q + 2]];
            }
        }
        for (i, wi) in w.iter().enumerate() {
            self.rigid.add_motion(i, *wi, z);
        }
        for (s, c) in self.contacts.iter().enumerate() {
            let wj = c.j.map_or([0.0; 3], |j| w[j]);
            z[self.lambda_len + s] += c.n[0] * (w[c.i][0] - wj[0]) + c.n[1] * (w[c.i][1] - wj[1]);
        }
    }

    /// z ← P_B z.
    pub fn project(&self, z: &mut [f64]) {
        self.impose(z, &vec![[0.0; 3]; self.rigid.particles()]);
    }
}

/// Cholesky factor L (row-major) of the symmetric positive semi-definite `m`. A pivot that
/// vanishes (a particle with fewer than two active points, or a contact direction its points
/// already fix) gets a unit diagonal and an empty column, and is marked: [`solve_cholesky`]
/// sets that unknown to zero, the particular solution of the consistent singular system.
fn cholesky(mut m: Vec<f64>) -> (Vec<f64>, Vec<bool>) {
    let k = (m.len() as f64).sqrt() as usize;
    let scale = (0..k).map(|i| m[i * k + i]).fold(0.0, f64::max);
    let mut zero = vec![false; k];
    for j in 0..k {
        let d = m[j * k + j] - (0..j).map(|q| m[j * k + q] * m[j * k + q]).sum::<f64>();
        if d <= 1e-14 * scale {
            (0..k).for_each(|q| m[j * k + q] = 0.0);
            m[j * k + j] = 1.0;
            (j + 1..k).for_each(|i| m[i * k + j] = 0.0);
            zero[j] = true;
            continue;
        }
        m[j * k + j] = d.sqrt();
        for i in j + 1..k {
            let s = m[i * k + j] - (0..j).map(|q| m[i * k + q] * m[j * k + q]).sum::<f64>();
            m[i * k + j] = s / m[j * k + j];
        }
    }
    for i in 0..k {
        (i + 1..k).for_each(|q| m[i * k + q] = 0.0);
    }
    (m, zero)
}

/// v ← (L Lᵀ)⁻¹ v, with the marked unknowns of `zero` set to zero.
fn solve_cholesky(l: &[f64], zero: &[bool], v: &mut [f64]) {
    let k = v.len();
    for i in 0..k {
        v[i] = match zero[i] {
            true => 0.0,
            false => (v[i] - (0..i).map(|q| l[i * k + q] * v[q]).sum::<f64>()) / l[i * k + i],
        };
    }
    for i in (0..k).rev() {
        v[i] = match zero[i] {
            true => 0.0,
            false => (v[i] - (i + 1..k).map(|q| l[q * k + i] * v[q]).sum::<f64>()) / l[i * k + i],
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::rigid_ring::RingPoint;

    fn ring(n: usize, a: f64, particle: usize) -> Vec<RingPoint> {
        (0..n)
            .map(|k| {
                let t = (k as f64 + 0.5) * std::f64::consts::TAU / n as f64;
                RingPoint {
                    particle,
                    k,
                    cell: 0,
                    n: [0.0; 9],
                    r: [a * t.cos(), a * t.sin()],
                    active: k != 2,
                }
            })
            .collect()
    }

    /// Three particles, a pair contact (0, 1) and a wall contact of 2.
    fn space() -> ConstraintSpace {
        let mut pts = ring(10, 0.5, 0);
        pts.extend(ring(8, 0.5, 1));
        pts.extend(ring(12, 0.4, 2));
        let contact = |i, j, n: [f64; 2]| ContactConstraint { i, j, n, rate: 0.0 };
        let s = 0.5f64.sqrt();
        let contacts = [contact(0, Some(1), [s, s]), contact(2, None, [0.0, -1.0])];
        ConstraintSpace::new(RigidProjector::new(3, &pts), 2 * pts.len(), &contacts)
    }

    #[test]
    fn impose_reaches_the_target_balance_with_the_contact_forces() {
        let space = space();
        let mut z: Vec<f64> = (0..space.len()).map(|i| (0.7 * i as f64).cos()).collect();
        let target = [[0.5, -1.0, 0.2], [1.5, 0.3, -0.4], [0.0, 2.0, 0.1]];
        space.impose(&mut z, &target);
        for (i, b) in space.apply_b(&z).iter().enumerate() {
            for c in 0..3 {
                assert!((b[c] - target[i][c]).abs() < 1e-12, "particle {i}: {b:?}");
            }
        }
        assert_eq!((z[4], z[5]), (0.0, 0.0), "inactive point 2 of particle 0");
    }

    #[test]
    fn projection_is_orthogonal() {
        // P_B idempotent and symmetric: (P x)·y = x·(P y).
        let space = space();
        let x: Vec<f64> = (0..space.len()).map(|i| (0.3 * i as f64).sin()).collect();
        let y: Vec<f64> = (0..space.len()).map(|i| (1.1 * i as f64).cos()).collect();
        let p = |v: &[f64]| {
            let mut v = v.to_vec();
            space.project(&mut v);
            v
        };
        let (px, py) = (p(&x), p(&y));
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(a, b)| a * b).sum::<f64>();
        assert!((dot(&px, &y) - dot(&x, &py)).abs() < 1e-12);
        let ppx = p(&px);
        assert!(px.iter().zip(&ppx).all(|(a, b)| (a - b).abs() < 1e-12));
    }

    #[test]
    fn a_singular_block_gives_the_particular_solution() {
        // [[1, 1], [1, 1]] x = (a, a): x = (a, 0) (the dependent unknown set to zero).
        let (l, zero) = cholesky(vec![1.0, 1.0, 1.0, 1.0]);
        assert_eq!(zero, vec![false, true]);
        let mut v = vec![0.7, 0.7];
        solve_cholesky(&l, &zero, &mut v);
        assert_eq!(v, vec![0.7, 0.0]);
    }
}
