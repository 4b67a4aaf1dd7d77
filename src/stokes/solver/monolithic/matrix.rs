//! This step's coupled matrix (eqs. 33–35, layout in the parent module) in its reserved
//! pattern (`reservation`): while the ring points stay in the cells reserved for them and no
//! new pair touches, each step replaces only the ring and contact values in the same matrix,
//! so its factorisation is numeric only; otherwise a new reservation starts a new matrix with
//! the fluid rows copied.
use super::reservation::{CellBlocks, Reservation};
use crate::mesh::Mesh;
use crate::particles::rigid_ring::RingPoint;
use crate::particles::unilateral::ContactConstraint;
use crate::petsc::{Matrix, Petsc, Result};
use crate::stokes::discrete::contact_rows::{
    add_contact_sparsity, set_contact_rows, SlottedContacts,
};
use crate::stokes::discrete::fluid::FluidBlocks;
use crate::stokes::solver::options::SolverOptions;
use crate::stokes::{StepContext, StokesDofs};

/// Stored non-zeros of each owned row, in the diagonal and off-diagonal blocks.
#[derive(Debug, Clone)]
struct Nnz {
    diagonal: Vec<i32>,
    off_diagonal: Vec<i32>,
}

/// The coupled matrix of this step and the reservation its pattern follows.
pub struct StepMatrix<'p> {
    /// Non-zeros of the fluid rows of [A Bᵀ; B 0] (each new pattern starts from them).
    fluid_nnz: Nnz,
    matrix: Option<Matrix<'p>>,
    reservation: Option<Reservation>,
    blocks: CellBlocks,
    /// Keep patterns across steps (`-stokes_reserve_pattern`); false builds one per assembly.
    reserve: bool,
    /// Steps of motion ahead a moving point reserves (`-stokes_reserve_steps`).
    reserve_steps: usize,
    /// Patterns built so far (the current pattern's id).
    pub patterns: usize,
    /// The slot of each active contact of this step's matrix.
    contact_slots: Vec<usize>,
}

impl<'p> StepMatrix<'p> {
    pub fn new(
        fluid: &FluidBlocks,
        mesh: &Mesh,
        dofs: &StokesDofs,
        options: &SolverOptions,
    ) -> Result<Self> {
        Ok(StepMatrix {
            fluid_nnz: fluid_row_counts(&fluid.operator, dofs)?,
            matrix: None,
            reservation: None,
            blocks: CellBlocks::new(mesh),
            reserve: options.reserve_pattern,
            reserve_steps: options.reserve_steps,
            patterns: 0,
            contact_slots: Vec::new(),
        })
    }

    /// Set this step's ring and contact values (collective); true if that took a new pattern.
    pub fn update(
        &mut self,
        petsc: &'p Petsc<'_>,
        fluid: &FluidBlocks,
        ctx: &StepContext,
        contacts: &[ContactConstraint],
    ) -> Result<bool> {
        let (dofs, mesh, points) = (ctx.dofs, ctx.mesh, ctx.points);
        let held = (self.reservation.as_ref()).filter(|r| self.reserve && r.holds_points(points));
        let fresh = match held.and_then(|r| r.slots_of(contacts)) {
            Some(slots) if self.matrix.is_some() => {
                self.contact_slots = slots;
                if let Some(r) = self.reservation.as_mut() {
                    r.note_update(mesh, points);
                }
                false
            }
            _ => {
                tracing::debug!(
                    points_held = held.is_some(),
                    "new coupled-matrix pattern (a ring point left its cells or a new pair touched)"
                );
                self.new_pattern(petsc, fluid, ctx, contacts)?;
                true
            }
        };
        let (m, reserved) = match (&self.matrix, &self.reservation) {
            (Some(m), Some(r)) => (m, r),
            _ => unreachable!("a pattern was built above"),
        };
        set_ring(m, dofs, mesh, points, reserved)?;
        set_rigid_diagonals(m, dofs)?;
        let active = SlottedContacts {
            contacts,
            slots: &self.contact_slots,
        };
        set_contact_rows(m, dofs, reserved.pairs(), active)?;
        m.assemble()?;
        if fresh {
            m.freeze_pattern()?;
        }
        Ok(fresh)
    }

    /// This step's matrix (after `update`).
    pub fn matrix(&self) -> &Matrix<'p> {
        self.matrix.as_ref().expect("assembled before use")
    }

    /// Put `m` (this step's values in a new matrix object) in place of this step's matrix.
    pub fn replace(&mut self, m: Matrix<'p>) {
        self.matrix = Some(m);
    }

    /// The slot of each active contact in this step's matrix.
    pub fn contact_slots(&self) -> &[usize] {
        &self.contact_slots
    }

    /// Drop the reservation: the next step builds a new pattern.
    pub fn forget_reservation(&mut self) {
        self.reservation = None;
    }

    /// Reserve around this step's points and contacts (keeping the earlier reservation's
    /// contact pairs) and start a matrix in that pattern with the fluid rows copied.
    fn new_pattern(
        &mut self,
        petsc: &'p Petsc<'_>,
        fluid: &FluidBlocks,
        ctx: &StepContext,
        contacts: &[ContactConstraint],
    ) -> Result<()> {
        let (dofs, points) = (ctx.dofs, ctx.points);
        let previous = self.reservation.take();
        let reserved = Reservation::new(
            ctx.mesh,
            &self.blocks,
            &dofs.boundary.prescribed,
            points,
            contacts,
            dofs.contact_slots,
            self.reserve_steps,
            previous.as_ref(),
        );
        self.contact_slots = reserved
            .slots_of(contacts)
            .expect("a new reservation holds this step's contacts (more contacts than slots?)");
        let (lo, hi) = dofs.my_range();
        let nnz = self.sparsity(dofs, points, &reserved);
        self.matrix = None; // free the last pattern's matrix first (unless the KSP holds it)
        let m = Matrix::aij(petsc, hi - lo, &nnz.diagonal, &nnz.off_diagonal)?;
        m.keep_zero_entries()?; // the reserved entries are zeros until a point moves there
        let mut copy = Ok(());
        fluid.operator.for_each_row(|row, cols, vals| {
            if copy.is_ok() {
                copy = m.add_block(&[row as i32], cols, vals);
            }
        })?;
        copy?;
        m.flush()?;
        self.matrix = Some(m);
        self.reservation = Some(reserved);
        self.patterns += 1;
        Ok(())
    }

    /// Non-zeros per owned row of the coupled matrix in the pattern of `reserved`
    /// (`reservation`).
    fn sparsity(&self, dofs: &StokesDofs, points: &[RingPoint], reserved: &Reservation) -> Nnz {
        let (lo, hi) = dofs.my_range();
        let last = dofs.rank + 1 == dofs.size;
        let mut d = self.fluid_nnz.diagonal.clone();
        let mut o = self.fluid_nnz.off_diagonal.clone();
        d.resize(hi - lo, 0);
        o.resize(hi - lo, 0);
        for nodes in &reserved.nodes {
            for &n in nodes {
                for c in 0..2 {
                    let row = dofs.vel[n][c] as usize;
                    if (lo..hi).contains(&row) {
                        // Cᵀ: one multiplier column, on the last rank.
                        if last {
                            d[row - lo] += 1
                        } else {
                            o[row - lo] += 1
                        }
                    }
                }
            }
        }
        if last {
            for (p, nodes) in points.iter().zip(&reserved.nodes) {
                let in_mine = nodes
                    .iter()
                    .filter(|&&n| dofs.is_mine(dofs.vel[n][0] as usize))
                    .count();
                for m in dofs.multiplier(p.particle, p.k) {
                    // + U_c and ω, + the diagonal (0, or 1 for an inactive point).
                    d[m as usize - lo] += in_mine as i32 + 3;
                    o[m as usize - lo] += (nodes.len() - in_mine) as i32;
                }
            }
            for i in 0..dofs.particle_offsets.len() - 1 {
                let ncp =
                    ((dofs.particle_offsets[i + 1] - dofs.particle_offsets[i] - 3) / 2) as i32;
                let w = dofs.rigid(i);
                d[w[0] as usize - lo] += ncp + 1;
                d[w[1] as usize - lo] += ncp + 1;
                d[w[2] as usize - lo] += 2 * ncp + 1;
            }
            add_contact_sparsity(&mut d, lo, dofs, reserved.pairs());
        }
        Nnz {
            diagonal: d,
            off_diagonal: o,
        }
    }
}

/// Diagonal- and off-diagonal-block nonzeros of this rank's fluid rows of `operator` (the
/// preallocation of each new coupled matrix starts from them).
fn fluid_row_counts(operator: &Matrix, dofs: &StokesDofs) -> Result<Nnz> {
    let (lo, hi) = dofs.my_range();
    let (flo, fhi) = dofs.my_fluid_range();
    let mut d = vec![0i32; fhi - flo];
    let mut o = vec![0i32; fhi - flo];
    operator.for_each_row(|row, cols, _| {
        let nd = cols
            .iter()
            .filter(|&&c| (lo..hi).contains(&(c as usize)))
            .count();
        d[row - flo] = nd as i32;
        o[row - flo] = (cols.len() - nd) as i32;
    })?;
    Ok(Nnz {
        diagonal: d,
        off_diagonal: o,
    })
}

/// Cᵀ in this rank's velocity rows; on the last rank also the C rows and the force and
/// torque balance rows (-Gᵀ). Every reserved entry is set, zero at the nodes of the point's
/// block outside its current cell, so the values replace the last step's.
fn set_ring(
    m: &Matrix,
    dofs: &StokesDofs,
    mesh: &Mesh,
    points: &[RingPoint],
    reserved: &Reservation,
) -> Result<()> {
    let last = dofs.rank + 1 == dofs.size;
    for (p, nodes) in points.iter().zip(&reserved.nodes) {
        let cell = mesh.cells[p.cell];
        let lam = dofs.multiplier(p.particle, p.k);
        let w = dofs.rigid(p.particle);
        // N_a(x_k) at each reserved node: the shape value in the current cell, else 0. An
        // inactive point (λ_k = 0) keeps only its identity diagonal.
        let value = |n: usize| match p.active {
            true => cell.iter().position(|&m| m == n).map_or(0.0, |a| p.n[a]),
            false => 0.0,
        };
        let vals: Vec<f64> = nodes.iter().map(|&n| value(n)).collect();
        for c in 0..2 {
            let mut cols = Vec::with_capacity(nodes.len() + 3);
            for (&n, &v) in nodes.iter().zip(&vals) {
                let row = dofs.vel[n][c];
                if dofs.is_mine(row as usize) {
                    m.set_block(&[row], &[lam[c]], &[v])?;
                }
                cols.push(row);
            }
            if !last {
                continue;
            }
            // λ rows: u_c(x_k) - (U_c + (ω × r)_c) = 0, (ω × r) = (-ω r_y, ω r_x).
            let lever = if c == 0 { p.r[1] } else { -p.r[0] };
            let (g, diag) = match p.active {
                true => ([-1.0, lever], 0.0),
                false => ([0.0, 0.0], 1.0),
            };
            cols.extend([w[c], w[2], lam[c]]);
            let mut row_vals = vals.clone();
            row_vals.extend([g[0], g[1], diag]);
            m.set_block(&[lam[c]], &cols, &row_vals)?;
            // W rows: -Σ λ_c and -Σ (r × λ): the transpose of the two G entries.
            m.set_block(&[w[c]], &[lam[c]], &[g[0]])?;
            m.set_block(&[w[2]], &[lam[c]], &[g[1]])?;
        }
    }
    Ok(())
}

/// Explicit zero diagonals on the rigid-body rows (the λ rows get theirs in `set_ring`).
fn set_rigid_diagonals(m: &Matrix, dofs: &StokesDofs) -> Result<()> {
    if dofs.rank + 1 != dofs.size {
        return Ok(());
    }
    for i in 0..dofs.particle_offsets.len() - 1 {
        for w in dofs.rigid(i) {
            m.set_block(&[w], &[w], &[0.0])?;
        }
    }
    Ok(())
}
