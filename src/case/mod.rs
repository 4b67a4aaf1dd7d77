//! The case file: a TOML description of one scene (domain, mesh, fluid, applied field,
//! particles, time stepping, output and solver options), parsed with serde and validated.
//!
//! The case file is the public interface of magsim. Every section is one struct, and every
//! struct rejects unknown keys, so that a misspelt key is an error instead of a silently
//! ignored setting. [`Case::from_file`] / [`Case::from_str`] read, parse and validate; every
//! error is a [`CaseError`] naming the file, the dotted key (for example
//! `particles[2].radius`, with 0-based particle indices) and a fix.
//!
//! Units are SI-consistent but free: lengths in the unit of the domain, times in the unit
//! of `time.dt`, the field in the unit of `field.b0`. The model follows Kang et al. (2008):
//! linear magnetisable particles (relative permeability `mu_r`) in a Stokes fluid.
//!
//! ```toml
//! [domain]
//! kind = "circle"            # or kind = "rectangle" with x = [x0, x1], y = [y0, y1]
//! center = [0.5, 0.5]
//! radius = 0.5
//! [mesh]
//! kind = "regular"           # or "fitted" (boundary-fitted reference, one particle)
//! n = 120                    # circle: elements across the diameter; rectangle: nx, ny
//! [field]
//! kind = "rotating"          # or "uniform", "wire", "magnet"; or [[field.sources]] tables
//! b0 = 1.0
//! omega = 1.0
//! [[particles]]
//! center = [0.1, 0.5]
//! radius = 0.025
//! mu_r = 2.0
//! ```

mod field;
mod flow;
mod injection;
mod parse;
mod validate;

pub use field::{Field, Source, SourceKind, TimeFactor, Waveform};
pub use flow::{FlowSpec, Profile, Side, SideName};
pub use injection::{Capture, Injection};

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// One complete, validated scene as read from a case file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// `[domain]` (required): the fluid domain.
    pub domain: Domain,
    /// `[mesh]` (required): how the domain is meshed.
    pub mesh: MeshSpec,
    /// `[fluid]` (optional): fluid properties.
    #[serde(default)]
    pub fluid: Fluid,
    /// `[field]` (required): the applied magnetic field.
    pub field: Field,
    /// `[[particles]]` (optional, any number): the suspended particles.
    #[serde(default)]
    pub particles: Vec<ParticleSpec>,
    /// `[time]` (optional): time stepping.
    #[serde(default)]
    pub time: Time,
    /// `[output]` (optional): where and how often results are written.
    #[serde(default)]
    pub output: Output,
    /// `[solver]` (optional): PETSc options per problem.
    #[serde(default)]
    pub solver: Solver,
    /// `[stokes]`: rigid-ring discretisation (optional).
    pub stokes: StokesSpec,
    /// `[contact]`: short-range repulsion (optional).
    pub contact: ContactSpec,
    /// `[flow]`: the condition on each side of a rectangle (optional; walls by default).
    #[serde(default, skip_serializing_if = "FlowSpec::is_closed_cavity")]
    pub flow: FlowSpec,
    /// `[injection]`: particles fed in through the inflow (optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub injection: Option<Injection>,
    /// `[capture]`: when a particle held by a wall counts as captured (optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub capture: Option<Capture>,
}

/// `[domain]`: the fluid domain, selected by `kind`. Lengths in domain units.
///
/// Deserialisation goes through a flat helper struct (see `parse.rs`) so that type errors
/// carry the exact key position; unknown keys, and keys of the other kind, are rejected.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", try_from = "parse::DomainRaw")]
pub enum Domain {
    /// Axis-aligned rectangle `[x0, x1] x [y0, y1]`.
    Rectangle {
        /// `[x0, x1]`, x0 < x1.
        x: [f64; 2],
        /// `[y0, y1]`, y0 < y1.
        y: [f64; 2],
    },
    /// Disk of `radius` around `center`.
    Circle {
        /// Centre `[cx, cy]`.
        center: [f64; 2],
        /// Radius R > 0.
        radius: f64,
    },
}

/// `mesh.kind`: structured regular mesh or boundary-fitted reference mesh.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MeshKind {
    /// Regular mesh that ignores the particles (fictitious-domain method). Default.
    #[default]
    Regular,
    /// Boundary-fitted reference mesh (currently: exactly one particle).
    Fitted,
}

/// `[mesh]`: element counts. A circle uses `n` (elements across the diameter, a multiple
/// of 4 that is at least 8, for the O-grid); a rectangle uses `nx` and `ny`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSpec {
    /// `mesh.kind`, default `"regular"`.
    #[serde(default)]
    pub kind: MeshKind,
    /// Circle only: elements across the diameter.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub n: Option<usize>,
    /// Rectangle only: elements along x.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nx: Option<usize>,
    /// Rectangle only: elements along y.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ny: Option<usize>,
    /// Quadrature sub-squares per direction in cells cut by a particle boundary, where μ_r
    /// jumps (1..=16, default 4; 1 samples μ_r at the 3×3 Gauss points only, as the paper).
    #[serde(default = "default_cut_subdivisions")]
    pub cut_subdivisions: usize,
    /// μ_r across a particle boundary on a regular mesh: `"auto"` (default: smoothed for
    /// particles up to `AUTO_SMOOTHED_MU_R`, sampled above), `"smoothed"` (an anisotropic
    /// average over a band one element wide, `magnetics::permeability`) or `"sampled"` (the
    /// paper: eq. 6 at each quadrature point).
    #[serde(default)]
    pub permeability: PermeabilitySampling,
}

/// `mesh.permeability`: how μ_r is evaluated near a particle boundary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PermeabilitySampling {
    /// Smoothed for linear particles up to `AUTO_SMOOTHED_MU_R`, sampled for the others.
    #[default]
    Auto,
    /// μ_r of eq. (6) at every quadrature point (the paper).
    Sampled,
    /// The harmonic mean across and the arithmetic mean along the boundary, over ±h/2.
    Smoothed,
}

/// The largest μ_r that `mesh.permeability = "auto"` smooths. The smoothed force's error is
/// second order with a constant that grows with the contrast; at 8 elements per diameter it
/// matches the sampled force's near μ_r = 20 (exact benchmark: 0.23 % against 0.24 %) and is
/// 3-40x larger from μ_r = 50 on, while at 16 both stay within 0.2 % up to μ_r = 100
/// (docs/verification.md, "Fixed-mesh accuracy").
pub const AUTO_SMOOTHED_MU_R: f64 = 20.0;

impl PermeabilitySampling {
    /// The largest μ_r smoothed (None: every particle sampled).
    pub fn smoothed_up_to(self) -> Option<f64> {
        match self {
            PermeabilitySampling::Auto => Some(AUTO_SMOOTHED_MU_R),
            PermeabilitySampling::Sampled => None,
            PermeabilitySampling::Smoothed => Some(f64::INFINITY),
        }
    }
}

fn default_cut_subdivisions() -> usize {
    4
}

/// `[fluid]`: Newtonian fluid properties.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Fluid {
    /// Dynamic viscosity eta > 0 (Pa s). Default 1.0.
    pub viscosity: f64,
    /// Magnetic permeability mu_0 of the fluid > 0 (H/m). Default 1.0.
    pub permeability: f64,
}

impl Default for Fluid {
    fn default() -> Self {
        Fluid {
            viscosity: 1.0,
            permeability: 1.0,
        }
    }
}

/// `[[particles]]`: one rigid circular particle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleSpec {
    /// Centre `[x, y]` at t = 0 (domain units).
    #[serde(deserialize_with = "parse::pair")]
    pub center: [f64; 2],
    /// Radius > 0 (domain units).
    pub radius: f64,
    /// Permeability relative to the fluid, mu_p / mu_0 > 0 (paramagnetic: > 1); the linear
    /// law only (a saturating particle's low-field value is 1 + chi0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mu_r: Option<f64>,
    /// Magnetisation law: `linear` (M = (mu_r - 1) H), `frohlich-kennelly` or `langevin`.
    #[serde(default, skip_serializing_if = "LawKind::is_linear")]
    pub law: LawKind,
    /// Initial susceptibility χ0 > 0 of a saturating law.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chi0: Option<f64>,
    /// Saturation magnetisation Ms > 0 of a saturating law, in units of H (B = μ0 (H + M)).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ms: Option<f64>,
    /// Prescribed external force on the particle `[fx, fy]` (force per unit length), added to
    /// its force balance (eq. 29). Default zero: the paper's particles are driven only by the
    /// Maxwell stress.
    #[serde(
        default,
        deserialize_with = "parse::pair",
        skip_serializing_if = "is_zero_pair"
    )]
    pub force: [f64; 2],
    /// Prescribed external torque (per unit length), added to the torque balance (eq. 30).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub torque: f64,
}

/// `particles.law`: how a particle's magnetisation follows the field.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LawKind {
    #[default]
    Linear,
    FrohlichKennelly,
    Langevin,
}

impl LawKind {
    fn is_linear(&self) -> bool {
        *self == LawKind::Linear
    }
}

impl Case {
    /// True if particles may leave (an outflow) or be captured: the run then updates its
    /// particle list every step and writes `events.csv`.
    pub fn population_changes(&self) -> bool {
        self.flow.has_outflow() || self.capture.is_some()
    }

    /// The radius of particle `id`: a listed particle's, or past them an injected one's.
    pub fn radius_of(&self, id: usize) -> Option<f64> {
        match self.particles.get(id) {
            Some(p) => Some(p.radius),
            None => self.injection.as_ref().map(|j| j.radius),
        }
    }
}

impl ParticleSpec {
    /// The low-field relative permeability: `mu_r`, or 1 + chi0 for a saturating law (NaN
    /// before validation when neither is given).
    pub fn low_field_mu_r(&self) -> f64 {
        match self.law {
            LawKind::Linear => self.mu_r.unwrap_or(f64::NAN),
            _ => 1.0 + self.chi0.unwrap_or(f64::NAN),
        }
    }
}

fn is_zero_pair(v: &[f64; 2]) -> bool {
    v[0] == 0.0 && v[1] == 0.0
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// `[contact]`: what keeps particles apart: hard contacts solved with the flow (default), or
/// the short-range repulsion of Glowinski et al. (2001).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ContactSpec {
    /// `"hard"` (default): frictionless unilateral contacts at the gap `min_gap`, their forces
    /// solved in the coupled system (`particles::unilateral`; by either Stokes method, not on
    /// the fitted mesh). `"soft"`: the repulsion of `range` and `strength`.
    #[serde(skip_serializing_if = "ContactKind::is_hard")]
    pub kind: ContactKind,
    /// Switch both off (the overlap projection still guarantees gaps ≥ 0).
    pub disabled: bool,
    /// Range ρ (length): the force acts for gaps below ρ. Default min(h/2, a_min/4).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub range: Option<f64>,
    /// Force at zero gap F0 (force per unit length). Default the largest magnetic force on a
    /// particle at t = 0, capped by the time step's stability limit (printed, in run.json).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub strength: Option<f64>,
    /// The gap g* hard contacts hold, and the smallest the overlap projection allows
    /// (length); 0 lets particles touch. Default the range ρ: closer than about 0.1 a the
    /// resolved magnetic attraction of two particles reverses into a spurious repulsion (measured at h = 0.29 a), so the mesh cannot
    /// represent such gaps.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_gap: Option<f64>,
    /// Gap below which two particles count as one chain (length). Default twice the range.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chain_gap: Option<f64>,
    /// Gap below which particles' magnetic forces come from the exact multipole solution of
    /// the cylinders in the applied field instead of the mesh (length; the cluster's total
    /// force and torque stay the mesh's: `magnetics::near_contact`). Default 3 h; 0 turns the
    /// replacement off (the paper's plain Maxwell-stress forces).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub magnetic_range: Option<f64>,
}

/// `contact.kind`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ContactKind {
    #[default]
    Hard,
    Soft,
}

impl ContactKind {
    fn is_hard(&self) -> bool {
        *self == ContactKind::Hard
    }
}

/// `[stokes]`: the rigid-ring discretisation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StokesSpec {
    /// Solve the flow (default true). `false` runs magnetostatics only: particles stay put.
    pub enabled: bool,
    /// Collocation points per element length crossed by a particle boundary (> 0; the
    /// paper's choice, §4.2, is 2). Default 2.
    pub collocation_density: f64,
    /// A fixed number of collocation points per particle (≥ 3), overriding the density.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub collocation_points: Option<usize>,
    /// The collocation ring's radius is a - `ring_shift` h (element lengths, |shift| ≤ 0.5).
    /// Default: `RETRACTION_IN_H` with `constraint = "area"`, 0 (the paper's ring on the
    /// boundary, eq. 35) with `constraint = "ring"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ring_shift: Option<f64>,
    /// Where the rigid-body constraint is collocated: `"area"` (default: the ring and interior
    /// rings filling the particle, the rigid-body description of Glowinski et al.) or
    /// `"ring"` (the paper's rigid ring on the boundary only, §2.3).
    pub constraint: ConstraintFill,
    /// How the Maxwell stress loads the coupled system: `"rigid"` (default: each particle's
    /// contour force and torque, eq. 16, on its rigid-body rows; the fluid is non-magnetic, so
    /// div T vanishes outside the particles) or `"volume"` (the paper's body force -∫T:D(v)
    /// of eq. 33).
    pub magnetic_load: MagneticLoad,
}

/// `stokes.magnetic_load`: where the magnetic force enters the coupled system.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MagneticLoad {
    /// The body force -∫T:D(v) over every cell (eq. 33; the paper's scheme).
    Volume,
    /// F_i and τ_i of eq. (16) on particle i's rigid-body rows; no body force on the fluid.
    #[default]
    Rigid,
}

/// `stokes.constraint`: the points that carry the rigid-body constraint (eq. 35).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ConstraintFill {
    /// The boundary ring only (Hwang et al.; the paper's choice).
    Ring,
    /// The boundary ring and concentric rings over the interior, one element length apart.
    #[default]
    Area,
}

/// The default retraction of a filled particle's outer ring [element lengths]. The driven
/// disk in a concentric cavity (R = 4a, 16 elements per diameter, `scripts/verify-accuracy`),
/// its force spread over the disk, has no translational error at 0.078 h and no rotational
/// error at 0.069 h; 0.074 h makes the larger of the two smallest (0.08 %).
pub const RETRACTION_IN_H: f64 = 0.074;

impl StokesSpec {
    /// The ring's retraction [element lengths]: `ring_shift`, or the default of `constraint`.
    pub fn shift(&self) -> f64 {
        self.ring_shift.unwrap_or(match self.constraint {
            ConstraintFill::Area => RETRACTION_IN_H,
            ConstraintFill::Ring => 0.0,
        })
    }
}

impl Default for StokesSpec {
    fn default() -> Self {
        StokesSpec {
            enabled: true,
            collocation_density: 2.0,
            collocation_points: None,
            ring_shift: None,
            constraint: ConstraintFill::Area,
            magnetic_load: MagneticLoad::Rigid,
        }
    }
}

/// `[time]`: time stepping.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Time {
    /// Time step > 0 (time units). Default 0.02.
    pub dt: f64,
    /// End time >= 0 (time units); 0 means one solve at t = 0 and no motion. Default 0.
    pub t_end: f64,
}

impl Default for Time {
    fn default() -> Self {
        Time {
            dt: 0.02,
            t_end: 0.0,
        }
    }
}

/// `[output]`: result files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Output {
    /// Output directory, non-empty. Default `"out"`.
    pub dir: String,
    /// Write every `every`-th step, >= 1. Default 1.
    pub every: usize,
    /// Write a restart checkpoint every `checkpoint_every` steps; 0 = never. Default 0.
    pub checkpoint_every: usize,
}

impl Default for Output {
    fn default() -> Self {
        Output {
            dir: "out".to_string(),
            every: 1,
            checkpoint_every: 0,
        }
    }
}

/// `[solver]`: PETSc options per problem (prefixed internally by the problem name).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Solver {
    /// Options for the magnetostatic solve, e.g. `"-ksp_type cg -pc_type hypre"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub magnetic: Option<String>,
    /// Options for the coupled Stokes solve, e.g. `"-ksp_type fgmres -pc_type fieldsplit"`
    /// (monolithic) or `"-ring_ksp_rtol 1e-12 -fluid_pc_type fieldsplit"` (ring-schur).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stokes: Option<String>,
    /// How the coupled Stokes system is solved. Default `"auto"`.
    pub stokes_method: StokesMethod,
}

/// `solver.stokes_method`: the strategy for the coupled Stokes system of each step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StokesMethod {
    /// The default strategy: currently `monolithic` (`ring-schur` is not faster yet).
    #[default]
    Auto,
    /// The fluid operator solved by one factorisation for the whole run, CG on the rigid-ring
    /// multipliers each step (options `-stokes_fluid_*`, `-stokes_ring_*`; see
    /// `stokes::ring_schur`).
    RingSchur,
    /// One matrix with every unknown, its ring values replaced each step in a pattern kept
    /// while the points stay in their reserved cells (options `-stokes_*`; MUMPS LDLᵀ).
    Monolithic,
}

/// An error in a case file: which file, which dotted key, what is wrong and how to fix it.
///
/// Displayed as `"{file}: `{key}`: {message}. Fix: {fix}"`. For errors that concern the
/// file as a whole (it cannot be read) the key is `(file)`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: `{key}`: {message}. Fix: {fix}", file.display())]
pub struct CaseError {
    /// The case file.
    pub file: PathBuf,
    /// Dotted key, e.g. `mesh.n` or `particles[2].radius` (0-based index).
    pub key: String,
    /// What is wrong.
    pub message: String,
    /// How to fix it.
    pub fix: String,
}

impl CaseError {
    /// Build an error for `file` at dotted `key`.
    pub fn new(
        file: &Path,
        key: impl Into<String>,
        message: impl Into<String>,
        fix: impl Into<String>,
    ) -> Self {
        CaseError {
            file: file.to_path_buf(),
            key: key.into(),
            message: message.into(),
            fix: fix.into(),
        }
    }
}

impl Case {
    /// Read, parse and validate the case file at `path`. `path` is used in every message.
    pub fn from_file(path: &Path) -> Result<Case, CaseError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            CaseError::new(
                path,
                "(file)",
                format!("cannot read the case file: {e}"),
                "check the path and that the file is readable UTF-8 text",
            )
        })?;
        Case::from_str(&text, path)
    }

    /// Parse and validate case-file `text`; `path` is only used in messages.
    pub fn from_str(text: &str, path: &Path) -> Result<Case, CaseError> {
        let case = parse::parse(text, path)?;
        validate::validate(&case, path)?;
        Ok(case)
    }

    /// Mesh element counts actually used: `(nx, ny)` for a rectangle, `(n, n)` for a
    /// circle. A count that is absent (only possible for an unvalidated case) is 0.
    pub fn mesh_counts(&self) -> (usize, usize) {
        if self.mesh.kind == MeshKind::Fitted {
            let n = self.mesh.n.unwrap_or(0);
            return (n, n); // elements across the particle diameter
        }
        match self.domain {
            Domain::Rectangle { .. } => (self.mesh.nx.unwrap_or(0), self.mesh.ny.unwrap_or(0)),
            Domain::Circle { .. } => {
                let n = self.mesh.n.unwrap_or(0);
                (n, n)
            }
        }
    }

    /// |B0| of a Mason-number run: 1/sqrt(χ_p Ma) with χ_p = μ_r - 1 (eq. 45 with η = μ0 = ω
    /// = 1). `None` unless `field.mason` is given.
    pub fn mason_field(&self) -> Option<f64> {
        match self.field.only() {
            Some(SourceKind::Rotating {
                mason: Some(ma), ..
            }) => {
                let chi = self
                    .particles
                    .first()
                    .map_or(1.0, |p| p.low_field_mu_r() - 1.0);
                Some((chi * ma).recip().sqrt())
            }
            _ => None,
        }
    }

    /// Characteristic element size h in domain units: for a rectangle the larger of
    /// width / nx and height / ny, for a circle 2R / n. Counts of 0 are treated as 1.
    pub fn element_size(&self) -> f64 {
        let (nx, ny) = self.mesh_counts();
        let (nx, ny) = (nx.max(1) as f64, ny.max(1) as f64);
        match self.domain {
            Domain::Rectangle { x, y } => ((x[1] - x[0]) / nx).max((y[1] - y[0]) / ny),
            Domain::Circle { radius, .. } => 2.0 * radius / nx,
        }
    }
}
#[cfg(test)]
mod tests;
