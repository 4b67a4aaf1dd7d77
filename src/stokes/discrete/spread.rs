//! The filled particle's load as a uniform force density F_i/|P_i| over its disk P_i.
//!
//! A rigid body's motion depends only on the resultant of its load, so the load may act
//! anywhere on it. On the rigid-body rows it must reach the fluid through the multipliers,
//! which then also balance the pressure gradient that the outer flow continues into the
//! particle (for a translating disk the outer pressure F·n/(πa) at r = a continues as F·x/(πa²)),
//! and the nodes between the collocation points sag. Spread over the disk, the load balances
//! that gradient itself: the interior multipliers only hold the rigid motion. The torque
//! stays on the rigid rows (the rotating disk's pressure is constant), together with
//! whatever part of F lands on prescribed nodes and the torque of the spread force.
use super::context::StepContext;
use crate::fem::geometry::for_each_point;
use crate::fem::NN;
use crate::magnetics::field::all_sum;
use crate::magnetics::permeability::circumcircle;
use crate::petsc::{Result, Vector};
use mpi::topology::Communicator;

/// Sub-squares per direction for the disk's indicator in a cut cell.
const CUT_SUBDIVISIONS: usize = 8;

/// ∫ N_a over the part of one local cell inside one particle.
struct CellShare {
    /// Local cell (index into `dist.my_cells`).
    lc: usize,
    particle: usize,
    /// ∫_{cell ∩ P_i} N_a for the cell's nine nodes.
    weights: [f64; NN],
}

/// This step's spread load.
#[derive(Default)]
pub struct SpreadLoad {
    shares: Vec<CellShare>,
    /// Per particle the force density [force/length²].
    density: Vec<[f64; 2]>,
    /// Per particle (F_x, F_y, τ) that the spread density puts on the free velocity nodes.
    pub totals: Vec<[f64; 3]>,
}

impl SpreadLoad {
    /// Spread the force of each particle's (F_x, F_y, τ) in `loads` over its disk into `rhs`;
    /// returns the rest, for the rigid rows (collective).
    pub fn apply<C: Communicator>(
        rhs: &Vector,
        ctx: &StepContext,
        loads: &[[f64; 3]],
        comm: &C,
    ) -> Result<(SpreadLoad, Vec<[f64; 3]>)> {
        let shares = cell_shares(ctx);
        let n = loads.len();
        // Per particle: area, ∫ over free nodes' N_a, and its first moment about the centre.
        let mut sums = vec![0.0; 4 * n];
        for s in &shares {
            let cell = &ctx.mesh.cells[ctx.dist.my_cells[s.lc]];
            let c = ctx.disks[s.particle].center;
            for (k, &node) in cell.iter().enumerate() {
                let w = s.weights[k];
                sums[4 * s.particle] += w;
                if !ctx.dofs.boundary.prescribed[node] {
                    let x = ctx.mesh.nodes[node];
                    sums[4 * s.particle + 1] += w;
                    sums[4 * s.particle + 2] += w * (x[0] - c[0]);
                    sums[4 * s.particle + 3] += w * (x[1] - c[1]);
                }
            }
        }
        all_sum(comm, &mut sums);
        let mut spread = SpreadLoad {
            shares,
            density: vec![[0.0; 2]; n],
            totals: vec![[0.0; 3]; n],
        };
        let mut rest = loads.to_vec();
        for (i, l) in loads.iter().enumerate() {
            let s = &sums[4 * i..4 * i + 4];
            if s[0] > 0.0 {
                let f = [l[0] / s[0], l[1] / s[0]];
                spread.density[i] = f;
                spread.totals[i] = [f[0] * s[1], f[1] * s[1], s[2] * f[1] - s[3] * f[0]];
                (0..3).for_each(|k| rest[i][k] -= spread.totals[i][k]);
            }
        }
        spread.add_to(rhs, ctx)?;
        Ok((spread, rest))
    }

    /// Add ∫ f_i·v over the disks to `rhs` (this rank's cells).
    fn add_to(&self, rhs: &Vector, ctx: &StepContext) -> Result<()> {
        let mut idx = [0i32; 2 * NN];
        let mut v = [0.0; 2 * NN];
        for s in &self.shares {
            let f = self.density[s.particle];
            let cell = &ctx.mesh.cells[ctx.dist.my_cells[s.lc]];
            for (k, &node) in cell.iter().enumerate() {
                let free = !ctx.dofs.boundary.prescribed[node];
                for comp in 0..2 {
                    idx[2 * k + comp] = if free { ctx.dofs.vel[node][comp] } else { -1 };
                    v[2 * k + comp] = s.weights[k] * f[comp];
                }
            }
            rhs.add_values(&idx, &v)?;
        }
        Ok(())
    }

    /// This rank's part of ∫ f·u over the disks, for the velocity `uc(lc)` at the nodes of
    /// local cell lc: the spread load's power, which equals [`SpreadLoad::rigid_power`] only
    /// if u is rigid on every node the disks' cells hold.
    pub fn local_power(&self, uc: impl Fn(usize) -> [[f64; 2]; NN]) -> f64 {
        (self.shares.iter())
            .map(|s| {
                let (u, f) = (uc(s.lc), self.density[s.particle]);
                (0..NN)
                    .map(|k| s.weights[k] * (f[0] * u[k][0] + f[1] * u[k][1]))
                    .sum::<f64>()
            })
            .sum()
    }

    /// F·U + τω of the spread totals (the same on every rank).
    pub fn rigid_power(&self, velocity: &[[f64; 3]]) -> f64 {
        (self.totals.iter().zip(velocity))
            .map(|(t, w)| t[0] * w[0] + t[1] * w[1] + t[2] * w[2])
            .sum()
    }
}

/// ∫ N_a over each local cell's part inside each particle that overlaps it.
fn cell_shares(ctx: &StepContext) -> Vec<CellShare> {
    let mut shares = Vec::new();
    let mut near = Vec::new();
    for (lc, &c) in ctx.dist.my_cells.iter().enumerate() {
        let coords = ctx.mesh.cells[c].map(|n| ctx.mesh.nodes[n]);
        let (centre, reach) = circumcircle(&coords);
        near.clear();
        ctx.bins.for_each_near(centre, reach, |i| near.push(i));
        for &i in &near {
            let d = &ctx.disks[i];
            let dist = |x: [f64; 2]| (x[0] - d.center[0]).hypot(x[1] - d.center[1]);
            let corners = coords[..4].iter().filter(|&&x| dist(x) < d.radius).count();
            // Straight-sided cells: all corners inside a disk puts the whole cell inside.
            let (sub, all_in) = match corners {
                4 => (1, true),
                _ if dist(centre) > d.radius + reach => continue,
                _ => (CUT_SUBDIVISIONS, false),
            };
            let mut weights = [0.0; NN];
            for_each_point(&coords, sub, |p| {
                if all_in || dist(p.x) < d.radius {
                    (0..NN).for_each(|k| weights[k] += p.wdet * p.n[k]);
                }
            });
            if weights.iter().any(|&w| w != 0.0) {
                shares.push(CellShare {
                    lc,
                    particle: i,
                    weights,
                });
            }
        }
    }
    shares
}
