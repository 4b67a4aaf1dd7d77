//! Every option of magsim's own solver code, read in one typed place (after the case file's
//! `[solver]` options and the command line's have entered PETSc's options database). The
//! PETSc objects' own options (`-stokes_ksp_type`, `-stokes_ring_ksp_rtol`, …) are read by
//! PETSc under each problem's prefix; [`explain`] lists both.
use super::monolithic::lag::MAX_LAG_DRIFT;
use super::monolithic::reservation::RESERVE_STEPS;
use super::ring_schur::patch::DEFAULT_MARGIN;
use crate::petsc::{KspDefaults, Petsc, PetscError, Result};

/// magsim's solver options (defaults in [`SolverOptions::default`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SolverOptions {
    /// `-stokes_reserve_pattern`: keep the coupled matrix's pattern across steps.
    pub reserve_pattern: bool,
    /// `-stokes_reserve_steps`: steps of motion ahead a moving ring point reserves.
    pub reserve_steps: usize,
    /// `-stokes_lag_max_drift`: largest drift of the collocation points since the last
    /// factorisation, in element lengths, at which a lagged solve is tried.
    pub lag_max_drift: f64,
    /// `-stokes_fixed_ordering`: factorise in the fixed nested-dissection fluid order; None:
    /// yes unless the run solves once.
    pub fixed_ordering: Option<bool>,
    /// `-stokes_ring_patch_margin`: width of the ring-Schur preconditioner's patches beyond
    /// each particle, in radii.
    pub patch_margin: f64,
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            reserve_pattern: true,
            reserve_steps: RESERVE_STEPS,
            lag_max_drift: MAX_LAG_DRIFT,
            fixed_ordering: None,
            patch_margin: DEFAULT_MARGIN,
        }
    }
}

/// One option's name, value type, default and meaning (for `magsim-mpi check --explain`).
pub struct OptionHelp {
    pub name: &'static str,
    pub value: &'static str,
    pub default: String,
    pub help: &'static str,
}

impl SolverOptions {
    /// Read from PETSc's options database; an out-of-range value is an error naming it.
    pub fn read(petsc: &Petsc<'_>) -> Result<Self> {
        let d = SolverOptions::default();
        let o = SolverOptions {
            reserve_pattern: (petsc.option_bool("-stokes_reserve_pattern")?)
                .unwrap_or(d.reserve_pattern),
            reserve_steps: (petsc.option_int("-stokes_reserve_steps")?).map_or(
                Ok(d.reserve_steps),
                |n| {
                    usize::try_from(n).map_err(|_| PetscError::InvalidOption {
                        name: "-stokes_reserve_steps",
                        message: format!("{n} is not a number of steps ≥ 0"),
                    })
                },
            )?,
            lag_max_drift: (petsc.option_real("-stokes_lag_max_drift")?).unwrap_or(d.lag_max_drift),
            fixed_ordering: petsc.option_bool("-stokes_fixed_ordering")?,
            patch_margin: (petsc.option_real("-stokes_ring_patch_margin")?)
                .unwrap_or(d.patch_margin),
        };
        if o.patch_margin.is_nan() || o.patch_margin <= 0.0 {
            return Err(PetscError::InvalidOption {
                name: "-stokes_ring_patch_margin",
                message: format!("{} is not a positive width in radii", o.patch_margin),
            });
        }
        if o.lag_max_drift.is_nan() || o.lag_max_drift < 0.0 {
            return Err(PetscError::InvalidOption {
                name: "-stokes_lag_max_drift",
                message: format!("{} is not a drift ≥ 0 in element lengths", o.lag_max_drift),
            });
        }
        Ok(o)
    }

    /// The options with their defaults and help text.
    pub fn help() -> Vec<OptionHelp> {
        let d = SolverOptions::default();
        vec![
            OptionHelp {
                name: "-stokes_reserve_pattern",
                value: "bool",
                default: d.reserve_pattern.to_string(),
                help: "monolithic: keep one matrix pattern while the ring points stay in their \
                       reserved cells, so a step refactorises numerically only",
            },
            OptionHelp {
                name: "-stokes_reserve_steps",
                value: "integer ≥ 0",
                default: d.reserve_steps.to_string(),
                help: "monolithic: a moving ring point also reserves the cells along its way in \
                       this many steps (at its last speed), so fast particles keep a pattern",
            },
            OptionHelp {
                name: "-stokes_lag_max_drift",
                value: "real",
                default: d.lag_max_drift.to_string(),
                help: "monolithic: try the last factorisation as the preconditioner while the \
                       collocation points have drifted less than this many element lengths",
            },
            OptionHelp {
                name: "-stokes_fixed_ordering",
                value: "bool",
                default: "true unless the run solves once".into(),
                help: "monolithic: factorise in a nested-dissection order of the fluid unknowns \
                       made once per run (false: PETSc's MUMPS orders each pattern)",
            },
            OptionHelp {
                name: "-stokes_ring_patch_margin",
                value: "real > 0",
                default: d.patch_margin.to_string(),
                help: "ring-schur: width of the local Stokes patches that precondition the \
                       multiplier CG, in radii beyond each particle",
            },
            OptionHelp {
                name: "-magnetic_guess_history",
                value: "integer",
                default: crate::magnetics::scalar::GUESS_HISTORY.to_string(),
                help: "magnetics: earlier potentials whose span gives the initial guess \
                       (read with the magnetic system, `magnetics::scalar`)",
            },
        ]
    }
}

/// The text of `magsim-mpi check --explain`: magsim's options, then each PETSc solver's
/// prefix with its defaults (every one overridable on the command line after `--`).
pub fn explain() -> String {
    let mut s =
        String::from("magsim solver options (after `--`, or in the case's [solver] table):\n");
    for o in SolverOptions::help() {
        s += &format!(
            "  {:<28} {:<9} default {}\n      {}\n",
            o.name, o.value, o.default, o.help
        );
    }
    s += "\nPETSc solvers (any KSP/PC/MUMPS option under the prefix, e.g. -stokes_ksp_monitor):\n";
    for (prefix, what, d) in prefixes() {
        s += &format!(
            "  -{prefix:<16} {what}\n      default -{prefix}ksp_type {} -{prefix}pc_type {}{} \
             -{prefix}ksp_rtol {:e} -{prefix}ksp_max_it {}\n",
            d.ksp_type,
            d.pc_type,
            d.factor_solver.map_or(String::new(), |f| format!(
                " -{prefix}pc_factor_mat_solver_type {f}"
            )),
            d.rtol,
            d.max_it,
        );
    }
    s
}

/// The PETSc solvers of a run: prefix, what it solves, its defaults in code.
fn prefixes() -> Vec<(&'static str, &'static str, KspDefaults)> {
    use super::monolithic;
    use super::ring_schur::{self, fluid, patch};
    vec![
        (
            crate::magnetics::problem::PREFIX,
            "magnetostatics for A (eq. 12)",
            crate::magnetics::problem::defaults(),
        ),
        (
            monolithic::PREFIX,
            "coupled Stokes system, monolithic (eqs. 33-35)",
            monolithic::defaults(),
        ),
        (
            fluid::FLUID_PREFIX,
            "ring-schur: the fixed fluid operator [A B^T; B 0]",
            fluid::fluid_defaults(),
        ),
        (
            ring_schur::RING_PREFIX,
            "ring-schur: CG on the multipliers",
            ring_schur::ring_defaults(),
        ),
        (
            patch::PATCH_PREFIX,
            "ring-schur: the patch factorisations",
            patch::patch_defaults(),
        ),
    ]
}
