//! Rank-independence matrix: four short scenes (a wire and one particle, two particles in a
//! uniform field, the 17-particle chain, 50 particles in a square cavity) run on 1, 2, 3 and 4
//! ranks (4 is oversubscribed on small machines: this checks correctness, not speed) give the
//! same `particles.csv` and the same nodal A and u of the last output step in `fields.h5` as
//! on 1 rank, to 1e-10 relative. METIS partitions the mesh differently for every rank count, so
//! assembly and reduction orders, the AMG hierarchy and the MUMPS pivoting all change; the
//! answer must not.
//!
//! Solver settings. With the defaults (magnetic CG + BoomerAMG at rtol 1e-12, Stokes GMRES +
//! lagged MUMPS LU at rtol 1e-12) the runs differ by up to 9e-9: not 1e-10. The magnetic
//! tolerance is what matters; the Stokes one changes nothing (its monitored true residual is
//! already 1e-14 to 1e-16 of ‖b‖ in these short runs, where the LU is fresh most steps). Measured
//! on 2 busy cores, max over 2, 3 and 4 ranks, steps as in `scenes()`; rerun any row with
//! `PARALLEL_MATRIX_PETSC="OPTIONS" cargo test --release --test parallel_matrix -- --nocapture`:
//!
//! ```text
//! options (after --)                particles.csv (scaled)           nodal u, last step
//!                                   wire    pair    chain   many     wire    pair    chain   many
//! (defaults)                        5.4e-10 9.2e-9  1.4e-9  1.4e-9   2.3e-9  4.3e-9  4.4e-10 2.3e-9
//! -stokes_ksp_rtol 1e-14            the same as the defaults, to 2 digits
//! -magnetic_ksp_rtol 1e-13          9.8e-11 6.3e-10 2.6e-10 3.4e-10  3.5e-10 3.3e-10 8.7e-11 3.4e-10
//! -magnetic_ksp_rtol 1e-14          6.1e-12 4.9e-11 1.6e-11 3.7e-11  2.4e-11 3.3e-11 1.7e-11 2.9e-11
//!   with -stokes_ksp_type preonly   6.1e-12 4.9e-11 2.5e-11 3.7e-11  2.4e-11 3.7e-11 2.8e-11 3.4e-11
//! -magnetic_ksp_rtol 1e-15 (used)   2.7e-12 2.7e-11 8.6e-12 1.1e-11  4.6e-12 3.4e-11 1.1e-11 1.8e-11
//! ```
//!
//! With the projected initial guess (`magnetics::guess`, the default)
//! at 1e-15 the pair's scaled torque on 4 ranks differs by 1.1e-10 (3.9e-11 with
//! `-magnetic_guess_history 0`; every other cell within 2.0e-11 of the plain warm start's): the
//! guess is a combination whose coefficients are dot products rounded differently on each
//! rank count, so CG takes another path to the same tolerance. Like the tolerance, the guess
//! is a solver setting, not a partition effect, so the test takes it out of the comparison too
//! (`-magnetic_guess_history 0`); the default path's rank agreement is checked by
//! `tests/applications.rs` (1 against 2 ranks over 100 steps of the breaking chain).
//!
//! Nodal A differs by at most 1.3e-12 with the defaults and 2e-14 from 1e-14 on. 1e-14 is
//! enough, 1e-15 leaves a margin of 3 (CG + BoomerAMG still converges, in 10–14 iterations);
//! what remains in u (3e-11 on the pair) does not shrink with the Stokes tolerance either. It is
//! noise, not a partition effect: two identical 3-rank runs of the pair differ by 2.4e-11 in u
//! (and 3e-10 in the plain torque column) after 3 steps. Parallel runs are not bitwise
//! reproducible: at step 0 on 2 ranks A is bitwise equal between runs but u differs by 2e-14
//! (the parallel Stokes assembly or MUMPS), and the steps amplify it; 1-rank runs are bitwise
//! equal.
//!
//! Scaling of `particles.csv`. Every column is compared relative to its largest magnitude in
//! the 1-rank run, but for quantities that vanish in the continuum that scale is itself
//! discretisation error: the magnetic torque on a circular, isotropic particle is exactly zero
//! (rotating the disk about its centre does not change the field energy), so the `torque`
//! column is only 5e-4 to 7e-2 of F a, the sum it comes from cancels that much, and solver
//! error and round-off of 1e-13 to 1e-12 absolute show up as 1e-9 relative to the column
//! (defaults: up to 3e-7; with 1e-15: up to 4e-9 on the wire, 4e-10 on the pair). The scales
//! are therefore floored by the natural ones: (x, y), (u, v) and (fx, fy) share one scale per
//! pair, ω is floored by V/a, θ by V t/a and the torque by F a (V, F the largest speed and
//! force, a the radius). The table printed also shows the plain column-max comparison.
//!
//! Runtime: 16 runs, 60–120 s on two busy cores (4 ranks oversubscribed).
mod common;
use std::path::Path;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const RANKS: [usize; 4] = [1, 2, 3, 4];
/// The setting that reaches the required agreement (`parallel_matrix.ranks_agreement` of
/// tests/reference.toml; see the module comment for what the defaults give).
const PETSC: &str = "-magnetic_ksp_rtol 1e-15 -magnetic_guess_history 0";
/// Environment variable replacing [`PETSC`] (whitespace-separated; empty = the defaults), to
/// measure other settings: `PARALLEL_MATRIX_PETSC= cargo test --release --test parallel_matrix
/// -- --nocapture` prints the table for the defaults (and fails).
const PETSC_ENV: &str = "PARALLEL_MATRIX_PETSC";

fn petsc_options() -> Vec<String> {
    let opts = std::env::var(PETSC_ENV).unwrap_or_else(|_| PETSC.to_string());
    opts.split_whitespace().map(String::from).collect()
}

/// One scene of the matrix: case text, number of time steps, particle radius (all equal).
struct Scene {
    name: &'static str,
    text: String,
    steps: usize,
    radius: f64,
}

/// A shipped case with `edits` applied; every edited text must occur in the file.
fn shipped(file: &str, edits: &[(&str, &str)]) -> String {
    let mut text = std::fs::read_to_string(Path::new(ROOT).join("cases").join(file)).unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "{file}: `{from}` not found");
        text = text.replace(from, to);
    }
    text
}

/// 50 particles (a = 0.025, 4 elements per diameter) on a 10 × 5 lattice in the unit square,
/// jittered by a fixed integer formula: centre distances ≥ 0.07 (gaps ≥ 0.02 > contact range),
/// wall gaps ≥ 0.01. Uniform horizontal field.
fn fifty_particles() -> String {
    let mut text = String::from(
        "[domain]\nkind = \"rectangle\"\nx = [0.0, 1.0]\ny = [0.0, 1.0]\n\
         [mesh]\nnx = 80\nny = 80\n[field]\nkind = \"uniform\"\nb0 = [30.0, 0.0]\n",
    );
    for k in 0..50usize {
        let (i, j) = ((k % 10) as f64, (k / 10) as f64);
        let jx = 0.015 * (((37 * k) % 17) as f64 / 8.0 - 1.0);
        let jy = 0.03 * (((53 * k) % 19) as f64 / 9.0 - 1.0);
        text += &format!(
            "[[particles]]\ncenter = [{:?}, {:?}]\nradius = 0.025\nmu_r = 2.0\n",
            0.05 + 0.1 * i + jx,
            0.1 + 0.2 * j + jy
        );
    }
    text + "[time]\ndt = 0.02\n[output]\nevery = 1\n"
}

fn scenes() -> Vec<Scene> {
    vec![
        // M1 (34 × 34, 6.8 elements per diameter); the particle is moved off the wire's
        // symmetry axis, where y, v, θ, ω, fy and the torque would all be round-off.
        Scene {
            name: "wire",
            text: shipped(
                "wire-single.toml",
                &[
                    ("nx = 102", "nx = 34"),
                    ("ny = 102", "ny = 34"),
                    ("center = [0.0, 0.0]", "center = [-1.0, 2.5]"),
                ],
            ),
            steps: 2,
            radius: 2.0,
        },
        Scene {
            name: "pair",
            text: shipped(
                "two-particles-theta45-coarse.toml",
                &[("every = 20", "every = 1")],
            ),
            steps: 3,
            radius: 0.025,
        },
        // n = 80 is the coarsest mesh the validation accepts (4 elements per diameter; n = 64
        // gives 3.2). dt* = 0.01 instead of the shipped 0.02: with the contact strength
        // 3 F_max of commit 734d78d the chain ends moved 0.56 a in the first step at 0.02 on
        // this mesh and the explicit-stability check stopped the run (exit 3); half the step
        // keeps the scene clear of that check whatever the contact default.
        Scene {
            name: "chain",
            text: common::coarse_chain_text(&shipped(
                "chain-ma0.002.toml",
                &[("dt = 0.02", "dt = 0.01"), ("every = 10", "every = 1")],
            )),
            steps: 3,
            radius: 0.025,
        },
        Scene {
            name: "many",
            text: fifty_particles(),
            steps: 2,
            radius: 0.025,
        },
    ]
}

/// Header and rows of `particles.csv`.
fn particles(out: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(out.join("particles.csv")).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert!(
        rows.iter().flatten().all(|v| v.is_finite()),
        "{}: non-finite value in particles.csv",
        out.display()
    );
    (header, rows)
}

/// Index of the last output step in `fields.h5`.
fn last_step(out: &Path) -> usize {
    let f = hdf5::File::open(out.join("fields.h5")).unwrap();
    let steps = f.group("steps").unwrap().member_names().unwrap();
    steps
        .iter()
        .map(|s| s.parse::<usize>().unwrap())
        .max()
        .unwrap()
}

fn max_abs(v: impl IntoIterator<Item = f64>) -> f64 {
    v.into_iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// max |a - b| / max |a|.
fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    assert!(a.iter().chain(b).all(|v| v.is_finite()), "non-finite field");
    max_abs(a.iter().zip(b).map(|(x, y)| x - y)) / max_abs(a.iter().copied())
}

/// Per column of the reference rows: the comparison scale (column max floored by the natural
/// scale, see the module comment) and the plain column max.
fn column_scales(header: &[String], rows: &[Vec<f64>], radius: f64) -> Vec<(f64, f64)> {
    let col = |name: &str| {
        let c = header.iter().position(|h| h == name);
        max_abs(rows.iter().map(|r| c.map_or(0.0, |c| r[c])))
    };
    let position = col("x").max(col("y"));
    let speed = col("u").max(col("v"));
    let force = col("fx").max(col("fy"));
    let t_end = col("t");
    header
        .iter()
        .map(|h| {
            let plain = col(h);
            let floor = match h.as_str() {
                "x" | "y" => position,
                "u" | "v" => speed,
                "fx" | "fy" => force,
                "omega" => speed / radius,
                "theta" => speed * t_end / radius,
                "torque" => force * radius,
                _ => 0.0,
            };
            (plain.max(floor), plain)
        })
        .collect()
}

/// One row of the table: differences of a run against the 1-rank run.
struct Diff {
    scene: &'static str,
    ranks: usize,
    csv: (f64, String),
    csv_plain: (f64, String),
    a: f64,
    u: f64,
}

fn compare(scene: &Scene, ranks: usize, reference: &Path, out: &Path) -> Diff {
    let (header, r0) = particles(reference);
    let (header1, r1) = particles(out);
    assert_eq!(header, header1, "{}: particles.csv header", scene.name);
    assert_eq!(r0.len(), r1.len(), "{}: particles.csv rows", scene.name);
    let scales = column_scales(&header, &r0, scene.radius);
    let (mut csv, mut csv_plain) = ((0.0f64, String::new()), (0.0f64, String::new()));
    for (c, name) in header.iter().enumerate() {
        let d = max_abs(r0.iter().zip(&r1).map(|(a, b)| a[c] - b[c]));
        if ["step", "id"].contains(&name.as_str()) {
            assert_eq!(d, 0.0, "{}: column {name} differs", scene.name);
        }
        let (scaled, plain) = scales[c];
        let rel = |s: f64| if s > 0.0 { d / s } else { d };
        if rel(scaled) > csv.0 || csv.1.is_empty() {
            csv = (rel(scaled), name.clone());
        }
        if rel(plain) > csv_plain.0 || csv_plain.1.is_empty() {
            csv_plain = (rel(plain), name.clone());
        }
    }
    let k = last_step(reference);
    assert_eq!(k, scene.steps, "{}: last output step", scene.name);
    assert_eq!(last_step(out), k, "{}: last output step", scene.name);
    let field = |name: &str| {
        let path = format!("steps/{k}/{name}");
        rel_diff(
            &common::read_dataset(reference, &path),
            &common::read_dataset(out, &path),
        )
    };
    Diff {
        scene: scene.name,
        ranks,
        csv,
        csv_plain,
        a: field("A"),
        u: field("u"),
    }
}

/// Run `scene` on `ranks` ranks into `out`; every rank must own cells.
fn run(scene: &Scene, case: &Path, ranks: usize, out: &Path, petsc: &[String]) {
    let mut cmd = common::magsim(ranks);
    cmd.arg(case)
        .arg("--output")
        .arg(out)
        .args(["--force", "--steps", &scene.steps.to_string()]);
    if !petsc.is_empty() {
        cmd.arg("--").args(petsc);
    }
    let o = cmd.output().expect("spawn magsim-mpi");
    assert!(
        o.status.success(),
        "{} on {ranks} ranks failed:\n{}\n{}",
        scene.name,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(common::run_json(out)["ranks"].as_u64(), Some(ranks as u64));
    let part = common::read_dataset_i32(out, "mesh/partition");
    let used: std::collections::BTreeSet<i32> = part.into_iter().collect();
    assert_eq!(used.len(), ranks, "{}: every rank owns cells", scene.name);
}

#[test]
fn scenes_agree_on_1_2_3_and_4_ranks() {
    let dir = tempfile::tempdir().unwrap();
    let petsc = petsc_options();
    let total = std::time::Instant::now();
    let mut table = Vec::new();
    for scene in scenes() {
        let case = common::write_case(dir.path(), &format!("{}.toml", scene.name), &scene.text);
        let out = |ranks: usize| dir.path().join(format!("{}-{ranks}", scene.name));
        for ranks in RANKS {
            let start = std::time::Instant::now();
            run(&scene, &case, ranks, &out(ranks), &petsc);
            println!(
                "{} on {ranks} rank(s): {:.1} s",
                scene.name,
                start.elapsed().as_secs_f64()
            );
        }
        for ranks in &RANKS[1..] {
            table.push(compare(&scene, *ranks, &out(1), &out(*ranks)));
        }
    }
    println!(
        "\nmax difference from 1 rank after {:.0} s (PETSc options: {:?})",
        total.elapsed().as_secs_f64(),
        petsc.join(" ")
    );
    println!(
        "{:<6} {:>5}  {:>20}  {:>20}  {:>9}  {:>9}",
        "scene", "ranks", "particles.csv", "(plain column max)", "A", "u"
    );
    for d in &table {
        println!(
            "{:<6} {:>5}  {:>9.2e} {:>10}  {:>9.2e} {:>10}  {:>9.2e}  {:>9.2e}",
            d.scene, d.ranks, d.csv.0, d.csv.1, d.csv_plain.0, d.csv_plain.1, d.a, d.u
        );
    }
    let tol = common::reference::tol("parallel_matrix.ranks_agreement");
    let bad: Vec<String> = table
        .iter()
        .filter(|d| !(d.csv.0 < tol && d.a < tol && d.u < tol))
        .map(|d| {
            format!(
                "{} on {} ranks: particles.csv {:e} ({}), A {:e}, u {:e}",
                d.scene, d.ranks, d.csv.0, d.csv.1, d.a, d.u
            )
        })
        .collect();
    assert!(
        bad.is_empty(),
        "differ from 1 rank by more than {tol:e}:\n{}",
        bad.join("\n")
    );
}
