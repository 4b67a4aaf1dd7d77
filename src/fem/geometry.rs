//! Isoparametric Q2 geometry: physical point, weighted Jacobian and physical shape gradients at
//! a reference point. Pure functions over fixed-size arrays: no allocation, no MPI, no PETSc.
use super::q2::{self, NN};
use super::quadrature::gauss3x3;

/// Everything a kernel needs at one quadrature point of one element.
#[derive(Debug, Clone, Copy)]
pub struct Point {
    /// Reference coordinates ξ.
    pub xi: [f64; 2],
    /// Physical coordinates x(ξ) [length].
    pub x: [f64; 2],
    /// Quadrature weight times |det J| [length²].
    pub wdet: f64,
    /// Shape values N_a(ξ).
    pub n: [f64; NN],
    /// Physical gradients ∇N_a [1/length].
    pub grad: [[f64; 2]; NN],
}

/// Map the reference point `xi` (weight `w`) through the element with node `coords`.
pub fn map_point(coords: &[[f64; 2]; NN], xi: [f64; 2], w: f64) -> Point {
    let (n, g) = q2::shape(xi);
    let mut x = [0.0; 2];
    let mut j = [[0.0; 2]; 2]; // j[i][k] = ∂x_i/∂ξ_k
    for a in 0..NN {
        for i in 0..2 {
            x[i] += n[a] * coords[a][i];
            for k in 0..2 {
                j[i][k] += coords[a][i] * g[a][k];
            }
        }
    }
    let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
    // ∇N = J^{-T} ∇_ξ N
    let inv = [
        [j[1][1] / det, -j[0][1] / det],
        [-j[1][0] / det, j[0][0] / det],
    ];
    let mut grad = [[0.0; 2]; NN];
    for a in 0..NN {
        for i in 0..2 {
            grad[a][i] = inv[0][i] * g[a][0] + inv[1][i] * g[a][1];
        }
    }
    Point {
        xi,
        x,
        wdet: w * det.abs(),
        n,
        grad,
    }
}

/// Visit the points of the element's quadrature rule: the 3×3 Gauss rule on each of
/// `sub` × `sub` equal sub-squares of the reference element (`sub = 1`: the plain rule). Cells
/// cut by a particle boundary use `sub > 1` so that the jump of μ_r (eq. 6) is integrated
/// accurately rather than sampled at nine points.
pub fn for_each_point(coords: &[[f64; 2]; NN], sub: usize, mut f: impl FnMut(&Point)) {
    let h = 2.0 / sub as f64;
    let scale = 0.25 * h * h;
    for sj in 0..sub {
        for si in 0..sub {
            let c = [-1.0 + h * (si as f64 + 0.5), -1.0 + h * (sj as f64 + 0.5)];
            for (q, w) in gauss3x3() {
                let xi = [c[0] + 0.5 * h * q[0], c[1] + 0.5 * h * q[1]];
                f(&map_point(coords, xi, w * scale));
            }
        }
    }
}

/// Inverse map: the reference point of physical `x` in the element, by Newton iteration from
/// the centre. Returns `None` if Newton does not converge (x far outside the element).
pub fn inverse_map(coords: &[[f64; 2]; NN], x: [f64; 2]) -> Option<[f64; 2]> {
    let mut xi = [0.0, 0.0];
    for _ in 0..30 {
        let p = map_point(coords, xi, 1.0);
        let r = [x[0] - p.x[0], x[1] - p.x[1]];
        let (_, g) = q2::shape(xi);
        let mut j = [[0.0; 2]; 2];
        for a in 0..NN {
            for i in 0..2 {
                for k in 0..2 {
                    j[i][k] += coords[a][i] * g[a][k];
                }
            }
        }
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        let d = [
            (j[1][1] * r[0] - j[0][1] * r[1]) / det,
            (-j[1][0] * r[0] + j[0][0] * r[1]) / det,
        ];
        xi = [xi[0] + d[0], xi[1] + d[1]];
        // ξ lives on [-1, 1]²: an update below 1e-12 is at round-off for any cell size.
        if d[0].abs() + d[1].abs() < 1e-12 {
            return Some(xi);
        }
        if xi[0].abs() > 1e3 || xi[1].abs() > 1e3 {
            return None; // diverging: x is far outside this cell
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A curved element: the reference square under a smooth non-affine map.
    fn curved() -> [[f64; 2]; NN] {
        q2::NODES.map(|[s, t]| [2.0 + s + 0.1 * t * t, 1.0 + 0.5 * t + 0.05 * s * t])
    }

    #[test]
    fn area_of_affine_element_is_exact() {
        let coords = q2::NODES.map(|[s, t]| [3.0 * s + t, 0.5 * t]); // |det| = 1.5
        let area: f64 = gauss3x3()
            .iter()
            .map(|&(xi, w)| map_point(&coords, xi, w).wdet)
            .sum();
        assert!((area - 4.0 * 1.5).abs() < 1e-13);
    }

    #[test]
    fn physical_gradients_reproduce_a_quadratic_field() {
        // u = x² - xy + 3y is in the isoparametric Q2 space only for affine maps; use one.
        let coords = q2::NODES.map(|[s, t]| [1.0 + 0.7 * s - 0.2 * t, 0.3 * s + 0.9 * t]);
        let u = |p: [f64; 2]| p[0] * p[0] - p[0] * p[1] + 3.0 * p[1];
        let du = |p: [f64; 2]| [2.0 * p[0] - p[1], -p[0] + 3.0];
        let vals = coords.map(u);
        for &(xi, w) in gauss3x3().iter() {
            let p = map_point(&coords, xi, w);
            let mut g = [0.0; 2];
            for a in 0..NN {
                g[0] += vals[a] * p.grad[a][0];
                g[1] += vals[a] * p.grad[a][1];
            }
            let e = du(p.x);
            assert!((g[0] - e[0]).abs() < 1e-12 && (g[1] - e[1]).abs() < 1e-12);
        }
    }

    #[test]
    fn gradients_match_finite_differences_on_a_curved_element() {
        let coords = curved();
        let xi = [0.2, -0.3];
        let p = map_point(&coords, xi, 1.0);
        let eps = 1e-6;
        // Finite difference in physical space through the inverse map.
        for d in 0..2 {
            let mut xp = p.x;
            let mut xm = p.x;
            xp[d] += eps;
            xm[d] -= eps;
            let np = map_point(&coords, inverse_map(&coords, xp).unwrap(), 1.0).n;
            let nm = map_point(&coords, inverse_map(&coords, xm).unwrap(), 1.0).n;
            for a in 0..NN {
                let fd = (np[a] - nm[a]) / (2.0 * eps);
                assert!((fd - p.grad[a][d]).abs() < 1e-7, "a={a} d={d}");
            }
        }
    }

    #[test]
    fn composite_rule_integrates_a_kink_better() {
        // ∫ over [-1,1]² of max(x - 0.3, 0): exact 2 · 0.7²/2 = 0.49.
        let coords = q2::NODES;
        let integral = |sub| {
            let mut s = 0.0;
            for_each_point(&coords, sub, |p| s += p.wdet * (p.x[0] - 0.3).max(0.0));
            s
        };
        let (e1, e8) = ((integral(1) - 0.49f64).abs(), (integral(8) - 0.49f64).abs());
        assert!(e8 < 1e-3 && e8 < 0.1 * e1, "{e1} {e8}");
        let mut area = 0.0;
        for_each_point(&coords, 5, |p| area += p.wdet);
        assert!((area - 4.0).abs() < 1e-13);
    }

    #[test]
    fn inverse_map_round_trips() {
        let coords = curved();
        let xi = [0.6, 0.9];
        let x = map_point(&coords, xi, 1.0).x;
        let back = inverse_map(&coords, x).unwrap();
        assert!((back[0] - xi[0]).abs() < 1e-12 && (back[1] - xi[1]).abs() < 1e-12);
    }
}
