//! What passes each side of a rectangular domain: the volume flux ∫ u·n ds, the mean
//! pressure, and the viscous and pressure force of the fluid on the side. The force is the
//! residual of the side's prescribed velocity rows, -(A u + Bᵀ p), the traction the discrete
//! solution actually exerts (consistent, unlike a traction sampled at the wall).
use super::dofs::StokesDofs;
use super::fluid::element;
use crate::case::SideName;
use crate::fem::q2::NN;
use crate::fem::stokes::NP;
use crate::magnetics::field::all_sum;
use crate::mesh::topology::EDGES;
use crate::mesh::{numbering::Distribution, Mesh};

/// One side's flow (run.json, `diagnostics.sides`).
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct SideFlow {
    pub side: &'static str,
    pub kind: &'static str,
    /// ∫ u·n ds with the outward normal: negative where fluid enters.
    pub flux: f64,
    /// ∫ p ds / length. With a pinned pressure (no outflow) only differences mean something.
    pub mean_pressure: f64,
    /// Force of the fluid on the side (its prescribed nodes; zero on an outflow).
    pub force: [f64; 2],
}

/// The cell's velocity at its nodes and pressure at its corners, from this rank's ghosts.
pub struct CellState {
    pub u: [[f64; 2]; NN],
    pub p: [f64; NP],
}

/// Per side: [flux, ∫p ds, length, F_x, F_y], summed over this rank's cells.
type Sums = [[f64; 5]; 4];

/// The flow through every side (collective). `state(lc)` gives local cell lc's state.
pub fn side_flows<C: mpi::topology::Communicator>(
    mesh: &Mesh,
    dist: &Distribution,
    dofs: &StokesDofs,
    eta: f64,
    state: impl Fn(usize) -> CellState,
    comm: &C,
) -> Vec<SideFlow> {
    let b = &dofs.boundary;
    if b.side.iter().all(Option::is_none) {
        return Vec::new();
    }
    let mut sums: Sums = [[0.0; 5]; 4];
    for (lc, &c) in dist.my_cells.iter().enumerate() {
        let cell = mesh.cells[c];
        if cell.iter().all(|&n| b.side[n].is_none()) {
            continue;
        }
        let s = state(lc);
        add_edges(mesh, dofs, &cell, &s, &mut sums);
        add_reaction(mesh, dofs, c, &s, eta, &mut sums);
    }
    let mut flat: Vec<f64> = sums.iter().flatten().copied().collect();
    all_sum(comm, &mut flat);
    SideName::ALL
        .iter()
        .enumerate()
        .map(|(k, &side)| {
            let v = &flat[5 * k..5 * k + 5];
            SideFlow {
                side: side.key(),
                kind: b.kinds[k],
                flux: v[0],
                mean_pressure: if v[2] > 0.0 { v[1] / v[2] } else { 0.0 },
                force: [v[3], v[4]],
            }
        })
        .collect()
}

/// Flux (Simpson's rule, exact for Q2 on a straight edge) and ∫ p (trapezoid, exact for Q1)
/// over the cell's edges that lie on a side: those whose mid node does.
fn add_edges(mesh: &Mesh, dofs: &StokesDofs, cell: &[usize; 9], s: &CellState, sums: &mut Sums) {
    for [a, m, e] in EDGES {
        let Some(side) = dofs.boundary.side[cell[m]] else {
            continue;
        };
        let (xa, xe) = (mesh.nodes[cell[a]], mesh.nodes[cell[e]]);
        let len = (xe[0] - xa[0]).hypot(xe[1] - xa[1]);
        let n = side.normal();
        let un = |k: usize| s.u[k][0] * n[0] + s.u[k][1] * n[1];
        // Corners 0..3 hold the pressures in cell order.
        let row = &mut sums[side as usize];
        row[0] += len / 6.0 * (un(a) + 4.0 * un(m) + un(e));
        row[1] += len / 2.0 * (s.p[a] + s.p[e]);
        row[2] += len;
    }
}

/// -(A u + Bᵀ p) at the cell's prescribed velocity rows, added to the side of each node.
fn add_reaction(
    mesh: &Mesh,
    dofs: &StokesDofs,
    c: usize,
    s: &CellState,
    eta: f64,
    sums: &mut Sums,
) {
    let e = element(mesh, dofs, c, eta);
    let b = &dofs.boundary;
    for (a, &n) in mesh.cells[c].iter().enumerate() {
        let (Some(side), true) = (b.side[n], b.prescribed[n]) else {
            continue;
        };
        for c in 0..2 {
            let i = 2 * a + c;
            let au: f64 = (0..2 * NN).map(|j| e.a[i][j] * s.u[j / 2][j % 2]).sum();
            let bp: f64 = (0..NP).map(|q| e.b[q][i] * s.p[q]).sum();
            sums[side as usize][3 + c] -= au + bp;
        }
    }
}
