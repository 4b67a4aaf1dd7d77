//! Near-contact magnetic forces (`magnetics::near_contact`): a pair 0.15 a apart along a
//! uniform field, on a mesh of h = 0.3 a (the chain's resolution), placed at four offsets
//! within an element. The mesh's Maxwell-stress pair force depends on the offset (the gap is
//! half an element); with the replacement (default `contact.magnetic_range` = 3 h) the pair
//! force is the exact one at every offset.
//!
//! Reference: the Rayleigh multipole series of two cylinders (μ_r = 2, a = 0.025, gap 0.15 a,
//! H = 1, μ0 = 1), summed to order 48 by an independent NumPy script during development:
//! F = 4.8925e-3 (attracting). Its line-dipole limit would be 3.51e-3.
mod common;
use common::reference::{reference, tol};

/// The pair about (0.5 + s h, 0.5 + 0.37 s h) in a cavity of radius 0.15 (n = 40: h = 0.0075).
fn pair_case(offset: f64, magnetic_range: Option<f64>) -> String {
    let (a, h) = (0.025, 0.0075);
    let d = 2.15 * a;
    let (x, y) = (0.5 + offset * h, 0.5 + 0.37 * offset * h);
    let range = magnetic_range.map_or(String::new(), |r| format!("magnetic_range = {r}\n"));
    format!(
        r#"[domain]
kind = "circle"
center = [0.5, 0.5]
radius = 0.15
[mesh]
n = 40
[fluid]
viscosity = 1.0
permeability = 1.0
[field]
kind = "uniform"
b0 = [1.0, 0.0]
[[particles]]
center = [{x0}, {y}]
radius = {a}
mu_r = 2.0
[[particles]]
center = [{x1}, {y}]
radius = {a}
mu_r = 2.0
[contact]
min_gap = 0.001
{range}[time]
dt = 0.01
t_end = 0.0
"#,
        x0 = x - d / 2.0,
        x1 = x + d / 2.0,
    )
}

/// Half the difference of the two particles' x forces: the pair's mutual attraction.
fn pair_force(dir: &std::path::Path, name: &str, text: &str) -> f64 {
    let case = common::write_case(dir, &format!("{name}.toml"), text);
    let out = dir.join(name);
    common::run_ok(1, &case, &out, &[]);
    let csv = std::fs::read_to_string(out.join("particles.csv")).unwrap();
    let fx: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(9).unwrap().parse().unwrap())
        .collect();
    (fx[0] - fx[1]) / 2.0
}

#[test]
fn close_pair_force_is_exact_at_every_grid_offset() {
    let dir = tempfile::tempdir().unwrap();
    let mut worst_mesh: f64 = 0.0;
    let exact_force = reference("near_contact.pair_force");
    let (exact_force, rel) = (exact_force.value, exact_force.tol);
    for (k, s) in [0.0, 0.25, 0.5, 0.75].into_iter().enumerate() {
        let mesh = pair_force(dir.path(), &format!("mesh{k}"), &pair_case(s, Some(0.0)));
        let exact = pair_force(dir.path(), &format!("exact{k}"), &pair_case(s, None));
        eprintln!("offset {s} h: mesh {mesh:.4e}, replaced {exact:.4e}, exact {exact_force:.4e}");
        assert!(
            (exact / exact_force - 1.0).abs() < rel,
            "offset {s}: replaced force {exact} against {exact_force}"
        );
        worst_mesh = worst_mesh.max((mesh / exact_force - 1.0).abs());
    }
    // Why the replacement exists: the resolved pair force is off by far more somewhere.
    assert!(
        worst_mesh > tol("near_contact.mesh_pair_force_error"),
        "mesh pair force within {worst_mesh} of exact"
    );
}
