//! The fixed fluid solve of the ring-Schur method: K = [A Bᵀ; B 0] (eqs. 33–34) set up once
//! per run, and the products with S = C K⁻¹ Cᵀ built from it.
use crate::mesh::{numbering::Distribution, Mesh};
use crate::petsc::{Ksp, KspDefaults, Petsc, Result, Vector};
use crate::stokes::discrete::pressure_mass::{pressure_mass, PressureLayout};
use crate::stokes::discrete::ring::{sample, spread};
use crate::stokes::{StepContext, StokesDofs};
use mpi::collective::SystemOperation;
use mpi::traits::*;

/// Options prefix of the fixed fluid solve.
pub const FLUID_PREFIX: &str = "stokes_fluid_";
/// Default fluid solver: one MUMPS LDLᵀ of K for the whole run (K is symmetric, see
/// [`super::super::monolithic::defaults`]).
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

/// Work counts of the last step (logged).
#[derive(Debug, Clone, Copy, Default)]
pub struct RingStats {
    /// CG iterations on the multipliers.
    pub ring_iterations: i32,
    /// Fluid solves (one per CG iteration, plus two).
    pub fluid_solves: usize,
    /// Krylov iterations summed over the fluid solves (0 for a direct fluid solver).
    pub fluid_iterations: i32,
}

/// Defaults of the iterative fluid solve (`-stokes_fluid_pc_type fieldsplit`): FGMRES to
/// 1e-10 on K, fields "u" and "p", the Schur factorisation preconditioned by the pressure mass
/// matrix -M_p/η (spectrally equivalent to B A⁻¹ Bᵀ), BoomerAMG on the velocity block as a
/// system of two unknowns (block size 2), whose iterations grow less under refinement than
/// with scalar AMG. M_p is applied by four local symmetric SOR sweeps, close to its exact
/// inverse (its Jacobi diagonal alone took 1.5-2x the iterations), and BoomerAMG relaxes by
/// Chebyshev, which costs less per cycle than its hybrid SOR at the same iterations
/// (docs/performance.md). Every default can be overridden under `-stokes_fluid_`.
pub fn iterative_fluid<'p>(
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
        (
            "fieldsplit_u_pc_hypre_boomeramg_relax_type_all",
            "Chebyshev",
        ),
        ("fieldsplit_p_ksp_type", "preonly"),
        ("fieldsplit_p_pc_type", "sor"),
        ("fieldsplit_p_pc_sor_local_symmetric", ""),
        ("fieldsplit_p_pc_sor_its", "4"),
    ] {
        petsc.default_option(&format!("-{FLUID_PREFIX}{name}"), value)?;
    }
    ksp.configure()?;
    let (u, p) = dofs.my_velocity_pressure_rows();
    // Velocities are interleaved (x, y per node), so "u" has block size 2.
    ksp.set_blocked_fields(&[("u", &u, 2), ("p", &p, 1)])?;
    let mass = pressure_mass(petsc, mesh, dist, dofs, &PressureLayout::new(dofs), eta)?;
    ksp.set_schur_preconditioner(&mass)
}

/// Everything a product with S needs: the fluid solver and its work vectors.
pub struct FluidSolve<'a, 'p> {
    pub world: &'a mpi::topology::SimpleCommunicator,
    pub ksp: &'a Ksp<'p>,
    pub t: &'a mut Vector<'p>,
    pub z: &'a mut Vector<'p>,
    pub stats: &'a mut RingStats,
}

impl<'p> FluidSolve<'_, 'p> {
    /// z = K⁻¹(f - Cᵀλ) for the replicated λ over the step's points; `f` optional.
    pub fn solve(
        &mut self,
        ctx: &StepContext,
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
            spread(ctx.dofs, &ctx.mesh.cells, ctx.points, lambda, -1.0, v);
        })?;
        let s = self.ksp.solve(self.t, self.z)?;
        self.stats.fluid_solves += 1;
        self.stats.fluid_iterations += s.iterations;
        Ok(())
    }

    /// C z summed over ranks, on the last rank (empty elsewhere).
    pub fn sample_to_last(&mut self, ctx: &StepContext) -> Result<Vec<f64>> {
        let partial = self
            .z
            .read(|v| sample(ctx.dofs, &ctx.mesh.cells, ctx.points, v))?;
        let root = self.world.process_at_rank(ctx.dofs.size as i32 - 1);
        if ctx.is_last_rank() {
            let mut full = vec![0.0; partial.len()];
            root.reduce_into_root(&partial[..], &mut full[..], SystemOperation::sum());
            Ok(full)
        } else {
            root.reduce_into(&partial[..], SystemOperation::sum());
            Ok(Vec::new())
        }
    }

    /// C K⁻¹(f - Cᵀλ) on the last rank (empty elsewhere).
    pub fn solve_and_sample(
        &mut self,
        ctx: &StepContext,
        f: &Vector<'p>,
        lambda: &[f64],
    ) -> Result<Vec<f64>> {
        self.solve(ctx, Some(f), lambda)?;
        self.sample_to_last(ctx)
    }

    /// S λ = C K⁻¹ Cᵀ λ on the last rank.
    pub fn schur(&mut self, ctx: &StepContext, lambda: &[f64]) -> Result<Vec<f64>> {
        self.solve(ctx, None, lambda)?;
        let mut s = self.sample_to_last(ctx)?;
        // solve() spread -λ: undo the sign.
        s.iter_mut().for_each(|v| *v = -*v);
        Ok(s)
    }
}

/// Copy `out` from the last rank to every rank.
pub fn broadcast_from_last(
    world: &mpi::topology::SimpleCommunicator,
    dofs: &StokesDofs,
    out: &mut [f64],
) {
    world
        .process_at_rank(dofs.size as i32 - 1)
        .broadcast_into(out);
}
