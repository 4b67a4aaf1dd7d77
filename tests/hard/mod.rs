//! Helpers of the hard-case tests (`tests/hard_cases_*.rs`): running a case on some ranks,
//! reading particles.csv and contacts.csv back, and the sanity checks every hard run must pass
//! (finite values, particles inside the domain, gaps ≥ 0).
use crate::common;
use std::path::Path;
use std::process::Output;

pub fn num(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// `[1.234e-5, ...]` with `digits` after the point.
pub fn sci(v: &[f64], digits: usize) -> String {
    let items: Vec<String> = v.iter().map(|x| format!("{x:.digits$e}")).collect();
    format!("[{}]", items.join(", "))
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `magsim-mpi case --output out --force [--steps N] [-- petsc...]` on `ranks` ranks.
pub fn launch(
    ranks: usize,
    case: &Path,
    out: &Path,
    steps: Option<usize>,
    petsc: &[&str],
) -> Output {
    let mut cmd = common::magsim(ranks);
    cmd.arg(case).arg("--output").arg(out).arg("--force");
    if let Some(n) = steps {
        cmd.args(["--steps", &n.to_string()]);
    }
    if !petsc.is_empty() {
        cmd.arg("--").args(petsc);
    }
    cmd.output().expect("spawn magsim-mpi")
}

/// Write the case `name`.toml, run it and return run.json (panics unless it succeeded).
pub fn run(
    dir: &Path,
    name: &str,
    text: &str,
    ranks: usize,
    steps: Option<usize>,
) -> serde_json::Value {
    let case = common::write_case(dir, &format!("{name}.toml"), text);
    let out = dir.join(name);
    let o = launch(ranks, &case, &out, steps, &[]);
    assert!(
        o.status.success(),
        "{name} failed on {ranks} rank(s) (exit {:?}):\n{}",
        o.status.code(),
        stderr(&o)
    );
    common::run_json(&out)
}

/// Rows of `particles.csv` as numbers (header checked).
pub fn tracks(out: &Path) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(out.join("particles.csv")).expect("particles.csv");
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("step,t,id,x,y,theta,u,v,omega,fx,fy,torque")
    );
    lines
        .map(|l| l.split(',').map(|v| v.parse().expect("number")).collect())
        .collect()
}

/// The `gap` column of `contacts.csv`.
pub fn gaps(out: &Path) -> Vec<f64> {
    let text = std::fs::read_to_string(out.join("contacts.csv")).expect("contacts.csv");
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("step,t,gap,chains"));
    lines
        .map(|l| l.split(',').nth(2).unwrap().parse().expect("number"))
        .collect()
}

#[derive(Clone, Copy)]
#[allow(dead_code)] // each hard-case crate builds one of the two kinds
pub enum Domain {
    Circle { center: [f64; 2], radius: f64 },
    Rect { x: [f64; 2], y: [f64; 2] },
}

impl Domain {
    /// Gap between a disk (centre `p`, radius `a`) and the wall, with the outward wall normal
    /// at the nearest wall point (negative gap: the disk crosses the wall).
    pub fn wall_gap(&self, p: [f64; 2], a: f64) -> (f64, [f64; 2]) {
        match *self {
            Domain::Circle { center, radius } => {
                let d = [p[0] - center[0], p[1] - center[1]];
                let r = d[0].hypot(d[1]);
                (radius - r - a, [d[0] / r, d[1] / r])
            }
            Domain::Rect { x, y } => [
                (p[0] - a - x[0], [-1.0, 0.0]),
                (x[1] - p[0] - a, [1.0, 0.0]),
                (p[1] - a - y[0], [0.0, -1.0]),
                (y[1] - p[1] - a, [0.0, 1.0]),
            ]
            .into_iter()
            .min_by(|u, v| u.0.total_cmp(&v.0))
            .unwrap(),
        }
    }
}

/// Every value of particles.csv finite, every particle inside the domain at every step,
/// every gap of contacts.csv finite and ≥ 0. Returns (rows, smallest wall clearance, smallest
/// contacts.csv gap).
pub fn assert_sane(out: &Path, domain: Domain, radii: &[f64]) -> (Vec<Vec<f64>>, f64, f64) {
    let rows = tracks(out);
    assert!(!rows.is_empty(), "particles.csv has no rows");
    let mut clearance = f64::INFINITY;
    for r in &rows {
        assert!(r.iter().all(|v| v.is_finite()), "non-finite row {r:?}");
        let a = radii[r[2] as usize];
        clearance = clearance.min(domain.wall_gap([r[3], r[4]], a).0);
    }
    assert!(
        clearance >= 0.0,
        "a particle crosses the wall: clearance {clearance:e}"
    );
    let g = gaps(out);
    assert!(
        g.iter().all(|v| v.is_finite() && *v >= 0.0),
        "contacts.csv gaps {g:?}"
    );
    let min_gap = g.iter().copied().fold(f64::INFINITY, f64::min);
    (rows, clearance, min_gap)
}
