//! Field sources as a list (issue: the magnets a lab has): the one-source `[field]` and the
//! `[[field.sources]]` form run the same scene, and a run with two sources is the sum of the
//! two one-source runs (A is linear in its Dirichlet data when no particle is present).
//!
//! Run: `cargo test --release --test magnets sources`.
use crate::common;
use std::path::Path;

const SCENE: &str = r#"
[domain]
kind = "rectangle"
x = [0.0, 1.0]
y = [0.0, 1.0]
[mesh]
nx = 32
ny = 32
"#;

fn run(dir: &Path, name: &str, field: &str, rest: &str) -> std::path::PathBuf {
    let case = common::write_case(
        dir,
        &format!("{name}.toml"),
        &format!("{SCENE}{field}{rest}"),
    );
    let out = dir.join(name);
    common::run_ok(2, &case, &out, &[]);
    out
}

const WIRE: &str = "kind = \"wire\"\nposition = [0.4, -0.25]\ncurrent = 3.0\n";
const MAGNET: &str =
    "kind = \"magnet\"\ncorners = [[1.1, 0.1], [1.4, 0.9]]\nmagnetization = [2.0, -1.0]\n";

#[test]
fn two_sources_superpose_to_1e_10() {
    let dir = tempfile::tempdir().unwrap();
    let rest = "[stokes]\nenabled = false\n";
    let both = run(
        dir.path(),
        "both",
        &format!("[[field.sources]]\n{WIRE}[[field.sources]]\n{MAGNET}"),
        rest,
    );
    let wire = run(dir.path(), "wire", &format!("[field]\n{WIRE}"), rest);
    let magnet = run(
        dir.path(),
        "magnet",
        &format!("[[field.sources]]\n{MAGNET}"),
        rest,
    );
    let a = |out: &Path| common::read_dataset(out, "steps/0/A");
    let (ab, aw, am) = (a(&both), a(&wire), a(&magnet));
    let scale = ab.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let d = ab
        .iter()
        .zip(aw.iter().zip(&am))
        .fold(0.0f64, |m, (b, (w, g))| m.max((b - w - g).abs()));
    println!(
        "A(wire + magnet) - A(wire) - A(magnet): {:.1e} of max |A| = {scale:.3e}",
        d / scale
    );
    assert!(
        scale > 0.0 && d <= 1e-10 * scale,
        "superposition off by {d:e}"
    );
}

#[test]
fn the_one_source_form_and_the_list_run_the_same_scene() {
    let dir = tempfile::tempdir().unwrap();
    let rest = "[[particles]]\ncenter = [0.4, 0.3]\nradius = 0.08\nmu_r = 3.0\n\
                [[particles]]\ncenter = [0.65, 0.45]\nradius = 0.08\nmu_r = 3.0\n\
                [time]\ndt = 0.01\nt_end = 0.03\n";
    let one = run(dir.path(), "one", &format!("[field]\n{WIRE}"), rest);
    let listed = run(
        dir.path(),
        "listed",
        &format!("[[field.sources]]\n{WIRE}"),
        rest,
    );
    let csv = |out: &Path| std::fs::read_to_string(out.join("particles.csv")).unwrap();
    let (a, b) = (csv(&one), csv(&listed));
    assert_eq!(a.lines().count(), 1 + 2 * 4, "{a}");
    // 2-rank MUMPS is not bit-reproducible: compare every number to 1e-10 of its column.
    let rows = |t: &str| -> Vec<Vec<f64>> {
        t.lines()
            .skip(1)
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect()
    };
    let (ra, rb) = (rows(&a), rows(&b));
    for c in 0..ra[0].len() {
        let scale = ra.iter().fold(0.0f64, |m, r| m.max(r[c].abs())).max(1e-300);
        for (x, y) in ra.iter().zip(&rb) {
            assert!(
                (x[c] - y[c]).abs() <= 1e-10 * scale,
                "column {c}: {x:?} vs {y:?}"
            );
        }
    }
    // The particles moved towards the wire: the scene is not trivially static.
    assert!(ra.last().unwrap()[3] != ra[1][3] || ra.last().unwrap()[2] != ra[1][2]);
}

#[test]
fn an_ac_wire_is_re_solved_every_step_with_its_time_factor() {
    // No particles, no flow: A(t_k) must be cos(2π f t_k + phase) times the DC potential, so the
    // run re-solves each step (the wall data depend on time) with the source's factor.
    let dir = tempfile::tempdir().unwrap();
    let rest = "[stokes]\nenabled = false\n[time]\ndt = 0.1\nt_end = 0.3\n";
    let ac = format!("[[field.sources]]\n{WIRE}frequency = 1.25\nphase = 0.5\n");
    let ac = run(dir.path(), "ac", &ac, rest);
    let dc = run(
        dir.path(),
        "dc",
        &format!("[field]\n{WIRE}"),
        "[stokes]\nenabled = false\n",
    );
    let a0 = common::read_dataset(&dc, "steps/0/A");
    let scale = a0.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for k in 0..=3 {
        let s = (2.0 * std::f64::consts::PI * 1.25 * 0.1 * k as f64 + 0.5).cos();
        let a = common::read_dataset(&ac, &format!("steps/{k}/A"));
        let d = a
            .iter()
            .zip(&a0)
            .fold(0.0f64, |m, (x, y)| m.max((x - s * y).abs()));
        assert!(d <= 1e-10 * scale, "step {k}: factor {s}, off by {d:e}");
    }
}
