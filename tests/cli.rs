//! The command line as a user meets it (issue: user experience): `check` on every shipped
//! case, `--dry-run`, `--help`, and a shipped case run end to end through `mpirun -n 2` whose
//! XDMF/HDF5 output meshio (Debian's python3-meshio) reads back with the solver's own values,
//! then `magsim-mpi plot` on it.
mod common;
use common::reference::reference;
use std::path::{Path, PathBuf};
use std::process::Command;

fn shipped_cases() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> =
        std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("cases"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
    v.sort();
    v
}

/// `cases/<name>` of this checkout.
fn shipped(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("cases")
        .join(name)
}

fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn check_succeeds_on_every_shipped_case_and_prints_dofs() {
    let cases = shipped_cases();
    assert!(cases.len() >= 15, "shipped cases: {}", cases.len());
    for case in cases {
        let o = common::magsim(1).arg("check").arg(&case).output().unwrap();
        let text = stdout(&o);
        assert!(
            o.status.success(),
            "{}: {}",
            case.display(),
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(text.contains("DOFs"), "{}: {text}", case.display());
        assert!(text.contains("memory"), "{text}");
    }
    // The chain case: numbers a user can check by hand (Q2 nodes, Q2/Q1 unknowns).
    let chain = shipped("chain-ma0.002.toml");
    let text = stdout(&common::magsim(1).arg("check").arg(&chain).output().unwrap());
    assert!(text.contains("55761 magnetic"), "{text}");
    assert!(text.contains("125531 Stokes"), "{text}");
    // 17 filled particles of 43 boundary points and 15 + 8 + 1 inside (3.4 h radius), 2 each.
    assert!(text.contains("2278 multipliers"), "{text}");
    assert!(text.contains("17"), "{text}");
}

#[test]
fn check_rejects_a_bad_case_with_exit_code_2() {
    let dir = tempfile::tempdir().unwrap();
    let case = common::write_case(dir.path(), "bad.toml", "[mesh]\nn = 8\n");
    let o = common::magsim(1).arg("check").arg(&case).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("bad.toml"));
}

#[test]
fn help_shows_examples_and_exit_codes() {
    let o = Command::new(common::binary())
        .arg("--help")
        .output()
        .unwrap();
    assert!(o.status.success());
    let text = stdout(&o);
    for word in [
        "Examples",
        "check",
        "plot",
        "--restart",
        "--dry-run",
        "Exit codes",
    ] {
        assert!(text.contains(word), "--help lacks {word}: {text}");
    }
}

#[test]
fn dry_run_prints_the_plan_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("never");
    let case = shipped("two-particles-theta45-coarse.toml");
    let o = common::magsim(2)
        .arg(&case)
        .arg("--output")
        .arg(&out)
        .arg("--dry-run")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = stdout(&o);
    assert!(
        text.contains("dry run") && text.contains("DOFs") && text.contains("cells per rank"),
        "{text}"
    );
    assert!(
        !out.exists(),
        "a dry run must not create the output directory"
    );
}

/// What meshio sees in `fields.xdmf`: per time step the point count, cell block type and
/// count, and the arrays' shapes, plus A of the last step.
const MESHIO_READER: &str = r#"
import json, sys, meshio
with meshio.xdmf.TimeSeriesReader(sys.argv[1]) as r:
    points, cells = r.read_points_cells()
    steps = []
    for k in range(r.num_steps):
        t, pd, cd = r.read_data(k)
        steps.append({"t": t, "shapes": {n: list(a.shape) for n, a in pd.items()}})
    last = pd["A"].tolist()
print(json.dumps({"points": list(points.shape), "cell_type": cells[0].type,
                  "cells": len(cells[0].data), "steps": steps, "A": last}))
"#;

#[test]
fn shipped_case_runs_end_to_end_opens_in_meshio_and_plots() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let case = shipped("two-particles-theta45-coarse.toml");
    let o = common::magsim(2)
        .arg(&case)
        .arg("--output")
        .arg(&out)
        .args(["--steps", "20"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        stdout(&o).contains("per step"),
        "run summary: {}",
        stdout(&o)
    );
    let o = Command::new(common::system_python())
        .arg("-c")
        .arg(MESHIO_READER)
        .arg(out.join("fields.xdmf"))
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "meshio: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let m: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let info = common::run_json(&out);
    let (nodes, cells) = (
        info["mesh"]["nodes"].as_u64().unwrap(),
        info["mesh"]["cells"].as_u64().unwrap(),
    );
    assert_eq!(m["points"], serde_json::json!([nodes, 2]));
    assert_eq!(m["cell_type"], "quad9");
    assert_eq!(m["cells"].as_u64(), Some(cells));
    let steps = m["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 2, "output every 20 steps: steps 0 and 20");
    let t = reference("cli.meshio_time");
    assert!((steps[1]["t"].as_f64().unwrap() - t.value).abs() < t.tol);
    let shapes = &steps[1]["shapes"];
    for (name, cols) in [("A", 1), ("B", 2), ("u", 2), ("p", 1), ("shear_rate", 1)] {
        let s = shapes[name]
            .as_array()
            .unwrap_or_else(|| panic!("{name} missing: {shapes}"));
        assert_eq!(s[0].as_u64(), Some(nodes), "{name}");
        assert_eq!(
            s.get(1).and_then(|c| c.as_u64()).unwrap_or(1),
            cols,
            "{name}"
        );
    }
    // meshio's A is the solver's A, value for value.
    let a = common::read_dataset(&out, "steps/20/A");
    let ma: Vec<f64> = m["A"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(a, ma);

    let o = common::magsim(1).arg("plot").arg(&out).output().unwrap();
    assert!(
        o.status.success(),
        "plot: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let files: Vec<PathBuf> = stdout(&o).lines().map(PathBuf::from).collect();
    let names: Vec<String> = files
        .iter()
        .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    for want in [
        "trajectories.png",
        "particles-step20.png",
        "field-B-step20.png",
        "field-speed-step20.png",
    ] {
        assert!(names.iter().any(|n| n == want), "{want} not in {names:?}");
    }
    for f in &files {
        assert!(f.starts_with(out.join("plots")));
        assert!(distinct_colours(f) > 100, "{} looks blank", f.display());
    }
}

/// Distinct RGB colours of a PNG (read by matplotlib): a blank or one-colour image has few.
fn distinct_colours(png: &Path) -> usize {
    let script = "import sys, numpy as np, matplotlib.image as m\n\
                  a = (m.imread(sys.argv[1])[..., :3] * 255).astype(int)\n\
                  print(len(np.unique(a.reshape(-1, 3), axis=0)))";
    let o = Command::new(common::system_python())
        .arg("-c")
        .arg(script)
        .arg(png)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).trim().parse().unwrap()
}

/// `check --explain` lists every solver option magsim reads and every PETSc prefix with its
/// defaults in code.
#[test]
fn check_explain_lists_the_solver_options_and_prefixes() {
    let case = concat!(env!("CARGO_MANIFEST_DIR"), "/cases/wire-single.toml");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_magsim-mpi"))
        .args(["check", case, "--explain"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0));
    let text = String::from_utf8_lossy(&o.stdout);
    for o in magsim::stokes::solver::SolverOptions::help() {
        assert!(text.contains(o.name), "{} missing:\n{text}", o.name);
    }
    for prefix in [
        "-magnetic_",
        "-stokes_",
        "-stokes_fluid_",
        "-stokes_ring_",
        "-stokes_patch_",
    ] {
        let line = format!("  {prefix} ");
        assert!(text.contains(&line), "{prefix} missing:\n{text}");
    }
    assert!(
        text.contains("-stokes_ksp_type fgmres -stokes_pc_type cholesky"),
        "{text}"
    );
}
