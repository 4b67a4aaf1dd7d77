//! Nodal output fields from the gathered Stokes solution (rank 0, natural node order):
//! pressure at all nodes (Q1 interpolated; shifted to zero mean over the fluid where only
//! its gradient is defined) and the
//! generalised shear rate γ̇ = sqrt(2 D:D) of Fig. 9, recovered like nodal B.
use super::gradient::velocity_gradient;
use crate::fem::geometry::{for_each_point, map_point};
use crate::fem::q2::{shape_q1, NODES};
use crate::magnetics::permeability::Permeability;
use crate::mesh::Mesh;

/// Pressure at every node from the Q1 vertex values `pv` (indexed by node; non-vertex
/// entries ignored), minus its mean over the fluid (points outside every particle) if
/// `zero_mean` (a pinned pressure; with an outflow the pressure is absolute).
pub fn nodal_pressure(mesh: &Mesh, pv: &[f64], perm: &Permeability, zero_mean: bool) -> Vec<f64> {
    let mut p = pv.to_vec();
    let (mut integral, mut area) = (0.0, 0.0);
    for cell in &mesh.cells {
        let coords = cell.map(|n| mesh.nodes[n]);
        let corners = [pv[cell[0]], pv[cell[1]], pv[cell[2]], pv[cell[3]]];
        for_each_point(&coords, 1, |q| {
            if perm.inside(q.x).is_none() {
                let n = shape_q1(q.xi);
                integral += q.wdet * (0..4).map(|k| n[k] * corners[k]).sum::<f64>();
                area += q.wdet;
            }
        });
        for k in 4..9 {
            let n = shape_q1(NODES[k]);
            p[cell[k]] = (0..4).map(|j| n[j] * corners[j]).sum();
        }
    }
    let mean = if area > 0.0 && zero_mean {
        integral / area
    } else {
        0.0
    };
    p.iter_mut().for_each(|v| *v -= mean);
    p
}

/// γ̇ = sqrt(2 D:D) at every node: the area-weighted mean over the cells containing the node
/// of γ̇ evaluated there. `u` is row-major N×2.
pub fn nodal_shear_rate(mesh: &Mesh, u: &[f64]) -> Vec<f64> {
    let mut sum = vec![0.0; mesh.num_nodes()];
    let mut weight = vec![0.0; mesh.num_nodes()];
    for cell in &mesh.cells {
        let coords = cell.map(|n| mesh.nodes[n]);
        let mut area = 0.0;
        for_each_point(&coords, 1, |q| area += q.wdet);
        for (k, &xi) in NODES.iter().enumerate() {
            let p = map_point(&coords, xi, 1.0);
            let uc = cell.map(|n| [u[2 * n], u[2 * n + 1]]);
            let g = velocity_gradient(&p, &uc);
            let d01 = 0.5 * (g[0][1] + g[1][0]);
            let dd = g[0][0] * g[0][0] + g[1][1] * g[1][1] + 2.0 * d01 * d01;
            sum[cell[k]] += area * (2.0 * dd).sqrt();
            weight[cell[k]] += area;
        }
    }
    sum.iter().zip(&weight).map(|(s, w)| s / w).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::{Disk, DiskBins};

    #[test]
    fn shear_rate_of_simple_shear_and_pressure_mean() {
        let mesh = crate::mesh::rectangle([0.0, 2.0], [0.0, 1.0], 4, 3);
        // u = (y, 0): D01 = 1/2, γ̇ = sqrt(2 · 2 · 1/4) = 1.
        let u: Vec<f64> = mesh.nodes.iter().flat_map(|x| [x[1], 0.0]).collect();
        let g = nodal_shear_rate(&mesh, &u);
        assert!(g.iter().all(|v| (v - 1.0).abs() < 1e-12));
        // p = x + 3 at vertices: nodal values linear, zero mean over the (particle-free) domain.
        let pv: Vec<f64> = mesh.nodes.iter().map(|x| x[0] + 3.0).collect();
        let disks: Vec<Disk> = Vec::new();
        let bins = DiskBins::new(&disks);
        let perm = Permeability {
            disks: &disks,
            bins: &bins,
        };
        let p = nodal_pressure(&mesh, &pv, &perm, true);
        for (x, v) in mesh.nodes.iter().zip(&p) {
            assert!((v - (x[0] - 1.0)).abs() < 1e-12);
        }
    }
}
