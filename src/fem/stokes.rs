//! Element kernels of the Stokes problem on Taylor–Hood Q2/Q1 (paper §3.2, eqs. 33–34):
//! viscous block ∫ 2η D(u):D(v) (or ∫ η ∇u:∇v, see [`ViscousForm`]), divergence block -∫ q ∇·u, pressure mass ∫ p q, and the
//! magnetic load -∫ T:D(v) (the Maxwell stress enters undifferentiated, eq. 33).
//! Local velocity dofs are interleaved: dof 2a + c is component c of node a.
use super::geometry::Point;
use super::q2::{shape_q1, NN};

/// Velocity dofs per element.
pub const NU: usize = 2 * NN;
/// Pressure dofs per element (Q1 corners).
pub const NP: usize = 4;

/// How the viscous term is written. Both give the same Stokes solution where the velocity is
/// prescribed on the whole boundary (their difference integrates to ∫ ∇(∇·u)·v and boundary
/// terms); they differ in their natural condition on an open side: the symmetric form's is
/// zero traction, the gradient form's the do-nothing (η∇u − pI)·n = 0, under which Poiseuille
/// flow leaves a channel undisturbed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ViscousForm {
    /// ∫ 2η D(u):D(v) (eq. 33, the paper's). Default.
    #[default]
    Symmetric,
    /// ∫ η ∇u:∇v.
    Gradient,
}

/// The fixed (geometry-only) element blocks.
#[derive(Debug, Clone, Copy)]
pub struct StokesElement {
    /// Viscous block A (NU × NU).
    pub a: [[f64; NU]; NU],
    /// Divergence block B (NP × NU): B_qv = -∫ Q_q ∇·v.
    pub b: [[f64; NU]; NP],
    /// Pressure mass matrix M_p (NP × NP) scaled by 1/η (the Schur-complement preconditioner).
    pub mp: [[f64; NP]; NP],
}

impl StokesElement {
    /// All zeros.
    pub fn zero() -> Self {
        StokesElement {
            a: [[0.0; NU]; NU],
            b: [[0.0; NU]; NP],
            mp: [[0.0; NP]; NP],
        }
    }

    /// Add one quadrature point with viscosity `eta`:
    /// 2η D(N_a e_c):D(N_b e_d) = η (δ_cd ∇N_a·∇N_b + ∂_d N_a ∂_c N_b), or its first term
    /// alone in the gradient form.
    pub fn add_point(&mut self, p: &Point, eta: f64, form: ViscousForm) {
        let w = p.wdet;
        let sym = (form == ViscousForm::Symmetric) as u8 as f64;
        for a in 0..NN {
            let ga = p.grad[a];
            for b in 0..NN {
                let gb = p.grad[b];
                let dot = ga[0] * gb[0] + ga[1] * gb[1];
                for c in 0..2 {
                    for d in 0..2 {
                        let delta = if c == d { dot } else { 0.0 };
                        self.a[2 * a + c][2 * b + d] += w * eta * (delta + sym * ga[d] * gb[c]);
                    }
                }
            }
        }
        let q = shape_q1(p.xi);
        for i in 0..NP {
            for b in 0..NN {
                for d in 0..2 {
                    self.b[i][2 * b + d] -= w * q[i] * p.grad[b][d];
                }
            }
            for j in 0..NP {
                self.mp[i][j] += w * q[i] * q[j] / eta;
            }
        }
    }
}

/// Add one quadrature point of the magnetic load f_(a,c) = -∫ Σ_j T_cj ∂_j N_a (eq. 33) for
/// the Maxwell stress `t` at that point.
pub fn add_maxwell_load(f: &mut [f64; NU], p: &Point, t: &[[f64; 2]; 2]) {
    for a in 0..NN {
        let g = p.grad[a];
        for c in 0..2 {
            f[2 * a + c] -= p.wdet * (t[c][0] * g[0] + t[c][1] * g[1]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::geometry::map_point;
    use crate::fem::q2;
    use crate::fem::quadrature::gauss3x3;

    fn element(coords: &[[f64; 2]; NN], eta: f64) -> StokesElement {
        let mut e = StokesElement::zero();
        for &(xi, w) in gauss3x3().iter() {
            e.add_point(&map_point(coords, xi, w), eta, ViscousForm::Symmetric);
        }
        e
    }

    fn sheared() -> [[f64; 2]; NN] {
        q2::NODES.map(|[s, t]| [1.5 * s + 0.3 * t, 0.7 * t + 0.1 * s])
    }

    #[test]
    fn rigid_motions_are_in_the_kernel_of_the_viscous_block() {
        let coords = sheared();
        let e = element(&coords, 2.0);
        let rigid: [[f64; NU]; 3] = [
            std::array::from_fn(|i| if i % 2 == 0 { 1.0 } else { 0.0 }),
            std::array::from_fn(|i| if i % 2 == 1 { 1.0 } else { 0.0 }),
            std::array::from_fn(|i| {
                let x = coords[i / 2];
                if i % 2 == 0 {
                    -x[1]
                } else {
                    x[0]
                }
            }),
        ];
        for r in &rigid {
            for row in &e.a {
                let s: f64 = row.iter().zip(r).map(|(a, b)| a * b).sum();
                assert!(s.abs() < 1e-12, "rigid motion not in kernel: {s}");
            }
        }
    }

    #[test]
    fn energy_of_a_pure_shear_is_exact() {
        // u = (y, x): D = [[0,1],[1,0]], 2η D:D = 4η per unit area.
        let coords = sheared();
        let eta = 1.7;
        let e = element(&coords, eta);
        let u: [f64; NU] = std::array::from_fn(|i| {
            let x = coords[i / 2];
            if i % 2 == 0 {
                x[1]
            } else {
                x[0]
            }
        });
        let area: f64 = gauss3x3()
            .iter()
            .map(|&(xi, w)| map_point(&coords, xi, w).wdet)
            .sum();
        let energy: f64 = (0..NU)
            .map(|i| (0..NU).map(|j| u[i] * e.a[i][j] * u[j]).sum::<f64>())
            .sum();
        assert!((energy - 4.0 * eta * area).abs() < 1e-11, "{energy}");
    }

    #[test]
    fn divergence_block_of_a_linear_field() {
        // u = (x, 0): ∇·u = 1, so Σ_q B_qv u_v = -∫ Σ_q Q_q = -area.
        let coords = sheared();
        let e = element(&coords, 1.0);
        let u: [f64; NU] = std::array::from_fn(|i| if i % 2 == 0 { coords[i / 2][0] } else { 0.0 });
        let total: f64 = (0..NP)
            .map(|q| (0..NU).map(|v| e.b[q][v] * u[v]).sum::<f64>())
            .sum();
        let area: f64 = 4.0 * (1.5 * 0.7 - 0.3 * 0.1);
        assert!((total + area).abs() < 1e-12, "{total}");
        let mass: f64 = e.mp.iter().flatten().sum();
        assert!((mass - area).abs() < 1e-12);
    }

    #[test]
    fn maxwell_load_of_a_uniform_stress_is_a_boundary_term() {
        // Constant T: Σ_a f_(a,c) = -∫ T_cj ∂_j Σ_a N_a = 0 (partition of unity).
        let coords = sheared();
        let t = [[0.5, 0.2], [0.2, -0.5]];
        let mut f = [0.0; NU];
        for &(xi, w) in gauss3x3().iter() {
            add_maxwell_load(&mut f, &map_point(&coords, xi, w), &t);
        }
        let sx: f64 = f.iter().step_by(2).sum();
        let sy: f64 = f.iter().skip(1).step_by(2).sum();
        assert!(sx.abs() < 1e-13 && sy.abs() < 1e-13);
        assert!(f.iter().any(|v| v.abs() > 1e-3));
    }
}
