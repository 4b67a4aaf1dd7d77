//! Hard cases of contact and time stepping (issue: hard cases). Each run must complete with
//! finite values, no overlap, particles inside the domain and the force balance satisfied to a
//! stated tolerance, or stop with exit code 3:
//! 1. near contact: two particles at gap 0.02 a, one particle at gap 0.05 a from the wall
//!    (force balance: the rigid-body rows Σλ = -F_contact to 1e-9 F0 and the power balance
//!    with the contact power to 1e-8; the contour drag F_h is printed, not asserted, because
//!    its cut-off reaches the wall and splits the narrow gap there);
//! 2. a time step beyond the explicit stability limit stops with exit code 3 and keeps the
//!    steps before it;
//! 3. a diverged solve (magnetic, Stokes, and a ring-Schur solve that fails only at step 1);
//! 4. (ignored, `scripts/verify-hard`) the coarse 17-particle chain for 2000 steps.
//!
//! The magnetic hard cases (permeability contrast, the partition boundary) are in
//! `tests/hard_cases_magnetic.rs`.
mod common;
mod hard;
use common::f64s;
use common::reference::{reference, tol};
use hard::{assert_sane, gaps, launch, num, run, sci, stderr, Domain};
use std::path::Path;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

// ---------------------------------------------------------------------------------------------
// 1. Near contact

const A: f64 = 0.025;
const CAVITY: Domain = Domain::Circle {
    center: [0.5, 0.5],
    radius: 0.5,
};

/// Uniform field B0 = (30, 0) in the circular cavity of the §5.1 cases (n = 80, 4 elements
/// per diameter), particles a = 0.025, mu_r = 2, at `centers`; `tail` appends sections.
fn cavity_case(centers: &[[f64; 2]], tail: &str) -> String {
    let mut s = String::from(
        "[domain]\nkind = \"circle\"\ncenter = [0.5, 0.5]\nradius = 0.5\n[mesh]\nn = 80\n\
         [field]\nkind = \"uniform\"\nb0 = [30.0, 0.0]\n",
    );
    for c in centers {
        s += &format!(
            "[[particles]]\ncenter = [{:?}, {:?}]\nradius = {A}\nmu_r = 2.0\n",
            c[0], c[1]
        );
    }
    s + tail
}

/// The Glowinski repulsion F0 ((ρ - g)/ρ)² (README "Contact") on every particle: pairs
/// along the line of centres, the wall along its normal.
fn contact_forces(centers: &[[f64; 2]], range: f64, strength: f64) -> Vec<[f64; 2]> {
    let push = |g: f64| {
        if g < range {
            strength * ((range - g) / range).powi(2)
        } else {
            0.0
        }
    };
    let mut f = vec![[0.0; 2]; centers.len()];
    for (i, c) in centers.iter().enumerate() {
        let (g, n) = CAVITY.wall_gap(*c, A);
        f[i][0] -= push(g) * n[0];
        f[i][1] -= push(g) * n[1];
        for (j, d) in centers.iter().enumerate().skip(i + 1) {
            let e = [d[0] - c[0], d[1] - c[1]];
            let r = e[0].hypot(e[1]);
            let p = push(r - 2.0 * A);
            for k in 0..2 {
                f[i][k] -= p * e[k] / r;
                f[j][k] += p * e[k] / r;
            }
        }
    }
    f
}

/// Five steps (dt = 0.02) of `centers` on 2 ranks, starting at gap `gap0` (asserted from
/// contacts.csv step 0); asserts finite values, gaps ≥ 0,
/// particles inside, the rigid-body rows (Σλ = -F_contact, to 1e-9 F0), the power balance
/// with the contact power (to 1e-8) and that the contact force acted.
fn near_contact(name: &str, centers: &[[f64; 2]], gap0: f64) {
    let dir = tempfile::tempdir().unwrap();
    // contact.min_gap = 0: the default hard core (ρ = 0.25 a here) would push the particles
    // to ρ before step 0, and the near-contact solve would never happen.
    let tail = "[contact]\nkind = \"soft\"\nmin_gap = 0.0\n[time]\ndt = 0.02\nt_end = 0.1\n";
    let text = cavity_case(centers, tail);
    let info = run(dir.path(), name, &text, 2, None);
    let out = dir.path().join(name);
    let radii = vec![A; centers.len()];
    let (rows, clearance, min_csv) = assert_sane(&out, CAVITY, &radii);
    assert_eq!(rows.len(), 6 * centers.len(), "steps 0..=5");
    let g = gaps(&out);
    let contact = &info["contact"];
    let min_gap = num(&contact["min_gap"]);
    let (range, strength) = (
        num(&contact["model"]["range"]),
        num(&contact["model"]["strength"]),
    );
    println!(
        "{name}: gap per step {}; run.json min_gap {min_gap:.3e} ({:.3} a), wall clearance {clearance:.3e}, contact range {range:.3e}, strength {strength:.4e}, projections {}",
        sci(&g, 3),
        min_gap / A,
        contact["projections"]
    );
    assert!(
        ((g[0] - gap0) / gap0).abs() < tol("hard_cases_contact.initial_gap"),
        "initial gap {} vs {gap0}",
        g[0]
    );
    assert!(min_gap >= 0.0, "overlap: min gap {min_gap:e}");
    assert!(
        min_gap <= min_csv * (1.0 + tol("hard_cases_contact.min_gap_vs_csv")),
        "run.json min_gap {min_gap:e} above contacts.csv {min_csv:e}"
    );
    // The rigid-body rows of the last solve: -Σλ_i = F_ext,i (the contact load), no torque.
    let parts = info["particles"].as_array().unwrap();
    let x: Vec<[f64; 2]> = parts
        .iter()
        .map(|p| {
            let c = f64s(&p["center"]);
            [c[0], c[1]]
        })
        .collect();
    let fc = contact_forces(&x, range, strength);
    let d = &info["diagnostics"];
    let mut ext_power = 0.0;
    let mut largest = 0.0f64;
    let (rows_tol, torque_tol) = (
        tol("hard_cases_contact.near_multiplier_sum"),
        tol("hard_cases_contact.near_multiplier_torque"),
    );
    for (i, p) in parts.iter().enumerate() {
        let sum = f64s(&d["multiplier_sum"][i]);
        let (u, fm) = (f64s(&p["velocity"]), f64s(&p["magnetic_force"]));
        let fh = f64s(&d["hydrodynamic_force"][i]);
        // The near-contact magnetic forces act as a load beside the contact's.
        let fx = rigid_row_magnetic_load(p);
        let err = (sum[0] + fc[i][0] + fx[0]).hypot(sum[1] + fc[i][1] + fx[1]) / strength;
        // Reported, not asserted: F_h + F_mag + F_ext = 0 holds only when the cut-off ψ_i
        // (reach 2.5 h, src/magnetics/force.rs) neither touches the wall nor splits a gap
        // narrower than an element; here it does both (see the hard-cases report).
        let res: Vec<f64> = (0..2).map(|k| fh[k] + fm[k] + fc[i][k]).collect();
        println!(
            "{name}: particle {i}: U = {}, F_contact = {}, Σλ = {} (|Σλ + F_contact|/F0 = {err:.1e}, Σr×λ = {:.1e}); F_mag = {}, F_h = {}, F_h + F_mag + F_contact = {}",
            sci(&u, 4),
            sci(&fc[i], 4),
            sci(&sum[..2], 4),
            sum[2],
            sci(&fm[..2], 4),
            sci(&fh[..2], 4),
            sci(&res, 3)
        );
        assert!(u.iter().chain(&fm).chain(&fh).all(|v| v.is_finite()));
        assert!(
            err < rows_tol,
            "{name}: Σλ {sum:?} vs contact force {:?}",
            fc[i]
        );
        assert!(
            (sum[2] + fx[2]).abs() < torque_tol * strength * A,
            "{name}: central contact force, no torque: {}",
            sum[2] + fx[2]
        );
        ext_power += (fc[i][0] + fx[0]) * u[0] + (fc[i][1] + fx[1]) * u[1] + fx[2] * u[2];
        largest = largest.max(fc[i][0].hypot(fc[i][1]));
    }
    assert!(
        largest > tol("hard_cases_contact.near_contact_acts") * strength,
        "{name}: the contact force must act in the last solve (largest {largest:e})"
    );
    // ∫2ηD:D = -∫T:D(u) + Σ F_ext·U (eq. 33 tested with v = u).
    let (diss, pow) = (
        num(&d["dissipation"]),
        num(&d["magnetic_power"]) + num(&d["spread_power"]),
    );
    let balance = (diss - pow - ext_power) / diss;
    println!(
        "{name}: dissipation {diss:.10e} = magnetic power {pow:.10e} + contact power {ext_power:.4e}, relative residual {balance:.1e}"
    );
    assert!(
        balance.abs() < tol("hard_cases_contact.near_power_balance"),
        "{name}: power balance {balance:e}"
    );
}

/// The magnetic load on a particle's rigid-body rows (run.json `magnetic_load`): the
/// near-contact replacement's difference with the paper's body force (zero outside a
/// cluster), the whole magnetic force with `stokes.magnetic_load = "rigid"`.
fn rigid_row_magnetic_load(p: &serde_json::Value) -> [f64; 3] {
    let m = f64s(&p["magnetic_load"]);
    [m[0], m[1], m[2]]
}

#[test]
fn two_particles_at_gap_0_02a_stay_apart_and_balance() {
    let g = 0.02 * A;
    let dx = A + 0.5 * g;
    near_contact("pair-0.02a", &[[0.5 - dx, 0.5], [0.5 + dx, 0.5]], g);
}

#[test]
fn particle_at_gap_0_05a_from_the_wall_stays_inside_and_balances() {
    let g = 0.05 * A;
    near_contact("wall-0.05a", &[[0.5, 1.0 - A - g]], g);
}

/// Hard contact (the default): the pair of `approaching_pair` closes, then is held at the
/// target gap g* = ρ = a/4 by its contact force, solved with the flow. Asserts the gap, a
/// compressive force, the rigid-body rows Σλ_i = -F_contact,i (1e-9) and the power balance
/// with the contact power (1e-8).
#[test]
fn hard_contact_holds_a_closing_pair_at_the_target_gap_and_balances() {
    let dir = tempfile::tempdir().unwrap();
    let info = run(dir.path(), "hard", &approaching_pair(0.02, ""), 2, Some(15));
    let out = dir.path().join("hard");
    let (_, _, min_gap) = assert_sane(&out, CAVITY, &[A, A]);
    let g = gaps(&out);
    let target = num(&info["contact"]["hard"]["target_gap"]);
    println!(
        "hard contact: g* = {target:.4e}, gap per step {}",
        sci(&g, 12)
    );
    let r = reference("hard_cases_contact.hard_target_gap");
    assert!(
        (target - r.value * A).abs() < r.tol,
        "g* = ρ = a/4 on n = 80"
    );
    let first = g
        .iter()
        .position(|&x| x < target * (1.0 + tol("hard_cases_contact.hard_closed")))
        .expect("the pair closes");
    assert!(
        first <= 10 && g[..first].windows(2).all(|w| w[1] < w[0]),
        "closes: {g:?}"
    );
    assert!(
        g[first..]
            .iter()
            .all(|&x| (x - target).abs() < tol("hard_cases_contact.hard_held_gap") * target),
        "held: {g:?}"
    );
    assert!(
        min_gap > target * (1.0 - tol("hard_cases_contact.hard_never_below")),
        "never below g*: {min_gap:e}"
    );
    let parts = info["particles"].as_array().unwrap();
    let d = &info["diagnostics"];
    let mut contact_power = 0.0;
    for (i, p) in parts.iter().enumerate() {
        let (fc, u) = (f64s(&p["contact_force"]), f64s(&p["velocity"]));
        let sum = f64s(&d["multiplier_sum"][i]);
        let fx = rigid_row_magnetic_load(p);
        let err = (sum[0] + fc[0] + fx[0]).hypot(sum[1] + fc[1] + fx[1]) / fc[0].hypot(fc[1]);
        println!(
            "particle {i}: F_contact = {}, Σλ = {}, |Σλ + F_contact|/|F_contact| = {err:.1e}",
            sci(&fc, 6),
            sci(&sum, 6)
        );
        assert!(
            err < tol("hard_cases_contact.hard_multiplier_sum"),
            "Σλ {sum:?} vs contact force {fc:?}"
        );
        // Compressive: particle 0 (left) pushed to -x, particle 1 to +x.
        let sign = if i == 0 { -1.0 } else { 1.0 };
        assert!(sign * fc[0] > 0.0, "compressive contact force {fc:?}");
        contact_power += (fc[0] + fx[0]) * u[0] + (fc[1] + fx[1]) * u[1] + fx[2] * u[2];
    }
    let (diss, pow) = (
        num(&d["dissipation"]),
        num(&d["magnetic_power"]) + num(&d["spread_power"]),
    );
    let balance = (diss - pow - contact_power) / diss;
    println!("dissipation {diss:.10e} = magnetic power {pow:.10e} + contact power {contact_power:.3e} ({balance:.1e})");
    assert!(
        balance.abs() < tol("hard_cases_contact.hard_power_balance"),
        "power balance {balance:e}"
    );
    assert_eq!(info["contact"]["hard"]["releases"], 0);
}

/// The ring-Schur method holds hard contacts as the monolithic one does: the same closing
/// pair, 15 steps, monolithic on 2 ranks against ring-schur on 1, 2 and 3. The contact forces are further constraint rows of its
/// multiplier CG (`solver::ring_schur::constraint`), so positions, velocities and contact
/// forces agree with the monolithic LDLᵀ to the CG's tolerance.
#[test]
fn ring_schur_holds_hard_contacts_as_the_monolithic_solve() {
    let dir = tempfile::tempdir().unwrap();
    let mut tracks_of = Vec::new();
    let mut forces = Vec::new();
    // Ring-schur also on 1 and 3 ranks: the multipliers live on the last rank, the fluid on all.
    let runs = [
        ("monolithic", 2),
        ("ring-schur", 2),
        ("ring-schur", 1),
        ("ring-schur", 3),
    ];
    for (method, ranks) in runs {
        let text =
            approaching_pair(0.02, "") + &format!("[solver]\nstokes_method = \"{method}\"\n");
        let name = format!("{method}-{ranks}");
        let info = run(dir.path(), &name, &text, ranks, Some(15));
        let active = &info["contact"]["hard"]["most_active"];
        assert_eq!(active, 1, "{name}: one contact");
        tracks_of.push(hard::tracks(&dir.path().join(&name)));
        let parts = info["particles"].as_array().unwrap();
        forces.push(
            parts
                .iter()
                .map(|p| f64s(&p["contact_force"]))
                .collect::<Vec<_>>(),
        );
    }
    let mono = &tracks_of[0];
    // Columns: step, t, id, x, y, theta, u, v, omega.
    let speed = mono.iter().map(|r| r[6].hypot(r[7])).fold(0.0, f64::max);
    let t = tol("coupled.ring_schur_vs_monolithic");
    for k in 1..runs.len() {
        let (ring, ranks) = (&tracks_of[k], runs[k].1);
        assert_eq!(mono.len(), ring.len());
        let (mut dx, mut du) = (0.0f64, 0.0f64);
        for (m, r) in mono.iter().zip(ring) {
            dx = dx.max((m[3] - r[3]).hypot(m[4] - r[4]) / A);
            du = du.max((m[6] - r[6]).hypot(m[7] - r[7]) / speed);
        }
        let df = (forces[0].iter().zip(&forces[k]))
            .map(|(m, r)| (m[0] - r[0]).hypot(m[1] - r[1]) / m[0].hypot(m[1]))
            .fold(0.0, f64::max);
        println!(
            "ring-schur on {ranks} rank(s) against monolithic over 15 steps: |Δx|/a {dx:.1e}, \
             |ΔU|/max|U| {du:.1e}, |ΔF_contact|/|F_contact| {df:.1e}"
        );
        assert!(
            dx < t && du < t && df < t,
            "{ranks} ranks: {dx:e} {du:e} {df:e}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// 2. Stability limit

/// The pair at gap 0.5 a drawn together by B0 = (30, 0), with `contact` appended.
fn approaching_pair(dt: f64, contact: &str) -> String {
    let dx = A + 0.25 * A;
    cavity_case(
        &[[0.5 - dx, 0.5], [0.5 + dx, 0.5]],
        &format!("{contact}[time]\ndt = {dt}\nt_end = 10.0\n"),
    )
}

/// A stiff soft repulsion set by hand: F0 = 10 (≈ 3 max|F_mag|, the earlier default) and no hard
/// core. The default contact caps F0 at the explicit limit of dt and keeps the pair a range
/// apart, so it cannot go unstable; this one overshoots once the pair is within range.
/// The mesh's own magnetic forces (`magnetic_range = 0`): F0 was set against them, and the
/// exact near-contact attraction is stronger.
const STIFF: &str =
    "[contact]\nkind = \"soft\"\nmin_gap = 0.0\nstrength = 10.0\nmagnetic_range = 0.0\n";

/// The number after `key` in `text` (e.g. "at step 6" → 6).
fn number_after(text: &str, key: &str) -> Option<f64> {
    let rest = &text[text.find(key)? + key.len()..];
    let end = rest
        .find(|c: char| !(c.is_ascii_digit() || ".e-+".contains(c)))
        .unwrap_or(rest.len());
    rest[..end].trim_end_matches('.').parse().ok()
}

#[test]
fn dt_beyond_the_stability_limit_stops_with_exit_3_and_keeps_the_earlier_steps() {
    let dir = tempfile::tempdir().unwrap();
    let radii = [A, A];
    // Stable: dt = 0.02, ten steps, the pair closes smoothly.
    let case = common::write_case(dir.path(), "stable.toml", &approaching_pair(0.02, STIFF));
    let out = dir.path().join("stable");
    let o = launch(2, &case, &out, Some(10), &[]);
    assert!(
        o.status.success(),
        "dt = 0.02 must be stable: {}",
        stderr(&o)
    );
    let (_, clearance, min_gap) = assert_sane(&out, CAVITY, &radii);
    let g = gaps(&out);
    println!(
        "dt = 0.02: exit 0, gap {:.3e} → {:.3e}, min gap {min_gap:.3e}, wall clearance {clearance:.3e}",
        g[0],
        g[g.len() - 1]
    );
    // Smooth: the gap closes and never reopens by more than 1 % of the contact range (an
    // overshooting step throws the pair apart: at dt = 0.05 the gap went 2.8e-3 → 7.4e-3).
    let range = 0.5 / 80.0; // ρ = min(h/2, a/4)
    let reopen = tol("hard_cases_contact.stable_reopening");
    assert!(
        g[g.len() - 1] < g[0] && g.windows(2).all(|w| w[1] < w[0] + reopen * range),
        "smooth approach {g:?}"
    );
    // Unstable: dt = 0.1 overshoots into the repulsion within a few steps.
    let case = common::write_case(dir.path(), "unstable.toml", &approaching_pair(0.1, STIFF));
    let out = dir.path().join("unstable");
    let o = launch(2, &case, &out, Some(12), &[]);
    let err = stderr(&o);
    let msg = err
        .lines()
        .find(|l| l.contains("magsim-mpi: error"))
        .unwrap_or("");
    println!("dt = 0.1: exit {:?}: {msg}", o.status.code());
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(msg.contains("try dt"), "{err}");
    let step = number_after(msg, "at step ").expect("step number") as usize;
    let proposal = number_after(msg, "try dt = ").expect("proposed dt");
    assert!(
        (1..12).contains(&step),
        "the failure comes after good steps: step {step}"
    );
    assert!(proposal > 0.0 && proposal < 0.1, "proposed dt {proposal}");
    // The steps before the failure are kept, every one and nothing after it: the step named
    // is either the solve that gave the runaway velocities (not written) or the step whose
    // motion was rejected after its output (written), so the last kept row is step or step-1.
    let (rows, _, min_gap) = assert_sane(&out, CAVITY, &radii);
    let last = rows.last().unwrap()[0] as usize;
    let f = hdf5::File::open(out.join("fields.h5")).expect("fields.h5 opens");
    let u: Vec<f64> = f
        .dataset(&format!("steps/{last}/u"))
        .expect("last kept step")
        .read_raw()
        .unwrap();
    println!(
        "dt = 0.1: stopped at step {step}, proposed dt {proposal:.3e}; kept {} rows (steps 0..={last}), fields.h5 /steps/{last}/u ({} values), min gap {min_gap:.3e}",
        rows.len(),
        u.len()
    );
    assert!(
        last + 1 == step || last == step,
        "last kept step {last} vs failure at step {step}"
    );
    let steps: Vec<usize> = rows.iter().map(|r| r[0] as usize).collect();
    let expected: Vec<usize> = (0..=last).flat_map(|k| [k, k]).collect();
    assert_eq!(steps, expected, "two rows for every step 0..={last}");
    assert!(u.iter().all(|v| v.is_finite()));
    assert!(
        f.group(&format!("steps/{}", last + 1)).is_err(),
        "nothing written after the last kept step"
    );
}

// ---------------------------------------------------------------------------------------------
// 3. Solver failures

/// Runs `case` on 2 ranks with `petsc`; asserts exit code 3 and returns the error line (and
/// all of stderr, for failure messages).
fn fails_with_exit_3(case: &Path, out: &Path, steps: usize, petsc: &[&str]) -> (String, String) {
    let o = launch(2, case, out, Some(steps), petsc);
    let err = stderr(&o);
    let msg = err
        .lines()
        .find(|l| l.contains("magsim-mpi: error"))
        .unwrap_or("")
        .to_string();
    println!("{petsc:?}: exit {:?}: {msg}", o.status.code());
    assert_eq!(o.status.code(), Some(3), "{err}");
    (msg, err)
}

/// As `fails_with_exit_3`, with a message naming `solver`, DIVERGED_ITS and the step; returns
/// the step.
fn diverges(case: &Path, out: &Path, steps: usize, petsc: &[&str], solver: &str) -> usize {
    let (msg, err) = fails_with_exit_3(case, out, steps, petsc);
    assert!(
        msg.contains(&format!("{solver} solve diverged")) && msg.contains("DIVERGED_ITS"),
        "{err}"
    );
    number_after(&msg, "at step ").expect("step in the message") as usize
}

/// A MUMPS phase that fails (here: 1 MB of working memory allowed, ICNTL(23)) stops the run
/// with exit code 3 and MUMPS's INFOG codes in the message, on every rank.
#[test]
fn a_failed_factorisation_exits_3_with_mumps_infog() {
    let dir = tempfile::tempdir().unwrap();
    let case = common::write_case(dir.path(), "pair.toml", &approaching_pair(0.02, ""));
    let out = dir.path().join("out");
    let petsc = ["-stokes_mat_mumps_icntl_23", "1"];
    let (msg, err) = fails_with_exit_3(&case, &out, 2, &petsc);
    assert!(
        msg.contains("MUMPS numeric factorisation failed: INFOG(1) = -19")
            && msg.contains("at step 0"),
        "{err}"
    );
    assert!(!out.join("particles.csv").exists(), "nothing to keep");
}

#[test]
fn diverged_solves_exit_3_with_the_reason_and_the_step() {
    let dir = tempfile::tempdir().unwrap();
    let case = common::write_case(dir.path(), "pair.toml", &approaching_pair(0.02, ""));
    // At step 0: nothing was written, so no output directory is left.
    for (k, (petsc, solver)) in [
        (&["-magnetic_ksp_max_it", "1"][..], "magnetic"),
        (
            &[
                "-stokes_ksp_type",
                "gmres",
                "-stokes_pc_type",
                "none",
                "-stokes_ksp_max_it",
                "3",
            ][..],
            "stokes",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let out = dir.path().join(format!("step0-{k}"));
        assert_eq!(diverges(&case, &out, 2, petsc, solver), 0);
        assert!(!out.join("particles.csv").exists(), "nothing to keep");
    }
    // After step 0: the ring-Schur CG's iterations vary a little as the pair closes without
    // contact forces (held, they stay at step 0's count). Measure them over 30 steps, then
    // cap them at step 0's count: the run stops at the first step that needs more, and keeps
    // the steps before it.
    let text = approaching_pair(0.02, "[contact]\ndisabled = true\n")
        + "[solver]\nstokes_method = \"ring-schur\"\n";
    let case = common::write_case(dir.path(), "ring.toml", &text);
    let out = dir.path().join("ring-measure");
    let o = common::magsim(2)
        .arg(&case)
        .arg("--output")
        .arg(&out)
        .args(["--steps", "30", "--", "-stokes_ring_ksp_converged_reason"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let its: Vec<usize> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .filter(|l| l.contains("stokes_ring_ solve converged"))
        .map(|l| number_after(l, "iterations ").unwrap() as usize)
        .collect();
    println!("ring-Schur CG iterations at steps 0-30: {its:?}");
    assert_eq!(its.len(), 31);
    let first = its.iter().position(|&k| k > its[0]);
    let first = first.expect("some step must need more iterations than step 0");
    let out = dir.path().join("ring-fail");
    let cap = its[0].to_string();
    let step = diverges(
        &case,
        &out,
        30,
        &["-stokes_ring_ksp_max_it", &cap],
        "stokes_ring",
    );
    assert_eq!(
        step, first,
        "fails at the first step needing more than {cap}"
    );
    let (rows, _, _) = assert_sane(&out, CAVITY, &[A, A]);
    let u = common::read_dataset(&out, "steps/0/u");
    println!(
        "ring-Schur failure at step {first}: kept {} rows, fields.h5 /steps/0/u finite ({} values)",
        rows.len(),
        u.len()
    );
    assert_eq!(rows.len(), 2 * first, "steps 0..{first} kept");
    assert!(rows.iter().all(|r| (r[0] as usize) < first));
    assert!(u.iter().all(|v| v.is_finite()));
}

// ---------------------------------------------------------------------------------------------
// 4. Long run (ignored; scripts/verify-hard)

/// Environment override of a long test's parameter.
fn env_or<T: std::str::FromStr>(key: &str, default: T) -> T {
    std::env::var(key)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

#[test]
#[ignore = "long: about 35 minutes on 2 ranks (1.0 s per step); run by scripts/verify-hard"]
fn coarse_chain_for_2000_steps_stays_finite_apart_and_inside() {
    // cases/chain-ma0.002.toml on the coarse mesh n = 80, fields every 500 steps.
    // HARD_CHAIN_STEPS (2000) and HARD_CHAIN_DT (the case's 0.02) override.
    let steps: usize = env_or("HARD_CHAIN_STEPS", 2000);
    let dt: f64 = env_or("HARD_CHAIN_DT", 0.02);
    let shipped = std::fs::read_to_string(Path::new(ROOT).join("cases/chain-ma0.002.toml"));
    let text = common::coarse_chain_text(&shipped.unwrap())
        .replace("every = 10", "every = 500")
        .replace("dt = 0.02", &format!("dt = {dt:?}"));
    assert!(text.contains("n = 80") && text.contains("every = 500"));
    let dir = tempfile::tempdir().unwrap();
    let case = common::write_case(dir.path(), "chain.toml", &text);
    let out = dir.path().join("chain");
    let start = std::time::Instant::now();
    let o = launch(2, &case, &out, Some(steps), &[]);
    let wall = start.elapsed().as_secs_f64();
    assert!(
        o.status.success(),
        "chain (dt = {dt}) failed after {wall:.0} s, exit {:?}:\n{}",
        o.status.code(),
        stderr(&o)
    );
    let (rows, clearance, min_csv) = assert_sane(&out, CAVITY, &[A; 17]);
    let info = common::run_json(&out);
    let min_gap = num(&info["contact"]["min_gap"]);
    println!(
        "chain n = 80, dt = {dt}, {steps} steps on 2 ranks: {wall:.0} s ({:.2} s/step), min gap {min_gap:.3e} (contacts.csv {min_csv:.3e}), wall clearance {clearance:.3e}, chains at the end {}, projections {}",
        wall / steps as f64,
        info["contact"]["chains"],
        info["contact"]["projections"]
    );
    assert_eq!(rows.len(), (steps + 1) * 17);
    assert!(min_gap >= 0.0, "overlap: {min_gap:e}");
}
