//! The coupled system of one time step (eqs. 33–35): the fixed fluid blocks plus the
//! rigid-ring rows and columns of the particles' current positions,
//!
//! ```text
//! [ A   Bᵀ  Cᵀ  0  ] [u]   [-∫T:D(v)]
//! [ B   0   0   0  ] [p] = [   0    ]
//! [ C   0   0  -G  ] [λ]   [   0    ]
//! [ 0   0  -Gᵀ  0  ] [W]   [  F_ext ]
//! ```
//!
//! with C the Q2 point evaluation at the collocation points and G the rigid motion
//! W = (U_i, ω_i) ↦ U_i + ω_i × (x_k - X_i). The W rows are the force and torque balance
//! -Σ_k λ_k = F_ext, -Σ_k r_k × λ_k = T_ext (eqs. 29–30 through the combined weak form: -λ_k
//! is the force point k of the ring exerts on the fluid). The magnetic force acts on the fluid
//! through -∫T:D(v), so F_ext = 0 and Σ_k λ_k = 0 in the paper's problems.
//!
//! The matrix keeps one sparsity pattern while the ring points stay in the cells reserved for
//! them (`reserved`): each step then only replaces the ring and contact values, and the
//! factorisation is redone numerically, without a new analysis. A point that leaves its
//! cells starts a new pattern: the fluid rows copied into a new matrix.
use super::contact_rows::{add_contact_sparsity, set_contact_rows};
use super::direct::FixedOrderLdlt;
use super::dofs::StokesDofs;
use super::fluid::FluidBlocks;
use super::lag::{ContactRow, LagPolicy, Outcome, RingState, MAX_LAGGED_ITERATIONS, MAX_LAG_DRIFT};
use super::reserved::{CellBlocks, Reservation};
use super::ring_schur::{RingSchur, RingStep};
use super::schur::{pressure_mass, schur_preconditioner, SchurLayout};
use crate::particles::rigid_ring::RingPoint;
use crate::particles::unilateral::ContactConstraint;
use crate::petsc::Gather;
use crate::petsc::{Ksp, KspDefaults, Matrix, Petsc, Result, SolveStats, Vector};
use mpi::traits::*;

/// Options prefix of the Stokes solver.
pub const PREFIX: &str = "stokes_";

/// Default: FGMRES preconditioned by a MUMPS factorisation of the system of an earlier step (a
/// lagged factorisation, see [`StokesSystem::solve`]). `-stokes_ksp_type preonly` gives a fresh
/// direct solve every step.
///
/// The system is symmetric (indefinite) by construction: Cᵀ beside C, -G beside -Gᵀ, the contact
/// rows beside their columns, the pinned pressure eliminated symmetrically. So the factorisation
/// is MUMPS's LDLᵀ (`cholesky`, MUMPS SYM = 2), measured on the 17-particle chain on 2 ranks at
/// 0.45 s numeric + 0.15 s symbolic (per pattern, see `reserved`) against 0.86 + 0.22 s for its
/// LU, and each
/// triangular solve 56 ms against 71 ms. FGMRES runs on the full matrix, so a factor of a matrix
/// that were not exactly symmetric would cost iterations, never accuracy; `-stokes_pc_type lu`
/// restores the LU. FGMRES rather than GMRES: it keeps the preconditioned directions, so
/// forming the solution costs no extra triangular solve (41 against 55 solves in the first 10
/// chain steps: one per fresh factorisation instead of two).
pub fn defaults() -> KspDefaults {
    KspDefaults {
        ksp_type: "fgmres",
        pc_type: "cholesky",
        rtol: 1e-12,
        atol: 1e-50,
        max_it: MAX_LAGGED_ITERATIONS,
        factor_solver: Some("mumps"),
    }
}

/// Matrix, vectors and solver of the coupled Stokes system.
pub struct StokesSystem<'p> {
    fluid: FluidBlocks<'p>,
    /// Stored non-zeros of each owned fluid row of [A Bᵀ; B 0] (diagonal, off-diagonal).
    fluid_nnz: (Vec<i32>, Vec<i32>),
    /// This step's matrix, in the pattern of `reservation`: its values are replaced in place
    /// while the reservation holds.
    matrix: Option<Matrix<'p>>,
    /// The matrix whose factorisation preconditions the lagged solves (an earlier step's
    /// values in the same pattern, or an older pattern's), and the pattern it has. The
    /// fixed-order LDLᵀ (`direct`) keeps its factors itself and reads the particle rows
    /// from `matrix`, so it needs no such copy: `factored` stays None, and its factors exist
    /// once it has counted the flops of one (`factor_flops`).
    factored: Option<Matrix<'p>>,
    factored_pattern: usize,
    /// The collocation points and contact rows of the factorised matrix, and this step's
    /// contact rows (the lag compares them, `lag::RingState`).
    factored_from: RingState,
    contact_rows: Vec<ContactRow>,
    /// Where the ring and contact couplings may lie, the cell blocks it is built from, and the
    /// number of patterns built so far (the current pattern's id).
    reservation: Option<Reservation>,
    blocks: CellBlocks,
    /// Keep patterns across steps (`-stokes_reserve_pattern`, default true); false builds a
    /// new pattern at every assembly, as before the reservation.
    reserve: bool,
    pub patterns: usize,
    /// The slot of each active contact of this step's matrix.
    contact_slots: Vec<usize>,
    /// The preconditioner is a factorisation that can be lagged (set at configuration).
    lagged: bool,
    /// The factorisation: MUMPS's LDLᵀ in a fixed fluid order (`direct`), unless PETSc's
    /// MUMPS keeps it (`-stokes_fixed_ordering false`, another PC type such as `lu`, or a
    /// single-solve run).
    direct: Option<FixedOrderLdlt<'p>>,
    /// MUMPS's ordering (ICNTL(7)) when PETSc drives it: AMF, or METIS on fitted meshes.
    petsc_ordering: &'static str,
    /// The run solves this system once (t_end = 0): the fixed order would not pay for itself.
    single_solve: bool,
    /// When to try the lagged factorisation (`lag`).
    lag: LagPolicy,
    /// Factorisations so far (for the run summary).
    pub factorisations: usize,
    pub rhs: Vector<'p>,
    pub solution: Vector<'p>,
    ksp: Ksp<'p>,
    configured: bool,
    /// The iterative path's Schur-complement preconditioner (see `schur`).
    schur: SchurParts<'p>,
    /// Set when the step is solved by the rigid-ring Schur complement (no coupled matrix).
    ring_schur: Option<RingSchur<'p>>,
}

/// What the Schur preconditioner keeps between steps.
struct SchurParts<'p> {
    layout: SchurLayout,
    /// -M_p/η in the "c" layout, assembled once.
    mass: Option<Matrix<'p>>,
    /// diag(A) at every velocity dof (natural node order; last rank only).
    diag_a: Vec<f64>,
    eta: f64,
    /// This step's S_p (kept alive while the PC uses it).
    current: Option<Matrix<'p>>,
}

/// Default MUMPS controls of every factorisation of the Stokes problem (coupled system,
/// ring-Schur fluid factor, patches), under the user's options; returns the ordering
/// (ICNTL(7)) for the coupled system when PETSc drives its factorisation.
fn mumps_defaults(petsc: &Petsc<'_>, dofs: &StokesDofs) -> Result<&'static str> {
    // MUMPS ordering when PETSc drives it (the monolithic system's own driver, `direct`,
    // orders by METIS once per run). Regular meshes: AMF (0.76 s against 1.06 s with METIS
    // per LU of the 17-particle chain system on 2 ranks; METIS's analysis 3.5–5× longer
    // with the LDLᵀ, and the chain needs one every 2.4 steps). The fitted O-grid (the only
    // mesh with a pressure split): METIS (LDLᵀ of the wire reference at n = 64 and 128:
    // 0.51 and 1.9 s against 2.1 and 13 s with AMF). The ring-Schur fluid factor, made
    // once per run and then solved with every CG iteration: METIS (chain, 2 ranks: 15.5M
    // factor entries against AMF's 18.0M, so each triangular solve reads 14 % less).
    let fluid_prefix = super::ring_schur::FLUID_PREFIX;
    petsc.default_option(&format!("-{fluid_prefix}mat_mumps_icntl_7"), "5")?;
    // No matching-based scaling (ICNTL(6)) and compressed ordering (ICNTL(12)) in MUMPS's
    // LDLᵀ of these saddle-point systems: on one rank the analysis of the chain system took
    // 7.3 s with them and 0.15 s without (numeric 0.9 against 1.0 s); on two ranks it made
    // no difference (±5 %); the ring-Schur patches' analysis fell from 0.5 to 0.2 s.
    // ICNTL(14): 100 % more working space than the analysis estimates. The LDLᵀ pivots
    // (2×2 and delayed pivots) can outgrow the default 20 %: the full Ma = 0.002 chain run
    // stopped with MUMPS INFOG(1) = -9 (workspace too small) at step 163 or 207; from the
    // step-150 checkpoint it runs on with 50 % or 100 %.
    let patch = super::ring_patch::PATCH_PREFIX;
    for prefix in [PREFIX, super::ring_schur::FLUID_PREFIX, patch] {
        petsc.default_option(&format!("-{prefix}mat_mumps_icntl_6"), "0")?;
        petsc.default_option(&format!("-{prefix}mat_mumps_icntl_12"), "1")?;
        petsc.default_option(&format!("-{prefix}mat_mumps_icntl_14"), "100")?;
    }
    let fitted = dofs.inside.iter().any(|&c| c);
    Ok(if fitted { "5" } else { "2" })
}

/// Diagonal- and off-diagonal-block nonzeros of this rank's fluid rows of `operator` (the
/// preallocation of each new coupled matrix starts from them).
fn fluid_row_counts(operator: &Matrix, dofs: &StokesDofs) -> Result<(Vec<i32>, Vec<i32>)> {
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
    Ok((d, o))
}

impl<'p> StokesSystem<'p> {
    /// Assemble the fixed blocks and create the solver: the rigid-ring Schur complement
    /// method if `ring_schur`, else the monolithic system.
    pub fn new(
        petsc: &'p Petsc<'_>,
        mesh: &crate::mesh::Mesh,
        dist: &crate::mesh::numbering::Distribution,
        dofs: &StokesDofs,
        eta: f64,
        ring_schur: bool,
    ) -> Result<Self> {
        let fluid = FluidBlocks::assemble(petsc, mesh, dist, dofs, eta)?;
        let ordering = mumps_defaults(petsc, dofs)?;
        let ring_schur = match ring_schur {
            true => Some(RingSchur::new(
                petsc,
                &fluid.operator,
                mesh,
                dist,
                dofs,
                eta,
            )?),
            false => None,
        };
        let fluid_nnz = fluid_row_counts(&fluid.operator, dofs)?;
        let (lo, hi) = dofs.my_range();
        let rhs = Vector::mpi(petsc, hi - lo)?;
        let solution = rhs.duplicate()?;
        Ok(StokesSystem {
            fluid,
            fluid_nnz,
            matrix: None,
            factored: None,
            factored_pattern: 0,
            factored_from: RingState::default(),
            contact_rows: Vec::new(),
            reservation: None,
            blocks: CellBlocks::new(mesh),
            reserve: petsc
                .option_bool(&format!("-{PREFIX}reserve_pattern"))?
                .unwrap_or(true),
            patterns: 0,
            contact_slots: Vec::new(),
            lagged: false,
            direct: None,
            petsc_ordering: ordering,
            single_solve: false,
            lag: LagPolicy::with_max_drift(
                petsc
                    .option_real(&format!("-{PREFIX}lag_max_drift"))?
                    .unwrap_or(MAX_LAG_DRIFT),
            ),
            factorisations: 0,
            rhs,
            solution,
            ksp: Ksp::new(petsc, PREFIX, &defaults())?,
            configured: false,
            schur: SchurParts {
                layout: SchurLayout::new(dofs),
                mass: None,
                diag_a: Vec::new(),
                eta,
                current: None,
            },
            ring_schur,
        })
    }

    /// Non-zeros per owned row of the coupled matrix in the pattern of `reserved`.
    fn sparsity(
        &self,
        dofs: &StokesDofs,
        points: &[RingPoint],
        reserved: &Reservation,
    ) -> (Vec<i32>, Vec<i32>) {
        let (lo, hi) = dofs.my_range();
        let last = dofs.rank + 1 == dofs.size;
        let mut d = self.fluid_nnz.0.clone();
        let mut o = self.fluid_nnz.1.clone();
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
        (d, o)
    }
}

impl<'p> StokesSystem<'p> {
    /// Build this step's matrix: the ring rows and columns and the contact rows
    /// (`contact_rows`), over the fluid rows. While the reservation (`reserved`) holds the
    /// points and contacts, the values are replaced in the same matrix, which keeps its
    /// pattern, so the factorisation is redone numerically only; otherwise a new reservation
    /// and a new matrix with the fluid rows copied.
    pub fn assemble(
        &mut self,
        petsc: &'p Petsc<'_>,
        dofs: &StokesDofs,
        mesh: &crate::mesh::Mesh,
        dist: &crate::mesh::numbering::Distribution,
        (points, contacts): (&[RingPoint], &[ContactConstraint]),
    ) -> Result<()> {
        if self.ring_schur.is_some() {
            assert!(contacts.is_empty(), "ring-Schur has no hard contacts");
            return Ok(()); // nothing to assemble: the ring is applied matrix-free
        }
        let held = (self.reservation.as_ref()).filter(|r| self.reserve && r.holds_points(points));
        let fresh = match held.and_then(|r| r.slots_of(contacts)) {
            Some(slots) if self.matrix.is_some() => {
                self.contact_slots = slots;
                false
            }
            _ => {
                tracing::debug!(
                    points_held = held.is_some(),
                    "new coupled-matrix pattern (a ring point left its cells or a new pair touched)"
                );
                self.new_pattern(petsc, dofs, mesh, points, contacts)?;
                true
            }
        };
        let slots = self.contact_slots.iter();
        self.contact_rows = slots.zip(contacts).map(|(&s, c)| (s, c.i, c.j)).collect();
        let (m, reserved) = match (&self.matrix, &self.reservation) {
            (Some(m), Some(r)) => (m, r),
            _ => unreachable!("a pattern was built above"),
        };
        set_ring(m, dofs, mesh, points, reserved)?;
        set_rigid_diagonals(m, dofs)?;
        set_contact_rows(m, dofs, reserved.pairs(), (contacts, &self.contact_slots))?;
        m.assemble()?;
        if fresh {
            m.freeze_pattern()?;
        }
        if !self.configured {
            self.ksp.set_right_preconditioning()?;
            self.ksp.configure()?;
            let fixed = petsc.option_bool(&format!("-{PREFIX}fixed_ordering"))?;
            let fixed = fixed.unwrap_or(!self.single_solve);
            self.direct = match fixed {
                true => fixed_order_factorisation(&self.ksp, petsc, dofs)?,
                false => None,
            };
            if self.direct.is_none() {
                let name = format!("-{PREFIX}mat_mumps_icntl_7");
                petsc.default_option(&name, self.petsc_ordering)?;
            }
            let petsc_factor = matches!(self.ksp.pc_type()?.as_str(), "lu" | "cholesky");
            let direct = self.direct.is_some() || petsc_factor;
            self.lagged = direct && self.ksp.ksp_type()? != "preonly";
            let fields = field_rows(dofs);
            let refs: Vec<(&str, &[i32])> = fields.iter().map(|(n, r)| (*n, &r[..])).collect();
            self.ksp.set_fields(&refs)?;
            self.configured = true;
        }
        // The lagged path sets its operators when it solves: handing the PC another matrix
        // object here would make it forget the analysis of the factorised one.
        if !self.lagged {
            self.ksp.replace_operator(m)?;
        }
        if self.ksp.pc_type()? == "fieldsplit" {
            self.update_schur(petsc, mesh, dist, dofs, points)?;
        }
        Ok(())
    }

    /// One solve of the coupled KSP, preconditioned by `direct` when it is the factorisation.
    fn ksp_solve(&mut self) -> Result<SolveStats> {
        let StokesSystem {
            ksp,
            direct,
            rhs,
            solution,
            ..
        } = self;
        match direct {
            Some(d) => ksp.solve_preconditioned(d, rhs, solution),
            None => ksp.solve(rhs, solution),
        }
    }

    /// The slot of each active contact in this step's matrix (`contact_rows`).
    pub fn contact_slots(&self) -> &[usize] {
        &self.contact_slots
    }

    /// Reserve around this step's points and contacts (keeping the earlier reservation's
    /// contact pairs) and start a matrix in that pattern with the fluid rows copied.
    fn new_pattern(
        &mut self,
        petsc: &'p Petsc<'_>,
        dofs: &StokesDofs,
        mesh: &crate::mesh::Mesh,
        points: &[RingPoint],
        contacts: &[ContactConstraint],
    ) -> Result<()> {
        let previous = self.reservation.take();
        let slots = (contacts, dofs.contact_slots);
        let reserved = Reservation::new(
            mesh,
            &self.blocks,
            &dofs.wall,
            points,
            slots,
            previous.as_ref(),
        );
        self.contact_slots = reserved
            .slots_of(contacts)
            .expect("a new reservation holds this step's contacts (more contacts than slots?)");
        let (lo, hi) = dofs.my_range();
        let (d, o) = self.sparsity(dofs, points, &reserved);
        self.matrix = None; // free the last pattern's matrix first (unless the KSP holds it)
        let m = Matrix::aij(petsc, hi - lo, &d, &o)?;
        m.keep_zero_entries()?; // the reserved entries are zeros until a point moves there
        let mut copy = Ok(());
        self.fluid.operator.for_each_row(|row, cols, vals| {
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

    /// This step's Schur-complement preconditioner of the iterative path (`schur`).
    fn update_schur(
        &mut self,
        petsc: &'p Petsc<'_>,
        mesh: &crate::mesh::Mesh,
        dist: &crate::mesh::numbering::Distribution,
        dofs: &StokesDofs,
        points: &[RingPoint],
    ) -> Result<()> {
        let sp = &mut self.schur;
        sp.current = None;
        if sp.mass.is_none() {
            // Built on first use: the direct default never needs them.
            sp.mass = Some(pressure_mass(petsc, mesh, dist, dofs, &sp.layout, sp.eta)?);
            sp.diag_a = velocity_diagonal(petsc, &self.fluid, dofs)?;
        }
        let mass = sp.mass.as_ref().expect("built above");
        let s = schur_preconditioner(petsc, mass, dofs, &sp.layout, mesh, points, &sp.diag_a)?;
        self.ksp.set_schur_preconditioner(&s)?;
        sp.current = Some(s);
        Ok(())
    }
}

/// Cᵀ in this rank's velocity rows; on the last rank also the C rows and the force and
/// torque balance rows (-Gᵀ). Every reserved entry is set, zero at the nodes of the point's
/// block outside its current cell, so the values replace the last step's.
fn set_ring(
    m: &Matrix,
    dofs: &StokesDofs,
    mesh: &crate::mesh::Mesh,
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

impl<'p> StokesSystem<'p> {
    /// Solve this step's system (after `assemble`); a failed factorisation or diverged
    /// iteration is an error carrying the reason. `resolve`: the step's system solved again
    /// after its contact set changed (only the contact rows differ from the last solve's).
    pub fn solve(
        &mut self,
        petsc: &'p Petsc<'_>,
        step: &RingStep,
        resolve: bool,
    ) -> Result<SolveStats> {
        match self.ring_schur.as_mut() {
            Some(rs) => rs.solve(petsc, step, &self.rhs, &mut self.solution),
            None if self.lagged => self.solve_lagged(step, resolve),
            None => {
                self.factorisations += 1;
                if let (Some(d), Some(m)) = (self.direct.as_mut(), self.matrix.as_ref()) {
                    d.factorise(m, self.patterns, false)?;
                    return self.ksp_solve();
                }
                let direct = matches!(self.ksp.pc_type()?.as_str(), "lu" | "cholesky");
                match self.ksp.solve(&self.rhs, &mut self.solution) {
                    Err(crate::petsc::PetscError::Diverged { .. }) if direct => {
                        // As in `solve_refactorised`: a new matrix object, a new analysis.
                        let fresh = self.matrix.as_ref().expect("assembled").duplicate()?;
                        self.ksp.replace_operator(&fresh)?;
                        self.matrix = Some(fresh);
                        self.factorisations += 1;
                        self.ksp.solve(&self.rhs, &mut self.solution)
                    }
                    other => other,
                }
            }
        }
    }

    /// FGMRES preconditioned by an earlier matrix's factorisation, warm-started from the last
    /// solution, when [`LagPolicy`] says it may win; else, or if it fails to converge within
    /// [`MAX_LAGGED_ITERATIONS`], a factorisation of this step's matrix.
    fn solve_lagged(&mut self, step: &RingStep, resolve: bool) -> Result<SolveStats> {
        self.ksp.set_initial_guess_nonzero(true)?;
        let now = RingState::new(ring_positions(step), self.contact_rows.iter().copied());
        let difference = self.factored_from.difference(&now, step.mesh.h);
        let try_lag = self.lag.begin_solve(resolve, difference);
        let earlier = match (&self.factored, &self.matrix) {
            (Some(old), Some(current)) => Some((current, old)),
            (None, Some(current)) if self.factor_flops().is_some() => Some((current, current)),
            _ => None,
        };
        let (stats, outcome) = match earlier {
            Some((current, old)) if try_lag => {
                self.ksp.set_operators(current, old)?;
                self.ksp.set_reuse_preconditioner(true)?;
                match self.ksp_solve() {
                    Err(crate::petsc::PetscError::Diverged { .. }) => {
                        (self.solve_refactorised()?, Outcome::LagFailed)
                    }
                    other => (other?, Outcome::Lagged),
                }
            }
            _ => (self.solve_refactorised()?, Outcome::Fresh),
        };
        if outcome != Outcome::Lagged {
            self.factored_from = now;
        }
        self.lag.record(resolve, outcome, stats.iterations);
        tracing::debug!(
            resolve,
            ?outcome,
            iterations = stats.iterations,
            drift = difference.drift,
            contact_changes = difference.contact_changes,
            "coupled solve"
        );
        Ok(stats)
    }

    /// Factorise this step's matrix and solve. A numeric factorisation reuses the analysis of
    /// the pattern's first; if its solve fails (MUMPS's pivots can outgrow the workspace the
    /// analysis planned for other values), the step is factorised again from a new analysis.
    fn solve_refactorised(&mut self) -> Result<SolveStats> {
        let reused = self.refactorise(false)?;
        match self.ksp_solve() {
            Err(crate::petsc::PetscError::Diverged { .. }) if reused => {
                self.refactorise(true)?;
                self.ksp_solve()
            }
            other => other,
        }
    }

    /// Forget the lag history and the reservation: the next step builds a new pattern and
    /// refactorises, as a run restarted from a checkpoint does, so that the continued run
    /// repeats the uninterrupted one (called at checkpoints).
    pub fn restart_point(&mut self) -> Result<()> {
        // A restarted run has no initial guess either.
        self.solution.set_all(0.0)?;
        self.lag.reset();
        self.reservation = None;
        Ok(())
    }

    /// Make this step's values the factorised ones: copied into the factorised matrix while
    /// the pattern is the same (a numeric factorisation only; returns true), else into a new
    /// matrix (a new analysis), as also when `new_analysis`. The fixed-order LDLᵀ reads them
    /// from this step's matrix itself.
    fn refactorise(&mut self, new_analysis: bool) -> Result<bool> {
        let m = self.matrix.as_ref().expect("assembled before solve");
        let reuse = !new_analysis && self.factored_pattern == self.patterns;
        if let Some(d) = self.direct.as_mut() {
            // No copy: a lagged solve's PC is the factors, whatever matrix the KSP holds
            // (on `suspension-200` the copy was a full duplicate of the coupled matrix per
            // pattern and a MatCopy per step; one matrix fewer is alive, though the peak
            // RSS is not simply lower: README, "The coupled system").
            self.ksp.set_reuse_preconditioner(false)?;
            self.ksp.set_operators(m, m)?;
            d.factorise(m, self.patterns, new_analysis)?;
            self.factored_pattern = self.patterns;
            self.factorisations += 1;
            return Ok(reuse);
        }
        match &self.factored {
            Some(f) if reuse => f.copy_values_from(m)?,
            _ => {
                self.factored = None;
                self.factored = Some(m.duplicate()?);
                self.factored_pattern = self.patterns;
            }
        }
        let f = self.factored.as_ref().expect("set above");
        self.ksp.set_reuse_preconditioner(false)?;
        self.ksp.set_operators(f, f)?;
        self.factorisations += 1;
        Ok(reuse)
    }

    /// Whether the run solves this system only once (`t_end = 0`). Then the default is
    /// PETSc's MUMPS with AMF: the fixed order's METIS pass costs more than it saves on one
    /// factorisation (the wire case: 1.68 against 2.90 s for the whole run, 1.3 s of it METIS).
    pub fn set_single_solve(&mut self, single: bool) {
        self.single_solve = single;
    }

    /// Flops of the last numeric factorisation, when `direct` made it.
    pub fn factor_flops(&self) -> Option<f64> {
        self.direct.as_ref().map(|d| d.flops).filter(|&f| f > 0.0)
    }

    /// Work of the last ring-Schur step (None for the monolithic method).
    pub fn ring_stats(&self) -> Option<super::ring_schur::RingStats> {
        self.ring_schur.as_ref().map(|r| r.stats)
    }
}

/// The LDLᵀ default (PC "cholesky") as the fixed-order driver (`direct`, the KSP's PC then a
/// shell); None for another PC type, which PETSc's MUMPS keeps.
fn fixed_order_factorisation<'p>(
    ksp: &Ksp<'p>,
    petsc: &'p Petsc<'_>,
    dofs: &StokesDofs,
) -> Result<Option<FixedOrderLdlt<'p>>> {
    if ksp.pc_type()? != "cholesky" {
        return Ok(None);
    }
    let (lo, hi) = dofs.my_range();
    let n = dofs.fluid_len() + dofs.particle_len();
    let direct = FixedOrderLdlt::new(petsc, PREFIX, n, dofs.fluid_len(), hi - lo)?;
    ksp.use_shell_pc()?;
    Ok(Some(direct))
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

/// The entries `idx` of the particle block of `solution` (rigid motions, multipliers, contact
/// forces: all on the last rank), read there and broadcast to every rank (collective).
pub fn particle_values(
    petsc: &Petsc,
    dofs: &StokesDofs,
    solution: &Vector,
    idx: &[i32],
) -> Result<Vec<f64>> {
    let mut out = vec![0.0; idx.len()];
    let last = dofs.size - 1;
    if dofs.rank == last {
        let (lo, _) = dofs.my_range();
        solution.read(|v| {
            for (o, &g) in out.iter_mut().zip(idx) {
                *o = v[g as usize - lo];
            }
        })?;
    }
    petsc
        .world()
        .process_at_rank(last as i32)
        .broadcast_into(&mut out[..]);
    Ok(out)
}

/// A's diagonal at every velocity dof in natural node order, on the last rank (collective).
fn velocity_diagonal(petsc: &Petsc, fluid: &FluidBlocks, dofs: &StokesDofs) -> Result<Vec<f64>> {
    let diag = fluid.operator.diagonal(petsc)?;
    let idx: Vec<i32> = if dofs.rank + 1 == dofs.size {
        dofs.vel.iter().flatten().copied().collect()
    } else {
        Vec::new()
    };
    let mut g = Gather::new(petsc, &diag, &idx)?;
    g.update(&diag)?;
    g.local.read(|v| v.to_vec())
}

/// The two fields of the saddle point for PCFIELDSPLIT (this rank's rows): velocity "u" and
/// the constraints "c" = pressure (incompressibility) + rigid-ring unknowns (λ, U, ω). With
/// `-stokes_pc_fieldsplit_type schur` the Schur complement lives on "c".
fn field_rows(dofs: &StokesDofs) -> Vec<(&'static str, Vec<i32>)> {
    let (fhi, hi) = (dofs.my_fluid_range().1, dofs.my_range().1);
    let (u, mut c) = dofs.my_velocity_pressure_rows();
    c.extend((fhi..hi).map(|g| g as i32));
    vec![("u", u), ("c", c)]
}

/// The collocation points x_k = X_i + r_k of this step, in ring order (the same on every
/// rank: particle data is replicated).
fn ring_positions(step: &RingStep) -> Vec<[f64; 2]> {
    (0..step.points.len())
        .map(|j| step.point_position(j))
        .collect()
}
