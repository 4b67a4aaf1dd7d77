//! `magsim-mpi CASE.toml [--output DIR] [--force] [-- PETSc options]`
//!
//! Start-up order: MPI → PETSc → run → PETSc finalised → MPI finalised (the lifetimes of
//! `Universe` and `Petsc` enforce it). Exit codes: 0 success, 2 bad input, 3 numerical
//! failure, 1 other errors.
use clap::Parser;
use magsim::petsc::Petsc;
use magsim::run::{run, RunOptions};
use std::path::PathBuf;

/// Direct simulation of flows with suspended paramagnetic particles (Kang et al. 2008).
#[derive(Parser, Debug)]
#[command(
    version,
    about,
    after_help = "Examples:\n  mpirun -n 2 magsim-mpi cases/cylinder-uniform.toml\n  \
                  magsim-mpi cases/wire-field.toml --output out/w --force -- -magnetic_ksp_monitor"
)]
struct Cli {
    /// Case file (TOML).
    case: PathBuf,
    /// Output directory (overrides `output.dir` of the case).
    #[arg(long)]
    output: Option<PathBuf>,
    /// Write into an existing non-empty output directory.
    #[arg(long)]
    force: bool,
    /// Stop after N time steps (overrides `time.t_end`).
    #[arg(long, value_name = "N")]
    steps: Option<usize>,
    /// PETSc options, after `--` (e.g. -magnetic_ksp_monitor -log_view).
    #[arg(last = true, allow_hyphen_values = true)]
    petsc: Vec<String>,
}

fn main() {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            std::process::exit(code);
        }
    };
    let code = run_mpi(cli);
    std::process::exit(code);
}

fn run_mpi(cli: Cli) -> i32 {
    let Some(universe) = mpi::initialize() else {
        eprintln!("magsim-mpi: MPI initialisation failed");
        return 1;
    };
    // A panic on one rank would hang the others: abort the whole job instead.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        default_hook(info);
        // SAFETY: MPI is initialised; MPI_Abort does not return.
        unsafe {
            mpi::ffi::MPI_Abort(mpi::ffi::RSMPI_COMM_WORLD, 101);
        }
    }));
    let petsc = match Petsc::initialize(&universe, &cli.petsc) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("magsim-mpi: {e}");
            return 1;
        }
    };
    init_logging(petsc.rank());
    let opts = RunOptions {
        case_path: cli.case,
        output: cli.output,
        force: cli.force,
        petsc_args: cli.petsc,
        steps: cli.steps,
    };
    let code = match run(&petsc, &opts) {
        Ok(info) => {
            if petsc.rank() == 0 {
                println!(
                    "magsim-mpi: {} steps on {} ranks in {:.3} s ({} magnetic DOFs)",
                    info.steps,
                    info.ranks,
                    info.wall_s,
                    info.dofs.get("magnetic").copied().unwrap_or(0)
                );
            }
            0
        }
        Err(e) => {
            // Rank-local errors were reported and aborted inside the run; the rest are
            // collective: rank 0 reports, every rank unwinds.
            if petsc.rank() == 0 {
                eprintln!("magsim-mpi: error: {e}");
            }
            e.exit_code()
        }
    };
    drop(petsc);
    drop(universe);
    code
}

/// `tracing` to stderr on rank 0 (level from `RUST_LOG`, default info); other ranks only warn.
fn init_logging(rank: i32) {
    let filter = if rank == 0 {
        tracing_subscriber::EnvFilter::try_from_default_env()
            .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"))
    } else {
        tracing_subscriber::EnvFilter::new("warn")
    };
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .try_init();
}
