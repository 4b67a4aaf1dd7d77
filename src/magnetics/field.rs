//! Fields derived from the vector potential: B = curl A (eq. 10), H = B/μ, the Maxwell stress
//! T = μ(HH - ½H²I) (eq. 16), nodal B for output, and integrals over the particles.
use crate::fem::geometry::for_each_point;
use crate::fem::{Point, NN};
use crate::mesh::{numbering::Distribution, Mesh};
use mpi::collective::SystemOperation;
use mpi::traits::*;

/// B = (∂A/∂y, -∂A/∂x) at a point from the element's nodal A (eq. 10) [T].
pub fn flux_density(p: &Point, a: &[f64; NN]) -> [f64; 2] {
    let mut b = [0.0; 2];
    for k in 0..NN {
        b[0] += a[k] * p.grad[k][1];
        b[1] -= a[k] * p.grad[k][0];
    }
    b
}

/// Maxwell stress T = μ(HH - ½ H·H I) with H = B/μ, so T = (BB - ½ B·B I)/μ (eq. 16)
/// [N/m² in SI]. `mu` is the absolute permeability μ0 μ_r at the point.
pub fn maxwell_stress(b: [f64; 2], mu: f64) -> [[f64; 2]; 2] {
    let half = 0.5 * (b[0] * b[0] + b[1] * b[1]);
    [
        [(b[0] * b[0] - half) / mu, b[0] * b[1] / mu],
        [b[1] * b[0] / mu, (b[1] * b[1] - half) / mu],
    ]
}

/// Visit every quadrature point of this rank's cells with the cell's nodal values of a
/// field stored at `dist.local_nodes` (`local`): `f(point, nodal values)`.
pub fn for_each_local_point(
    mesh: &Mesh,
    dist: &Distribution,
    local: &[f64],
    sub: impl Fn(&[[f64; 2]; NN]) -> usize,
    mut f: impl FnMut(&Point, &[f64; NN]),
) {
    for (lc, &c) in dist.my_cells.iter().enumerate() {
        let coords = mesh.cells[c].map(|n| mesh.nodes[n]);
        let vals = dist.local_cells[lc].map(|l| local[l as usize]);
        for_each_point(&coords, sub(&coords), |p| f(p, &vals));
    }
}

/// Sum `values` elementwise over all ranks (every rank gets the result).
pub fn all_sum<C: Communicator>(comm: &C, values: &mut [f64]) {
    let local = values.to_vec();
    comm.all_reduce_into(&local[..], values, SystemOperation::sum());
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::{geometry::map_point, q2};

    #[test]
    fn maxwell_stress_of_a_uniform_field() {
        // B = (2, 0), μ = 4: T = diag(B²/2μ, -B²/2μ) = diag(0.5, -0.5).
        let t = maxwell_stress([2.0, 0.0], 4.0);
        assert_eq!(t, [[0.5, 0.0], [0.0, -0.5]]);
        // Traceless in 2D and symmetric for any B.
        let t = maxwell_stress([0.3, -1.1], 1.7);
        assert!((t[0][0] + t[1][1]).abs() < 1e-15 && t[0][1] == t[1][0]);
    }

    #[test]
    fn curl_of_a_linear_potential() {
        // A = 3x - 2y: B = (∂A/∂y, -∂A/∂x) = (-2, -3).
        let coords = q2::NODES.map(|[s, t]| [2.0 * s + 1.0, t - 0.5]);
        let a = coords.map(|x| 3.0 * x[0] - 2.0 * x[1]);
        let b = flux_density(&map_point(&coords, [0.3, 0.1], 1.0), &a);
        assert!((b[0] + 2.0).abs() < 1e-13 && (b[1] + 3.0).abs() < 1e-13);
    }
}
