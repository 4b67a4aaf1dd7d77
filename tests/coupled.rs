//! The coupled solver against closed-form answers (issue: coupled solver):
//! - the 2-D mobility of a disk at the centre of a circular cavity under a prescribed force
//!   and torque (no magnetic field);
//! - the exact coupled benchmark: a permeable cylinder beside a wire with the wire's images on
//!   the wall, where the Maxwell-stress force and the resulting velocity are known exactly;
//! - the identities every solve must satisfy (power balance, multiplier sums);
//! - the time integration (Euler then AB2) read back from `particles.csv`.
mod common;
use std::f64::consts::PI;

fn disk_in_cavity(n: usize) -> String {
    format!(
        r#"
[domain]
kind = "circle"
center = [0.0, 0.0]
radius = 5.0
[mesh]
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

pub fn exact_benchmark(n: usize) -> String {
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
mu_r = 2.0
"#
    )
}

fn f64s(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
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
        errors.last().unwrap().abs() < 0.01,
        "{what}: finest error {:?} ≥ 1%",
        errors.last()
    );
}

#[test]
fn disk_mobility_and_rotation_rate_converge_to_the_exact_values() {
    let dir = tempfile::tempdir().unwrap();
    let (r, a, eta) = (5.0f64, 1.0f64, 1.0);
    let mobility = ((r / a).ln() - (r * r - a * a) / (r * r + a * a)) / (4.0 * PI * eta);
    let rotation = (r * r - a * a) / (4.0 * PI * eta * a * a * r * r);
    let (mut eu, mut ew) = (Vec::new(), Vec::new());
    for n in [40usize, 80, 160] {
        let info = run(dir.path(), &format!("mob{n}"), &disk_in_cavity(n), 2);
        let v = f64s(&info["particles"][0]["velocity"]);
        let (e1, e2) = ((v[0] - mobility) / mobility, (v[2] - rotation) / rotation);
        println!("n = {n:3}: U = {:.6e} (exact {mobility:.6e}, error {e1:.3e}), ω = {:.6e} (exact {rotation:.6e}, error {e2:.3e})", v[0], v[2]);
        let d = &info["diagnostics"];
        let sum = f64s(&d["multiplier_sum"][0]);
        assert!(
            (sum[0] + 1.0).abs() < 1e-8 && sum[1].abs() < 1e-8 && (sum[2] + 1.0).abs() < 1e-8,
            "Σλ = -F_ext: {sum:?}"
        );
        let power = v[0] * 1.0 + v[2] * 1.0;
        let diss = d["dissipation"].as_f64().unwrap();
        assert!(
            ((diss - power) / power).abs() < 1e-8,
            "dissipation {diss} vs F·U + T·ω {power}"
        );
        eu.push(e1);
        ew.push(e2);
    }
    assert_converges("mobility", &eu);
    assert_converges("rotation rate", &ew);
}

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
        let info = run(dir.path(), &format!("ex{n}"), &exact_benchmark(n), 2);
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
        assert!(((diss - pow) / pow).abs() < 1e-6, "power balance");
        assert!(
            sum[0].hypot(sum[1]) < 1e-8 * force,
            "Σλ must vanish (no external force)"
        );
        assert!(
            f[1].abs() < 1e-8 * force && v[1].abs() < 1e-8 * speed,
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
        devs.windows(2).all(|w| w[1] < w[0]) && devs[2] < 0.025,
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
        assert!(((x - u[0]) / u[0]).abs() < 1e-10, "{u:?}");
    }
}
