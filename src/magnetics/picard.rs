//! The magnetic solve of one time step. Linear particles: one solve of eq. (31). Saturating
//! particles (`law`): Picard on the secant permeability, μ_r = |B|/(μ0 H) from the last
//! potential at every quadrature point inside them, reassembled and solved until the
//! nonlinear residual ‖K(A) A − F‖/‖F‖ falls below `-magnetic_picard_rtol` (default 1e-10).
//! The plain fixed point contracts by about (μ − 1)/(μ + 1) per sweep (a cylinder's interior
//! field), tens of sweeps at μ_r ≈ 4; each sweep is relaxed by the Irons–Tuck form of Aitken's
//! Δ² (A ← A_k + ω_k (G(A_k) − A_k), ω_k from the last two updates), which takes that to a few.
use super::problem::PREFIX;
use super::Magnetostatics;
use crate::mesh::{numbering::Distribution, Mesh};
use crate::particles::{Disk, DiskBins};
use crate::petsc::{Petsc, PetscError, SolveStats, Vector};
use crate::phases::Phases;

/// Picard defaults, before `-magnetic_picard_rtol` and `-magnetic_picard_max_it`.
const PICARD_RTOL: f64 = 1e-10;
const PICARD_MAX_IT: usize = 200;

/// The Picard settings of one run (read once from the options database).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PicardOptions {
    pub rtol: f64,
    pub max_it: usize,
}

impl PicardOptions {
    /// The defaults, overridden by `-magnetic_picard_rtol` and `-magnetic_picard_max_it`.
    pub fn from_options(petsc: &Petsc<'_>) -> Result<Self, PetscError> {
        let rtol = petsc.option_real(&format!("-{PREFIX}picard_rtol"))?;
        let max_it = petsc.option_real(&format!("-{PREFIX}picard_max_it"))?;
        Ok(PicardOptions {
            rtol: rtol.unwrap_or(PICARD_RTOL),
            max_it: max_it.map_or(PICARD_MAX_IT, |m| m.max(1.0) as usize),
        })
    }
}

/// What one step's magnetic solve did.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct MagneticSolve {
    /// The last Krylov solve.
    pub last: SolveStats,
    /// Picard sweeps (0 for linear particles) and the nonlinear residual reached.
    pub picard: usize,
    pub residual: f64,
    /// Krylov iterations over the sweeps.
    pub krylov: usize,
}

/// Why the magnetic solve failed.
#[derive(Debug, thiserror::Error)]
pub enum MagneticError {
    #[error(transparent)]
    Petsc(#[from] PetscError),
    #[error(
        "the magnetic Picard iteration for the saturating particles did not converge: \
         residual {residual:.2e} after {sweeps} sweeps (tolerance {rtol:.0e}); fix: raise \
         -magnetic_picard_max_it, or check the particles' chi0 and ms"
    )]
    NotConverged {
        sweeps: usize,
        residual: f64,
        rtol: f64,
    },
}

/// Irons–Tuck relaxation: with the sweep's update d_k = G(A_k) − A_k,
/// ω_k = −ω_(k−1) d_(k−1)·(d_k − d_(k−1)) / |d_k − d_(k−1)|², ω_0 = 1.
#[derive(Default)]
struct Relaxation<'p> {
    omega: f64,
    last: Option<Vector<'p>>,
}

impl<'p> Relaxation<'p> {
    /// ω for the update from `previous` to `solved`.
    fn next(&mut self, solved: &Vector<'p>, previous: &Vector<'p>) -> Result<f64, PetscError> {
        let mut d = solved.duplicate()?;
        d.copy_from(solved)?;
        d.axpy(-1.0, previous)?;
        let omega = match self.last.take() {
            None => 1.0,
            Some(mut old) => {
                // old ← d_k − d_(k−1), scaled: ω = −ω_(k−1) d_(k−1)·Δ / Δ·Δ.
                old.scale(-1.0)?;
                old.axpy(1.0, &d)?;
                let dd = old.dot(&old)?;
                let back = old.dot(&d)? - dd; // d_(k−1)·Δ = d_k·Δ − Δ·Δ
                let w = -self.omega * back / dd;
                if w.is_finite() && dd > 0.0 {
                    w
                } else {
                    1.0
                }
            }
        };
        self.omega = omega;
        self.last = Some(d);
        Ok(omega)
    }
}

/// The scene of one solve.
pub struct MagneticScene<'a> {
    pub mesh: &'a Mesh,
    pub dist: &'a Distribution,
    pub disks: &'a [Disk],
    pub bins: &'a DiskBins,
    pub t: f64,
}

impl Magnetostatics<'_> {
    /// Assemble and solve for the scene (collective), timing `magnetic_assembly` and
    /// `magnetic_solve` in `phases`.
    pub fn solve_scene(
        &mut self,
        s: &MagneticScene,
        phases: &mut Phases,
    ) -> Result<MagneticSolve, MagneticError> {
        let assemble = |m: &mut Self, phases: &mut Phases| {
            phases.time("magnetic_assembly", || {
                m.assemble(s.mesh, s.dist, s.disks, s.bins, s.t)
            })
        };
        assemble(self, phases)?;
        let mut out = MagneticSolve::default();
        if !s.disks.iter().any(|d| d.law.is_nonlinear()) {
            out.last = phases.time("magnetic_solve", || self.solve())?;
            out.krylov = out.last.iterations.max(0) as usize;
            return Ok(out);
        }
        let opt = self.picard;
        let mut relax = Relaxation::default();
        loop {
            out.residual = self.relative_residual()?;
            tracing::debug!(
                sweep = out.picard,
                residual = out.residual,
                "magnetic Picard"
            );
            if out.residual <= opt.rtol {
                return Ok(out);
            }
            if out.picard == opt.max_it || !out.residual.is_finite() {
                return Err(MagneticError::NotConverged {
                    sweeps: out.picard,
                    residual: out.residual,
                    rtol: opt.rtol,
                });
            }
            let mut previous = self.potential().duplicate()?;
            previous.copy_from(self.potential())?;
            out.last = phases.time("magnetic_solve", || self.solve())?;
            out.krylov += out.last.iterations.max(0) as usize;
            out.picard += 1;
            let omega = relax.next(self.potential(), &previous)?;
            self.relax(&previous, omega)?;
            assemble(self, phases)?;
        }
    }
}
