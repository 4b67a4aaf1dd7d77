//! The magnetostatic problem of one time step (paper §2.2, §3.1): assemble eq. (31) with
//! κ = 1/μ_r from the particles, A from eq. (15) or (38) on the wall, solve with CG and a
//! two-level preconditioner (BoomerAMG on the Q1 vertex space; overridable with `-magnetic_*`),
//! and derive B, H and the Maxwell stress.
use super::field::{all_sum, flux_density, for_each_local_point};
use super::permeability::{Permeability, Smoothing};
use super::picard::PicardOptions;
use super::scalar::{Coefficients, ScalarSystem};
use super::wall::WallPotential;
use crate::fem::{Point, NN};
use crate::mesh::{numbering::Distribution, Mesh};
use crate::particles::{Disk, DiskBins};
use crate::petsc::{Gather, KspDefaults, Petsc, Result, SolveStats, Vector};

/// Quadrature sub-squares per direction in cells cut by a particle boundary. The paper samples
/// μ_r at the Gauss points only; sub-dividing cut cells integrates the jump of eq. (6) more
/// accurately at a cost limited to the O(perimeter/h) cut cells.
pub const CUT_CELL_SUBDIVISIONS: usize = 4;

/// Options prefix of the magnetic solver.
pub const PREFIX: &str = "magnetic_";

/// Solver defaults before `-magnetic_*` options apply: CG + the two-level preconditioner of
/// `scalar` (`-magnetic_pc_type hypre` for BoomerAMG on the whole Q2 matrix), rtol 1e-13.
/// The magnetic force is a small difference of O(B²) Maxwell stresses (eq. 16), so the
/// potential is solved well below the 1e-10 the particle velocities are expected to hold; the
/// two-level residual bounds that error more loosely than BoomerAMG's, hence a digit tighter
/// (the measured errors of U: docs/verification.md, "Magnetic solver tolerance").
pub fn defaults() -> KspDefaults {
    KspDefaults {
        ksp_type: "cg",
        pc_type: "mg",
        rtol: 1e-13,
        atol: 1e-50,
        max_it: 10_000,
        factor_solver: None,
    }
}

struct MagneticCoefficients<'a> {
    perm: Permeability<'a>,
    sub: usize,
    /// The last potential at `dist.local_nodes` and the cells' local nodes, for the secant
    /// permeability of saturating particles (Picard on eq. 31).
    iterate: Option<(&'a [f64], &'a Distribution)>,
    mu0: f64,
    /// The smoothed interface (None: μ_r sampled at the points, eq. 6).
    smoothing: Option<Smoothing>,
}

impl Coefficients for MagneticCoefficients<'_> {
    fn at(&self, p: &Point) -> (f64, f64) {
        (1.0 / self.perm.mu_r(p.x), 0.0)
    }
    fn at_cell(&self, cell: usize, p: &Point) -> (f64, f64) {
        let disk = self.perm.disk_at(p.x);
        let mu_r = match (disk, self.iterate) {
            (Some(d), Some((a, dist))) if d.law.is_nonlinear() => {
                let vals = dist.local_cells[cell].map(|l| a[l as usize]);
                let b = flux_density(p, &vals);
                d.law.secant_mu_r(b[0].hypot(b[1]) / self.mu0)
            }
            (Some(d), _) => d.mu_r,
            (None, _) => 1.0,
        };
        (1.0 / mu_r, 0.0)
    }
    fn tensor_at_cell(&self, _cell: usize, p: &Point) -> Option<[[f64; 2]; 2]> {
        self.perm.smoothed_reluctivity(p.x, self.smoothing?)
    }
    fn subdivisions(&self, coords: &[[f64; 2]; NN]) -> usize {
        let band = Smoothing::half_width_of(self.smoothing);
        self.perm.subdivisions_within(coords, self.sub, band)
    }
    /// μ_r = 1 in a cell wholly in the fluid (and beyond the smoothing band); only the cells
    /// a particle covers or leaves are assembled again.
    fn background(&self, coords: &[[f64; 2]; NN]) -> bool {
        self.perm
            .fluid_beyond(coords, Smoothing::half_width_of(self.smoothing))
    }
}

/// What [`Magnetostatics::summary`] measures.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldSummary {
    pub mean_b: Vec<[f64; 2]>,
    pub energy: f64,
}

/// Magnetostatics on a fixed distributed mesh.
pub struct Magnetostatics<'p> {
    system: ScalarSystem<'p>,
    wall: WallPotential,
    mu0: f64,
    /// Sub-division of cut cells (1 reproduces the paper's plain Gauss sampling of μ_r).
    pub cut_subdivisions: usize,
    /// The Picard iteration for saturating particles (`picard`).
    pub picard: PicardOptions,
    /// The smoothed particle boundary (`mesh.permeability`); None: μ_r sampled (eq. 6).
    pub smoothing: Option<Smoothing>,
}

impl<'p> Magnetostatics<'p> {
    /// Set up matrix pattern and solver; Dirichlet nodes are the wall nodes.
    pub fn new(
        petsc: &'p Petsc<'_>,
        mesh: &Mesh,
        dist: &Distribution,
        wall: WallPotential,
        mu0: f64,
    ) -> Result<Self> {
        let system =
            ScalarSystem::new(petsc, mesh, dist, mesh.on_wall.clone(), PREFIX, &defaults())?;
        Ok(Magnetostatics {
            system,
            wall,
            mu0,
            cut_subdivisions: CUT_CELL_SUBDIVISIONS,
            picard: PicardOptions::from_options(petsc)?,
            smoothing: None,
        })
    }

    /// Assemble eq. (31) for the particle configuration `disks` at time `t`.
    pub fn assemble(
        &mut self,
        mesh: &Mesh,
        dist: &Distribution,
        disks: &[Disk],
        bins: &DiskBins,
        t: f64,
    ) -> Result<()> {
        let nonlinear = disks.iter().any(|d| d.law.is_nonlinear());
        let last = if nonlinear {
            self.system.local_values(|a| a.to_vec())?
        } else {
            Vec::new()
        };
        let coef = MagneticCoefficients {
            perm: Permeability { disks, bins },
            sub: self.cut_subdivisions,
            iterate: nonlinear.then_some((last.as_slice(), dist)),
            mu0: self.mu0,
            smoothing: self.smoothing,
        };
        let wall = &self.wall;
        self.system
            .assemble(mesh, dist, &coef, |x| wall.value(x, t))
    }

    /// Replace the potential A by previous + ω (A − previous) (a relaxed Picard sweep).
    pub fn relax(&mut self, previous: &Vector<'p>, omega: f64) -> Result<()> {
        self.system.relax(previous, omega)
    }

    /// ‖K x − F‖/‖F‖ of the assembled system at the current potential (collective): with
    /// saturating particles, assembled at that potential, the nonlinear residual.
    pub fn relative_residual(&self) -> Result<f64> {
        self.system.relative_residual()
    }

    /// Solve the assembled system.
    pub fn solve(&mut self) -> Result<SolveStats> {
        self.system.solve()
    }

    /// Write this rank's owned entries of the potential (to restore it from a checkpoint, the
    /// next solve's initial guess) and refresh its ghost values, which a saturating particle's
    /// secant permeability reads at the next assembly. The earlier potentials are forgotten.
    pub fn set_potential(&mut self, f: impl FnOnce(&mut [f64])) -> Result<()> {
        self.system.set_solution(f)
    }

    /// The distributed A (PETSc order).
    pub fn potential(&self) -> &Vector<'p> {
        self.system.solution()
    }

    /// The earlier potentials the next solve's initial guess is projected on, newest first
    /// (`guess`); a checkpoint keeps them so that a restart repeats the solves.
    pub fn earlier_potentials(&self) -> Vec<&Vector<'p>> {
        self.system.history().earlier().collect()
    }

    /// Restore the earlier potentials (after [`Magnetostatics::set_potential`], which forgets
    /// them): this rank's owned entries of each, newest first.
    pub fn restore_earlier_potentials(&mut self, owned: Vec<Vec<f64>>) -> Result<()> {
        let mut vectors = Vec::with_capacity(owned.len());
        for values in owned {
            let mut v = self.system.solution().duplicate()?;
            v.write(|x| x.copy_from_slice(&values))?;
            vectors.push(v);
        }
        self.system.history_mut().restore(vectors);
        Ok(())
    }

    /// The end-of-run figures of the last solve, summed over ranks (collective), with the
    /// assembly's quadrature: the mean B over each particle, ∫_P B dA / ∫_P dA, and the field
    /// energy W = ∫_Ω ∫₀^B H·dB dA. At fixed wall data (fixed flux) the magnetic force on
    /// particle i is −∂W/∂X_i: the virtual-work check of the Maxwell stress.
    pub fn summary(
        &self,
        mesh: &Mesh,
        dist: &Distribution,
        disks: &[Disk],
        bins: &DiskBins,
        comm: &impl mpi::topology::Communicator,
    ) -> Result<FieldSummary> {
        let perm = Permeability { disks, bins };
        // Per particle ∫B_x, ∫B_y, area; then the energy.
        let mut sums = vec![0.0; 3 * disks.len() + 1];
        self.system.local_values(|a| {
            let band = Smoothing::half_width_of(self.smoothing);
            let sub = |c: &[[f64; 2]; NN]| perm.subdivisions_within(c, self.cut_subdivisions, band);
            for_each_local_point(mesh, dist, a, sub, |p, vals| {
                let b = flux_density(p, vals);
                if let Some(i) = perm.inside(p.x) {
                    sums[3 * i] += p.wdet * b[0];
                    sums[3 * i + 1] += p.wdet * b[1];
                    sums[3 * i + 2] += p.wdet;
                }
                sums[3 * disks.len()] += p.wdet * self.energy_density(&perm, p.x, b);
            });
        })?;
        all_sum(comm, &mut sums);
        let energy = sums.pop().unwrap_or(0.0);
        let mean_b = sums.chunks(3).map(|s| [s[0] / s[2], s[1] / s[2]]).collect();
        Ok(FieldSummary { mean_b, energy })
    }

    /// ∫₀^B H·dB at x, with the smoothed reluctivity where the assembly used it (then
    /// ½ ∇A·κ∇A/μ0 with ∇A = (−B_y, B_x)), so that W is the energy of the solved problem.
    fn energy_density(&self, perm: &Permeability, x: [f64; 2], b: [f64; 2]) -> f64 {
        match self.smoothing.and_then(|w| perm.smoothed_reluctivity(x, w)) {
            Some(k) => {
                let g = [-b[1], b[0]];
                let kg = [
                    k[0][0] * g[0] + k[0][1] * g[1],
                    k[1][0] * g[0] + k[1][1] * g[1],
                ];
                0.5 * (g[0] * kg[0] + g[1] * kg[1]) / self.mu0
            }
            None => perm.energy(x, b, self.mu0),
        }
    }

    /// Permeability μ0 of the fluid.
    pub fn mu0(&self) -> f64 {
        self.mu0
    }

    /// Values of A at `dist.local_nodes`.
    pub fn local_potential<R>(&self, f: impl FnOnce(&[f64]) -> R) -> Result<R> {
        self.system.local_values(f)
    }
}

/// Gathers nodal fields to rank 0 in the mesh's natural order (for output).
pub struct RootGather<'p> {
    scalar: Gather<'p>,
}

impl<'p> RootGather<'p> {
    /// Prepare a gather of a nodal vector with `bs` interleaved components per node laid out
    /// like `like` (collective). The result holds node n's components at `bs*n..bs*n+bs`.
    pub fn new(
        petsc: &'p Petsc<'_>,
        dist: &Distribution,
        like: &Vector<'p>,
        bs: usize,
    ) -> Result<Self> {
        let idx: Vec<i32> = if petsc.rank() == 0 {
            let b = bs as i32;
            dist.petsc_of
                .iter()
                .flat_map(|&p| (0..b).map(move |k| b * p + k))
                .collect()
        } else {
            Vec::new()
        };
        Ok(RootGather {
            scalar: Gather::new(petsc, like, &idx)?,
        })
    }

    /// Gather the entries `indices` (given on rank 0 only; empty elsewhere) of vectors laid
    /// out like `like` (collective).
    pub fn with_indices(petsc: &'p Petsc<'_>, like: &Vector<'p>, indices: &[i32]) -> Result<Self> {
        Ok(RootGather {
            scalar: Gather::new(petsc, like, indices)?,
        })
    }

    /// Values of `v` in natural node order on rank 0 (empty elsewhere). Collective.
    pub fn gather(&mut self, v: &Vector<'p>) -> Result<Vec<f64>> {
        self.scalar.update(v)?;
        self.scalar.local.read(|x| x.to_vec())
    }
}
