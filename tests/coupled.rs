//! The coupled solver against closed-form answers (issue: coupled solver):
//! - the 2-D mobility of a disk at the centre of a circular cavity under a prescribed force
//!   and torque (no magnetic field);
//! - the exact coupled benchmark: a permeable cylinder beside a wire with the wire's images on
//!   the wall, where the Maxwell-stress force and the resulting velocity are known exactly;
//! - the identities every solve must satisfy (power balance, multiplier sums);
//! - the time integration (Euler then AB2) read back from `particles.csv`.
mod common;
use common::f64s;
use common::reference::tol;
use std::f64::consts::PI;

fn disk_in_cavity(n: usize) -> String {
    disk_in_cavity_on("regular", n)
}

fn disk_in_cavity_on(kind: &str, n: usize) -> String {
    format!(
        r#"
[domain]
kind = "circle"
center = [0.0, 0.0]
radius = 5.0
[mesh]
kind = "{kind}"
n = {n}
[field]
kind = "uniform"
b0 = [0.0, 0.0]
[[particles]]
center = [0.0, 0.0]
radius = 1.0
mu_r = 1.0
force = [1.0, 0.0]
torque = 1.0
"#
    )
}

fn exact_benchmark(n: usize) -> String {
    common::exact_benchmark(2.0, n)
}

fn run(dir: &std::path::Path, name: &str, text: &str, ranks: usize) -> serde_json::Value {
    let case = common::write_case(dir, &format!("{name}.toml"), text);
    let out = dir.join(name);
    common::run_ok(ranks, &case, &out, &[]);
    common::run_json(&out)
}

fn assert_converges(what: &str, errors: &[f64]) {
    assert!(
        errors.windows(2).all(|w| w[1].abs() < w[0].abs()),
        "{what}: errors not decreasing {errors:?}"
    );
    assert!(
        errors.last().unwrap().abs() < tol("coupled.finest_error"),
        "{what}: finest error {:?} ≥ 1%",
        errors.last()
    );
}

/// The paper's scheme converges at first order (the default's accuracy: tests/accuracy.rs).
#[test]
fn disk_mobility_and_rotation_rate_converge_to_the_exact_values() {
    let dir = tempfile::tempdir().unwrap();
    let (r, a, eta) = (5.0f64, 1.0f64, 1.0);
    let mobility = ((r / a).ln() - (r * r - a * a) / (r * r + a * a)) / (4.0 * PI * eta);
    let rotation = (r * r - a * a) / (4.0 * PI * eta * a * a * r * r);
    let (mut eu, mut ew) = (Vec::new(), Vec::new());
    let (sums, drags, power_tol) = (
        tol("coupled.disk_multiplier_sum"),
        tol("coupled.disk_drag"),
        tol("coupled.disk_power_balance"),
    );
    for n in [40usize, 80, 160] {
        let text = common::with_scheme(&disk_in_cavity(n), common::PAPER_SCHEME);
        let info = run(dir.path(), &format!("mob{n}"), &text, 2);
        let v = f64s(&info["particles"][0]["velocity"]);
        let (e1, e2) = ((v[0] - mobility) / mobility, (v[2] - rotation) / rotation);
        println!("n = {n:3}: U = {:.6e} (exact {mobility:.6e}, error {e1:.3e}), ω = {:.6e} (exact {rotation:.6e}, error {e2:.3e})", v[0], v[2]);
        let d = &info["diagnostics"];
        let sum = f64s(&d["multiplier_sum"][0]);
        assert!(
            (sum[0] + 1.0).abs() < sums && sum[1].abs() < sums && (sum[2] + 1.0).abs() < sums,
            "Σλ = -F_ext: {sum:?}"
        );
        let drag = f64s(&d["hydrodynamic_force"][0]);
        assert!(
            (drag[0] + 1.0).abs() < drags && (drag[2] + 1.0).abs() < drags,
            "drag balances the load: {drag:?}"
        );
        let power = v[0] * 1.0 + v[2] * 1.0;
        let diss = d["dissipation"].as_f64().unwrap();
        assert!(
            ((diss - power) / power).abs() < power_tol,
            "dissipation {diss} vs F·U + T·ω {power}"
        );
        eu.push(e1);
        ew.push(e2);
    }
    assert_converges("mobility", &eu);
    assert_converges("rotation rate", &ew);
}

#[test]
fn fitted_mode_reproduces_mobility_and_rotation_rate_to_a_tenth_of_a_percent() {
    // The boundary-fitted reference (§4.1): constraints at the boundary nodes, pressure free
    // to jump across the particle boundary.
    let dir = tempfile::tempdir().unwrap();
    let (r, a) = (5.0f64, 1.0f64);
    let mobility = ((r / a).ln() - (r * r - a * a) / (r * r + a * a)) / (4.0 * PI);
    let rotation = (r * r - a * a) / (4.0 * PI * a * a * r * r);
    for n in [16usize, 32] {
        let info = run(
            dir.path(),
            &format!("fit{n}"),
            &disk_in_cavity_on("fitted", n),
            2,
        );
        let v = f64s(&info["particles"][0]["velocity"]);
        let (e1, e2) = ((v[0] - mobility) / mobility, (v[2] - rotation) / rotation);
        println!("fitted n = {n}: mobility error {e1:.3e}, rotation error {e2:.3e}");
        assert!(
            e1.abs() < tol("coupled.fitted_error") && e2.abs() < tol("coupled.fitted_error"),
            "fitted errors {e1:e} {e2:e}"
        );
    }
}

/// The paper's scheme converges at first order (the default's accuracy: tests/accuracy.rs).
#[test]
fn exact_coupled_benchmark_force_and_velocity_converge() {
    let dir = tempfile::tempdir().unwrap();
    let (mu0, i, a, d, r) = (1.0f64, 1.0f64, 1.0f64, 6.0f64, 4.0f64);
    let beta = (2.0 - 1.0) / (2.0 + 1.0);
    let force = mu0 * beta * i * i * a * a / (2.0 * PI * d * (d * d - a * a));
    let speed = force * ((r / a).ln() - (r * r - a * a) / (r * r + a * a)) / (4.0 * PI);
    println!("exact F = {force:.6e}, U = {speed:.6e}");
    let (mut ef, mut eu, mut devs) = (Vec::new(), Vec::new(), Vec::new());
    for n in [32usize, 64, 128] {
        let text = common::with_scheme(&exact_benchmark(n), common::PAPER_SCHEME);
        let info = run(dir.path(), &format!("ex{n}"), &text, 2);
        let p = &info["particles"][0];
        let (f, v) = (f64s(&p["magnetic_force"]), f64s(&p["velocity"]));
        let diag = &info["diagnostics"];
        let (diss, pow) = (
            diag["dissipation"].as_f64().unwrap(),
            diag["magnetic_power"].as_f64().unwrap(),
        );
        let sum = f64s(&diag["multiplier_sum"][0]);
        let dev = diag["interior_deviation"][0].as_f64().unwrap();
        println!(
            "n = {n:3}: F = {:.6e} (error {:.3e}), U = {:.6e} (error {:.3e}), power balance {:.1e}, |Σλ|/F {:.1e}, interior deviation {dev:.3e}",
            f[0], (f[0] - force) / force, v[0], (v[0] - speed) / speed, (diss - pow) / pow, sum[0].hypot(sum[1]) / force
        );
        assert!(
            ((diss - pow) / pow).abs() < tol("coupled.benchmark_power_balance"),
            "power balance"
        );
        let (drags, sums, symmetry) = (
            tol("coupled.benchmark_drag") * force,
            tol("coupled.benchmark_multiplier_sum") * force,
            tol("coupled.benchmark_symmetry"),
        );
        // The drag on a contour around the particle balances the Maxwell-stress force.
        let drag = f64s(&diag["hydrodynamic_force"][0]);
        assert!(
            (drag[0] + f[0]).abs() < drags && (drag[1] + f[1]).abs() < drags,
            "drag {drag:?} vs magnetic force {f:?}"
        );
        assert!(
            sum[0].hypot(sum[1]) < sums,
            "Σλ must vanish (no external force)"
        );
        assert!(
            f[1].abs() < symmetry * force && v[1].abs() < symmetry * speed,
            "symmetry: no y motion"
        );
        devs.push(dev);
        ef.push((f[0] - force) / force);
        eu.push((v[0] - speed) / speed);
    }
    assert_converges("magnetic force", &ef);
    assert_converges("particle velocity", &eu);
    // Rigid motion inside the particle is only enforced on the ring: it must improve with h.
    assert!(
        devs.windows(2).all(|w| w[1] < w[0])
            && devs[2] < tol("coupled.benchmark_interior_deviation"),
        "interior deviation {devs:?}"
    );
}

#[test]
fn particle_velocity_is_the_same_on_1_2_and_3_ranks() {
    let dir = tempfile::tempdir().unwrap();
    let u: Vec<f64> = (1..=3)
        .map(|ranks| {
            f64s(
                &run(
                    dir.path(),
                    &format!("r{ranks}"),
                    &exact_benchmark(32),
                    ranks,
                )["particles"][0]["velocity"],
            )[0]
        })
        .collect();
    println!("U on 1, 2, 3 ranks: {u:?}");
    for x in &u[1..] {
        assert!(
            ((x - u[0]) / u[0]).abs() < tol("coupled.velocity_across_ranks"),
            "{u:?}"
        );
    }
}

fn two_particles(n: usize) -> String {
    format!(
        r#"
[domain]
kind = "circle"
center = [0.5, 0.5]
radius = 0.5
[mesh]
n = {n}
[field]
kind = "rotating"
b0 = 1.0
omega = 1.0
[[particles]]
center = [0.42, 0.48]
radius = 0.025
mu_r = 2.0
[[particles]]
center = [0.5, 0.53]
radius = 0.025
mu_r = 2.0
[time]
dt = 0.5
t_end = 1.5
[output]
every = 3
"#
    )
}

/// Rows of `particles.csv` as numbers (header checked).
fn read_tracks(out: &std::path::Path) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(out.join("particles.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("step,t,id,x,y,theta,u,v,omega,fx,fy,torque")
    );
    lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect()
}

#[test]
fn particles_move_by_euler_then_adams_bashforth_and_ranks_agree() {
    let dir = tempfile::tempdir().unwrap();
    let case = common::write_case(dir.path(), "two.toml", &two_particles(80));
    let mut tracks = Vec::new();
    // Small particles in a strong field: the force is a ~1e-5 difference of O(1) Maxwell
    // stresses, so A is solved to 1e-15 here to compare the partitions at round-off.
    for ranks in [1usize, 2] {
        let out = dir.path().join(format!("out{ranks}"));
        common::run_ok(ranks, &case, &out, &["-magnetic_ksp_rtol", "1e-15"]);
        tracks.push(read_tracks(&out));
    }
    let rows = &tracks[0];
    assert_eq!(rows.len(), 4 * 2, "steps 0..=3, two particles each");
    let dt = 0.5;
    let step_tol = tol("coupled.euler_ab2_step");
    for id in 0..2 {
        let r: Vec<&Vec<f64>> = rows.iter().filter(|r| r[2] == id as f64).collect();
        for c in [3usize, 4, 5] {
            let v = c + 3; // x→u, y→v, θ→ω
                           // Step 1: explicit Euler; steps 2, 3: AB2.
            let euler = r[0][c] + dt * r[0][v];
            assert!((r[1][c] - euler).abs() < step_tol, "Euler step");
            for k in 2..4 {
                let ab2 = r[k - 1][c] + dt * (1.5 * r[k - 1][v] - 0.5 * r[k - 2][v]);
                assert!((r[k][c] - ab2).abs() < step_tol, "AB2 step {k}");
            }
        }
        let moved = (r[3][3] - r[0][3]).hypot(r[3][4] - r[0][4]);
        println!("particle {id}: moved {moved:.3e}");
        assert!(
            moved > tol("coupled.euler_ab2_moved"),
            "the particles must attract and move"
        );
    }
    // Each quantity (x, y, θ, u, v, ω) relative to its largest magnitude in the run: a
    // component that passes near zero would otherwise turn round-off into a large ratio
    // (measured: at most 4e-11 this way; per entry, 1.0e-9 on a velocity component of 7e-6).
    for c in 3..9 {
        let scale = rows.iter().map(|r| r[c].abs()).fold(1e-300, f64::max);
        for (a, b) in tracks[0].iter().zip(&tracks[1]) {
            let d = (a[c] - b[c]).abs() / scale;
            assert!(
                d < tol("coupled.euler_ab2_across_ranks"),
                "1 vs 2 ranks, column {c}: {} {} ({d:.1e})",
                a[c],
                b[c]
            );
        }
    }
}

/// The coupled LDLᵀ in the fixed nested-dissection order (`stokes::direct`, the default)
/// solves the same system as PETSc's MUMPS with AMF (`-stokes_fixed_ordering false`), with
/// fewer flops than MUMPS's own AMF order in the same driver (`-stokes_mat_mumps_icntl_7 2`):
/// measured 1.08 against 1.80 GFlop on this mesh (n = 80, 2 ranks).
#[test]
fn fixed_order_factorisation_matches_petscs_with_fewer_flops() {
    let dir = tempfile::tempdir().unwrap();
    let case = common::write_case(dir.path(), "two.toml", &two_particles(80));
    let variants: [&[&str]; 3] = [
        &[],
        &["-stokes_fixed_ordering", "false"],
        &["-stokes_mat_mumps_icntl_7", "2"],
    ];
    let (mut tracks, mut flops) = (Vec::new(), Vec::new());
    for (k, petsc) in variants.iter().enumerate() {
        let out = dir.path().join(format!("out{k}"));
        common::run_ok(2, &case, &out, petsc);
        tracks.push(read_tracks(&out));
        flops.push(common::run_json(&out)["factor_flops"].as_f64());
    }
    println!("GFlop per factorisation: fixed order {flops:?}");
    for other in &tracks[1..] {
        for (a, b) in tracks[0].iter().zip(other) {
            for (x, y) in a.iter().zip(b).skip(3).take(6) {
                let scale = x.abs().max(1e-9);
                assert!(
                    ((x - y) / scale).abs() < tol("coupled.fixed_order_vs_petsc"),
                    "orderings differ: {x} {y}"
                );
            }
        }
    }
    let (fixed, amf) = (flops[0].expect("fixed order"), flops[2].expect("AMF"));
    assert!(flops[1].is_none(), "PETSc's MUMPS reports no flops");
    assert!(
        fixed < 0.8 * amf,
        "fixed order {fixed:.3e} against AMF {amf:.3e} flops"
    );
}

/// The rigid-ring Schur complement method (fixed fluid LU + CG on the multipliers) solves the
/// same system as the monolithic one: same velocity, force and torque balance, on 2 ranks,
/// for the prescribed-force disk and the wire benchmark.
#[test]
fn ring_schur_method_matches_the_monolithic_solve() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [("disk", disk_in_cavity(32)), ("wire", exact_benchmark(32))];
    let ring_tol = tol("coupled.ring_schur_vs_monolithic");
    for (name, text) in cases {
        let mut v = Vec::new();
        for method in ["monolithic", "ring-schur"] {
            let text = format!("{text}[solver]\nstokes_method = \"{method}\"\n");
            let info = run(dir.path(), &format!("{name}-{method}"), &text, 2);
            v.push(f64s(&info["particles"][0]["velocity"]));
        }
        let scale = v[0][0].hypot(v[0][1]);
        for (c, (mono, ring)) in v[0].iter().zip(&v[1]).take(2).enumerate() {
            let rel = (ring - mono).abs() / scale;
            println!(
                "{name}: U_{c} monolithic {mono:.12e}, ring-schur {ring:.12e}, difference {rel:.1e}"
            );
            assert!(rel < ring_tol, "{name}: velocity differs by {rel:e}");
        }
        let rel = (v[1][2] - v[0][2]).abs() / v[0][2].abs().max(scale);
        assert!(rel < ring_tol, "{name}: rotation rate differs by {rel:e}");
    }
}

/// The ring-Schur CG with the patch preconditioner (`solver::ring_schur::patch`) needs the
/// same number of iterations on every mesh: the patches carry the mesh-scale part of S exactly
/// (cold start, step 0, 8, 16 and 32 elements per diameter).
#[test]
fn ring_schur_iterations_stay_bounded_under_refinement() {
    let dir = tempfile::tempdir().unwrap();
    let mut its = Vec::new();
    for n in [32, 64, 128] {
        let text = format!(
            "{}[solver]\nstokes_method = \"ring-schur\"\n",
            exact_benchmark(n)
        );
        let case = common::write_case(dir.path(), &format!("w{n}.toml"), &text);
        let out = dir.path().join(format!("w{n}"));
        common::run_ok(2, &case, &out, &[]);
        let info = common::run_json(&out);
        assert_eq!(info["steps"].as_u64(), Some(0), "one static solve");
        its.push(info["ksp"]["stokes"]["iterations"].as_i64().unwrap());
    }
    println!("ring-Schur CG iterations at n = 32, 64, 128: {its:?}");
    assert!(its.iter().all(|&k| (1..=8).contains(&k)), "{its:?}");
    assert!(
        its.iter().max().unwrap() - its.iter().min().unwrap() <= 1,
        "{its:?}"
    );
}

/// The fully iterative path (ring-Schur CG outside, FGMRES + fieldsplit with BoomerAMG on the
/// velocity and the pressure mass matrix on the Schur complement inside) solves the same
/// system as the direct one, and its inner iterations stay below 36 and barely grow under
/// refinement (measured 27 → 30 at 8 and 16 elements per diameter; 49 → 52 before the mass
/// matrix got SSOR sweeps instead of its diagonal).
#[test]
fn iterative_fluid_solve_matches_the_direct_one_and_stays_bounded() {
    let dir = tempfile::tempdir().unwrap();
    let mut inner = Vec::new();
    for n in [32, 64] {
        let text = format!(
            "{}[solver]\nstokes_method = \"ring-schur\"\n",
            exact_benchmark(n)
        );
        let case = common::write_case(dir.path(), &format!("w{n}.toml"), &text);
        let mut u = Vec::new();
        for (name, petsc) in [
            ("direct", &[][..]),
            (
                "iterative",
                &[
                    "-stokes_fluid_pc_type",
                    "fieldsplit",
                    "-stokes_fluid_ksp_converged_reason",
                ][..],
            ),
        ] {
            let out = dir.path().join(format!("{name}{n}"));
            let o = common::run_case(2, &case, &out, petsc);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let most = String::from_utf8_lossy(&o.stdout)
                .lines()
                .filter(|l| l.contains("stokes_fluid_ solve converged"))
                .filter_map(|l| l.rsplit(' ').next()?.parse::<u32>().ok())
                .max();
            inner.extend(most);
            u.push(f64s(&common::run_json(&out)["particles"][0]["velocity"])[0]);
        }
        let rel = (u[1] - u[0]).abs() / u[0].abs();
        println!(
            "n = {n}: U direct {:.12e}, iterative {:.12e}, difference {rel:.1e}",
            u[0], u[1]
        );
        assert!(
            rel < tol("coupled.iterative_vs_direct"),
            "iterative fluid solve differs by {rel:e}"
        );
    }
    println!("most inner iterations per fluid solve at n = 32, 64: {inner:?}");
    assert_eq!(inner.len(), 2);
    assert!(
        inner[1] <= 36 && inner[1] * 100 <= inner[0] * 115,
        "{inner:?}"
    );
}

/// magsim's own solver options are checked where they are read (`stokes::solver::options`):
/// a patch width that is not positive, or a negative number of steps to reserve, stops the run
/// before any solve with exit code 2, the option's name and the fix, and leaves no output
/// directory.
#[test]
fn an_out_of_range_solver_option_exits_2_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        "{}[solver]\nstokes_method = \"ring-schur\"\n",
        exact_benchmark(32)
    );
    let case = common::write_case(dir.path(), "w.toml", &text);
    let out = dir.path().join("out");
    let bad = [
        (
            "-stokes_ring_patch_margin",
            "0",
            "0 is not a positive width",
        ),
        (
            "-stokes_reserve_steps",
            "-1",
            "-1 is not a number of steps ≥ 0",
        ),
    ];
    for (name, value, why) in bad {
        let o = common::run_case(2, &case, &out, &[name, value]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.contains(&format!("invalid solver option {name}: {why}"))
                && err.contains("check --explain"),
            "{err}"
        );
        assert!(!out.exists(), "no half-written output");
    }
}
