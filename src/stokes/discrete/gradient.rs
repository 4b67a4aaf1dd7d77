//! The velocity gradient of a Q2 field at a quadrature point, shared by the traction, the
//! diagnostics and the nodal shear rate.
use crate::fem::NN;

/// ∇u (g[i][j] = ∂u_i/∂x_j) at a point from the cell's nodal velocities.
pub fn velocity_gradient(p: &crate::fem::Point, uc: &[[f64; 2]; NN]) -> [[f64; 2]; 2] {
    let mut g = [[0.0; 2]; 2];
    for k in 0..NN {
        for i in 0..2 {
            for j in 0..2 {
                g[i][j] += uc[k][i] * p.grad[k][j];
            }
        }
    }
    g
}
