//! One run of a case: make the mesh, partition it, set up the problems, step in time, write.
//! The phases mirror the paper's time step (§3); each is timed and is a PETSc log stage.
pub mod error;
mod particles;
pub mod plan;
mod progress;
mod restart;
pub mod simulation;
pub mod stop;
mod writer;

use crate::case::{Case, Domain, LawKind, MeshKind, ParticleSpec};
use crate::magnetics::law::Law;
use crate::mesh::{self, numbering::Distribution, partition::partition_cells, Mesh};
use crate::output::{Checkpoint, OutputDir, RunInfo};
use crate::particles::{Disk, DiskBins};
use crate::petsc::{prefix_options, Petsc};
use crate::phases::Phases;
pub use error::RunError;
use mpi::traits::*;
use simulation::Simulation;
use std::path::{Path, PathBuf};
use std::time::Instant;
use writer::Writer;
pub use writer::PARTICLE_COLUMNS;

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
    /// Stop after this many steps (overrides `time.t_end`).
    pub steps: Option<usize>,
    /// Set up, print the plan, solve and write nothing.
    pub dry_run: bool,
    /// Continue from the newest checkpoint in the output directory.
    pub restart: bool,
    /// Stop with a checkpoint before the run has taken this long (`--max-wall-time`).
    pub max_wall_time: Option<std::time::Duration>,
}

/// The mesh a case asks for and, for the boundary-fitted reference, the nodes on the
/// particle boundary (where the rigid-body constraints go, §4.1).
pub struct BuiltMesh {
    pub mesh: Mesh,
    pub fitted: Option<FittedParts>,
}

/// What a boundary-fitted mesh adds: the particle's boundary nodes (counter-clockwise) and
/// which cells lie inside the particle.
pub struct FittedParts {
    pub boundary_nodes: Vec<usize>,
    pub inside: Vec<bool>,
}

/// Build the mesh a case asks for.
pub fn build_mesh(case: &Case) -> BuiltMesh {
    let (nx, ny) = case.mesh_counts();
    if case.mesh.kind == MeshKind::Fitted {
        let p = &case.particles[0];
        let f = match case.domain {
            Domain::Rectangle { x, .. } => {
                mesh::fitted::fitted_square(p.center, 0.5 * (x[1] - x[0]), p.radius, nx)
            }
            Domain::Circle { radius, .. } => {
                mesh::fitted::fitted_circle(p.center, radius, p.radius, nx)
            }
        };
        return BuiltMesh {
            mesh: f.mesh,
            fitted: Some(FittedParts {
                boundary_nodes: f.boundary_nodes,
                inside: f.inside,
            }),
        };
    }
    let mesh = match case.domain {
        Domain::Rectangle { x, y } => mesh::rectangle(x, y, nx, ny),
        Domain::Circle { center, radius } => mesh::circle(center, radius, nx),
    };
    BuiltMesh { mesh, fitted: None }
}

/// The particles of a case as disks.
pub fn disks(case: &Case) -> Vec<Disk> {
    case.particles.iter().map(disk).collect()
}

/// The disk of a particle table.
pub(crate) fn disk(p: &ParticleSpec) -> Disk {
    Disk {
        center: p.center,
        radius: p.radius,
        mu_r: p.low_field_mu_r(),
        law: law(p),
    }
}

/// A particle's magnetisation law.
fn law(p: &ParticleSpec) -> Law {
    let (chi0, ms) = (p.chi0.unwrap_or(0.0), p.ms.unwrap_or(0.0));
    match p.law {
        LawKind::Linear => Law::Linear,
        LawKind::FrohlichKennelly => Law::FrohlichKennelly { chi0, ms },
        LawKind::Langevin => Law::Langevin { chi0, ms },
    }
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
    let per_problem = [
        (
            "solver.magnetic",
            &case.solver.magnetic,
            crate::magnetics::problem::PREFIX,
        ),
        (
            "solver.stokes",
            &case.solver.stokes,
            crate::stokes::solver::monolithic::PREFIX,
        ),
    ];
    for (key, opts, prefix) in per_problem {
        if let Some(opts) = opts {
            petsc
                .insert_options(&prefix_options(opts, prefix))
                .map_err(|e| bad(key, e))?;
        }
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
    if opts.dry_run {
        return dry_run(petsc, &case, opts, start);
    }
    let out_path = opts
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from(&case.output.dir));
    let (mut out_dir, resume) = match opts.restart {
        false => (OutputDir::check(&out_path, opts.force)?, None),
        true => {
            let dir = OutputDir::existing(&out_path)?;
            let cp = Checkpoint::newest(&out_path)?.ok_or_else(|| {
                RunError::Input(format!(
                    "--restart: no checkpoint in {}/checkpoints; the earlier run needs `output.checkpoint_every` > 0 in the case file",
                    out_path.display()
                ))
            })?;
            (dir, Some(cp))
        }
    };
    let result = simulate(petsc, &case, opts, &mut out_dir, resume.as_ref(), start);
    if let Err(e) = &result {
        // A numerical failure keeps the steps written before it, a stopped run its checkpoint.
        if petsc.rank() == 0 && !e.keeps_output() {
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
    resume: Option<&Checkpoint>,
    start: Instant,
) -> Result<RunInfo, RunError> {
    // Installed before the set-up, so that a signal during it stops after the first step.
    let mut stop = stop::StopWatch::new(start, opts.max_wall_time)?;
    let mut phases = Phases::register()?;
    let built = phases.time("mesh", || build_mesh(case));
    let part = phases.time("partition", || partition(petsc, &built.mesh))?;
    let dist = Distribution::new(&built.mesh, part, petsc.rank(), petsc.size());
    let steps = opts.steps.unwrap_or_else(|| step_count(case));
    let mut sim = Simulation::new(petsc, case, built, dist, &mut phases, steps == 0)?;
    let mut writer = Writer::new(petsc, &sim)?;
    let mut first = 0;
    if let Some(cp) = resume {
        if restart::restore(petsc, case, &mut sim, cp)? {
            writer.follow_flow(petsc, &sim)?;
        }
        if petsc.rank() == 0 {
            writer.resume(out_dir, &sim, cp.step)?;
            tracing::info!(
                step = cp.step,
                "restarting after the checkpoint of step {}",
                cp.step
            );
        }
        first = cp.step + 1;
    }
    let looped = time_loop(
        petsc,
        case,
        out_dir,
        &mut sim,
        &mut writer,
        &mut phases,
        Steps {
            range: first..=steps,
            stop: &mut stop,
        },
    );
    if let Err(e) = &looped {
        abort_if_local(petsc, e);
    }
    looped?;
    let mut info = summary(petsc, opts, &sim, &phases, steps, start)?;
    info.output = out_dir.path.display().to_string();
    let solver = sim.solver_stats();
    info.population = case.population_changes().then_some(sim.tally);
    info.factorisations = solver.factorisations;
    info.patterns = solver.patterns;
    info.fluid_orderings = solver.fluid_orderings;
    info.factor_flops = solver.factor_flops;
    info.stokes_solves = solver.solves;
    info.stokes_iterations = solver.iterations;
    info.fluid_solves = solver.fluid_solves;
    info.fluid_iterations = solver.fluid_iterations;
    info.diagnostics = sim.diagnostics(petsc)?;
    if petsc.rank() == 0 {
        writer.finish(out_dir, &info, &opts.case_path)?;
    }
    Ok(info)
}

/// `--dry-run`: the options are in, the mesh is built and partitioned; print the plan with
/// the cells per rank, write nothing.
fn dry_run(
    petsc: &Petsc,
    case: &Case,
    opts: &RunOptions,
    start: Instant,
) -> Result<RunInfo, RunError> {
    let built = build_mesh(case);
    let part = partition(petsc, &built.mesh)?;
    if petsc.rank() == 0 {
        let mut per_rank = vec![0usize; petsc.size() as usize];
        part.iter().for_each(|&r| per_rank[r as usize] += 1);
        let plan = plan::Plan::of(case, petsc.size() as usize, opts.steps);
        println!(
            "{}: dry run, nothing solved or written",
            opts.case_path.display()
        );
        println!("{plan}");
        println!("partition:   cells per rank {per_rank:?}");
    }
    Ok(RunInfo {
        case: opts.case_path.display().to_string(),
        ranks: petsc.size(),
        wall_s: start.elapsed().as_secs_f64(),
        ..RunInfo::default()
    })
}

/// An error that may have happened on this rank only (I/O, a failed PETSc call) must not
/// unwind: the PETSc objects' destructors are collective and would wait for the other ranks
/// forever. Report it with the rank and end the whole job (exit code of the error).
fn abort_if_local(petsc: &Petsc, e: &RunError) {
    if petsc.size() > 1 && !e.is_collective() {
        eprintln!("magsim-mpi: error on rank {}: {e}", petsc.rank());
        crate::ffi::mpi_abort::abort_job(e.exit_code());
    }
}

/// The steps a run makes: `range` (0..=steps, or from a checkpoint on), unless `stop` ends
/// it earlier.
struct Steps<'s> {
    range: std::ops::RangeInclusive<usize>,
    stop: &'s mut stop::StopWatch,
}

/// The steps: magnetics, forces, coupled solve, output, motion, checkpoint; a requested stop (signal or wall
/// time) ends the loop with a checkpoint after the motion (`RunError::Stopped`, exit code 4).
fn time_loop<'p>(
    petsc: &'p Petsc<'_>,
    case: &Case,
    out_dir: &mut OutputDir,
    sim: &mut Simulation<'p>,
    writer: &mut Writer<'p>,
    phases: &mut Phases,
    Steps { range, stop }: Steps<'_>,
) -> Result<(), RunError> {
    sim.record_gap();
    let dt = case.time.dt;
    let steps = *range.end();
    let progress = progress::Progress::new(petsc.rank(), steps);
    let every = case.output.checkpoint_every;
    for step in range {
        let step_start = Instant::now();
        let t = step as f64 * dt;
        if case.population_changes() {
            phases.time("population", || -> Result<(), RunError> {
                let update = sim.update_population(petsc, case, step, t)?;
                writer.population(petsc, out_dir, sim, &update)
            })?;
        }
        // Particles move only when there is flow; a static field is then solved once.
        let moved = step > 0 && sim.flow.is_some();
        sim.magnetic_step(phases, step, t, moved)?;
        let loads = sim.forces(petsc, phases, t)?;
        sim.coupled_solve(petsc, phases, &loads, step, t)?;
        sim.check_motion(step, t, dt)?;
        #[cfg(debug_assertions)]
        check_replicated(petsc, &sim.particles.disks);
        phases.time("output", || -> Result<(), RunError> {
            writer.particle_rows(petsc.rank(), out_dir, sim, step, t)?;
            writer.contact_row(petsc.rank(), out_dir, sim, step, t)?;
            if step % case.output.every == 0 || step == steps {
                writer.write_step(petsc, sim, out_dir, step, t)?;
            }
            Ok(())
        })?;
        if step < steps {
            phases.time("particles", || sim.advance(dt, step, t))?;
            let scheduled = every > 0 && (step + 1) % every == 0;
            stop.step_took(step_start.elapsed().as_secs_f64());
            let reason = stop.poll(petsc.world());
            if scheduled || reason.is_some() {
                phases.time("output", || {
                    restart::write_checkpoint(petsc, sim, writer, out_dir, step)
                })?;
            }
            if let Some(reason) = reason {
                progress.finish();
                return Err(RunError::Stopped {
                    step,
                    time: t,
                    reason,
                });
            }
        }
        progress.step(step, t);
    }
    progress.finish();
    Ok(())
}

/// Every rank must hold the same particle positions (debug builds check it every step).
#[cfg(debug_assertions)]
fn check_replicated(petsc: &Petsc, disks: &[Disk]) {
    use mpi::collective::SystemOperation;
    let local: Vec<f64> = disks.iter().flat_map(|d| d.center).collect();
    let mut max = vec![0.0; local.len()];
    let mut min = vec![0.0; local.len()];
    let w = petsc.world();
    w.all_reduce_into(&local[..], &mut max[..], SystemOperation::max());
    w.all_reduce_into(&local[..], &mut min[..], SystemOperation::min());
    assert_eq!(max, min, "particle positions differ between ranks");
}

fn summary(
    petsc: &Petsc,
    opts: &RunOptions,
    sim: &Simulation<'_>,
    phases: &Phases,
    steps: usize,
    start: Instant,
) -> Result<RunInfo, RunError> {
    let mut info = RunInfo::default();
    let bins = DiskBins::new(&sim.particles.disks);
    let field = sim.magnetics.summary(
        &sim.mesh,
        &sim.dist,
        &sim.particles.disks,
        &bins,
        petsc.world(),
    )?;
    info.magnetic_energy = field.energy;
    let p = &sim.particles;
    let contact = p.unilateral.as_ref().map(|u| u.loads(p.disks.len()));
    info.particles = field
        .mean_b
        .iter()
        .enumerate()
        .map(|(id, &b)| crate::output::runinfo::ParticleSummary {
            id,
            mean_b: b,
            center: p.disks[id].center,
            velocity: p.velocity[id],
            magnetic_force: p.magnetic[id],
            contact_force: contact.as_ref().map(|f| f[id]),
            resolved_magnetic_force: p
                .resolved_magnetic
                .as_ref()
                .map(|r| r[id])
                .filter(|&r| r != p.magnetic[id]),
            magnetic_load: p.magnetic_load(id, sim.rigid_magnetic_load()),
        })
        .collect();
    info.case = opts.case_path.display().to_string();
    info.ranks = petsc.size();
    info.steps = steps;
    info.dofs.insert("magnetic".into(), sim.mesh.num_nodes());
    if let Some(f) = &sim.flow {
        info.dofs.insert("stokes".into(), f.dofs.fluid_len());
        let counts = f.counts();
        let lambdas: usize = counts.iter().map(|c| 2 * c).sum();
        info.dofs.insert("multipliers".into(), lambdas);
        info.dofs.insert("rigid".into(), 3 * counts.len());
    }
    if let Some(s) = sim.last_magnetic {
        info.ksp.insert("magnetic".into(), s);
    }
    info.magnetic_picard = (sim.picard.solves > 0).then_some(sim.picard);
    if let Some(s) = sim.last_stokes {
        info.ksp.insert("stokes".into(), s);
    }
    info.mesh = crate::output::runinfo::MeshSummary {
        nodes: sim.mesh.num_nodes(),
        cells: sim.mesh.num_cells(),
        h: sim.mesh.h,
    };
    info.phases = phases.max_over_ranks(petsc.world());
    info.versions = versions(petsc);
    if !p.disks.is_empty() {
        info.contact = Some(crate::output::runinfo::ContactSummary {
            model: p.contact,
            hard: p.unilateral.as_ref().map(|u| u.summary()),
            min_gap: p.min_gap,
            projections: p.projections,
            chains: sim.chains(),
            chain_gap: sim.chain_gap(),
            magnetic_range: sim.magnetic_range(),
            most_clustered: sim.most_clustered,
        });
    }
    info.wall_s = start.elapsed().as_secs_f64();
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
