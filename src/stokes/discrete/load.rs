//! Right-hand side of the coupled system: the magnetic load -∫ T:D(v) (eq. 33) with the
//! Maxwell stress evaluated from the magnetostatic solution at the same quadrature points
//! (cut cells sub-divided exactly as in the magnetic assembly), and prescribed external
//! forces and torques on the particles' rigid-body rows.
use super::context::StepContext;
use super::dofs::StokesDofs;
use super::ring::prescribed_at_points;
use crate::fem::geometry::for_each_point;
use crate::fem::stokes::{add_maxwell_load, NU};
use crate::magnetics::field::flux_density;
use crate::magnetics::permeability::Permeability;
use crate::magnetics::Magnetostatics;
use crate::mesh::{numbering::Distribution, Mesh};
use crate::petsc::{Result, Vector};

/// Add -∫ T:D(v) over this rank's cells to `rhs`.
pub fn add_magnetic_load(
    rhs: &Vector,
    mesh: &Mesh,
    dist: &Distribution,
    dofs: &StokesDofs,
    magnetics: &Magnetostatics,
    perm: &Permeability,
) -> Result<()> {
    let sub = magnetics.cut_subdivisions;
    magnetics.local_potential(|a_local| -> Result<()> {
        let mut idx = [0i32; NU];
        for (lc, &c) in dist.my_cells.iter().enumerate() {
            let cell = mesh.cells[c];
            let coords = cell.map(|n| mesh.nodes[n]);
            let a = dist.local_cells[lc].map(|l| a_local[l as usize]);
            let mut f = [0.0; NU];
            for_each_point(&coords, perm.subdivisions(&coords, sub), |p| {
                let t = perm.stress(p.x, flux_density(p, &a), magnetics.mu0());
                add_maxwell_load(&mut f, p, &t);
            });
            for (k, &n) in cell.iter().enumerate() {
                for comp in 0..2 {
                    idx[2 * k + comp] = if dofs.boundary.prescribed[n] {
                        -1
                    } else {
                        dofs.vel[n][comp]
                    };
                }
            }
            rhs.add_values(&idx, &f)?;
        }
        Ok(())
    })?
}

/// Put F_ext and T_ext of each particle on its rigid-body rows (last rank): varying V_i and
/// χ_i in the combined weak form gives -Σ_k λ_k = F_ext and -Σ_k r_k × λ_k = T_ext.
pub fn add_external_loads(rhs: &Vector, dofs: &StokesDofs, loads: &[[f64; 3]]) -> Result<()> {
    if dofs.rank + 1 != dofs.size {
        return Ok(());
    }
    for (i, l) in loads.iter().enumerate() {
        rhs.add_values(&dofs.rigid(i), l)?;
    }
    Ok(())
}

/// The prescribed boundary velocity on the λ rows: C leaves the prescribed nodes out, so
/// C_free u - (U + ω × r) = -Σ_D N_a(x_k) g_a at each active point (last rank).
pub fn add_boundary_ring_load(rhs: &Vector, ctx: &StepContext) -> Result<()> {
    if !ctx.is_last_rank() || !ctx.dofs.boundary.is_inhomogeneous() {
        return Ok(());
    }
    let g = prescribed_at_points(ctx.dofs, &ctx.mesh.cells, ctx.points);
    for (j, p) in ctx.points.iter().enumerate() {
        if g[2 * j] != 0.0 || g[2 * j + 1] != 0.0 {
            let lam = ctx.dofs.multiplier(p.particle, p.k);
            rhs.add_values(&lam, &[-g[2 * j], -g[2 * j + 1]])?;
        }
    }
    Ok(())
}
