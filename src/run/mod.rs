//! One run of a case: make the mesh, partition it, set up the problems, step in time, write.
//! The phases mirror the paper's time step (§3); each is timed and is a PETSc log stage.
pub mod error;
pub mod phases;
mod writer;

use crate::case::{Case, Domain};
use crate::magnetics::{Magnetostatics, WallPotential};
use crate::mesh::{self, numbering::Distribution, partition::partition_cells, Mesh};
use crate::output::{OutputDir, RunInfo};
use crate::particles::{Disk, DiskBins};
use crate::petsc::{prefix_options, Petsc};
pub use error::RunError;
use mpi::traits::*;
use phases::Phases;
use std::path::{Path, PathBuf};
use std::time::Instant;
use writer::Writer;

/// What the command line asks for.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub case_path: PathBuf,
    /// Overrides `output.dir`.
    pub output: Option<PathBuf>,
    /// Allow writing into an existing non-empty directory.
    pub force: bool,
    /// PETSc options given after `--` (inserted last, so they win).
    pub petsc_args: Vec<String>,
}

/// Build the mesh a case asks for.
pub fn build_mesh(case: &Case) -> Mesh {
    let (nx, ny) = case.mesh_counts();
    match case.domain {
        Domain::Rectangle { x, y } => mesh::rectangle(x, y, nx, ny),
        Domain::Circle { center, radius } => mesh::circle(center, radius, nx),
    }
}

/// The particles of a case as disks.
pub fn disks(case: &Case) -> Vec<Disk> {
    case.particles
        .iter()
        .map(|p| Disk {
            center: p.center,
            radius: p.radius,
            mu_r: p.mu_r,
        })
        .collect()
}

/// Number of time steps: 0 when `t_end` = 0 (one solve at t = 0).
pub fn step_count(case: &Case) -> usize {
    if case.time.t_end <= 0.0 {
        0
    } else {
        (case.time.t_end / case.time.dt - 1e-9).ceil() as usize
    }
}

/// Insert case-file solver options (prefixed per problem) then the command-line ones.
fn insert_options(petsc: &Petsc, case: &Case, cli: &[String]) -> Result<(), RunError> {
    let bad = |what: &str, e| RunError::Input(format!("invalid PETSc options in {what}: {e}"));
    if let Some(opts) = &case.solver.magnetic {
        let prefixed = prefix_options(opts, crate::magnetics::problem::PREFIX);
        petsc
            .insert_options(&prefixed)
            .map_err(|e| bad("solver.magnetic", e))?;
    }
    if !cli.is_empty() {
        petsc
            .insert_options(&cli.join(" "))
            .map_err(|e| bad("the command line", e))?;
    }
    Ok(())
}

/// Partition on rank 0 and broadcast, so every rank holds the same cell owners.
fn partition(petsc: &Petsc, mesh: &Mesh) -> Result<Vec<i32>, RunError> {
    let world = petsc.world();
    let mut part = vec![0i32; mesh.num_cells()];
    let mut status = 0i32;
    if petsc.rank() == 0 {
        match partition_cells(mesh, petsc.size() as usize) {
            Ok(p) => part = p,
            Err(_) => status = 1,
        }
    }
    let root = world.process_at_rank(0);
    root.broadcast_into(&mut status);
    if status != 0 {
        return Err(partition_cells(mesh, petsc.size() as usize)
            .unwrap_err()
            .into());
    }
    root.broadcast_into(&mut part[..]);
    Ok(part)
}

/// Run a case end to end. Collective over the world communicator.
pub fn run(petsc: &Petsc, opts: &RunOptions) -> Result<RunInfo, RunError> {
    let start = Instant::now();
    let case = Case::from_file(&opts.case_path)?;
    insert_options(petsc, &case, &opts.petsc_args)?;
    let out_path = opts
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from(&case.output.dir));
    let mut out_dir = OutputDir::check(&out_path, opts.force)?;
    let result = simulate(petsc, &case, opts, &mut out_dir, start);
    if let Err(e) = &result {
        if petsc.rank() == 0 && !matches!(e, RunError::Numerical { .. }) {
            out_dir.abandon();
        }
    }
    result
}

fn simulate(
    petsc: &Petsc,
    case: &Case,
    opts: &RunOptions,
    out_dir: &mut OutputDir,
    start: Instant,
) -> Result<RunInfo, RunError> {
    let mut phases = Phases::register()?;
    let mesh = phases.time("mesh", || build_mesh(case));
    let part = phases.time("partition", || partition(petsc, &mesh))?;
    let dist = Distribution::new(&mesh, part, petsc.rank(), petsc.size());
    let wall = WallPotential::from_case(case);
    let time_dependent = wall.is_time_dependent();
    let mut magnetics = Magnetostatics::new(petsc, &mesh, &dist, wall, case.fluid.permeability)?;
    magnetics.cut_subdivisions = case.mesh.cut_subdivisions;
    let disks = disks(case);
    let bins = DiskBins::new(&disks);
    let steps = step_count(case);
    let mut writer = Writer::new(petsc, &dist, magnetics.potential())?;
    let mut info = RunInfo::default();
    for step in 0..=steps {
        let t = step as f64 * case.time.dt;
        // The mesh and particles are fixed here, so A changes only if the wall data does.
        if step == 0 || time_dependent {
            phases.time("magnetic_assembly", || {
                magnetics.assemble(&mesh, &dist, &disks, &bins, t)
            })?;
            let stats = phases
                .time("magnetic_solve", || magnetics.solve())
                .map_err(|e| RunError::at_step(e, step, t))?;
            tracing::debug!(step, iterations = stats.iterations, "magnetic solve");
            info.ksp.insert("magnetic".into(), stats);
        }
        if step % case.output.every == 0 || step == steps {
            phases.time("output", || {
                writer.write_step(petsc, &mesh, &dist, &magnetics, out_dir, step, t)
            })?;
        }
    }
    let mean_b = magnetics.mean_flux_density(&mesh, &dist, &disks, &bins, petsc.world())?;
    info.particles = mean_b
        .iter()
        .enumerate()
        .map(|(id, &b)| crate::output::runinfo::ParticleSummary { id, mean_b: b })
        .collect();
    info.case = opts.case_path.display().to_string();
    info.ranks = petsc.size();
    info.steps = steps;
    info.dofs.insert("magnetic".into(), mesh.num_nodes());
    info.mesh = crate::output::runinfo::MeshSummary {
        nodes: mesh.num_nodes(),
        cells: mesh.num_cells(),
        h: mesh.h,
    };
    info.phases = phases.max_over_ranks(petsc.world());
    info.versions = versions(petsc);
    info.wall_s = start.elapsed().as_secs_f64();
    if petsc.rank() == 0 {
        writer.finish(out_dir, &info, &opts.case_path)?;
    }
    Ok(info)
}

fn versions(petsc: &Petsc) -> std::collections::BTreeMap<String, String> {
    [
        ("magsim", env!("CARGO_PKG_VERSION").to_string()),
        ("petsc", petsc.version()),
        ("git", env!("MAGSIM_GIT").to_string()),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect()
}

/// Path helper for tests and scripts: the `run.json` of an output directory.
pub fn run_json(dir: &Path) -> PathBuf {
    dir.join("run.json")
}
