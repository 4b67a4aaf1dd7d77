//! Generates the PETSc FFI (`petsc::sys`) with bindgen from Debian's PETSc 3.18, found through
//! pkg-config. MPI types are not generated: they come from `mpi::ffi` (rsmpi), so PETSc calls
//! take `comm.as_raw()` directly.
use std::{env, path::PathBuf};

fn main() {
    println!("cargo:rerun-if-changed=src/petsc/wrapper.h");
    println!("cargo:rerun-if-changed=build.rs");
    // The commit recorded in run.json: HEAD names the branch, the branch ref moves on commit.
    println!("cargo:rerun-if-changed=.git/HEAD");
    println!("cargo:rerun-if-changed=.git/refs/heads");
    let git = std::process::Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=MAGSIM_GIT={git}");
    let petsc = pkg_config::Config::new()
        .atleast_version("3.18")
        .probe("PETSc")
        .or_else(|_| pkg_config::Config::new().probe("petsc"))
        .expect("PETSc 3.18 not found by pkg-config: run scripts/setup (libpetsc-real3.18-dev)");
    let ompi = pkg_config::Config::new()
        .cargo_metadata(false)
        .probe("ompi")
        .expect("OpenMPI not found by pkg-config: run scripts/setup (libopenmpi-dev)");
    // MUMPS (Debian's libmumps-dev, the one PETSc is built with) is called directly too.
    println!("cargo:rustc-link-lib=dmumps");
    // libpetsc lives outside the default linker path: record it as an rpath.
    for dir in &petsc.link_paths {
        println!("cargo:rustc-link-arg=-Wl,-rpath,{}", dir.display());
    }
    let mut builder = bindgen::Builder::default()
        .header("src/petsc/wrapper.h")
        .allowlist_function("(Vec|Mat|KSP|PC|IS|ISLocalToGlobalMapping)[A-Z].*")
        .allowlist_function("Petsc(Initialize|Finalize|Initialized|Finalized)")
        .allowlist_function("Petsc(PushErrorHandler|PopErrorHandler|ReturnErrorHandler)")
        .allowlist_function("Petsc(ErrorMessage|GetVersion|GetVersionNumber)")
        .allowlist_function(
            "PetscOptions(InsertString|SetValue|ClearValue|HasName|GetReal|GetInt|GetBool|Left|Clear)",
        )
        .allowlist_function("PetscLogStage(Register|Push|Pop)|PetscLogDefaultBegin")
        .allowlist_var("PETSC_COMM_WORLD")
        // MUMPS's double-precision driver, called directly for the coupled Stokes LDLᵀ
        // (`petsc::mumps`): PETSc cannot hand MUMPS a pivot order for a distributed matrix.
        .allowlist_function("dmumps_c")
        .allowlist_type("DMUMPS_STRUC_C")
        .allowlist_type("KSPConvergedReason|InsertMode|MatAssemblyType|MatOption|NormType")
        .allowlist_type("ScatterMode|PetscCopyMode|MatReuse|PCFieldSplitSchurFactType")
        .blocklist_type("MPI_.*")
        .blocklist_type("ompi_.*")
        .newtype_enum("KSPConvergedReason")
        .rustified_enum("InsertMode|MatAssemblyType|ScatterMode|PetscCopyMode|NormType")
        .derive_default(false)
        .layout_tests(false)
        .generate_comments(false);
    for p in petsc.include_paths.iter().chain(ompi.include_paths.iter()) {
        builder = builder.clang_arg(format!("-I{}", p.display()));
    }
    let bindings = builder.generate().expect("bindgen failed on petscksp.h");
    let out = PathBuf::from(env::var("OUT_DIR").unwrap()).join("petsc_bindings.rs");
    bindings
        .write_to_file(out)
        .expect("cannot write PETSc bindings");
}
