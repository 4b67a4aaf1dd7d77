//! The fixed-mesh scheme of issue 28 against closed forms and the fitted reference, on the
//! coarse levels (docs/verification.md, "Fixed-mesh accuracy"): the filled particle retracted
//! 0.074 h with its force spread over the disk (`stokes.constraint = "area"`), the magnetic
//! force as a particle load (`stokes.magnetic_load = "rigid"`) and the smoothed permeability
//! (`mesh.permeability`).
//! - the exact coupled benchmark: U within 0.4 % and 0.15 % at 8 and 16 elements per
//!   diameter, the force within 0.05 %, 1 and 2 ranks alike, the fluid inside the particle
//!   within 0.5 % of rigid motion at 16;
//! - a driven disk in a cavity of another size (R = 5, the retraction was read at R = 4):
//!   mobility within 0.1 % and rotation rate within 0.3 % at 16 elements per diameter;
//! - the paper's wire case on M1–M3 against the fitted reference.
//!
//! Run: `cargo test --release --test accuracy`.
mod common;
use common::f64s;
use common::reference::{reference, tol};
use std::f64::consts::PI;

/// The default scheme's keys, spelled out so that the test does not follow a later default.
const DEFAULT: (&str, &str) = (
    "constraint = \"area\"\nmagnetic_load = \"rigid\"\n",
    "permeability = \"smoothed\"\n",
);

fn default_scheme(text: &str) -> String {
    common::with_scheme(text, DEFAULT)
}

/// run.json for `text` on `ranks` ranks.
fn run(dir: &std::path::Path, name: &str, text: &str, ranks: usize) -> serde_json::Value {
    let case = common::write_case(dir, &format!("{name}.toml"), text);
    let out = dir.join(name);
    common::run_ok(ranks, &case, &out, &[]);
    common::run_json(&out)
}

/// The first particle's entry of run.json for `text` on `ranks` ranks.
fn particle(dir: &std::path::Path, name: &str, text: &str, ranks: usize) -> serde_json::Value {
    run(dir, name, text, ranks)["particles"][0].clone()
}

/// The identities of a solve whose magnetic force loads the rigid rows: Σλ = -F_mag, the
/// contour drag = -F_mag (relative to the force), dissipation = F_mag · U + τ ω (relative).
fn assert_rigid_load_identities(info: &serde_json::Value) {
    let (p, d) = (&info["particles"][0], &info["diagnostics"]);
    let f = f64s(&p["magnetic_force"]);
    let (sum, drag) = (
        f64s(&d["multiplier_sum"][0]),
        f64s(&d["hydrodynamic_force"][0]),
    );
    let size = f[0].hypot(f[1]);
    let rows = (sum[0] + f[0]).hypot(sum[1] + f[1]) / size;
    let contour = (drag[0] + f[0]).hypot(drag[1] + f[1]) / size;
    let diss = d["dissipation"].as_f64().unwrap();
    let power = (diss - common::magnetic_forcing_power(info)) / diss;
    println!("|Σλ + F|/F {rows:.1e}, |F_h + F|/F {contour:.1e}, power balance {power:.1e}");
    assert!(
        rows < tol("accuracy.multiplier_sum"),
        "Σλ {sum:?} against F {f:?}"
    );
    assert!(
        contour < tol("accuracy.drag"),
        "drag {drag:?} against F {f:?}"
    );
    assert!(
        power.abs() < tol("accuracy.power_balance"),
        "power balance {power:e}"
    );
}

#[test]
fn exact_benchmark_velocity_and_force_meet_the_targets() {
    let dir = tempfile::tempdir().unwrap();
    let (i, a, d, r) = (1.0f64, 1.0f64, 6.0f64, 4.0f64);
    let force = (1.0 / 3.0) * i * i * a * a / (2.0 * PI * d * (d * d - a * a));
    let speed = force * ((r / a).ln() - (r * r - a * a) / (r * r + a * a)) / (4.0 * PI);
    let mut ef = Vec::new();
    let levels = [
        (32usize, tol("accuracy.benchmark_u_8")),
        (64, tol("accuracy.benchmark_u_16")),
    ];
    for (n, bound) in levels {
        let text = default_scheme(&common::exact_benchmark(2.0, n));
        let info = run(dir.path(), &format!("ex{n}"), &text, 2);
        assert_rigid_load_identities(&info);
        let p = &info["particles"][0];
        let (f, v) = (f64s(&p["magnetic_force"]), f64s(&p["velocity"]));
        let (e_f, e_u) = ((f[0] - force) / force, (v[0] - speed) / speed);
        println!(
            "{} elements per diameter: F error {e_f:+.3e}, U error {e_u:+.3e}",
            n / 4
        );
        assert!(e_u.abs() < bound, "U error {e_u:e} at n = {n}");
        ef.push(e_f);
        if n == 64 {
            let dev = info["diagnostics"]["interior_deviation"][0]
                .as_f64()
                .unwrap();
            println!("interior deviation {dev:.3e}");
            assert!(
                dev < tol("accuracy.interior_deviation_16"),
                "interior deviation {dev:e} at 16 elements per diameter"
            );
            let one = f64s(&particle(dir.path(), "ex64r1", &text, 1)["velocity"]);
            let spread = (one[0] - v[0]).abs() / speed;
            assert!(
                spread < tol("accuracy.ranks"),
                "1 against 2 ranks: {spread:e}"
            );
        }
    }
    // The area-keeping band leaves a force error at the level of the other discretisation
    // errors already at 8 elements per diameter (its order shows at μ_r = 100,
    // tests/hard_cases_magnetic.rs).
    assert!(
        ef.iter().all(|e| e.abs() < tol("accuracy.benchmark_force")),
        "force errors {ef:?}"
    );
}

#[test]
fn driven_disk_in_a_wider_cavity_moves_and_turns_at_the_exact_rates() {
    let dir = tempfile::tempdir().unwrap();
    let (r, a) = (5.0f64, 1.0f64);
    let mobility = ((r / a).ln() - (r * r - a * a) / (r * r + a * a)) / (4.0 * PI);
    let rotation = (r * r - a * a) / (4.0 * PI * a * a * r * r);
    let text = default_scheme(&format!(
        "[domain]\nkind = \"circle\"\ncenter = [0.0, 0.0]\nradius = {r}\n[mesh]\nn = 80\n\
         [field]\nkind = \"uniform\"\nb0 = [0.0, 0.0]\n[[particles]]\ncenter = [0.0, 0.0]\n\
         radius = {a}\nmu_r = 1.0\nforce = [1.0, 0.0]\ntorque = 1.0\n"
    ));
    let v = f64s(&particle(dir.path(), "disk", &text, 2)["velocity"]);
    let (e_m, e_w) = ((v[0] - mobility) / mobility, (v[2] - rotation) / rotation);
    println!("16 elements per diameter: mobility error {e_m:+.3e}, rotation error {e_w:+.3e}");
    assert!(
        e_m.abs() < tol("accuracy.disk_mobility_16"),
        "mobility {e_m:e}"
    );
    assert!(
        e_w.abs() < tol("accuracy.disk_rotation_16"),
        "rotation {e_w:e}"
    );
}

#[test]
fn wire_case_on_m1_to_m3_is_within_the_targets_of_the_fitted_reference() {
    let dir = tempfile::tempdir().unwrap();
    let root = env!("CARGO_MANIFEST_DIR");
    let case = std::fs::read_to_string(format!("{root}/cases/wire-single.toml")).unwrap();
    let u_ref = reference("accuracy.wire_fitted_u").value;
    let meshes = [
        ("M1", 34, tol("accuracy.wire_m1")),
        ("M2", 68, tol("accuracy.wire_m2")),
        ("M3", 102, tol("accuracy.wire_m3")),
    ];
    for (name, m, bound) in meshes {
        let text = case
            .replace("nx = 102", &format!("nx = {m}"))
            .replace("ny = 102", &format!("ny = {m}"));
        let v = f64s(&particle(dir.path(), name, &default_scheme(&text), 2)["velocity"]);
        let e = (v[0] - u_ref) / u_ref;
        println!("{name}: U = {:.9e}, error {e:+.3e}", v[0]);
        assert!(e.abs() < bound, "{name}: {e:e}");
    }
}
