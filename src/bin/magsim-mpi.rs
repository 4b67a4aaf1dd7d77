//! `magsim-mpi CASE.toml [--output DIR] [--force] [--steps N] [--max-wall-time T] [--dry-run]
//! [-- PETSc options]`,
//! `magsim-mpi check CASE.toml`, `magsim-mpi plot OUTDIR`.
//!
//! Start-up order: MPI → PETSc → run → PETSc finalised → MPI finalised (the lifetimes of
//! `Universe` and `Petsc` enforce it). Exit codes: 0 success, 2 bad input, 3 numerical
//! failure, 4 stopped early (signal or wall time) with a checkpoint, 1 other errors.
use clap::{Args, Parser, Subcommand};
use magsim::petsc::Petsc;
use magsim::run::{run, RunOptions};
use std::path::PathBuf;

/// Direct simulation of flows with suspended paramagnetic particles (Kang et al. 2008).
#[derive(Parser, Debug)]
#[command(
    version,
    about,
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true,
    after_help = "Examples:\n  \
        mpirun -n 2 magsim-mpi cases/chain-ma0.002.toml\n  \
        magsim-mpi check cases/chain-ma0.002.toml\n  \
        mpirun -n 2 magsim-mpi cases/wire-single.toml --output out/w --force -- -stokes_ksp_monitor -log_view\n  \
        magsim-mpi plot out/w\n\n\
        Exit codes: 0 success, 2 bad input (case file, command line, PETSc options),\n\
        3 numerical failure (divergence, NaN, blow-up; the last good state is kept),\n\
        4 stopped early by SIGUSR1/SIGUSR2/SIGTERM/SIGINT or --max-wall-time, with a\n\
        checkpoint to continue from with --restart; 1 other."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Validate a case and print what it will compute (mesh, DOFs, particles, memory).
    Check {
        /// Case file (TOML).
        case: PathBuf,
        /// Ranks to estimate the memory for.
        #[arg(long, default_value_t = 1)]
        ranks: usize,
        /// Also list every solver option (magsim's and each PETSc prefix's) with its default.
        #[arg(long)]
        explain: bool,
    },
    /// Draw a finished run's trajectories, particles and fields as PNG files.
    Plot {
        /// Output directory of a run.
        outdir: PathBuf,
        /// Where to write the pictures (default OUTDIR/plots).
        #[arg(long)]
        output: Option<PathBuf>,
        /// Snapshot times (default: first and last output step).
        #[arg(long, value_delimiter = ',')]
        times: Option<Vec<f64>>,
    },
}

#[derive(Args, Debug)]
struct RunArgs {
    /// Case file (TOML).
    #[arg(required = true)]
    case: Option<PathBuf>,
    /// Output directory (overrides `output.dir` of the case).
    #[arg(long)]
    output: Option<PathBuf>,
    /// Write into an existing non-empty output directory.
    #[arg(long)]
    force: bool,
    /// Stop after N time steps (overrides `time.t_end`).
    #[arg(long, value_name = "N")]
    steps: Option<usize>,
    /// Stop at a step boundary with a checkpoint before the run has taken this long: seconds,
    /// [HH:]MM:SS or D-HH[:MM[:SS]] (exit code 4; continue with --restart). SIGUSR1 stops at
    /// the end of the current step.
    #[arg(long, value_name = "T", value_parser = magsim::run::stop::parse_wall_time)]
    max_wall_time: Option<std::time::Duration>,
    /// Set everything up (options, mesh, partition, unknowns), print the plan, solve nothing.
    #[arg(long)]
    dry_run: bool,
    /// Continue the run in the output directory from its newest checkpoint
    /// (`output.checkpoint_every`); rows after it are cut, none duplicated.
    #[arg(long, conflicts_with = "force")]
    restart: bool,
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
    let code = match cli.command {
        Some(Command::Check {
            case,
            ranks,
            explain,
        }) => check(&case, ranks, explain),
        Some(Command::Plot {
            outdir,
            output,
            times,
        }) => plot(&outdir, output, times),
        None => run_mpi(cli.run),
    };
    std::process::exit(code);
}

/// `magsim-mpi check`: no MPI, no PETSc; exit code 2 on a bad case.
fn check(case: &std::path::Path, ranks: usize, explain: bool) -> i32 {
    match magsim::case::Case::from_file(case) {
        Ok(c) => {
            let mut text = format!("{}: valid\n", case.display());
            text += &format!("{}\n", magsim::run::plan::Plan::of(&c, ranks.max(1), None));
            if explain {
                text += &format!("\n{}\n", magsim::stokes::solver::options::explain());
            }
            // A reader that stops early (`| head`) closes the pipe: not an error of the case.
            let _ = std::io::Write::write_all(&mut std::io::stdout().lock(), text.as_bytes());
            0
        }
        Err(e) => {
            eprintln!("magsim-mpi: error: {e}");
            2
        }
    }
}

/// `magsim-mpi plot`: exit code 2 when the directory is not a readable run.
fn plot(outdir: &std::path::Path, output: Option<PathBuf>, times: Option<Vec<f64>>) -> i32 {
    let dir = output.unwrap_or_else(|| outdir.join("plots"));
    let opts = magsim::plot::PlotOptions { times };
    match magsim::plot::plot_run(outdir, &dir, &opts) {
        Ok(files) => {
            for f in files {
                println!("{}", f.display());
            }
            0
        }
        Err(e) => {
            eprintln!("magsim-mpi: error: {e}");
            2
        }
    }
}

fn run_mpi(cli: RunArgs) -> i32 {
    let Some(universe) = mpi::initialize() else {
        eprintln!("magsim-mpi: MPI initialisation failed");
        return 1;
    };
    // A panic on one rank would hang the others: abort the whole job instead.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        default_hook(info);
        magsim::ffi::mpi_abort::abort_job(101);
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
        case_path: cli.case.expect("required by clap"),
        dry_run: cli.dry_run,
        restart: cli.restart,
        output: cli.output,
        force: cli.force,
        petsc_args: cli.petsc,
        steps: cli.steps,
        max_wall_time: cli.max_wall_time,
    };
    let code = match run(&petsc, &opts) {
        Ok(info) => {
            if petsc.rank() == 0 && !opts.dry_run {
                println!("{}", info.report());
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
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .try_init();
}
