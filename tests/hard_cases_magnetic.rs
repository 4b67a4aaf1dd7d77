//! Hard cases of the magnetic solve (issue: hard cases). Each run must complete with finite
//! values, particles inside the domain and the force balance satisfied to a stated tolerance:
//! 1. permeability contrast mu_r = 10, 100, 1000: the magnetic solve converges in a bounded
//!    number of iterations and the magnetic force converges under refinement (a single
//!    particle beside a wire, and the exact wire benchmark), with μ_r sampled (the paper) and
//!    smoothed (the default: second order, with a constant that grows with the contrast);
//! 2. a particle straddling the METIS partition with its collocation points on mesh lines and
//!    nodes: 1 and 2 ranks agree.
//!
//! The contact and time-stepping hard cases are in `tests/hard_cases_contact.rs`.
mod common;
mod hard;
use common::f64s;
use common::reference::tol;
use hard::{assert_sane, launch, num, run, sci, stderr, Domain};
use std::path::Path;

// ---------------------------------------------------------------------------------------------
// 1. Permeability contrast

/// cases/wire-single.toml (a = 2 in [-10, 10]², wire at (20, 0)) on an n × n mesh, one solve,
/// with `mesh.permeability = how`.
fn wire_single(mu_r: f64, n: usize, how: &str) -> String {
    format!(
        r#"
[domain]
kind = "rectangle"
x = [-10.0, 10.0]
y = [-10.0, 10.0]
[mesh]
permeability = "{how}"
nx = {n}
ny = {n}
[field]
kind = "wire"
position = [20.0, 0.0]
current = 94.24777960769379
[[particles]]
center = [0.0, 0.0]
radius = 2.0
mu_r = {mu_r}
[time]
t_end = 0.0
"#
    )
}

/// Magnetic iterations (converged, < 100), the identities of a single particle away from
/// walls (power balance, drag = -magnetic force, Σλ = 0) and the magnetic force F_x.
fn contrast_solve(info: &serde_json::Value, what: &str) -> f64 {
    let ksp = &info["ksp"]["magnetic"];
    let (its, reason) = (
        ksp["iterations"].as_i64().unwrap(),
        ksp["reason"].as_i64().unwrap(),
    );
    let f = f64s(&info["particles"][0]["magnetic_force"]);
    let d = &info["diagnostics"];
    let (diss, pow) = (num(&d["dissipation"]), common::magnetic_forcing_power(info));
    let drag = f64s(&d["hydrodynamic_force"][0]);
    // Σλ = -(the magnetic load on the rigid rows): 0 with the body force of eq. (33).
    let (sum, load) = (
        f64s(&d["multiplier_sum"][0]),
        f64s(&info["particles"][0]["magnetic_load"]),
    );
    let power = ((diss - pow) / pow).abs();
    let balance = (drag[0] + f[0]).hypot(drag[1] + f[1]) / f[0].abs();
    let mult = (sum[0] + load[0]).hypot(sum[1] + load[1]) / f[0].abs();
    println!(
        "{what}: magnetic iterations {its} (reason {reason}), F_x = {:.8e}, power balance {power:.1e}, |F_h + F_mag|/F {balance:.1e}, |Σλ|/F {mult:.1e}",
        f[0]
    );
    assert!(reason > 0 && its < 100, "{what}: magnetic solve {ksp}");
    assert!(
        f.iter().all(|v| v.is_finite()) && f[0] > 0.0,
        "{what}: force {f:?}"
    );
    assert!(
        power < tol("hard_cases_magnetic.contrast_power_balance"),
        "{what}: power balance {power:e}"
    );
    assert!(
        balance < tol("hard_cases_magnetic.contrast_drag"),
        "{what}: drag vs magnetic force {balance:e}"
    );
    assert!(
        mult < tol("hard_cases_magnetic.contrast_multiplier_sum"),
        "{what}: Σλ must balance the rigid rows' magnetic load, {mult:e}"
    );
    f[0]
}

/// The force beside the wire on 20², 40² and 80² (4, 8, 16 elements per diameter) with
/// `mesh.permeability = how`, and its changes under refinement.
fn wire_forces(dir: &Path, mu_r: f64, how: &str) -> (Vec<f64>, [f64; 2]) {
    let f: Vec<f64> = [20usize, 40, 80]
        .iter()
        .map(|&n| {
            let name = format!("wire-{how}-mu{mu_r}-n{n}");
            let info = run(dir, &name, &wire_single(mu_r, n, how), 1, None);
            contrast_solve(&info, &format!("{how} mu_r = {mu_r:6}, {n:2}×{n:2}"))
        })
        .collect();
    let d = [f[1] - f[0], f[2] - f[1]];
    println!(
        "{how} mu_r = {mu_r}: F(20,40,80) = {}, differences {}, ratio {:.2}",
        sci(&f, 6),
        sci(&d, 2),
        d[1] / d[0]
    );
    (f, d)
}

#[test]
fn permeability_contrast_magnetic_force_converges_beside_a_wire_when_sampled() {
    let dir = tempfile::tempdir().unwrap();
    for mu_r in [10.0, 100.0, 1000.0] {
        let (f, d) = wire_forces(dir.path(), mu_r, "sampled");
        assert!(
            d[1].abs() < d[0].abs(),
            "mu_r = {mu_r}: differences under refinement not decreasing {d:?}"
        );
        assert!(
            d[1].abs() < tol("hard_cases_magnetic.wire_finest_change") * f[2],
            "mu_r = {mu_r}: finest change {:.2e} ≥ 1 %",
            d[1] / f[2]
        );
    }
}

/// The smoothed force's error is second order with a constant that grows with the contrast
/// (docs/verification.md): at mu_r = 1000 it still changes by 2 % from 8 to 16 elements per
/// diameter, so the test asserts the rate at which the changes fall.
#[test]
fn permeability_contrast_magnetic_force_converges_beside_a_wire_when_smoothed() {
    let dir = tempfile::tempdir().unwrap();
    for mu_r in [10.0, 100.0, 1000.0] {
        let (_, d) = wire_forces(dir.path(), mu_r, "smoothed");
        assert!(
            (d[1] / d[0]).abs() < tol("hard_cases_magnetic.wire_smoothed_ratio"),
            "mu_r = {mu_r}: changes {d:?} do not fall fast enough"
        );
    }
}

/// The exact benchmark on an n-cell O-grid with `mesh.permeability = how` (None: the default).
fn exact_case(mu_r: f64, n: usize, how: Option<&str>) -> String {
    let text = common::exact_benchmark(mu_r, n);
    match how {
        Some(h) => text.replace("[mesh]\n", &format!("[mesh]\npermeability = \"{h}\"\n")),
        None => text,
    }
}

/// The exact benchmark's relative force errors at n = 32, 64, 128 (8, 16, 32 elements per
/// diameter) with `mesh.permeability = how`.
fn exact_errors(dir: &Path, mu_r: f64, how: &str) -> Vec<f64> {
    // F = μ0 β I² a² / (2π d (d² - a²)), β = (μ_r - 1)/(μ_r + 1) (tests/coupled.rs).
    let (i, a, d) = (1.0f64, 1.0f64, 6.0f64);
    let beta = (mu_r - 1.0) / (mu_r + 1.0);
    let exact = beta * i * i * a * a / (2.0 * std::f64::consts::PI * d * (d * d - a * a));
    let e: Vec<f64> = [32usize, 64, 128]
        .iter()
        .map(|&n| {
            let name = format!("exact-{how}-mu{mu_r}-n{n}");
            let info = run(dir, &name, &exact_case(mu_r, n, Some(how)), 1, None);
            let f = contrast_solve(&info, &format!("exact {how} mu_r = {mu_r:6}, n = {n:3}"));
            (f - exact) / exact
        })
        .collect();
    println!(
        "exact {how} mu_r = {mu_r}: F = {exact:.6e}, errors at n = 32, 64, 128: {}",
        sci(&e, 3)
    );
    e
}

#[test]
fn permeability_contrast_exact_benchmark_force_error_falls_at_second_order_when_smoothed() {
    let dir = tempfile::tempdir().unwrap();
    let (order, floor) = (
        tol("hard_cases_magnetic.smoothed_order"),
        tol("hard_cases_magnetic.smoothed_floor"),
    );
    for mu_r in [10.0, 100.0, 1000.0] {
        let e = exact_errors(dir.path(), mu_r, "smoothed");
        // Each halving of h divides the error by 2^order, until the other discretisation
        // errors (about 1e-4 at mu_r = 2..10) take over; at mu_r = 10 the second halving
        // already meets that floor (the band's area shift is asserted in tests/accuracy.rs).
        for k in 0..2 {
            assert!(
                e[k + 1].abs() <= (e[k].abs() / order.exp2()).max(floor),
                "mu_r = {mu_r}: errors {e:?} do not fall at order {order}"
            );
        }
        assert!(
            e[2].abs() < tol("hard_cases_magnetic.exact_finest_error"),
            "mu_r = {mu_r}: errors {e:?} (finest must be < 0.5 %)"
        );
    }
}

/// The default `mesh.permeability = "auto"` smooths a particle of μ_r = 10 and samples one of
/// μ_r = 1000 (above `AUTO_SMOOTHED_MU_R` = 20): the same force as the explicit choice, to
/// the last bit of a deterministic 1-rank run (with no particle to smooth, auto sets up no band).
#[test]
fn auto_permeability_smooths_moderate_contrast_and_samples_high_contrast() {
    let dir = tempfile::tempdir().unwrap();
    let force = |mu_r: f64, how: Option<&str>| {
        let name = format!("auto-{mu_r}-{}", how.unwrap_or("default"));
        let info = run(dir.path(), &name, &exact_case(mu_r, 32, how), 1, None);
        f64s(&info["particles"][0]["magnetic_force"])[0]
    };
    for (mu_r, like, other) in [
        (10.0, "smoothed", "sampled"),
        (1000.0, "sampled", "smoothed"),
    ] {
        let (auto, same, not) = (
            force(mu_r, None),
            force(mu_r, Some(like)),
            force(mu_r, Some(other)),
        );
        println!("mu_r = {mu_r}: auto {auto:.9e}, {like} {same:.9e}, {other} {not:.9e}");
        assert_eq!(auto, same, "mu_r = {mu_r}: auto is not the {like} scheme");
        assert!(
            ((auto - not) / not).abs() > 1e-4,
            "mu_r = {mu_r}: the two schemes agree ({auto:e}, {not:e}): the test cannot tell"
        );
    }
}

#[test]
fn permeability_contrast_exact_benchmark_force_error_is_smallest_on_the_finest_mesh_when_sampled() {
    let dir = tempfile::tempdir().unwrap();
    for mu_r in [10.0, 100.0, 1000.0] {
        let e = exact_errors(dir.path(), mu_r, "sampled");
        // Not asymptotic yet: at mu_r = 100 the error changes sign between n = 32 and 64
        // (measured +2.1e-4, -8.6e-4, -1.1e-4), so the finest mesh must be the best, not
        // every refinement better.
        assert!(
            e[2].abs() < e[0].abs() && e[2].abs() < e[1].abs(),
            "mu_r = {mu_r}: the finest mesh is not the most accurate {e:?}"
        );
        assert!(
            e.iter()
                .all(|x| x.abs() < tol("hard_cases_magnetic.exact_error"))
                && e[2].abs() < tol("hard_cases_magnetic.exact_finest_error"),
            "mu_r = {mu_r}: errors {e:?} (finest must be < 0.5 %)"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// 2. Partition boundary, points on mesh lines

const NX: usize = 32;

/// The unit square, NX × NX, a wire at (2, 0.3), one particle (a = 4h, 6 collocation points).
fn square_case(center: [f64; 2], radius: f64, stokes: bool) -> String {
    format!(
        r#"
[domain]
kind = "rectangle"
x = [0.0, 1.0]
y = [0.0, 1.0]
[mesh]
nx = {NX}
ny = {NX}
[field]
kind = "wire"
position = [2.0, 0.3]
current = 10.0
[[particles]]
center = [{:?}, {:?}]
radius = {radius:?}
mu_r = 2.0
[stokes]
enabled = {stokes}
collocation_points = 6
[time]
dt = 0.05
t_end = 0.0
"#,
        center[0], center[1]
    )
}

/// The collocation points as src/particles/rigid_ring.rs places them at θ = 0:
/// angles (k + 1/2) 2π/N.
fn ring(center: [f64; 2], radius: f64, n: usize) -> Vec<[f64; 2]> {
    (0..n)
        .map(|k| {
            let phi = 2.0 * std::f64::consts::PI * (k as f64 + 0.5) / n as f64;
            [
                center[0] + radius * phi.cos(),
                center[1] + radius * phi.sin(),
            ]
        })
        .collect()
}

/// `/mesh/cells` (corner nodes only) and `/mesh/nodes` of fields.h5.
fn mesh_of(out: &Path) -> (Vec<[usize; 4]>, Vec<[f64; 2]>) {
    let f = hdf5::File::open(out.join("fields.h5")).expect("open fields.h5");
    let cells: Vec<i64> = f.dataset("mesh/cells").unwrap().read_raw().unwrap();
    let nodes: Vec<f64> = f.dataset("mesh/nodes").unwrap().read_raw().unwrap();
    (
        cells
            .chunks(9)
            .map(|c| [0, 1, 2, 3].map(|k| c[k] as usize))
            .collect(),
        nodes.chunks(2).map(|p| [p[0], p[1]]).collect(),
    )
}

/// Ranks of the cells whose closed square contains `x` (within the locator's 1e-10).
fn ranks_at(x: [f64; 2], cells: &[[usize; 4]], nodes: &[[f64; 2]], part: &[i32]) -> Vec<i32> {
    let mut r: Vec<i32> = cells
        .iter()
        .zip(part)
        .filter(|(c, _)| {
            (0..2).all(|k| {
                let lo = c.iter().map(|&n| nodes[n][k]).fold(f64::MAX, f64::min);
                let hi = c.iter().map(|&n| nodes[n][k]).fold(f64::MIN, f64::max);
                x[k] >= lo - 1e-10 && x[k] <= hi + 1e-10
            })
        })
        .map(|(_, &p)| p)
        .collect();
    r.sort();
    r.dedup();
    r
}

#[test]
fn particle_across_the_partition_with_points_on_mesh_lines_is_rank_independent() {
    let dir = tempfile::tempdir().unwrap();
    let h = 1.0 / NX as f64;
    let radius = 4.0 * h;
    // The partition depends on the mesh only: read it from a 2-rank magnetostatic run.
    let probe = dir.path().join("probe");
    let case = common::write_case(
        dir.path(),
        "probe.toml",
        &square_case([0.5, 0.5], radius, false),
    );
    common::run_ok(2, &case, &probe, &[]);
    let part = common::read_dataset_i32(&probe, "mesh/partition");
    let (cells, nodes) = mesh_of(&probe);
    assert_eq!(part.len(), NX * NX);
    assert!(part.contains(&0) && part.contains(&1));
    // Candidate centres: mesh vertices (i h, j h) at least a + 2h from the walls. Score: the
    // number of collocation points on an edge or node shared by cells of both ranks.
    let mut best: Option<(usize, f64, [f64; 2])> = None;
    for i in 6..=NX - 6 {
        for j in 6..=NX - 6 {
            let c = [i as f64 * h, j as f64 * h];
            let score = ring(c, radius, 6)
                .iter()
                .filter(|&&x| ranks_at(x, &cells, &nodes, &part).len() == 2)
                .count();
            let dist = (c[0] - 0.5).hypot(c[1] - 0.5);
            if best.is_none_or(|b| score > b.0 || (score == b.0 && dist < b.1)) {
                best = Some((score, dist, c));
            }
        }
    }
    let (score, _, center) = best.unwrap();
    let points = ring(center, radius, 6);
    // Every point on a mesh line (x or y a multiple of h), two of them on vertices.
    let off = |v: f64| (v / h - (v / h).round()).abs() * h;
    let mut on_vertex = 0;
    for x in &points {
        let (ox, oy) = (off(x[0]), off(x[1]));
        println!(
            "collocation point ({:.15}, {:.15}): distance to grid lines x {ox:.1e}, y {oy:.1e}, cells of ranks {:?}",
            x[0],
            x[1],
            ranks_at(*x, &cells, &nodes, &part)
        );
        assert!(ox.min(oy) < 1e-15, "point {x:?} not on a mesh line");
        on_vertex += (ox.max(oy) < 1e-15) as usize;
    }
    assert_eq!(on_vertex, 2, "points at ±90° on vertices");
    // The disk covers cells of both ranks.
    let mut covered = [0usize; 2];
    for (c, &p) in cells.iter().zip(&part) {
        let m = [0, 1].map(|k| c.iter().map(|&n| nodes[n][k]).sum::<f64>() / 4.0);
        if (m[0] - center[0]).hypot(m[1] - center[1]) < radius {
            covered[p as usize] += 1;
        }
    }
    println!(
        "particle at ({}, {}) = ({}h, {}h), a = 4h: cells inside on rank 0/1 {covered:?}, {score} of 6 points on the partition boundary",
        center[0],
        center[1],
        center[0] / h,
        center[1] / h
    );
    assert!(
        covered[0] > 0 && covered[1] > 0,
        "the disk must straddle the partition"
    );
    assert!(score >= 1, "no collocation point on the partition boundary");
    // One solve and two steps on 1 and 2 ranks.
    let case = common::write_case(
        dir.path(),
        "square.toml",
        &square_case(center, radius, true),
    );
    let mut runs = Vec::new();
    for ranks in [1usize, 2] {
        let out = dir.path().join(format!("r{ranks}"));
        // A is solved to 1e-15 so that the comparison sees the partition, not the AMG
        // tolerance (at the default 1e-12: velocities differ by 2.3e-10 relative).
        let o = launch(
            ranks,
            &case,
            &out,
            Some(2),
            &["-magnetic_ksp_rtol", "1e-15"],
        );
        assert!(o.status.success(), "{ranks} rank(s): {}", stderr(&o));
        let square = Domain::Rect {
            x: [0.0, 1.0],
            y: [0.0, 1.0],
        };
        let (rows, clearance, _) = assert_sane(&out, square, &[radius]);
        let info = common::run_json(&out);
        let d = &info["diagnostics"];
        let (diss, pow) = (
            num(&d["dissipation"]),
            common::magnetic_forcing_power(&info),
        );
        println!(
            "{ranks} rank(s): U at step 0 = ({:.12e}, {:.12e}, {:.12e}), wall clearance {clearance:.3e}, power balance {:.1e}",
            rows[0][6],
            rows[0][7],
            rows[0][8],
            (diss - pow) / pow
        );
        assert!(
            ((diss - pow) / pow).abs() < tol("hard_cases_magnetic.partition_power_balance"),
            "power balance"
        );
        let u = common::read_dataset(&out, "steps/0/u");
        assert!(u.iter().all(|v| v.is_finite()));
        runs.push((rows, u));
    }
    let (a, b) = (&runs[0], &runs[1]);
    assert_eq!(a.0.len(), 3, "steps 0, 1, 2");
    let speed = a.0[0][6].hypot(a.0[0][7]);
    assert!(speed > 0.0, "the wire must move the particle");
    let mut worst = [0.0f64; 3]; // position, velocity (u, v, ω a), force
    let fscale = a.0[0][9].hypot(a.0[0][10]);
    for (r1, r2) in a.0.iter().zip(&b.0) {
        for c in [3usize, 4] {
            worst[0] = worst[0].max((r1[c] - r2[c]).abs() / radius);
        }
        for (c, s) in [(6usize, 1.0), (7, 1.0), (8, radius)] {
            worst[1] = worst[1].max(s * (r1[c] - r2[c]).abs() / speed);
        }
        for c in [9usize, 10] {
            worst[2] = worst[2].max((r1[c] - r2[c]).abs() / fscale);
        }
    }
    let umax = a.1.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let ufield =
        a.1.iter()
            .zip(&b.1)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
            / umax;
    println!(
        "1 vs 2 ranks over steps 0..=2: positions {:.1e} a, velocities {:.1e} |U|, forces {:.1e} |F|, nodal u at step 0 {ufield:.1e} max|u|",
        worst[0], worst[1], worst[2]
    );
    let ranks = tol("hard_cases_magnetic.partition_ranks");
    assert!(worst[1] < ranks, "velocity differs by {:e}", worst[1]);
    assert!(worst[0] < ranks && worst[2] < ranks, "{worst:?}");
    assert!(ufield < ranks, "nodal velocity differs by {ufield:e}");
}
