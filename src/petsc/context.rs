//! PETSc start-up and shutdown, encoded in lifetimes.
//!
//! Order (see NOTES): rsmpi initialise → `PETSC_COMM_WORLD` = world → `PetscInitialize` → …
//! → every PETSc object dropped → `PetscFinalize` → MPI universe dropped. [`Petsc`] borrows the
//! [`mpi::environment::Universe`], and every PETSc owner borrows the [`Petsc`], so the compiler
//! enforces that order.
use super::error::Result;
use super::sys;
use crate::petsc_call;
use mpi::environment::Universe;
use mpi::raw::AsRaw;
use mpi::topology::{Communicator, SimpleCommunicator};
use std::ffi::CString;
use std::marker::PhantomData;

/// An initialised PETSc on the world communicator; finalised on drop.
pub struct Petsc<'u> {
    world: SimpleCommunicator,
    _universe: PhantomData<&'u Universe>,
}

impl<'u> Petsc<'u> {
    /// Initialise PETSc on `universe`'s world with command-line options `args` (so options
    /// read only at start-up, such as `-log_view`, work). Case-file options are inserted
    /// afterwards with [`Petsc::insert_options`], followed again by `args`, so the command
    /// line wins.
    pub fn initialize(universe: &'u Universe, args: &[String]) -> Result<Self> {
        let world = universe.world();
        let owned: Vec<CString> = std::iter::once("magsim-mpi".to_string())
            .chain(args.iter().cloned())
            .map(|a| CString::new(a).map_err(|_| super::PetscError::Nul("argument")))
            .collect::<Result<_>>()?;
        let mut ptrs: Vec<*mut std::os::raw::c_char> = owned
            .iter()
            .map(|c| c.as_ptr() as *mut std::os::raw::c_char)
            .chain(std::iter::once(std::ptr::null_mut()))
            .collect();
        let mut argc = owned.len() as std::os::raw::c_int;
        let mut argv = ptrs.as_mut_ptr();
        // SAFETY: PETSC_COMM_WORLD must be set before PetscInitialize; argv outlives the call.
        unsafe {
            sys::PETSC_COMM_WORLD = world.as_raw();
        }
        petsc_call!(PetscInitialize(
            &mut argc,
            &mut argv,
            std::ptr::null(),
            std::ptr::null()
        ))?;
        // Return errors to the caller on every rank instead of PETSc's default handler (which
        // makes non-zero ranks sleep and exit(0) on a parallel error).
        petsc_call!(PetscPushErrorHandler(
            Some(sys::PetscReturnErrorHandler),
            std::ptr::null_mut()
        ))?;
        Ok(Petsc {
            world,
            _universe: PhantomData,
        })
    }

    /// The world communicator PETSc runs on.
    pub fn world(&self) -> &SimpleCommunicator {
        &self.world
    }

    /// This process's rank in the world.
    pub fn rank(&self) -> i32 {
        self.world.rank()
    }

    /// Number of ranks.
    pub fn size(&self) -> i32 {
        self.world.size()
    }

    /// Insert options into PETSc's database; a later insertion of the same option wins.
    pub fn insert_options(&self, options: &str) -> Result<()> {
        let c = CString::new(options).map_err(|_| super::PetscError::Nul("options"))?;
        petsc_call!(PetscOptionsInsertString(std::ptr::null_mut(), c.as_ptr()))
    }

    /// Set `name` (e.g. "-stokes_mat_mumps_icntl_7") to `value` unless the case file or the
    /// command line already did: a default in code that the user can override.
    pub fn default_option(&self, name: &str, value: &str) -> Result<()> {
        let n = CString::new(name).map_err(|_| super::PetscError::Nul("option name"))?;
        let v = CString::new(value).map_err(|_| super::PetscError::Nul("option value"))?;
        let mut set = sys::PetscBool_PETSC_FALSE;
        petsc_call!(PetscOptionsHasName(
            std::ptr::null_mut(),
            std::ptr::null(),
            n.as_ptr(),
            &mut set
        ))?;
        if set == sys::PetscBool_PETSC_TRUE {
            return Ok(());
        }
        petsc_call!(PetscOptionsSetValue(
            std::ptr::null_mut(),
            n.as_ptr(),
            v.as_ptr()
        ))
    }

    /// The value of a real option (e.g. "-stokes_ring_patch_margin"), if the case file or the
    /// command line set it.
    pub fn option_real(&self, name: &str) -> Result<Option<f64>> {
        option_value(name, sys::PetscOptionsGetReal, "PetscOptionsGetReal")
    }

    /// The value of an integer option (e.g. "-stokes_reserve_steps 10"), if set.
    pub fn option_int(&self, name: &str) -> Result<Option<i64>> {
        let v = option_value(name, sys::PetscOptionsGetInt, "PetscOptionsGetInt")?;
        Ok(v.map(i64::from))
    }

    /// The value of a boolean option (e.g. "-stokes_reserve_pattern false"), if set.
    pub fn option_bool(&self, name: &str) -> Result<Option<bool>> {
        let v = option_value(name, sys::PetscOptionsGetBool, "PetscOptionsGetBool")?;
        Ok(v.map(|b| b == sys::PetscBool_PETSC_TRUE))
    }

    /// PETSc's version string, e.g. "PETSc Release Version 3.18.5, ...".
    pub fn version(&self) -> String {
        let mut buf = vec![0 as std::os::raw::c_char; 256];
        if petsc_call!(PetscGetVersion(buf.as_mut_ptr(), buf.len())).is_err() {
            return "unknown".into();
        }
        // SAFETY: PetscGetVersion NUL-terminates within the buffer.
        unsafe { std::ffi::CStr::from_ptr(buf.as_ptr()) }
            .to_string_lossy()
            .into_owned()
    }
}

impl Drop for Petsc<'_> {
    fn drop(&mut self) {
        // SAFETY: all PETSc objects borrow `self` and are therefore already destroyed.
        unsafe {
            sys::PetscFinalize();
        }
    }
}

/// Prefix every option of a PETSc option string with `prefix`: `-ksp_type cg` with prefix
/// `magnetic_` becomes `-magnetic_ksp_type cg`. Values (including negative numbers) are kept,
/// and a double-quoted value is one token, kept verbatim with its spaces (PETSc's option
/// tokenizer groups double-quoted text the same way).
pub fn prefix_options(options: &str, prefix: &str) -> String {
    option_tokens(options)
        .into_iter()
        .map(|tok| match tok.strip_prefix('-') {
            Some(rest) if rest.starts_with(|c: char| c.is_ascii_alphabetic()) => {
                format!("-{prefix}{rest}")
            }
            _ => tok.to_string(),
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// Split at whitespace outside double quotes; the quotes stay part of their token.
fn option_tokens(options: &str) -> Vec<&str> {
    let mut tokens = Vec::new();
    let mut start = None;
    let mut quoted = false;
    for (i, c) in options.char_indices() {
        if c == '"' {
            quoted = !quoted;
        }
        if c.is_whitespace() && !quoted {
            if let Some(s) = start.take() {
                tokens.push(&options[s..i]);
            }
        } else if start.is_none() {
            start = Some(i);
        }
    }
    if let Some(s) = start {
        tokens.push(&options[s..]);
    }
    tokens
}

/// PETSc's `PetscOptionsGet*` for one value type.
type OptionGetter<T> = unsafe extern "C" fn(
    sys::PetscOptions,
    *const std::os::raw::c_char,
    *const std::os::raw::c_char,
    *mut T,
    *mut sys::PetscBool,
) -> sys::PetscErrorCode;

/// Look `name` up in the global options database with `get` (`call` names it in errors).
fn option_value<T: Default>(
    name: &str,
    get: OptionGetter<T>,
    call: &'static str,
) -> Result<Option<T>> {
    let n = CString::new(name).map_err(|_| super::PetscError::Nul("option name"))?;
    let mut set = sys::PetscBool_PETSC_FALSE;
    let mut value = T::default();
    // SAFETY: the global database (null), no prefix, a NUL-terminated name and two live
    // out-pointers, as every PetscOptionsGet* takes them.
    let code = unsafe {
        get(
            std::ptr::null_mut(),
            std::ptr::null(),
            n.as_ptr(),
            &mut value,
            &mut set,
        )
    };
    super::error::check(code, call)?;
    Ok((set == sys::PetscBool_PETSC_TRUE).then_some(value))
}

#[cfg(test)]
mod tests {
    use super::prefix_options;

    #[test]
    fn prefixes_options_but_not_values() {
        assert_eq!(
            prefix_options("-ksp_type cg  -ksp_rtol 1e-10 -x -1.5", "magnetic_"),
            "-magnetic_ksp_type cg -magnetic_ksp_rtol 1e-10 -magnetic_x -1.5"
        );
    }

    #[test]
    fn quoted_values_keep_their_spaces() {
        assert_eq!(
            prefix_options(
                "-ksp_view \"ascii:/tmp/my run/ksp.txt\"  -ksp_monitor\t-pc_type  lu",
                "stokes_"
            ),
            "-stokes_ksp_view \"ascii:/tmp/my run/ksp.txt\" -stokes_ksp_monitor -stokes_pc_type lu"
        );
        // An unterminated quote runs to the end instead of being split.
        assert_eq!(prefix_options("-a \"x -b", "p_"), "-p_a \"x -b");
    }
}
