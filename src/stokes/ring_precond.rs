//! Preconditioner for the rigid-ring Schur complement S = C K⁻¹ Cᵀ (`ring_schur`): per
//! particle, the pseudo-inverse of its own block S_ii, ignoring the coupling between particles.
//!
//! S_ii is a discrete Stokes single-layer operator on the ring: its eigenvalues fall off like
//! 1/m with the Fourier mode m, so unpreconditioned CG needs more iterations as the mesh (and
//! with it N_cp) is refined. S_ii is measured once per run, column by column, on one reference
//! particle of each (radius, N_cp) class; written in each point's (normal, tangential) frame
//! it is nearly the same for every particle of the class (the mesh is regular), and averaging
//! it over rotations k → k + j of the ring makes it exactly rotation invariant. Its
//! pseudo-inverse drops the one near-null mode, the uniform normal force that incompressible
//! flow cannot feel.
use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// Eigenvalues below this fraction of the largest are treated as zero.
const NULL_FRACTION: f64 = 1e-8;

/// Rotation of point k's (normal, tangential) frame into (x, y): columns n_k, t_k.
fn frame(r: [f64; 2]) -> [[f64; 2]; 2] {
    let phi = r[1].atan2(r[0]);
    let (s, c) = phi.sin_cos();
    [[c, -s], [s, c]]
}

/// Points of a ring of `n` whose columns of S_ii are measured: at most `PROBES`, evenly spaced.
pub fn probe_points(n: usize) -> Vec<usize> {
    let q = n.min(PROBES);
    (0..q).map(|i| i * n / q).collect()
}

/// Probed points per class: the averaged block converges fast, and each probe costs two
/// fluid solves.
const PROBES: usize = 8;

/// The pseudo-inverse of the rotation-averaged block, in the (n, t) frame of each point.
///
/// `columns` holds, for probed points k, the two columns of S_ii for a unit force at k in x
/// and in y (2N entries each, point-major); `levers` are the points' r_k = x_k - X_i in ring
/// order (equally spaced angles). The average over the probes of S_nt[k + d, k] =
/// Q_{k+d}ᵀ S_xy[k + d, k] Q_k is the rotation-invariant block S̄(d).
pub fn ring_block_inverse(columns: &[(usize, DMatrix<f64>)], levers: &[[f64; 2]]) -> DMatrix<f64> {
    let n = levers.len();
    let frames: Vec<[[f64; 2]; 2]> = levers.iter().map(|&r| frame(r)).collect();
    let mut avg = vec![[[0.0; 2]; 2]; n];
    let w = 1.0 / columns.len() as f64;
    for (k, col) in columns {
        for l in 0..n {
            let d = (l + n - k) % n;
            for a in 0..2 {
                for b in 0..2 {
                    let mut v = 0.0;
                    for c in 0..2 {
                        for e in 0..2 {
                            v += frames[l][c][a] * col[(2 * l + c, e)] * frames[*k][e][b];
                        }
                    }
                    avg[d][a][b] += w * v;
                }
            }
        }
    }
    let mut m = DMatrix::<f64>::zeros(2 * n, 2 * n);
    for r in 0..n {
        for c in 0..n {
            let d = (r + n - c) % n;
            for a in 0..2 {
                for b in 0..2 {
                    m[(2 * r + a, 2 * c + b)] = avg[d][a][b];
                }
            }
        }
    }
    let sym = (&m + m.transpose()) * 0.5;
    pseudo_inverse(sym)
}

fn pseudo_inverse(m: DMatrix<f64>) -> DMatrix<f64> {
    let eig = SymmetricEigen::new(m);
    let top = eig.eigenvalues.iter().fold(0.0f64, |a, &v| a.max(v.abs()));
    let inv = DVector::from_iterator(
        eig.eigenvalues.len(),
        eig.eigenvalues.iter().map(|&v| {
            if v.abs() > NULL_FRACTION * top {
                1.0 / v
            } else {
                0.0
            }
        }),
    );
    &eig.eigenvectors * DMatrix::from_diagonal(&inv) * eig.eigenvectors.transpose()
}

/// y = M⁺ x for one particle's points: x, y in (x, y) components, point-major; `levers` as in
/// [`ring_block_inverse`]; inactive points (`active[k]` false) neither feed nor receive.
pub fn apply_ring_block(
    inverse: &DMatrix<f64>,
    levers: &[[f64; 2]],
    active: &[bool],
    x: &[f64],
    y: &mut [f64],
) {
    let n = levers.len();
    let frames: Vec<[[f64; 2]; 2]> = levers.iter().map(|&r| frame(r)).collect();
    let mut xn = DVector::<f64>::zeros(2 * n);
    for k in (0..n).filter(|&k| active[k]) {
        for a in 0..2 {
            xn[2 * k + a] = frames[k][0][a] * x[2 * k] + frames[k][1][a] * x[2 * k + 1];
        }
    }
    let yn = inverse * xn;
    for k in 0..n {
        if !active[k] {
            y[2 * k] = x[2 * k];
            y[2 * k + 1] = x[2 * k + 1];
            continue;
        }
        for c in 0..2 {
            y[2 * k + c] = frames[k][c][0] * yn[2 * k] + frames[k][c][1] * yn[2 * k + 1];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn levers(n: usize, a: f64) -> Vec<[f64; 2]> {
        (0..n)
            .map(|k| {
                let t = 0.3 + (k as f64 + 0.5) * std::f64::consts::TAU / n as f64;
                [a * t.cos(), a * t.sin()]
            })
            .collect()
    }

    /// The free-space Stokeslet single layer (regularised self term) between ring points.
    fn stokeslet_block(r: &[[f64; 2]]) -> DMatrix<f64> {
        let n = r.len();
        let mut m = DMatrix::zeros(2 * n, 2 * n);
        for k in 0..n {
            for l in 0..n {
                let d = [r[k][0] - r[l][0], r[k][1] - r[l][1]];
                let rho = (d[0] * d[0] + d[1] * d[1]).sqrt().max(0.05);
                for a in 0..2 {
                    for b in 0..2 {
                        let delta = if a == b { 1.0 } else { 0.0 };
                        m[(2 * k + a, 2 * l + b)] = -rho.ln() * delta + d[a] * d[b] / (rho * rho);
                    }
                }
            }
        }
        m
    }

    fn probe(s: &DMatrix<f64>, points: &[usize]) -> Vec<(usize, DMatrix<f64>)> {
        points
            .iter()
            .map(|&k| (k, s.columns(2 * k, 2).into_owned()))
            .collect()
    }

    #[test]
    fn inverse_of_a_rotation_invariant_block_is_exact_off_its_null_space() {
        // The Stokeslet block on a ring is already rotation invariant: averaging must not change
        // it, and M⁺ M must act as the identity on a vector away from the null mode.
        let r = levers(24, 0.8);
        let s = stokeslet_block(&r);
        let inv = ring_block_inverse(&probe(&s, &probe_points(24)), &r);
        let x: Vec<f64> = (0..48).map(|i| ((i * 7) as f64 * 0.13).cos()).collect();
        let sx = &s * DVector::from_column_slice(&x);
        let mut y = vec![0.0; 48];
        apply_ring_block(&inv, &r, &[true; 24], sx.as_slice(), &mut y);
        let sy = &s * DVector::from_column_slice(&y);
        let err = (&sy - &sx).norm() / sx.norm();
        assert!(err < 1e-8, "S M⁺ S x = S x: relative error {err}");
    }

    #[test]
    fn inactive_points_pass_through() {
        let r = levers(8, 1.0);
        let inv = ring_block_inverse(&probe(&stokeslet_block(&r), &[0, 3]), &r);
        let x: Vec<f64> = (0..16).map(|i| i as f64).collect();
        let mut y = vec![0.0; 16];
        let mut active = [true; 8];
        active[2] = false;
        apply_ring_block(&inv, &r, &active, &x, &mut y);
        assert_eq!((y[4], y[5]), (4.0, 5.0));
    }
}
