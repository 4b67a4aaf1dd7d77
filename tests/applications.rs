//! The paper's §5.1: two particles in a uniform horizontal field (shipped coarse twins
//! `cases/two-particles-theta*-coarse.toml`, 4 elements per diameter).
//! - The critical angle between attraction and repulsion, from the sign of the radial relative
//!   velocity at t = 0 over 0°–90° in 5° steps, lies within 45° ± 5° (paper: about 45°; the 2-D
//!   point-dipole limit is exactly 45°).
//! - From 0°, 20°, 45° and 80° the pair ends aligned with the field (line of centres below 10°),
//!   from 90° the particles separate; the gap never goes negative.
mod common;
use common::reference::{reference, tol};
use std::path::Path;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn shipped(theta: u32) -> String {
    std::fs::read_to_string(
        Path::new(ROOT).join(format!("cases/two-particles-theta{theta}-coarse.toml")),
    )
    .unwrap()
}

/// The coarse case with the pair placed at angle `deg` (centre distance 4a about (0.5, 0.5)).
fn pair_at(deg: f64) -> String {
    let (s, c) = deg.to_radians().sin_cos();
    let (a, x) = (0.025, 0.5);
    let text = shipped(0);
    let p1 = format!("center = [{}, {}]", x - 2.0 * a * c, x - 2.0 * a * s);
    let p2 = format!("center = [{}, {}]", x + 2.0 * a * c, x + 2.0 * a * s);
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let idx: Vec<usize> = lines
        .iter()
        .enumerate()
        .filter(|(_, l)| l.starts_with("center = ["))
        .map(|(i, _)| i)
        .collect();
    assert_eq!(idx.len(), 3, "domain centre + two particles");
    lines[idx[1]] = p1;
    lines[idx[2]] = p2;
    lines.join("\n").replace("t_end = 1.2", "t_end = 0.0")
}

fn rows(out: &Path) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(out.join("particles.csv")).unwrap();
    text.lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect()
}

/// Radial component of the relative velocity (U2 - U1)·e at t = 0 for the pair at `deg`, the
/// case text edited by `edit`.
fn radial_velocity(dir: &Path, deg: f64, edit: &dyn Fn(String) -> String) -> f64 {
    let name = format!("angle{deg}-{}", dir.read_dir().unwrap().count());
    let case = common::write_case(dir, &format!("{name}.toml"), &edit(pair_at(deg)));
    let out = dir.join(name);
    common::run_ok(1, &case, &out, &[]);
    let r = rows(&out);
    let (s, c) = deg.to_radians().sin_cos();
    (r[1][6] - r[0][6]) * c + (r[1][7] - r[0][7]) * s
}

/// The angle where the radial relative velocity changes sign over `angles` (linear
/// interpolation), after asserting that it changes sign exactly once, from attraction to
/// repulsion.
fn critical_angle(angles: &[f64], edit: &dyn Fn(String) -> String) -> f64 {
    let dir = tempfile::tempdir().unwrap();
    let v: Vec<f64> = angles
        .iter()
        .map(|&d| radial_velocity(dir.path(), d, edit))
        .collect();
    for (d, vr) in angles.iter().zip(&v) {
        println!(
            "theta = {d:4.1}°: radial relative velocity {vr:+.4e} ({})",
            if *vr < 0.0 { "attract" } else { "repel" }
        );
    }
    let k = v
        .windows(2)
        .position(|w| w[0] < 0.0 && w[1] >= 0.0)
        .expect("a sign change");
    assert!(
        v[..=k].iter().all(|&x| x < 0.0) && v[k + 1..].iter().all(|&x| x >= 0.0),
        "one sign change only"
    );
    let step = angles[k + 1] - angles[k];
    angles[k] + step * v[k] / (v[k] - v[k + 1])
}

#[test]
fn critical_angle_is_about_45_degrees() {
    let angles: Vec<f64> = (0..=18).map(|k| 5.0 * k as f64).collect();
    let crit = critical_angle(&angles, &|t| t);
    println!("critical angle (linear interpolation): {crit:.2}°");
    let r = reference("applications.critical_angle");
    assert!((crit - r.value).abs() <= r.tol, "critical angle {crit}");
}

/// Issue 4 asks that the critical angle not depend on the contact model. At the sweep's
/// centre distance of 4a the hard contact and its held gap are inactive, but the pair is a
/// cluster once `contact.magnetic_range` exceeds its gap of 2a: then the pair's forces are the
/// exact multipole ones instead of the mesh's (which are within 2 % at this gap), and the
/// critical angle must stay where it is.
#[test]
fn critical_angle_does_not_depend_on_the_near_contact_forces() {
    let angles: Vec<f64> = (6..=12).map(|k| 5.0 * k as f64).collect();
    let with_range = |range: f64| {
        move |t: String| {
            t.replace(
                "[time]",
                &format!("[contact]\nmagnetic_range = {range}\n\n[time]"),
            )
        }
    };
    let mesh = critical_angle(&angles, &with_range(0.0));
    let multipole = critical_angle(&angles, &with_range(0.1));
    println!("critical angle: mesh forces {mesh:.2}°, multipole forces {multipole:.2}°");
    let r = reference("applications.critical_angle");
    assert!((mesh - r.value).abs() <= r.tol, "critical angle {mesh}");
    assert!(
        (mesh - multipole).abs() <= tol("applications.critical_angle_near_contact"),
        "critical angle {mesh}° with the mesh's forces, {multipole}° with the near-contact ones"
    );
}

/// Run a shipped coarse case; return (final angle of the line of centres in degrees, final
/// distance / a, minimum gap over the run).
fn final_state(theta: u32) -> (f64, f64, f64) {
    let dir = tempfile::tempdir().unwrap();
    let case = common::write_case(dir.path(), "pair.toml", &shipped(theta));
    let out = dir.path().join("out");
    common::run_ok(1, &case, &out, &[]);
    let r = rows(&out);
    let last = &r[r.len() - 2..];
    let (dx, dy) = (last[1][3] - last[0][3], last[1][4] - last[0][4]);
    let info = common::run_json(&out);
    let gap = info["contact"]["min_gap"].as_f64().unwrap();
    let angle = dy.atan2(dx).to_degrees().abs();
    println!(
        "theta0 = {theta}°: final angle {angle:.2}°, distance {:.3} a, min gap {gap:.3e}",
        dx.hypot(dy) / 0.025
    );
    (angle, dx.hypot(dy) / 0.025, gap)
}

fn assert_aligned(theta: u32) {
    let (angle, dist, gap) = final_state(theta);
    assert!(
        angle < tol("applications.aligned_angle"),
        "theta0 = {theta}: the pair must end aligned with the field, angle {angle}"
    );
    assert!(
        dist < tol("applications.aligned_distance") && gap >= 0.0,
        "theta0 = {theta}: pair in contact without overlap ({dist} a, gap {gap})"
    );
}

#[test]
fn pair_from_0_degrees_aligns() {
    assert_aligned(0);
}

#[test]
fn pair_from_20_degrees_aligns() {
    assert_aligned(20);
}

#[test]
fn pair_from_45_degrees_aligns() {
    assert_aligned(45);
}

#[test]
fn pair_from_80_degrees_aligns() {
    assert_aligned(80);
}

#[test]
fn pair_from_90_degrees_separates() {
    let (angle, dist, gap) = final_state(90);
    let r = reference("applications.separated_angle");
    assert!(
        (angle - r.value).abs() < r.tol
            && dist > tol("applications.separated_distance")
            && gap > 0.0,
        "90°: {angle} {dist} {gap}"
    );
}

/// The shipped chain `cases/chain-ma{mason}.toml` on the coarse mesh n = 80 (4 elements per
/// diameter).
fn coarse_chain_at(mason: &str) -> String {
    common::coarse_chain_text(
        &std::fs::read_to_string(Path::new(ROOT).join(format!("cases/chain-ma{mason}.toml")))
            .unwrap(),
    )
}

/// The shipped Ma = 0.002 chain on the coarse mesh.
fn coarse_chain() -> String {
    coarse_chain_at("0.002")
}

/// Largest |x|, |y| difference between two particles.csv tables up to each step.
fn running_difference(a: &[Vec<f64>], b: &[Vec<f64>], steps: usize) -> Vec<f64> {
    let mut worst = vec![0.0f64; steps + 1];
    for (a, b) in a.iter().zip(b) {
        assert!(a.iter().all(|v| v.is_finite()), "NaN in particles.csv");
        let s = a[0] as usize;
        for c in [3usize, 4] {
            worst[s] = worst[s].max((a[c] - b[c]).abs());
        }
    }
    for s in 1..=steps {
        worst[s] = worst[s].max(worst[s - 1]);
    }
    worst
}

/// The chain count column of contacts.csv, one entry per step.
fn chain_counts(csv: &str) -> Vec<String> {
    csv.lines()
        .map(|l| l.rsplit(',').next().unwrap().to_string())
        .collect()
}

/// Run `steps` steps of the chain `case` on `ranks` ranks into `out` with the magnetic solve
/// to 1e-15 and the PETSc options `petsc`; its run.json.
fn run_chain(
    ranks: usize,
    case: &Path,
    out: &Path,
    steps: usize,
    petsc: &[&str],
) -> serde_json::Value {
    let o = common::magsim(ranks)
        .arg(case)
        .args(["--output", out.to_str().unwrap(), "--force"])
        .args(["--steps", &steps.to_string()])
        .args(["--", "-magnetic_ksp_rtol", "1e-15"])
        .args(petsc)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    common::run_json(out)
}

#[test]
fn chain_prefix_is_rank_independent_and_never_overlaps() {
    let dir = tempfile::tempdir().unwrap();
    let case = common::write_case(dir.path(), "chain.toml", &coarse_chain());
    let mut runs = Vec::new();
    let mut chains = Vec::new();
    for ranks in [1usize, 2] {
        let out = dir.path().join(format!("out{ranks}"));
        let info = run_chain(ranks, &case, &out, 100, &[]);
        let gap = info["contact"]["min_gap"].as_f64().unwrap();
        println!(
            "{ranks} rank(s): min gap {gap:.3e}, chains at step 100: {}",
            info["contact"]["chains"]
        );
        assert!(gap >= 0.0, "overlap: min gap {gap}");
        runs.push(rows(&out));
        chains.push(std::fs::read_to_string(out.join("contacts.csv")).unwrap());
    }
    assert_eq!(runs[0].len(), 101 * 17);
    let worst = running_difference(&runs[0], &runs[1], 100);
    println!(
        "max |x_1 - x_2| up to step 10, 20, 50, 100: {:.1e}, {:.1e}, {:.1e}, {:.1e}",
        worst[10], worst[20], worst[50], worst[100]
    );
    // The partitions differ in the solves' last digits: the sums, and preconditioners that
    // depend on the partition (BoomerAMG's coarsening, the Chebyshev eigenvalue estimate), so
    // solutions agree to the solver tolerance. The chain's break-up (7 chains by step 100 on
    // this coarse mesh) amplifies that smoothly: about 1.3x per step from step 10 to 40, 1.08x
    // from 50 to 100 (its rate scales as 1/Ma). Measured at commit 189fab6: 7.5e-13 at step 20,
    // 7.9e-10 at 50, 3.9e-8 at 100 (with `-stokes_ksp_type preonly`, whose solves are not
    // stopped at a tolerance: 3.0e-14, 1.6e-11, 9.5e-10). Before the active-set slack went from
    // 1e-3 to 1e-9 g*, a contact event shifted by round-off made the difference jump from
    // 3e-8 to 1.4e-6 between steps 98 and 99; the bound at step 100 catches such jumps.
    assert!(
        worst[20] < tol("applications.chain_ranks_step_20"),
        "positions differ by {} by step 20",
        worst[20]
    );
    assert!(
        worst[50] < tol("applications.chain_ranks_step_50"),
        "positions differ by {} by step 50",
        worst[50]
    );
    assert!(
        worst[100] < tol("applications.chain_ranks_step_100"),
        "positions differ by {} by step 100",
        worst[100]
    );
    // Issue 4's rank criterion on this chain, which bends and breaks and where round-off
    // grows about 3.5x every 10 steps: with the near-contact forces it agrees to 1e-8 after
    // 100 steps (measured 1.3e-9; on the paper's mesh n = 136, 4.6e-9; 3.9e-8 and 6.4e-7 with
    // the mesh's forces at g* = 0.15a).
    assert!(
        worst[100] < tol("applications.breaking_chain_ranks"),
        "positions differ by {} by step 100",
        worst[100]
    );
    assert_eq!(
        chain_counts(&chains[0]),
        chain_counts(&chains[1]),
        "chain counts differ"
    );
}

/// The largest position difference of the coarse chain at Mason number `mason` between 1 and
/// 2 ranks over the first 100 steps.
fn rank_difference_after_100_steps(mason: &str) -> f64 {
    let dir = tempfile::tempdir().unwrap();
    let case = common::write_case(dir.path(), "chain.toml", &coarse_chain_at(mason));
    let runs: Vec<_> = [1usize, 2]
        .into_iter()
        .map(|ranks| {
            let out = dir.path().join(format!("out{ranks}"));
            run_chain(ranks, &case, &out, 100, &[]);
            rows(&out)
        })
        .collect();
    let worst = running_difference(&runs[0], &runs[1], 100);
    println!(
        "Ma = {mason}: max |x_1 - x_2| by step 100: {:.1e}",
        worst[100]
    );
    worst[100]
}

/// Issue 4's rank criterion on a chain that does not break up: the coarse Ma = 0.1 chain
/// (it hardly rotates; its pairs open and close) on 1 and 2 ranks agrees to 1e-8 after 100
/// steps (measured 1.8e-15; on the paper's mesh n = 136, 4.7e-15).
#[test]
fn stiff_chain_agrees_on_1_and_2_ranks_after_100_steps() {
    let worst = rank_difference_after_100_steps("0.1");
    assert!(
        worst < tol("applications.stiff_chain_ranks"),
        "positions differ by {worst}"
    );
}

/// The reserved pattern (`stokes::reserved`) only saves work: 20 steps of the coarse chain
/// (its ends cross cells, contacts open and close, shadowed points switch off) with values
/// replaced in place must follow a run that builds a new pattern at every assembly
/// (`-stokes_reserve_pattern false`) to round-off, with the same chain counts, while
/// analysing far fewer patterns.
#[test]
fn reserved_pattern_follows_a_new_pattern_every_step() {
    let dir = tempfile::tempdir().unwrap();
    let case = common::write_case(dir.path(), "chain.toml", &coarse_chain());
    let mut runs = Vec::new();
    let mut patterns = Vec::new();
    let mut chains = Vec::new();
    for reserve in ["true", "false"] {
        let out = dir.path().join(format!("out-{reserve}"));
        let info = run_chain(1, &case, &out, 20, &["-stokes_reserve_pattern", reserve]);
        patterns.push(info["patterns"].as_u64().unwrap());
        runs.push(rows(&out));
        chains.push(std::fs::read_to_string(out.join("contacts.csv")).unwrap());
    }
    let worst = running_difference(&runs[0], &runs[1], 20);
    println!(
        "patterns {} (reserved) and {} (new every step); max |x| difference by step 20: {:.1e}",
        patterns[0], patterns[1], worst[20]
    );
    assert!(
        patterns[1] >= 21,
        "one pattern per assembly: {}",
        patterns[1]
    );
    assert!(3 * patterns[0] < patterns[1], "patterns kept: {patterns:?}");
    assert!(
        worst[20] < tol("applications.reserved_pattern"),
        "positions differ by {}",
        worst[20]
    );
    assert_eq!(
        chain_counts(&chains[0]),
        chain_counts(&chains[1]),
        "chain counts differ"
    );
}
