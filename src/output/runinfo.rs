//! `run.json`: what ran, how big, how long each phase took (max over ranks), how the solvers did.
use serde::Serialize;
use std::collections::BTreeMap;

/// Summary of a run, written by rank 0 at the end.
#[derive(Debug, Clone, Default, Serialize)]
pub struct RunInfo {
    pub case: String,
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
    /// Consistency checks of the last coupled solve.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diagnostics: Option<crate::stokes::diagnostics::FlowDiagnostics>,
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
}

/// Contact model and what it did.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ContactSummary {
    /// Range and strength used (None if disabled).
    pub model: Option<crate::particles::contact::ContactModel>,
    /// Smallest particle–particle or particle–wall gap over the run.
    pub min_gap: f64,
    /// Corrections made by the overlap projection.
    pub projections: usize,
    /// Chains at the end.
    pub chains: usize,
}
