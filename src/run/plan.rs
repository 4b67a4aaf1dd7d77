//! What a case will compute, without solving anything: mesh, unknowns, particles, collocation
//! points, steps and an estimate of the memory. Printed by `magsim-mpi check` and `--dry-run`.
use super::{build_mesh, step_count};
use crate::case::{Case, StokesMethod};
use crate::particles::rigid_ring::RingLayout;
use std::fmt;

/// Resident memory per coupled Stokes unknown (this step's matrix and its MUMPS LDLᵀ factors).
/// Calibrated on the peak RSS of one rank (`docs/performance.md`, "Memory"): about ±30 %.
const BYTES_PER_STOKES_DOF: f64 = 4.5e3;
/// The magnetic problem alone (CG + the two-level preconditioner), per unknown.
const BYTES_PER_MAGNETIC_DOF: f64 = 1.0e3;
/// Libraries and buffers per process (MPI, PETSc, HDF5).
const BYTES_PER_RANK: f64 = 50.0e6;

/// The size of a run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Plan {
    pub mesh_kind: &'static str,
    pub cells: usize,
    pub nodes: usize,
    /// Element size h [length].
    pub h: f64,
    /// Magnetic unknowns (one A per Q2 node).
    pub magnetic_dofs: usize,
    /// Stokes fluid unknowns (velocity + pressure), 0 without flow.
    pub stokes_dofs: usize,
    /// Rigid-ring multipliers (2 per collocation point) and rigid-body unknowns (3 per particle).
    pub multipliers: usize,
    pub rigid: usize,
    pub particles: usize,
    /// Collocation points per particle, smallest and largest.
    pub collocation: (usize, usize),
    /// Elements per particle diameter, smallest and largest.
    pub elements_per_diameter: (f64, f64),
    pub steps: usize,
    pub dt: f64,
    /// "monolithic" or "ring-schur".
    pub stokes_method: &'static str,
    /// Estimated peak resident memory of the whole job on `ranks` processes [bytes].
    pub memory_bytes: f64,
    pub ranks: usize,
}

impl Plan {
    /// The plan of `case` on `ranks` processes (`steps` overrides `time.t_end`).
    pub fn of(case: &Case, ranks: usize, steps: Option<usize>) -> Plan {
        let built = build_mesh(case);
        let mesh = &built.mesh;
        let vertex = mesh.vertex_mask();
        let vertices = vertex.iter().filter(|&&v| v).count();
        let flow = !case.particles.is_empty() && case.stokes.enabled;
        let counts: Vec<usize> = match &built.fitted {
            Some(f) => vec![f.boundary_nodes.len()],
            None => {
                let radii: Vec<f64> = case.particles.iter().map(|p| p.radius).collect();
                RingLayout::new(&radii, mesh.h, &case.stokes).counts
            }
        };
        // A fitted particle boundary carries a second pressure at each vertex (pressure jump).
        let twins = built.fitted.as_ref().map_or(0, |f| {
            f.boundary_nodes.iter().filter(|&&n| vertex[n]).count()
        });
        let stokes_dofs = if flow {
            2 * mesh.num_nodes() + vertices + twins
        } else {
            0
        };
        let per_diameter: Vec<f64> = case
            .particles
            .iter()
            .map(|p| 2.0 * p.radius / mesh.h)
            .collect();
        let (multipliers, rigid) = match flow {
            true => (2 * counts.iter().sum::<usize>(), 3 * counts.len()),
            false => (0, 0),
        };
        let memory = BYTES_PER_RANK * ranks as f64
            + BYTES_PER_MAGNETIC_DOF * mesh.num_nodes() as f64
            + BYTES_PER_STOKES_DOF * (stokes_dofs + multipliers) as f64;
        Plan {
            mesh_kind: if built.fitted.is_some() {
                "fitted"
            } else {
                "regular"
            },
            cells: mesh.num_cells(),
            nodes: mesh.num_nodes(),
            h: mesh.h,
            magnetic_dofs: mesh.num_nodes(),
            stokes_dofs,
            multipliers,
            rigid,
            particles: case.particles.len(),
            collocation: min_max(&counts),
            elements_per_diameter: min_max_f(&per_diameter),
            steps: steps.unwrap_or_else(|| step_count(case)),
            dt: case.time.dt,
            stokes_method: match case.solver.stokes_method {
                StokesMethod::RingSchur => "ring-schur",
                _ => "monolithic",
            },
            memory_bytes: memory,
            ranks,
        }
    }
}

fn min_max(v: &[usize]) -> (usize, usize) {
    (
        v.iter().copied().min().unwrap_or(0),
        v.iter().copied().max().unwrap_or(0),
    )
}

fn min_max_f(v: &[f64]) -> (f64, f64) {
    match v.is_empty() {
        true => (0.0, 0.0),
        false => v
            .iter()
            .fold((f64::MAX, 0.0f64), |(a, b), &x| (a.min(x), b.max(x))),
    }
}

impl fmt::Display for Plan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "mesh:        {} Q2, {} cells, {} nodes, h = {:.4e}",
            self.mesh_kind, self.cells, self.nodes, self.h
        )?;
        writeln!(f, "DOFs:        {} magnetic (Q2 A)", self.magnetic_dofs)?;
        if self.stokes_dofs > 0 {
            writeln!(
                f,
                "DOFs:        {} Stokes (Q2/Q1 u, p) + {} multipliers + {} rigid-body = {} coupled, solver {}",
                self.stokes_dofs,
                self.multipliers,
                self.rigid,
                self.stokes_dofs + self.multipliers + self.rigid,
                self.stokes_method
            )?;
        } else {
            writeln!(
                f,
                "DOFs:        no flow (no particles or stokes.enabled = false)"
            )?;
        }
        writeln!(f, "particles:   {}", self.particles)?;
        if self.particles > 0 {
            let (a, b) = self.elements_per_diameter;
            writeln!(f, "resolution:  {a:.1}–{b:.1} elements per diameter")?;
            let (c, d) = self.collocation;
            writeln!(f, "collocation: {c}–{d} points per particle")?;
        }
        writeln!(f, "time:        {} steps of dt = {}", self.steps, self.dt)?;
        write!(
            f,
            "memory:      about {:.0} MB on {} rank(s) (estimate)",
            self.memory_bytes / 1e6,
            self.ranks
        )
    }
}
