//! The Maxwell-stress force checked by virtual work, a route independent of the stress
//! formulation (issue: the magnets a lab has). With the wall data of A held (fixed flux), the
//! magnetic force on a particle is F = −∂W/∂X, W = ∫_Ω ∫₀^B H·dB dA the field energy
//! (`magnetic_energy` in run.json). Central differences over X ± h against the force of
//! eq. (21) from the coupled run (`magnetic_force`), one particle (a = 0.1, 16 elements per
//! diameter) in the unit square:
//! - beside a wire, linear (μ_r = 3) and Fröhlich–Kennelly (χ0 = 2, Ms = 0.2, H ≈ Ms at the
//!   particle): < 0.5 %;
//! - between two wires, where the force points at neither: < 1 %.
//!
//! Run: `cargo test --release --test magnets virtual_work`.
use crate::common;
use std::path::Path;

const N: usize = 80;

fn case(x: [f64; 2], stokes: bool, particle: &str, field: &str) -> String {
    format!(
        "[domain]\nkind = \"rectangle\"\nx = [0.0, 1.0]\ny = [0.0, 1.0]\n[mesh]\nnx = {N}\n\
         ny = {N}\n{field}\n[[particles]]\ncenter = [{}, {}]\nradius = 0.1\n{particle}\n\
         [stokes]\nenabled = {stokes}\n",
        x[0], x[1]
    )
}

fn run(dir: &Path, tag: &str, text: &str) -> serde_json::Value {
    let path = common::write_case(dir, &format!("{tag}.toml"), text);
    let out = dir.join(tag);
    common::run_ok(2, &path, &out, &[]);
    common::run_json(&out)
}

/// Relative difference between the Maxwell-stress force and −∂W/∂X, per component, relative
/// to |F|.
fn virtual_work(name: &str, particle: &str, field: &str) -> f64 {
    let dir = tempfile::tempdir().unwrap();
    let x = [0.5, 0.5];
    let info = run(dir.path(), "force", &case(x, true, particle, field));
    let f = common::f64s(&info["particles"][0]["magnetic_force"]);
    let h = 1.0 / N as f64;
    let mut g = [0.0; 2];
    for (c, gc) in g.iter_mut().enumerate() {
        let w: Vec<f64> = [-1.0, 1.0]
            .iter()
            .map(|s| {
                let mut y = x;
                y[c] += s * h;
                let e = run(dir.path(), "energy", &case(y, false, particle, field));
                e["magnetic_energy"].as_f64().unwrap()
            })
            .collect();
        *gc = -(w[1] - w[0]) / (2.0 * h);
    }
    let size = f[0].hypot(f[1]);
    let err = (g[0] - f[0]).hypot(g[1] - f[1]) / size;
    println!("{name}: Maxwell stress F = ({:.6e}, {:.6e}), -dW/dX = ({:.6e}, {:.6e}), difference {err:.2e} of |F|", f[0], f[1], g[0], g[1]);
    assert!(size > 0.0 && err.is_finite());
    err
}

const WIRE: &str = "[field]\nkind = \"wire\"\nposition = [0.5, -0.3]\ncurrent = 1.0";

#[test]
fn linear_particle_beside_a_wire() {
    assert!(virtual_work("linear, one wire", "mu_r = 3.0", WIRE) < 5e-3);
}

#[test]
fn frohlich_kennelly_particle_beside_a_wire() {
    let law = "law = \"frohlich-kennelly\"\nchi0 = 2.0\nms = 0.2";
    assert!(virtual_work("Fröhlich–Kennelly, one wire", law, WIRE) < 5e-3);
}

#[test]
fn linear_particle_between_two_wires() {
    let field = "[[field.sources]]\nkind = \"wire\"\nposition = [0.1, -0.3]\ncurrent = 1.0\n\
                 [[field.sources]]\nkind = \"wire\"\nposition = [1.3, 0.7]\ncurrent = -0.7";
    assert!(virtual_work("linear, two wires", "mu_r = 3.0", field) < 1e-2);
}
