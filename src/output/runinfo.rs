//! `run.json`: what ran, how big, how long each phase took (max over ranks), how the solvers did.
use serde::Serialize;
use std::collections::BTreeMap;

impl RunInfo {
    /// The end-of-run summary printed on rank 0: size, wall time, time per phase, contact.
    pub fn report(&self) -> String {
        let mut s = format!(
            "magsim-mpi: {} steps on {} ranks in {:.3} s ({} magnetic DOFs)",
            self.steps,
            self.ranks,
            self.wall_s,
            self.dofs.get("magnetic").copied().unwrap_or(0)
        );
        if let Some(n) = self.dofs.get("stokes") {
            let m = self.dofs.get("multipliers").copied().unwrap_or(0);
            s += &format!(
                "\n  Stokes DOFs {n} + {m} multipliers, {} factorisations",
                self.factorisations
            );
            if self.patterns > 0 {
                s += &format!(" of {} matrix patterns", self.patterns);
            }
            if let Some(f) = self.factor_flops {
                s += &format!(" ({:.2} GFlop each)", f * 1e-9);
            }
        }
        let total: f64 = self.phases.values().sum();
        let mut phases: Vec<(&String, &f64)> = self.phases.iter().collect();
        phases.sort_by(|a, b| b.1.total_cmp(a.1));
        let list: Vec<String> = phases
            .iter()
            .filter(|(_, &t)| t > 0.0)
            .map(|(n, &t)| format!("{n} {t:.2} s ({:.0} %)", 100.0 * t / total.max(1e-300)))
            .collect();
        s += &format!("\n  phases: {}", list.join(", "));
        if self.steps > 0 {
            s += &format!("; {:.3} s per step", self.wall_s / self.steps as f64);
        }
        if let Some(c) = &self.contact {
            s += &format!(
                "\n  minimum gap {:.3e}, {} overlap projections, {} chain(s) at the end",
                c.min_gap, c.projections, c.chains
            );
        }
        if !self.output.is_empty() {
            // particles.csv has a row per particle per step: none without particles.
            let csv = if self.particles.is_empty() {
                ""
            } else {
                " particles.csv,"
            };
            s += &format!(
                "\n  output: {}/ (fields.h5, fields.xdmf,{csv} run.json)",
                self.output
            );
        }
        s
    }
}

/// Summary of a run, written by rank 0 at the end.
#[derive(Debug, Clone, Default, Serialize)]
pub struct RunInfo {
    pub case: String,
    /// The output directory ("" for a dry run).
    pub output: String,
    /// Stokes factorisations over the run (the lagged LU refreshes, see `stokes::coupled`).
    pub factorisations: usize,
    /// Sparsity patterns of the coupled matrix (each one analysis, see
    /// `stokes::solver::monolithic::reservation`).
    pub patterns: usize,
    /// Nested dissections of the fluid for the coupled LDLᵀ: 1 per run, also when the
    /// particle list changes (`stokes::solver::monolithic::ordering`).
    pub fluid_orderings: usize,
    /// Flops of the last numeric factorisation of the coupled matrix (MUMPS's RINFOG(3), all
    /// ranks), when magsim drives MUMPS itself (`stokes::direct`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub factor_flops: Option<f64>,
    /// Coupled solves, their outer Krylov iterations, and the fixed fluid operator's solves
    /// (ring-schur) over the run, with the Krylov iterations of those fluid solves (0 when
    /// the fluid is factorised).
    pub stokes_solves: usize,
    pub stokes_iterations: usize,
    pub fluid_solves: usize,
    pub fluid_iterations: usize,
    pub ranks: i32,
    pub steps: usize,
    pub wall_s: f64,
    /// Degrees of freedom per problem, e.g. `magnetic`.
    pub dofs: BTreeMap<String, usize>,
    /// Seconds per phase summed over the run, max over ranks.
    pub phases: BTreeMap<String, f64>,
    /// Last solve of each problem: `iterations`, `reason`.
    pub ksp: BTreeMap<String, crate::petsc::SolveStats>,
    pub versions: BTreeMap<String, String>,
    /// Per-particle diagnostics of the last step.
    pub particles: Vec<ParticleSummary>,
    /// Mesh summary.
    pub mesh: MeshSummary,
    /// Contact statistics over the run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact: Option<ContactSummary>,
    /// Field energy ∫∫₀^B H·dB dA of the last magnetic solve (see `Magnetostatics::summary`).
    pub magnetic_energy: f64,
    /// The magnetic Picard iteration of saturating particles, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub magnetic_picard: Option<PicardSummary>,
    /// Particles that entered, left and were captured (runs with an outflow or `[capture]`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub population: Option<EventTally>,
    /// Consistency checks of the last coupled solve.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diagnostics: Option<crate::stokes::discrete::diagnostics::FlowDiagnostics>,
}

/// How many particles entered, left and were captured over the run (run.json).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct EventTally {
    pub entered: usize,
    pub left: usize,
    pub captured: usize,
}

/// Picard sweeps over the run: per nonlinear magnetic solve at most, in total, their Krylov
/// iterations in total, and the nonlinear residual ‖K(A) A − F‖/‖F‖ the last one reached.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct PicardSummary {
    pub solves: usize,
    pub sweeps: usize,
    pub max_sweeps: usize,
    pub krylov: usize,
    pub residual: f64,
}

impl PicardSummary {
    /// Add one nonlinear magnetic solve; true if its sweeps are a new maximum.
    pub fn record(&mut self, s: &crate::magnetics::picard::MagneticSolve) -> bool {
        let new_max = s.picard > self.max_sweeps;
        self.solves += 1;
        self.sweeps += s.picard;
        self.krylov += s.krylov;
        self.max_sweeps = self.max_sweeps.max(s.picard);
        self.residual = s.residual;
        new_max
    }
}

/// Mesh size figures.
#[derive(Debug, Clone, Default, Serialize)]
pub struct MeshSummary {
    pub nodes: usize,
    pub cells: usize,
    pub h: f64,
}

/// Diagnostics of one particle.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ParticleSummary {
    pub id: usize,
    /// ∫_P B dA / |P| at the last step.
    pub mean_b: [f64; 2],
    /// Centre at the last step.
    pub center: [f64; 2],
    /// Rigid velocity (U_x, U_y, ω) of the last solve.
    pub velocity: [f64; 3],
    /// Magnetic force and torque (F_x, F_y, τ) of the last solve.
    pub magnetic_force: [f64; 3],
    /// Hard-contact force (F_x, F_y, 0) of the last solve (hard contacts only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_force: Option<[f64; 3]>,
    /// The mesh's Maxwell-stress force before the near-contact replacement, when the particle
    /// was in a cluster at the last solve (`magnetic_force` minus this acts as an external load).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub resolved_magnetic_force: Option<[f64; 3]>,
    /// The magnetic part of the load on the rigid-body rows: the whole magnetic force with
    /// `stokes.magnetic_load = "rigid"`, else the near-contact replacement's difference.
    pub magnetic_load: [f64; 3],
}

/// Contact model and what it did.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ContactSummary {
    /// Range and strength of the repulsion (None if not used).
    pub model: Option<crate::particles::contact::ContactModel>,
    /// Hard contacts: the gap they hold (None if not used), the most active at once, and the
    /// releases (tensile contact forces).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hard: Option<crate::particles::unilateral::HardContactSummary>,
    /// Smallest particle–particle or particle–wall gap over the run.
    pub min_gap: f64,
    /// Corrections made by the overlap projection.
    pub projections: usize,
    /// Chains at the end, and the gap below which two particles belong to one [length].
    pub chains: usize,
    pub chain_gap: f64,
    /// Near-contact magnetic forces: the cluster gap (None: off) and the most particles in
    /// clusters at one solve.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub magnetic_range: Option<f64>,
    pub most_clustered: usize,
}
