//! A cell's nodal velocities and the velocity gradient of a Q2 field at a quadrature point,
//! shared by the traction, the diagnostics and the nodal shear rate.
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

/// The nodal velocities of a cell from the interleaved (u_x, u_y) values `u_local` at the
/// rank's local nodes, `local` the cell's local node indices.
pub fn cell_velocity(u_local: &[f64], local: &[u32; NN]) -> [[f64; 2]; NN] {
    std::array::from_fn(|k| {
        let n = 2 * local[k] as usize;
        [u_local[n], u_local[n + 1]]
    })
}
