//! Helpers for tests that run the real `magsim-mpi` binary, under `mpirun` when ranks > 1.
#![allow(dead_code)]
pub mod reference;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A shipped chain case (`cases/chain-ma*.toml`, n = 136) on the coarse mesh n = 80 (4
/// elements per diameter), its held gap g* = `contact.min_gap` doubled to 0.1 a with the
/// element length: at h = 0.5 a, 0.05 a let the chain's zig-zag grow (exit 3 at step 30).
pub fn coarse_chain_text(text: &str) -> String {
    assert!(text.contains("n = 136") && text.contains("min_gap = 0.00125"));
    text.replace("n = 136", "n = 80")
        .replace("min_gap = 0.00125", "min_gap = 0.0025")
}

/// Path of the built binary.
pub fn binary() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_magsim-mpi"))
}

/// A command running `magsim-mpi` on `ranks` ranks (no mpirun for one rank: singleton MPI).
pub fn magsim(ranks: usize) -> Command {
    let mut cmd = if ranks == 1 {
        Command::new(binary())
    } else {
        let mut c = Command::new("mpirun");
        c.args([
            "-n",
            &ranks.to_string(),
            "--oversubscribe",
            "--bind-to",
            "none",
        ])
        .args(["--mca", "mpi_yield_when_idle", "1"])
        .arg(binary());
        c
    };
    cmd.env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .env("OMP_NUM_THREADS", "1");
    cmd
}

/// Run `magsim-mpi case --output out --force [-- petsc...]` on `ranks` ranks.
pub fn run_case(ranks: usize, case: &Path, out: &Path, petsc: &[&str]) -> Output {
    let mut cmd = magsim(ranks);
    cmd.arg(case).arg("--output").arg(out).arg("--force");
    if !petsc.is_empty() {
        cmd.arg("--").args(petsc);
    }
    cmd.output().expect("spawn magsim-mpi")
}

/// Like [`run_case`] but panics with the output unless the run succeeded.
pub fn run_ok(ranks: usize, case: &Path, out: &Path, petsc: &[&str]) {
    let o = run_case(ranks, case, out, petsc);
    assert!(
        o.status.success(),
        "magsim-mpi failed on {ranks} ranks: {}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Write `text` as `name` in `dir`, returning the path.
pub fn write_case(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write case");
    p
}

/// `run.json` of an output directory.
pub fn run_json(out: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(out.join("run.json")).expect("run.json");
    serde_json::from_str(&text).expect("valid JSON")
}

/// A 1-D dataset of `fields.h5`.
pub fn read_dataset(out: &Path, name: &str) -> Vec<f64> {
    let f = hdf5::File::open(out.join("fields.h5")).expect("open fields.h5");
    f.dataset(name)
        .expect(name)
        .read_raw::<f64>()
        .expect("read")
}

/// The permeable-cylinder scene: circle R = 20, particle a = 1, mu_r = 2, uniform B0 = (1, 0).
pub fn cylinder_case(n: usize) -> String {
    format!(
        r#"
[domain]
kind = "circle"
center = [0.0, 0.0]
radius = 20.0
[mesh]
n = {n}
[field]
kind = "uniform"
b0 = [1.0, 0.0]
[[particles]]
center = [0.0, 0.0]
radius = 1.0
mu_r = 2.0
[stokes]
enabled = false
"#
    )
}

/// A 1-D integer dataset of `fields.h5`.
pub fn read_dataset_i32(out: &Path, name: &str) -> Vec<i32> {
    let f = hdf5::File::open(out.join("fields.h5")).expect("open fields.h5");
    f.dataset(name)
        .expect(name)
        .read_raw::<i32>()
        .expect("read")
}

/// A JSON array of numbers (from `run.json`).
/// The paper's fixed-mesh scheme (§3): the rigid ring, the body force of eq. (33), μ_r sampled
/// at the quadrature points (eq. 6), as ([stokes] keys, [mesh] keys).
pub const PAPER_SCHEME: (&str, &str) = (
    "constraint = \"ring\"\nmagnetic_load = \"volume\"\n",
    "permeability = \"sampled\"\n",
);

/// `text` with `scheme`'s keys in its [stokes] and [mesh] tables (added if missing).
pub fn with_scheme(text: &str, scheme: (&str, &str)) -> String {
    let mut text = text.to_string();
    for (head, keys) in [("[stokes]\n", scheme.0), ("[mesh]\n", scheme.1)] {
        text = match text.contains(head) {
            true => text.replacen(head, &format!("{head}{keys}"), 1),
            false => format!("{text}\n{head}{keys}"),
        };
    }
    text
}

/// The power of the magnetic forcing in the last solve (run.json): the body force's
/// `magnetic_power` (eq. 33 with v = u) plus each particle's rigid-row `magnetic_load` ·
/// (U, V, ω), plus what the nodes of filled particles take of the spread load beyond that.
/// Either part may be zero, depending on `stokes.magnetic_load` and `stokes.constraint`.
pub fn magnetic_forcing_power(info: &serde_json::Value) -> f64 {
    let d = &info["diagnostics"];
    // The body force's power, and the part of the load spread over filled particles that
    // their non-rigid nodes take beyond F·U + τω.
    let body = d["magnetic_power"].as_f64().unwrap() + d["spread_power"].as_f64().unwrap();
    let particles = info["particles"].as_array().unwrap();
    let rigid: f64 = particles
        .iter()
        .map(|p| {
            let (l, v) = (f64s(&p["magnetic_load"]), f64s(&p["velocity"]));
            l[0] * v[0] + l[1] * v[1] + l[2] * v[2]
        })
        .sum();
    body + rigid
}

pub fn f64s(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

/// The exact coupled benchmark: circular cavity R = 4, particle a = 1 (permeability `mu_r`) at
/// the centre, a wire I = 1 at d = 6 with its images in the cylinder (`field.images`).
pub fn exact_benchmark(mu_r: f64, n: usize) -> String {
    format!(
        r#"
[domain]
kind = "circle"
center = [0.0, 0.0]
radius = 4.0
[mesh]
n = {n}
[field]
kind = "wire"
position = [6.0, 0.0]
current = 1.0
images = true
[[particles]]
center = [0.0, 0.0]
radius = 1.0
mu_r = {mu_r}
"#
    )
}

/// The Python that has Debian's python3-meshio/h5py/numpy (installed by `scripts/setup`):
/// `/usr/bin/python3`, not a `python3` of another installation earlier on PATH (pyenv).
pub fn system_python() -> &'static str {
    if Path::new("/usr/bin/python3").exists() {
        "/usr/bin/python3"
    } else {
        "python3"
    }
}
