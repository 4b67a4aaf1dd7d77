//! Checks of a coupled solve that hold by construction and so expose bugs and loose
//! tolerances: the power balance ∫ 2η D(u):D(u) = -∫ T:D(u) (test eq. 33 with v = u; the
//! ring term vanishes because u = U + ω×r at the points and Σλ = 0), the multiplier sums
//! -Σλ = F_ext, -Σ r×λ = T_ext (with the part of the load spread over the disk added back),
//! and rigid motion of the fluid inside each particle.
use super::dofs::StokesDofs;
use super::gradient::{cell_velocity, velocity_gradient};
use super::sides::{side_flows, CellState, SideFlow};
use super::spread::SpreadLoad;
use crate::fem::geometry::for_each_point;
use crate::fem::NN;
use crate::magnetics::field::{all_sum, flux_density};
use crate::magnetics::permeability::Permeability;
use crate::mesh::{numbering::Distribution, Mesh};
use crate::particles::rigid_ring::RingPoint;
use crate::petsc::{Gather, Petsc, Result, Vector};
use mpi::traits::*;

/// Diagnostics of the last coupled solve.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct FlowDiagnostics {
    /// ∫ 2η D(u):D(u) over the domain.
    pub dissipation: f64,
    /// -∫ T:D(u), the power of the magnetic body force (0 when the magnetic forces load the
    /// rigid-body rows instead: their power is then Σ F·U + τ ω).
    pub magnetic_power: f64,
    /// Per particle (Σλ_x, Σλ_y, Σ r×λ) less the load spread over its disk, so that
    /// -multiplier_sum = (F_ext, T_ext) however the load enters.
    pub multiplier_sum: Vec<[f64; 3]>,
    /// ∫ f·u of the force spread over the filled particles less its rigid power F·U + τω
    /// (0 when the loads are on the rigid rows): the power balance reads ∫ 2ηD:D =
    /// magnetic_power + Σ (F·U + τω) + spread_power.
    pub spread_power: f64,
    /// Per particle: max over nodes within a/2 of the centre of |u - (U + ω×r)| / |U + ω a|.
    pub interior_deviation: Vec<f64>,
    /// Per particle: (F_x, F_y, τ) of the fluid on it (weak residual over the cut-off).
    pub hydrodynamic_force: Vec<[f64; 3]>,
    /// Whether the fluid pressure was pinned (no outflow fixes its level).
    pub pressure_pinned: bool,
    /// Flux, mean pressure and force of each side of a rectangle (empty otherwise).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub sides: Vec<SideFlow>,
}

/// Velocity at the nodes of this rank's cells.
pub struct VelocityGhosts<'p> {
    gather: Gather<'p>,
    pressure: super::traction::PressureGhosts<'p>,
}

impl<'p> VelocityGhosts<'p> {
    /// Prepare the gather of (u_x, u_y) at `dist.local_nodes` (collective).
    pub fn new(
        petsc: &'p Petsc<'_>,
        mesh: &Mesh,
        dist: &Distribution,
        dofs: &StokesDofs,
        like: &Vector<'p>,
    ) -> Result<Self> {
        let idx: Vec<i32> = dist.local_nodes.iter().flat_map(|&n| dofs.vel[n]).collect();
        Ok(VelocityGhosts {
            gather: Gather::new(petsc, like, &idx)?,
            pressure: super::traction::PressureGhosts::new(petsc, mesh, dist, dofs, like)?,
        })
    }
}

/// Everything `diagnose` needs about the solved state.
pub struct SolvedState<'a> {
    pub mesh: &'a Mesh,
    pub dist: &'a Distribution,
    pub dofs: &'a StokesDofs,
    pub perm: &'a Permeability<'a>,
    pub ring: &'a [RingPoint],
    pub velocity: &'a [[f64; 3]],
    pub eta: f64,
    pub mu0: f64,
    pub sub: usize,
    /// The magnetic force acted as the body force of eq. (33) (false: on the rigid rows).
    pub volume_load: bool,
    /// The load spread over the particles' disks in the last solve.
    pub spread: &'a SpreadLoad,
}

/// Raise `dev[i]` to the relative deviation from particle i's rigid motion of the velocity
/// `uc` at the nodes `coords` of one cell that lie within half a radius of its centre.
fn interior_deviation(
    s: &SolvedState,
    coords: &[[f64; 2]; NN],
    uc: &[[f64; 2]; NN],
    dev: &mut [f64],
) {
    for (k, x) in coords.iter().enumerate() {
        s.perm.bins.for_each_near(*x, 0.0, |i| {
            let d = s.perm.disks[i];
            let r = [x[0] - d.center[0], x[1] - d.center[1]];
            if r[0].hypot(r[1]) <= 0.5 * d.radius {
                let w = s.velocity[i];
                let rigid = [w[0] - w[2] * r[1], w[1] + w[2] * r[0]];
                let scale = w[0].hypot(w[1]) + w[2].abs() * d.radius;
                let e =
                    (uc[k][0] - rigid[0]).hypot(uc[k][1] - rigid[1]) / scale.max(f64::MIN_POSITIVE);
                dev[i] = f64::max(dev[i], e);
            }
        });
    }
}

/// Compute the diagnostics (collective). `local_a` is A at `dist.local_nodes`.
pub fn diagnose<'p>(
    petsc: &Petsc,
    ghosts: &mut VelocityGhosts<'p>,
    solution: &Vector<'p>,
    s: &SolvedState,
    local_a: &[f64],
) -> Result<FlowDiagnostics> {
    ghosts.gather.update(solution)?;
    let n = s.velocity.len();
    let mut sums = vec![0.0; 3];
    let mut dev = vec![0.0; n];
    ghosts.gather.local.read(|u| {
        sums[2] = (s.spread).local_power(|lc| cell_velocity(u, &s.dist.local_cells[lc]));
        for (lc, &c) in s.dist.my_cells.iter().enumerate() {
            let cell = s.mesh.cells[c];
            let coords = cell.map(|k| s.mesh.nodes[k]);
            let l = s.dist.local_cells[lc];
            let uc = cell_velocity(u, &l);
            let a = l.map(|k| local_a[k as usize]);
            if s.volume_load {
                for_each_point(&coords, s.perm.subdivisions(&coords, s.sub), |p| {
                    let g = velocity_gradient(p, &uc);
                    let d01 = 0.5 * (g[0][1] + g[1][0]);
                    let t = s.perm.stress(p.x, flux_density(p, &a), s.mu0);
                    sums[1] -=
                        p.wdet * (t[0][0] * g[0][0] + t[1][1] * g[1][1] + 2.0 * t[0][1] * d01);
                });
            }
            for_each_point(&coords, 1, |p| {
                let g = velocity_gradient(p, &uc);
                let d01 = 0.5 * (g[0][1] + g[1][0]);
                sums[0] += p.wdet
                    * 2.0
                    * s.eta
                    * (g[0][0] * g[0][0] + g[1][1] * g[1][1] + 2.0 * d01 * d01);
            });
            interior_deviation(s, &coords, &uc, &mut dev);
        }
    })?;
    all_sum(petsc.world(), &mut sums);
    let mut dev_max = vec![0.0; n];
    petsc.world().all_reduce_into(
        &dev[..],
        &mut dev_max[..],
        mpi::collective::SystemOperation::max(),
    );
    let hydro = ghosts.gather.local.read(|u| u.to_vec())?;
    let hydrodynamic_force = super::traction::hydrodynamic_forces(
        s.mesh,
        s.dist,
        &hydro,
        &mut ghosts.pressure,
        solution,
        s.perm,
        (s.eta, s.dofs.boundary.form),
        petsc.world(),
    )?;
    let sides = ghosts.pressure.read(|pc| {
        let state = |lc: usize| CellState {
            u: cell_velocity(&hydro, &s.dist.local_cells[lc]),
            p: std::array::from_fn(|q| pc[4 * lc + q]),
        };
        side_flows(s.mesh, s.dist, s.dofs, s.eta, state, petsc.world())
    })?;
    Ok(FlowDiagnostics {
        pressure_pinned: s.dofs.boundary.pin_pressure,
        sides,
        hydrodynamic_force,
        dissipation: sums[0],
        magnetic_power: sums[1],
        multiplier_sum: multiplier_sums(petsc, s.dofs, solution, s.ring, n)?
            .into_iter()
            .zip(s.spread.totals.iter().chain(std::iter::repeat(&[0.0; 3])))
            .map(|(m, t)| [m[0] - t[0], m[1] - t[1], m[2] - t[2]])
            .collect(),
        spread_power: sums[2] - s.spread.rigid_power(s.velocity),
        interior_deviation: dev_max,
    })
}

/// (Σλ_x, Σλ_y, Σ r×λ) per particle, read on the last rank and broadcast.
fn multiplier_sums(
    petsc: &Petsc,
    dofs: &StokesDofs,
    solution: &Vector,
    ring: &[RingPoint],
    n: usize,
) -> Result<Vec<[f64; 3]>> {
    let mut flat = vec![0.0; 3 * n];
    if dofs.rank + 1 == dofs.size {
        let (lo, _) = dofs.my_range();
        solution.read(|v| {
            for p in ring {
                let m = dofs.multiplier(p.particle, p.k);
                let l = [v[m[0] as usize - lo], v[m[1] as usize - lo]];
                let i = 3 * p.particle;
                flat[i] += l[0];
                flat[i + 1] += l[1];
                flat[i + 2] += p.r[0] * l[1] - p.r[1] * l[0];
            }
        })?;
    }
    petsc
        .world()
        .process_at_rank(dofs.size as i32 - 1)
        .broadcast_into(&mut flat[..]);
    Ok(flat.chunks(3).map(|c| [c[0], c[1], c[2]]).collect())
}
