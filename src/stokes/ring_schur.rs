//! The coupled Stokes step by the rigid-ring Schur complement (capacitance) method.
//!
//! The mesh never moves, so the fluid operator K = [A Bᵀ; B 0] (eqs. 33–34) is fixed for the
//! whole run: its solver (by default a MUMPS LU) is set up once and reused every step. Only
//! the rigid-ring part changes. Eliminating the fluid unknowns x = K⁻¹(f - Cᵀλ) from the
//! coupled system (see `coupled`) leaves, for the multipliers λ and rigid motions W,
//!
//! ```text
//! S λ + G W = C K⁻¹ f,    Gᵀ λ = -F_ext,    S = C K⁻¹ Cᵀ  (symmetric positive semi-definite)
//! ```
//!
//! Writing λ = λ₀ + δ with Gᵀλ₀ = -F_ext (λ₀ from the previous step: a warm start) and
//! δ = Pδ, this is P S P δ = P C K⁻¹(f - Cᵀλ₀), solved by PETSc CG (prefix `stokes_ring_`) on a
//! matrix-free operator preconditioned by local Stokes problems on patches around clusters of
//! particles (`ring_patch`, the default) or by the per-particle averaged blocks of
//! `ring_precond` (`-stokes_ring_patch_margin 0`). Each CG
//! iteration costs one fluid solve (prefix `stokes_fluid_`). Afterwards x = K⁻¹(f - Cᵀλ) and
//! W is the rigid motion that the fluid velocity at the points matches.
//!
//! The residual tolerance is relative to the velocity scale ‖C K⁻¹(f - Cᵀλ₀)‖ of the step,
//! not to the (warm-started, already small) initial residual.
use super::dofs::StokesDofs;
use super::ring_ops::{sample, spread, RigidProjector};
use super::ring_patch::{RingPatches, DEFAULT_MARGIN};
use super::ring_precond::{apply_ring_block, probe_points, ring_block_inverse};
use super::schur::{pressure_mass, SchurLayout};
use crate::mesh::{locate::CellLocator, numbering::Distribution, Mesh};
use crate::particles::rigid_ring::RingPoint;
use crate::particles::{Disk, DiskBins};
use crate::petsc::shell::LinearMap;
use crate::petsc::{Ksp, KspDefaults, Matrix, Petsc, Result, SolveStats, Vector};
use mpi::collective::SystemOperation;
use mpi::traits::*;
use nalgebra::DMatrix;

/// Options prefix of the fixed fluid solve.
pub const FLUID_PREFIX: &str = "stokes_fluid_";
/// Options prefix of the multiplier (Schur complement) iteration.
pub const RING_PREFIX: &str = "stokes_ring_";

/// Default fluid solver: one MUMPS LDLᵀ of K for the whole run (K is symmetric, see
/// [`super::coupled::defaults`]).
pub fn fluid_defaults() -> KspDefaults {
    KspDefaults {
        ksp_type: "preonly",
        pc_type: "cholesky",
        rtol: 1e-12,
        atol: 1e-50,
        max_it: 10_000,
        factor_solver: Some("mumps"),
    }
}

/// Default multiplier iteration: preconditioned CG to 1e-9 of the velocity scale.
pub fn ring_defaults() -> KspDefaults {
    KspDefaults {
        ksp_type: "cg",
        pc_type: "shell",
        rtol: 1e-9,
        atol: 0.0,
        max_it: 2_000,
        factor_solver: None,
    }
}

/// Work counts of the last step.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct RingStats {
    /// CG iterations on the multipliers.
    pub ring_iterations: i32,
    /// Fluid solves (one per CG iteration, plus two).
    pub fluid_solves: usize,
    /// Krylov iterations summed over the fluid solves (0 for a direct fluid solver).
    pub fluid_iterations: i32,
}

/// The reference block inverse of one (radius, N_cp) class.
struct RingClass {
    radius: f64,
    points: usize,
    inverse: DMatrix<f64>,
}

/// Solver state kept between steps.
pub struct RingSchur<'p> {
    fluid_ksp: Ksp<'p>,
    ring_ksp: Ksp<'p>,
    f: Vector<'p>,
    t: Vector<'p>,
    z: Vector<'p>,
    rhs_ring: Vector<'p>,
    delta: Vector<'p>,
    /// Last step's multipliers (replicated), the warm start.
    lambda: Vec<f64>,
    classes: Vec<RingClass>,
    /// The patch preconditioner (`ring_patch`) and its width in radii; `None` selects the
    /// per-particle averaged blocks (`-stokes_ring_patch_margin 0`).
    patches: Option<(RingPatches<'p>, f64)>,
    /// Work of the last step.
    pub stats: RingStats,
}

/// What one step needs besides the solver: layout, mesh, points, disks.
pub struct RingStep<'a> {
    pub dofs: &'a StokesDofs,
    pub mesh: &'a Mesh,
    pub locator: &'a CellLocator,
    pub points: &'a [RingPoint],
    pub disks: &'a [Disk],
    /// This step's bins of `disks`.
    pub bins: &'a DiskBins,
}

impl RingStep<'_> {
    /// The position x_k = X_i + r_k of collocation point `j` [length].
    pub fn point_position(&self, j: usize) -> [f64; 2] {
        let p = &self.points[j];
        let c = self.disks[p.particle].center;
        [c[0] + p.r[0], c[1] + p.r[1]]
    }
}

impl<'p> RingSchur<'p> {
    /// Solvers for the fixed fluid operator `k` (factorised on the first solve).
    pub fn new(
        petsc: &'p Petsc<'_>,
        k: &Matrix<'p>,
        mesh: &Mesh,
        dist: &Distribution,
        dofs: &StokesDofs,
        eta: f64,
    ) -> Result<Self> {
        let margin = petsc
            .option_real(&format!("-{RING_PREFIX}patch_margin"))?
            .unwrap_or(DEFAULT_MARGIN);
        let patches = (margin > 0.0).then(|| (RingPatches::new(mesh, eta), margin));
        let fluid_ksp = Ksp::new(petsc, FLUID_PREFIX, &fluid_defaults())?;
        fluid_ksp.set_operator(k)?;
        if fluid_ksp.pc_type()? == "fieldsplit" {
            iterative_fluid(petsc, &fluid_ksp, mesh, dist, dofs, eta)?;
        }
        let ring_ksp = Ksp::new(petsc, RING_PREFIX, &ring_defaults())?;
        // Tolerances are velocities [m/s]: measure the true residual, not M⁺r.
        ring_ksp.set_unpreconditioned_norm()?;
        ring_ksp.configure()?;
        let (flo, fhi) = dofs.my_fluid_range();
        let f = Vector::mpi(petsc, fhi - flo)?;
        let npts = (dofs.ring_len() - 3 * (dofs.particle_offsets.len() - 1)) / 2;
        let last = dofs.rank + 1 == dofs.size;
        let rhs_ring = Vector::mpi(petsc, if last { 2 * npts } else { 0 })?;
        Ok(RingSchur {
            z: f.duplicate()?,
            t: f.duplicate()?,
            f,
            delta: rhs_ring.duplicate()?,
            rhs_ring,
            fluid_ksp,
            ring_ksp,
            lambda: vec![0.0; 2 * npts],
            classes: Vec::new(),
            patches,
            stats: RingStats::default(),
        })
    }
}

/// Defaults of the iterative fluid solve (`-stokes_fluid_pc_type fieldsplit`): FGMRES to
/// 1e-10 on K, fields "u" and "p", the Schur factorisation preconditioned by the pressure mass
/// matrix -M_p/η (spectrally equivalent to B A⁻¹ Bᵀ), BoomerAMG on the velocity block as a
/// system of two unknowns (block size 2). Measured on the exact benchmark at 8, 16, 32
/// elements per diameter: 49, 52, 56 iterations per fluid solve; scalar AMG on the same block
/// (block size 1) needed 61, 77, 115. Every default can be overridden under `-stokes_fluid_`.
fn iterative_fluid<'p>(
    petsc: &'p Petsc<'_>,
    ksp: &Ksp<'p>,
    mesh: &Mesh,
    dist: &Distribution,
    dofs: &StokesDofs,
    eta: f64,
) -> Result<()> {
    for (name, value) in [
        ("ksp_type", "fgmres"),
        ("ksp_rtol", "1e-10"),
        // Restarts at 30 stalled on the exact benchmark.
        ("ksp_gmres_restart", "150"),
        ("pc_fieldsplit_type", "schur"),
        ("pc_fieldsplit_schur_fact_type", "upper"),
        ("fieldsplit_u_ksp_type", "preonly"),
        ("fieldsplit_u_pc_type", "hypre"),
        ("fieldsplit_p_ksp_type", "preonly"),
        ("fieldsplit_p_pc_type", "jacobi"),
    ] {
        petsc.default_option(&format!("-{FLUID_PREFIX}{name}"), value)?;
    }
    ksp.configure()?;
    let (u, p) = dofs.my_velocity_pressure_rows();
    // Velocities are interleaved (x, y per node), so "u" has block size 2.
    ksp.set_blocked_fields(&[("u", &u, 2), ("p", &p, 1)])?;
    let mass = pressure_mass(petsc, mesh, dist, dofs, &SchurLayout::pressures(dofs), eta)?;
    ksp.set_schur_preconditioner(&mass)
}

/// Everything a product with S needs: the fluid solver and its work vectors.
struct FluidSolve<'a, 'p> {
    world: &'a mpi::topology::SimpleCommunicator,
    ksp: &'a Ksp<'p>,
    t: &'a mut Vector<'p>,
    z: &'a mut Vector<'p>,
    stats: &'a mut RingStats,
}

impl<'p> FluidSolve<'_, 'p> {
    /// z = K⁻¹(f_scale·f - Cᵀλ) for the replicated λ over `points`; `f` optional.
    fn solve(
        &mut self,
        step: &RingStep,
        points: &[RingPoint],
        f: Option<&Vector<'p>>,
        lambda: &[f64],
    ) -> Result<()> {
        let base = match f {
            Some(f) => f.read(|v| v.to_vec())?,
            None => Vec::new(),
        };
        self.t.write(|v| {
            if base.is_empty() {
                v.fill(0.0)
            } else {
                v.copy_from_slice(&base)
            }
            spread(step.dofs, &step.mesh.cells, points, lambda, -1.0, v);
        })?;
        let s = self.ksp.solve(self.t, self.z)?;
        self.stats.fluid_solves += 1;
        self.stats.fluid_iterations += s.iterations;
        Ok(())
    }

    /// C z summed over ranks, on the last rank (empty elsewhere).
    fn sample_to_last(&mut self, step: &RingStep, points: &[RingPoint]) -> Result<Vec<f64>> {
        let partial = self
            .z
            .read(|v| sample(step.dofs, &step.mesh.cells, points, v))?;
        let root = self.world.process_at_rank(step.dofs.size as i32 - 1);
        if step.dofs.rank + 1 == step.dofs.size {
            let mut full = vec![0.0; partial.len()];
            root.reduce_into_root(&partial[..], &mut full[..], SystemOperation::sum());
            Ok(full)
        } else {
            root.reduce_into(&partial[..], SystemOperation::sum());
            Ok(Vec::new())
        }
    }

    /// S λ = C K⁻¹ Cᵀ λ on the last rank.
    fn schur(&mut self, step: &RingStep, points: &[RingPoint], lambda: &[f64]) -> Result<Vec<f64>> {
        self.solve(step, points, None, lambda)?;
        let mut s = self.sample_to_last(step, points)?;
        // solve() spread -λ: undo the sign.
        s.iter_mut().for_each(|v| *v = -*v);
        Ok(s)
    }
}

/// Copy `x` from the last rank into `out` on every rank.
fn broadcast_from_last(
    world: &mpi::topology::SimpleCommunicator,
    dofs: &StokesDofs,
    out: &mut [f64],
) {
    world
        .process_at_rank(dofs.size as i32 - 1)
        .broadcast_into(out);
}

/// The matrix-free P S P (identity on inactive points) for PETSc's CG.
struct ProjectedSchur<'a, 'b, 'p> {
    fluid: FluidSolve<'a, 'p>,
    step: &'a RingStep<'b>,
    proj: &'a RigidProjector,
}

impl LinearMap for ProjectedSchur<'_, '_, '_> {
    fn apply(&mut self, x: &[f64], y: &mut [f64]) -> Result<()> {
        let step = self.step;
        let mut lam = vec![0.0; 2 * step.points.len()];
        if !x.is_empty() {
            lam.copy_from_slice(x);
        }
        broadcast_from_last(self.fluid.world, step.dofs, &mut lam);
        self.proj.project(&mut lam);
        let mut s = self.fluid.schur(step, step.points, &lam)?;
        if !y.is_empty() {
            self.proj.project(&mut s);
            y.copy_from_slice(&s);
            pass_inactive(self.proj, x, y);
        }
        Ok(())
    }
}

/// Inactive multipliers are an identity block (they stay zero).
fn pass_inactive(proj: &RigidProjector, x: &[f64], y: &mut [f64]) {
    for j in (0..x.len() / 2).filter(|&j| !proj.is_active(j)) {
        y[2 * j] = x[2 * j];
        y[2 * j + 1] = x[2 * j + 1];
    }
}

/// What approximates S⁻¹ on the rigid-free subspace (last rank only: no communication).
enum RingInverse<'a, 'p> {
    /// Per particle: point range in the list and its class's averaged block inverse.
    Blocks(Vec<(std::ops::Range<usize>, &'a DMatrix<f64>)>),
    /// This step's factorised cluster patches.
    Patches(&'a mut RingPatches<'p>),
}

/// P M P with M ≈ S⁻¹ (`RingInverse`).
struct RingPreconditioner<'a, 'p> {
    proj: &'a RigidProjector,
    inverse: RingInverse<'a, 'p>,
    points: &'a [RingPoint],
}

impl LinearMap for RingPreconditioner<'_, '_> {
    fn apply(&mut self, x: &[f64], y: &mut [f64]) -> Result<()> {
        if x.is_empty() {
            return Ok(());
        }
        let mut px = x.to_vec();
        self.proj.project(&mut px);
        match &mut self.inverse {
            RingInverse::Patches(patches) => patches.apply(&px, y)?,
            RingInverse::Blocks(blocks) => {
                for (range, inv) in blocks.iter() {
                    let pts = &self.points[range.clone()];
                    let levers: Vec<[f64; 2]> = pts.iter().map(|p| p.r).collect();
                    let active: Vec<bool> = pts.iter().map(|p| p.active).collect();
                    let (a, b) = (2 * range.start, 2 * range.end);
                    apply_ring_block(inv, &levers, &active, &px[a..b], &mut y[a..b]);
                }
            }
        }
        self.proj.project(y);
        pass_inactive(self.proj, x, y);
        Ok(())
    }
}

/// This step's approximation of S⁻¹: the cluster patches, factorised (or kept) on the last
/// rank, or the per-particle class blocks.
fn ring_inverse<'a, 'p>(
    petsc: &'p Petsc<'_>,
    patches: &'a mut Option<(RingPatches<'p>, f64)>,
    classes: &'a [RingClass],
    step: &RingStep,
    ranges: &[std::ops::Range<usize>],
    class_of: &[usize],
) -> Result<RingInverse<'a, 'p>> {
    let last = step.dofs.rank + 1 == step.dofs.size;
    Ok(match patches {
        Some((patches, margin)) => {
            if last {
                patches.update(petsc, step, *margin)?;
            }
            RingInverse::Patches(patches)
        }
        None => RingInverse::Blocks(match last {
            true => ranges
                .iter()
                .zip(class_of)
                .map(|(r, &k)| (r.clone(), &classes[k].inverse))
                .collect(),
            false => Vec::new(),
        }),
    })
}

/// Contiguous point range of each particle (points come particle by particle, k in order).
fn particle_ranges(points: &[RingPoint], n: usize) -> Vec<std::ops::Range<usize>> {
    let mut ranges = vec![0..0; n];
    let mut start = 0;
    for j in 1..=points.len() {
        if j == points.len() || points[j].particle != points[start].particle {
            ranges[points[start].particle] = start..j;
            start = j;
        }
    }
    debug_assert!(points.windows(2).all(|w| w[0].particle <= w[1].particle));
    ranges
}

/// Columns of S_ii of one particle alone at its probe points (two fluid solves each), on
/// the last rank; every point counts as active for the measurement.
fn measure_block(
    fluid: &mut FluidSolve,
    step: &RingStep,
    ring: &[RingPoint],
) -> Result<Vec<(usize, DMatrix<f64>)>> {
    let pts: Vec<RingPoint> = ring
        .iter()
        .map(|p| RingPoint {
            active: true,
            particle: 0,
            ..*p
        })
        .collect();
    let m = 2 * pts.len();
    let last = step.dofs.rank + 1 == step.dofs.size;
    let mut out = Vec::new();
    for k in probe_points(pts.len()) {
        let mut cols = DMatrix::zeros(m, 2);
        for b in 0..2 {
            let mut e = vec![0.0; m];
            e[2 * k + b] = 1.0;
            let col = fluid.schur(step, &pts, &e)?;
            if last {
                cols.column_mut(b).copy_from_slice(&col);
            }
        }
        out.push((k, cols));
    }
    Ok(out)
}

impl<'p> RingSchur<'p> {
    /// The class (radius, N_cp) of every particle, measuring a reference block for each new
    /// class on first sight (collective).
    fn classes_of(
        &mut self,
        world: &mpi::topology::SimpleCommunicator,
        step: &RingStep,
        ranges: &[std::ops::Range<usize>],
    ) -> Result<Vec<usize>> {
        let mut of = Vec::with_capacity(ranges.len());
        for (i, range) in ranges.iter().enumerate() {
            let (radius, count) = (step.disks[i].radius, range.len());
            let same =
                |c: &RingClass| c.points == count && (c.radius - radius).abs() <= 1e-12 * radius;
            if let Some(k) = self.classes.iter().position(same) {
                of.push(k);
                continue;
            }
            let mut fluid = FluidSolve {
                world,
                ksp: &self.fluid_ksp,
                t: &mut self.t,
                z: &mut self.z,
                stats: &mut self.stats,
            };
            let block = measure_block(&mut fluid, step, &step.points[range.clone()])?;
            let inverse = if step.dofs.rank + 1 == step.dofs.size {
                let levers: Vec<[f64; 2]> =
                    step.points[range.clone()].iter().map(|p| p.r).collect();
                ring_block_inverse(&block, &levers)
            } else {
                DMatrix::zeros(0, 0)
            };
            tracing::info!(
                radius,
                points = count,
                "measured the rigid-ring block for the Schur preconditioner"
            );
            self.classes.push(RingClass {
                radius,
                points: count,
                inverse,
            });
            of.push(self.classes.len() - 1);
        }
        Ok(of)
    }
}

impl<'p> RingSchur<'p> {
    /// Solve the coupled system for `rhs` (coupled layout: fluid load, then F_ext in the
    /// rigid rows) into `solution` (coupled layout: fluid unknowns, λ, W). Collective.
    pub fn solve(
        &mut self,
        petsc: &'p Petsc<'_>,
        step: &RingStep,
        rhs: &Vector<'p>,
        solution: &mut Vector<'p>,
    ) -> Result<SolveStats> {
        self.stats = RingStats::default();
        let world = petsc.world();
        let (dofs, points) = (step.dofs, step.points);
        let n = step.disks.len();
        let last = dofs.rank + 1 == dofs.size;
        let target = self.load_rhs(world, dofs, n, rhs)?;
        let ranges = particle_ranges(points, n);
        let class_of = match self.patches {
            Some(_) => Vec::new(),
            None => self.classes_of(world, step, &ranges)?,
        };
        let proj = RigidProjector::new(n, points);
        // Warm start λ₀ with the force and torque balance Gᵀλ₀ = -F_ext.
        let mut lam0 = self.lambda.clone();
        proj.impose(&mut lam0, &target);
        let mut fluid = FluidSolve {
            world,
            ksp: &self.fluid_ksp,
            t: &mut self.t,
            z: &mut self.z,
            stats: &mut self.stats,
        };
        fluid.solve(step, points, Some(&self.f), &lam0)?;
        let mut b = fluid.sample_to_last(step, points)?;
        let mut scale = [b.iter().map(|v| v * v).sum::<f64>().sqrt()];
        broadcast_from_last(world, dofs, &mut scale);
        if last {
            proj.project(&mut b);
        }
        self.rhs_ring.write(|v| v.copy_from_slice(&b))?;
        let (rtol, _) = self.ring_ksp.tolerances()?;
        self.ring_ksp.set_atol(rtol * scale[0])?;
        self.delta.set_all(0.0)?;
        let inverse = ring_inverse(
            petsc,
            &mut self.patches,
            &self.classes,
            step,
            &ranges,
            &class_of,
        )?;
        let mut pc = RingPreconditioner {
            proj: &proj,
            inverse,
            points,
        };
        let mut op = ProjectedSchur {
            fluid,
            step,
            proj: &proj,
        };
        let local = b.len();
        let stats = self.ring_ksp.solve_matrix_free(
            local,
            &mut op,
            &mut pc,
            &self.rhs_ring,
            &mut self.delta,
        )?;
        let mut fluid = op.fluid;
        let mut lam = vec![0.0; lam0.len()];
        if last {
            self.delta.read(|v| lam.copy_from_slice(v))?;
        }
        broadcast_from_last(world, dofs, &mut lam);
        proj.project(&mut lam);
        lam.iter_mut().zip(&lam0).for_each(|(d, l0)| *d += l0);
        fluid.solve(step, points, Some(&self.f), &lam)?;
        let s = fluid.sample_to_last(step, points)?;
        self.stats.ring_iterations = stats.iterations;
        self.store_solution(dofs, &proj, &lam, &s, solution)?;
        self.lambda = lam;
        Ok(stats)
    }

    /// Copy the fluid load into `f`; return the target Gᵀλ = -F_ext of every particle.
    fn load_rhs(
        &mut self,
        world: &mpi::topology::SimpleCommunicator,
        dofs: &StokesDofs,
        n: usize,
        rhs: &Vector<'p>,
    ) -> Result<Vec<[f64; 3]>> {
        let lo = dofs.my_range().0;
        let nf = dofs.my_fluid_range().1 - lo;
        let mut fext = vec![0.0; 3 * n];
        let fluid = rhs.read(|v| {
            if dofs.rank + 1 == dofs.size {
                for i in 0..n {
                    for (c, g) in dofs.rigid(i).iter().enumerate() {
                        fext[3 * i + c] = v[*g as usize - lo];
                    }
                }
            }
            v[..nf].to_vec()
        })?;
        self.f.write(|v| v.copy_from_slice(&fluid))?;
        broadcast_from_last(world, dofs, &mut fext);
        Ok(fext.chunks(3).map(|c| [-c[0], -c[1], -c[2]]).collect())
    }

    /// Write z (fluid), λ and the fitted rigid motions W into the coupled solution vector.
    fn store_solution(
        &self,
        dofs: &StokesDofs,
        proj: &RigidProjector,
        lam: &[f64],
        s: &[f64],
        solution: &mut Vector<'p>,
    ) -> Result<()> {
        let fluid = self.z.read(|v| v.to_vec())?;
        let lo = dofs.my_range().0;
        let last = dofs.rank + 1 == dofs.size;
        let n = dofs.particle_offsets.len() - 1;
        let mut offset = 0;
        let mut starts = Vec::with_capacity(n);
        for i in 0..n {
            starts.push(offset);
            offset += (dofs.particle_offsets[i + 1] - dofs.particle_offsets[i] - 3) / 2;
        }
        solution.write(|v| {
            v[..fluid.len()].copy_from_slice(&fluid);
            if !last {
                return;
            }
            for i in 0..n {
                let w = proj.fit_motion(i, s);
                for (c, g) in dofs.rigid(i).iter().enumerate() {
                    v[*g as usize - lo] = w[c];
                }
                let count = (dofs.particle_offsets[i + 1] - dofs.particle_offsets[i] - 3) / 2;
                for k in 0..count {
                    let j = starts[i] + k;
                    for (c, g) in dofs.multiplier(i, k).iter().enumerate() {
                        v[*g as usize - lo] = lam[2 * j + c];
                    }
                }
            }
        })
    }
}
