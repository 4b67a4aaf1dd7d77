//! Checkpoint / restart (issue: reliability): a real `mpirun -n 2` run is killed with SIGKILL
//! mid-way; its HDF5 file is still readable; `--restart` continues from the newest checkpoint
//! and the final `particles.csv` equals the uninterrupted run's (same rows, values to 1e-12
//! relative), also when the restart uses another rank count (to round-off). A run asked to
//! stop (SIGUSR1 to `mpirun -n 2`, or `--max-wall-time` on 1 rank) ends at a step boundary with
//! exit code 4 and a checkpoint, and `--restart` completes it.
mod common;
use common::reference::tol;
use std::path::Path;
use std::time::{Duration, Instant};

const STEPS: usize = 80;

/// Two particles drawn toward a wire: slow, smooth motion, AB2 history and contact state.
fn case() -> String {
    format!(
        r#"
[domain]
kind = "rectangle"
x = [-10.0, 10.0]
y = [-10.0, 10.0]
[mesh]
nx = 32
ny = 32
[field]
kind = "wire"
position = [20.0, 0.0]
current = 94.24777960769379
[[particles]]
center = [0.0, 0.0]
radius = 2.0
mu_r = 2.0
[[particles]]
center = [-5.0, 3.0]
radius = 1.5
mu_r = 3.0
[time]
dt = 1.0
t_end = {STEPS}.0
[output]
every = 5
checkpoint_every = 10
"#
    )
}

/// (step, id) and the 10 value columns of every row of `particles.csv`.
fn rows(out: &Path) -> Vec<(String, Vec<f64>)> {
    let text = std::fs::read_to_string(out.join("particles.csv")).expect("particles.csv");
    text.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let key = format!("{},{}", f[0], f[2]);
            (key, f[3..].iter().map(|x| x.parse().unwrap()).collect())
        })
        .collect()
}

/// The smallest particle radius of [`case`]: the length that puts a rotation rate on the
/// scale of a velocity and a torque on the scale of a force.
const RADIUS: f64 = 1.5;

/// Each column's scale: its largest magnitude, and for ω and the torque (columns 5 and 8)
/// at least |U|/a and |F| a, for θ (column 2) at least that ω scale times the run's length. A circular linear particle feels no torque, so both are round-off
/// and discretisation residue, and their own largest magnitude would turn a difference at the
/// solver tolerance into an apparent relative difference of 1e-8.
fn column_scales(a: &[(String, Vec<f64>)]) -> Vec<f64> {
    let max = |c: usize| a.iter().map(|r| r.1[c].abs()).fold(1e-300, f64::max);
    let mut scales: Vec<f64> = (0..a[0].1.len()).map(max).collect();
    scales[5] = scales[5].max(scales[3].max(scales[4]) / RADIUS);
    scales[8] = scales[8].max(scales[6].max(scales[7]) * RADIUS);
    scales[2] = scales[2].max(scales[5] * STEPS as f64);
    scales
}

/// Largest difference relative to each column's scale ([`column_scales`]); panics if the rows
/// differ.
fn max_difference(a: &[(String, Vec<f64>)], b: &[(String, Vec<f64>)]) -> f64 {
    assert_eq!(
        a.len(),
        b.len(),
        "row counts differ: no row duplicated or lost"
    );
    let keys = |r: &[(String, Vec<f64>)]| r.iter().map(|x| x.0.clone()).collect::<Vec<_>>();
    assert_eq!(keys(a), keys(b), "(step, id) sequence differs");
    let mut worst = 0.0f64;
    for (c, scale) in column_scales(a).into_iter().enumerate() {
        for (ra, rb) in a.iter().zip(b) {
            worst = worst.max((ra.1[c] - rb.1[c]).abs() / scale);
        }
    }
    worst
}

fn last_step(out: &Path) -> Option<usize> {
    let text = std::fs::read_to_string(out.join("particles.csv")).ok()?;
    text.lines().last()?.split(',').next()?.parse().ok()
}

/// Start the run in its own session (`setsid`: mpirun puts its ranks in process groups of
/// their own), SIGKILL every process of the session once step `at` is written.
fn run_and_kill(ranks: usize, case: &Path, out: &Path, at: usize) -> usize {
    let inner = common::magsim(ranks);
    let mut cmd = std::process::Command::new("setsid");
    cmd.arg(inner.get_program()).args(inner.get_args());
    for (k, v) in inner.get_envs() {
        if let Some(v) = v {
            cmd.env(k, v);
        }
    }
    cmd.arg(case).arg("--output").arg(out);
    cmd.stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null());
    let mut child = cmd.spawn().expect("spawn setsid mpirun");
    let start = Instant::now();
    wait_for_step(&mut child, out, at);
    let session = child.id().to_string();
    let pkill = |signal: &str| {
        std::process::Command::new("pkill")
            .args([signal, "-s", &session])
            .status()
            .is_ok_and(|s| s.success())
    };
    assert!(pkill("-KILL"), "nothing to kill");
    let _ = child.wait();
    // pkill -0 succeeds while any process of the session (a rank holding a file lock) lives.
    while pkill("-0") {
        assert!(
            start.elapsed() < Duration::from_secs(150),
            "ranks survive SIGKILL"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    last_step(out).expect("rows written before the kill")
}

/// Wait until `child` has written step `at` to `out`; panics (with its stderr, if piped) if it
/// ends or takes more than 120 s before.
fn wait_for_step(child: &mut std::process::Child, out: &Path, at: usize) {
    let start = Instant::now();
    while last_step(out).is_none_or(|s| s < at) {
        if child.try_wait().unwrap().is_some() || start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            let mut err = String::new();
            if let Some(mut e) = child.stderr.take() {
                let _ = std::io::Read::read_to_string(&mut e, &mut err);
            }
            panic!("run ended or too slow before step {at}: {err}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn restart(ranks: usize, case: &Path, out: &Path) -> std::process::Output {
    common::magsim(ranks)
        .arg(case)
        .arg("--output")
        .arg(out)
        .arg("--restart")
        .output()
        .expect("spawn")
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to.join("checkpoints")).unwrap();
    for sub in ["", "checkpoints"] {
        for e in std::fs::read_dir(from.join(sub)).unwrap() {
            let e = e.unwrap();
            if e.file_type().unwrap().is_file() {
                std::fs::copy(e.path(), to.join(sub).join(e.file_name())).unwrap();
            }
        }
    }
}

/// Kill a run on `ranks` ranks after step 45, check its HDF5 file, restart it on `ranks` and
/// (from a copy) on `other` ranks; return the differences to the uninterrupted run `full`.
fn kill_and_restart(
    dir: &Path,
    case: &Path,
    full: &Path,
    ranks: usize,
    other: usize,
) -> (f64, f64) {
    let killed = dir.join(format!("killed-{ranks}"));
    let at = run_and_kill(ranks, case, &killed, 45);
    println!("{ranks} rank(s): killed after step {at} of {STEPS}");
    assert!(at < STEPS, "the kill must come mid-way");
    // Every step written before the kill is readable.
    let h5 = hdf5::File::open(killed.join("fields.h5")).expect("fields.h5 readable after SIGKILL");
    let stored = h5.group("steps").unwrap().member_names().unwrap();
    assert!(
        stored.len() >= 8,
        "steps readable after the kill: {stored:?}"
    );
    let a: Vec<f64> = h5.dataset("steps/40/A").unwrap().read_raw().unwrap();
    assert!(a.iter().all(|v| v.is_finite()) && !a.is_empty());
    drop(h5);
    let copy = dir.join(format!("killed-{ranks}-on-{other}"));
    copy_dir(&killed, &copy);
    let mut diffs = [0.0; 2];
    for (k, (out, n)) in [(&killed, ranks), (&copy, other)].into_iter().enumerate() {
        let o = restart(n, case, out);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        diffs[k] = max_difference(&rows(full), &rows(out));
        println!(
            "killed on {ranks}, restarted on {n} rank(s): max relative difference {:.2e}",
            diffs[k]
        );
    }
    let steps_h5 = |p: &Path| {
        let f = hdf5::File::open(p.join("fields.h5")).unwrap();
        let mut s = f.group("steps").unwrap().member_names().unwrap();
        s.sort();
        s
    };
    assert_eq!(
        steps_h5(full),
        steps_h5(&killed),
        "HDF5 steps after restart"
    );
    (diffs[0], diffs[1])
}

/// On one rank every solve is deterministic, so the restarted run repeats the uninterrupted
/// one to the last bit. On two ranks MUMPS's parallel factorisation is not bitwise
/// reproducible (two identical runs differ by ~1e-16 at step 0), and runs on different rank
/// counts differ by the solver tolerances (~1e-10 at step 0, amplified by the dynamics): a
/// restart must agree with the uninterrupted run within those spreads.
#[test]
fn killed_run_restarts_and_matches_the_uninterrupted_run() {
    let dir = tempfile::tempdir().unwrap();
    let case = common::write_case(dir.path(), "wire2.toml", &case());
    let full = |ranks: usize, tag: &str| {
        let out = dir.path().join(format!("full-{ranks}{tag}"));
        common::run_ok(ranks, &case, &out, &[]);
        rows(&out)
    };
    let (f1, f2, f2b, f3) = (full(1, ""), full(2, ""), full(2, "b"), full(3, ""));
    let spread = |a: &[(String, Vec<f64>)], b: &[(String, Vec<f64>)], what: &str| {
        let d = max_difference(a, b);
        println!("uninterrupted runs, {what}: max relative difference {d:.2e}");
        d
    };
    let s12 = spread(&f1, &f2, "1 vs 2 ranks");
    let s22 = spread(&f2, &f2b, "2 vs 2 ranks");
    let s23 = spread(&f2, &f3, "2 vs 3 ranks");
    let (same, other) = kill_and_restart(dir.path(), &case, &dir.path().join("full-1"), 1, 2);
    let (one_rank, floor) = (tol("restart.one_rank"), tol("restart.other_ranks_floor"));
    assert!(same <= one_rank, "1 rank: restart differs by {same:e}");
    assert!(
        other <= 2.0 * s12 + floor,
        "restart on 2 ranks: {other:e} vs spread {s12:e}"
    );
    let (same, other) = kill_and_restart(dir.path(), &case, &dir.path().join("full-2"), 2, 3);
    assert!(
        same <= (10.0 * s22).max(tol("restart.two_ranks_floor")),
        "2 ranks: restart differs by {same:e}"
    );
    assert!(
        other <= 2.0 * s23 + floor,
        "restart on 3 ranks: {other:e} vs spread {s23:e}"
    );
}

#[test]
fn restart_without_checkpoint_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let text = case()
        .replace("checkpoint_every = 10", "")
        .replace("80.0", "2.0");
    let case = common::write_case(dir.path(), "nock.toml", &text);
    let out = dir.path().join("out");
    common::run_ok(1, &case, &out, &[]);
    let o = restart(1, &case, &out);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("checkpoint_every"), "{err}");
    let o = restart(1, &case, &dir.path().join("missing"));
    assert_eq!(o.status.code(), Some(2));
}

/// Start `mpirun -n 2`; once step `at` is written, send SIGUSR1 to `mpirun` (which forwards it
/// to the ranks). Returns the run's output.
fn run_and_signal(case: &Path, out: &Path, at: usize) -> std::process::Output {
    let mut cmd = common::magsim(2);
    cmd.arg(case).arg("--output").arg(out);
    cmd.stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped());
    let mut child = cmd.spawn().expect("spawn mpirun");
    wait_for_step(&mut child, out, at);
    let sent = std::process::Command::new("kill")
        .args(["-USR1", &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(sent.success(), "SIGUSR1 not delivered");
    child.wait_with_output().expect("wait")
}

/// What a stopped run must leave: exit code 4, the step and `--restart` named, a checkpoint
/// of that step, no `run.json` (the run is not finished); returns the step.
fn assert_stopped(o: &std::process::Output, out: &Path, why: &str) -> usize {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(4), "exit code; stderr: {err}");
    assert!(
        err.contains(why) && err.contains("--restart"),
        "message: {err}"
    );
    let step: usize = err
        .split("stopped after step ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no step in: {err}"));
    assert!(step < STEPS, "stopped at {step}, not before the end");
    let cp = out.join(format!("checkpoints/step-{step:08}.json"));
    assert!(cp.exists(), "{} missing", cp.display());
    assert_eq!(last_step(out), Some(step), "rows up to the stop step");
    assert!(!out.join("run.json").exists(), "a stopped run is not done");
    step
}

/// SIGUSR1 to `mpirun -n 2` and the wall-clock limit on 1 rank stop a run with a checkpoint;
/// the restart finishes it, equal to the uninterrupted run up to the lagged solves' tolerance
/// (the stop's checkpoint makes the Stokes solver refactorise where the uninterrupted run
/// lagged) and, on 2 ranks, MUMPS's run-to-run spread (6e-12).
#[test]
fn stopped_runs_leave_a_checkpoint_and_restart_to_the_same_result() {
    let dir = tempfile::tempdir().unwrap();
    let case = common::write_case(dir.path(), "wire-stop.toml", &case());
    let full = |ranks: usize| {
        let out = dir.path().join(format!("full-{ranks}"));
        common::run_ok(ranks, &case, &out, &[]);
        out
    };
    let (full1, full2) = (full(1), full(2));
    let signalled = dir.path().join("signalled");
    let o = run_and_signal(&case, &signalled, 23);
    let step = assert_stopped(&o, &signalled, "SIGUSR1");
    println!("SIGUSR1 to mpirun -n 2: stopped after step {step}");
    let timed = dir.path().join("timed");
    let o = common::magsim(1)
        .arg(&case)
        .arg("--output")
        .arg(&timed)
        .args(["--max-wall-time", "0:01"])
        .output()
        .unwrap();
    // The set-up alone takes about a second; 80 steps take 5 s on an idle 2-core machine.
    let step = assert_stopped(&o, &timed, "wall-clock limit 1 s");
    println!("--max-wall-time 0:01: stopped after step {step}");
    for (out, ranks, full) in [(&signalled, 2, &full2), (&timed, 1, &full1)] {
        let o = restart(ranks, &case, out);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let d = max_difference(&rows(full), &rows(out));
        println!(
            "{}: restarted, max relative difference {d:.2e}",
            out.display()
        );
        assert!(
            d <= tol("restart.stopped_restart"),
            "{}: restart differs by {d:e}",
            out.display()
        );
    }
}

/// The ring-Schur solver forgets its warm starts and kept patches at every checkpoint
/// (`restart_point`), so on one rank a killed and restarted ring-schur run repeats the
/// uninterrupted one to the last bit, as the monolithic one does.
#[test]
fn ring_schur_run_restarts_and_matches_the_uninterrupted_run() {
    let dir = tempfile::tempdir().unwrap();
    let text = case() + "[solver]\nstokes_method = \"ring-schur\"\n";
    let case = common::write_case(dir.path(), "ring.toml", &text);
    let full = dir.path().join("full");
    common::run_ok(1, &case, &full, &[]);
    let killed = dir.path().join("killed");
    let at = run_and_kill(1, &case, &killed, 45);
    assert!(at < STEPS, "the kill must come mid-way");
    let o = restart(1, &case, &killed);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let d = max_difference(&rows(&full), &rows(&killed));
    println!("ring-schur, killed after step {at}, restarted: max relative difference {d:.2e}");
    assert!(d <= tol("restart.one_rank"), "restart differs by {d:e}");
}

/// Saturating particles: each step's Picard iteration starts from the last potential and its
/// guess history, both checkpointed, so a killed run restarts onto the uninterrupted one.
#[test]
fn saturating_run_restarts_and_matches_the_uninterrupted_run() {
    let dir = tempfile::tempdir().unwrap();
    let law = "law = \"frohlich-kennelly\"\nchi0 = 2.0\nms = 0.5";
    // 30 steps, killed after the checkpoint of step 10 or 20.
    let text = case().replace("mu_r = 2.0", law).replace("mu_r = 3.0", law);
    let text = text.replace(&format!("t_end = {STEPS}.0"), "t_end = 30.0");
    assert_eq!(text.matches("frohlich").count(), 2);
    assert!(text.contains("t_end = 30.0"));
    let case = common::write_case(dir.path(), "saturating.toml", &text);
    let full = dir.path().join("full");
    common::run_ok(1, &case, &full, &[]);
    let sweeps = common::run_json(&full)["magnetic_picard"]["max_sweeps"].as_u64();
    assert!(sweeps.is_some_and(|s| s >= 2), "Picard sweeps {sweeps:?}");
    let killed = dir.path().join("killed");
    let at = run_and_kill(1, &case, &killed, 15);
    assert!(at < 30, "the kill must come mid-way");
    let o = restart(1, &case, &killed);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let d = max_difference(&rows(&full), &rows(&killed));
    println!("saturating, killed after step {at}, restarted: max relative difference {d:.2e}");
    assert!(d <= tol("restart.one_rank"), "restart differs by {d:e}");
}

/// A channel that particles enter and leave: the checkpoint carries the changing list (ids,
/// injections made, the AB2 history of the ones still present), so the restarted run has the
/// same rows and the same events, nothing lost or doubled.
#[test]
fn channel_run_with_particles_coming_and_going_restarts_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let text = r#"
[domain]
kind = "rectangle"
x = [0.0, 2.4]
y = [-0.5, 0.5]
[mesh]
nx = 48
ny = 20
[field]
kind = "uniform"
b0 = [0.0, 0.0]
[flow]
left = { kind = "inflow", mean = 1.0 }
right = { kind = "outflow" }
[injection]
rate = 4.0
band = [-0.3, 0.3]
radius = 0.1
mu_r = 2.0
seed = 3
[time]
dt = 0.025
t_end = 2.5
[output]
every = 5
checkpoint_every = 10
"#;
    let case = common::write_case(dir.path(), "channel.toml", text);
    let full = dir.path().join("full");
    common::run_ok(1, &case, &full, &[]);
    let events = |out: &Path| std::fs::read_to_string(out.join("events.csv")).unwrap();
    let all = events(&full);
    let count = |kind: &str| all.lines().filter(|l| l.contains(kind)).count();
    assert!(
        count(",entered,") >= 6 && count(",left,") >= 3,
        "events:\n{all}"
    );
    let killed = dir.path().join("killed");
    // After the first two have left (steps 77 and 81) and before the third (86).
    let at = run_and_kill(1, &case, &killed, 83);
    assert!(at < 100, "the kill must come mid-way");
    let o = restart(1, &case, &killed);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(events(&killed), all, "events after the restart");
    let d = max_difference(&rows(&full), &rows(&killed));
    assert!(d <= tol("restart.one_rank"), "restart differs by {d:e}");
}
