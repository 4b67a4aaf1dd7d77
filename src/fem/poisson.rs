//! Element kernel of the scalar diffusion problem -∇·(κ ∇A) = f (eq. 9 with κ = 1/μ_r and
//! f = μ0 J), weak form (eq. 31): K_ab = ∫ κ ∇N_a·∇N_b, F_a = ∫ f N_a.
use super::geometry::Point;
use super::q2::NN;

/// Element stiffness (row-major 9×9) and load for the diffusion operator.
#[derive(Debug, Clone, Copy)]
pub struct ElementSystem {
    pub k: [[f64; NN]; NN],
    pub f: [f64; NN],
}

impl ElementSystem {
    /// All zeros.
    pub fn zero() -> Self {
        ElementSystem {
            k: [[0.0; NN]; NN],
            f: [0.0; NN],
        }
    }

    /// Add one quadrature point's contribution with diffusivity `kappa` and source `source`.
    pub fn add_diffusion(&mut self, p: &Point, kappa: f64, source: f64) {
        let c = p.wdet * kappa;
        for a in 0..NN {
            let ga = p.grad[a];
            for b in 0..NN {
                self.k[a][b] += c * (ga[0] * p.grad[b][0] + ga[1] * p.grad[b][1]);
            }
            self.f[a] += p.wdet * source * p.n[a];
        }
    }

    /// Add one quadrature point's contribution with the symmetric diffusivity tensor `kappa`
    /// (K_ab = ∫ ∇N_a · κ ∇N_b) and source `source`.
    pub fn add_tensor_diffusion(&mut self, p: &Point, kappa: &[[f64; 2]; 2], source: f64) {
        for a in 0..NN {
            let ga = p.grad[a];
            let kg = [
                p.wdet * (kappa[0][0] * ga[0] + kappa[0][1] * ga[1]),
                p.wdet * (kappa[1][0] * ga[0] + kappa[1][1] * ga[1]),
            ];
            for b in 0..NN {
                self.k[a][b] += kg[0] * p.grad[b][0] + kg[1] * p.grad[b][1];
            }
            self.f[a] += p.wdet * source * p.n[a];
        }
    }

    /// Eliminate prescribed values `g` on the element's `fixed` nodes, keeping symmetry: the
    /// known columns move to the right-hand side, a fixed row keeps only its diagonal with
    /// F_a = K_aa g_a. Summed over elements this gives (Σ K_aa) A_a = (Σ K_aa) g_a, i.e. A_a = g_a
    /// with a diagonal scaled like its neighbours (good for CG and AMG).
    pub fn apply_dirichlet(&mut self, fixed: &[bool; NN], g: &[f64; NN]) {
        for a in 0..NN {
            if fixed[a] {
                continue;
            }
            for b in 0..NN {
                if fixed[b] {
                    self.f[a] -= self.k[a][b] * g[b];
                    self.k[a][b] = 0.0;
                }
            }
        }
        for a in 0..NN {
            if fixed[a] {
                let kaa = self.k[a][a];
                self.k[a] = [0.0; NN];
                self.k[a][a] = kaa;
                self.f[a] = kaa * g[a];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::geometry::map_point;
    use crate::fem::q2;
    use crate::fem::quadrature::gauss3x3;

    fn stiffness(coords: &[[f64; 2]; NN]) -> ElementSystem {
        let mut e = ElementSystem::zero();
        for &(xi, w) in gauss3x3().iter() {
            e.add_diffusion(&map_point(coords, xi, w), 1.0, 1.0);
        }
        e
    }

    #[test]
    fn tensor_kernel_gives_the_directional_energy() {
        // u = 2x - y with κ = diag(3, 0.5): uᵀKu = ∫ ∇u·κ∇u = (3·4 + 0.5·1) · area.
        let coords = q2::NODES.map(|[s, t]| [s + 0.3 * t, 0.8 * t]);
        let mut e = ElementSystem::zero();
        for &(xi, w) in gauss3x3().iter() {
            e.add_tensor_diffusion(&map_point(&coords, xi, w), &[[3.0, 0.0], [0.0, 0.5]], 1.0);
        }
        let u = coords.map(|p| 2.0 * p[0] - p[1]);
        let energy: f64 = (0..NN)
            .map(|a| (0..NN).map(|b| u[a] * e.k[a][b] * u[b]).sum::<f64>())
            .sum();
        assert!((energy - 12.5 * 3.2).abs() < 1e-12, "{energy}");
        // κ = c I is the scalar kernel.
        let (mut iso, scalar) = (ElementSystem::zero(), stiffness(&coords));
        for &(xi, w) in gauss3x3().iter() {
            iso.add_tensor_diffusion(&map_point(&coords, xi, w), &[[1.0, 0.0], [0.0, 1.0]], 1.0);
        }
        for a in 0..NN {
            for b in 0..NN {
                assert!((iso.k[a][b] - scalar.k[a][b]).abs() < 1e-13);
            }
        }
    }

    #[test]
    fn energy_of_linear_field_is_exact() {
        // u = 2x - y on a sheared parallelogram: uᵀKu = ∫|∇u|² = 5 · area.
        let coords = q2::NODES.map(|[s, t]| [s + 0.3 * t, 0.8 * t]); // area 4 · 0.8
        let e = stiffness(&coords);
        let u = coords.map(|p| 2.0 * p[0] - p[1]);
        let energy: f64 = (0..NN)
            .map(|a| (0..NN).map(|b| u[a] * e.k[a][b] * u[b]).sum::<f64>())
            .sum();
        assert!((energy - 5.0 * 3.2).abs() < 1e-12, "{energy}");
        // Constants are in the kernel; the load integrates to the area.
        for a in 0..NN {
            assert!(e.k[a].iter().sum::<f64>().abs() < 1e-12);
        }
        assert!((e.f.iter().sum::<f64>() - 3.2).abs() < 1e-12);
    }

    #[test]
    fn unit_square_entries_match_exact_integrals() {
        // On [0,1]² the corner-corner entry of the Q2 Laplacian is 28/45 (exact integral of
        // |∇(L0(x)L0(y))|² with L0 = (1-x)(1-2x)).
        let coords = q2::NODES.map(|[s, t]| [(s + 1.0) / 2.0, (t + 1.0) / 2.0]);
        let e = stiffness(&coords);
        assert!((e.k[0][0] - 28.0 / 45.0).abs() < 1e-13, "{}", e.k[0][0]);
        assert!((e.k[8][8] - 256.0 / 45.0).abs() < 1e-12, "{}", e.k[8][8]);
    }

    #[test]
    fn dirichlet_elimination_keeps_symmetry_and_values() {
        let coords = q2::NODES.map(|[s, t]| [s, t]);
        let mut e = stiffness(&coords);
        let fixed = [true, true, false, false, true, false, false, false, false];
        let g = [1.0, 2.0, 0.0, 0.0, 1.5, 0.0, 0.0, 0.0, 0.0];
        e.apply_dirichlet(&fixed, &g);
        for a in 0..NN {
            for b in 0..NN {
                assert!((e.k[a][b] - e.k[b][a]).abs() < 1e-14);
            }
            if fixed[a] {
                assert!((e.f[a] / e.k[a][a] - g[a]).abs() < 1e-14);
            }
        }
    }
}
