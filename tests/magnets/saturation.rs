//! Saturating particles (issue: the magnets a lab has): a cylinder of radius a = 1 with a
//! Fröhlich–Kennelly or Langevin law (χ0 = 3, Ms = 1) at the centre of a circular cavity
//! R = 4 in a uniform field B0. The field inside stays uniform, so the exact solution is the
//! linear one, B_in = 2μ B0 / ((μ + 1) + (μ − 1)(a/R)²), at the secant permeability μ of
//! the interior field, found here from that scalar equation by bisection. The mean B inside
//! must be within 0.5 % at 16 elements per diameter and closer than at 8, from 0.1 to 10
//! times the saturation field μ0 Ms. Also: the Picard sweeps in run.json, bad laws (exit 2,
//! naming the key) and a Picard iteration that fails at a later step (exit 3, the earlier
//! steps kept).
//!
//! Run: `cargo test --release --test magnets saturation`.
use crate::common;
use magsim::magnetics::law::Law;
use std::path::Path;

const CHI0: f64 = 3.0;
const MS: f64 = 1.0;

fn case(law: &str, b0: f64, n: usize) -> String {
    format!(
        r#"
[domain]
kind = "circle"
center = [0.0, 0.0]
radius = 4.0
[mesh]
n = {n}
[field]
kind = "uniform"
b0 = [{b0}, 0.0]
[[particles]]
center = [0.0, 0.0]
radius = 1.0
law = "{law}"
chi0 = {CHI0}
ms = {MS}
[stokes]
enabled = false
"#
    )
}

/// The exact interior |B| (μ0 = 1): μ = secant μ_r(B_in(μ)) by bisection on [1, 1 + χ0].
fn exact(law: Law, b0: f64) -> f64 {
    let ratio = (1.0f64 / 4.0).powi(2);
    let b_in = |mu: f64| 2.0 * mu * b0 / ((mu + 1.0) + (mu - 1.0) * ratio);
    let (mut lo, mut hi) = (1.0, 1.0 + CHI0);
    for _ in 0..200 {
        let mu = 0.5 * (lo + hi);
        if mu > law.secant_mu_r(b_in(mu)) {
            hi = mu;
        } else {
            lo = mu;
        }
    }
    b_in(0.5 * (lo + hi))
}

#[test]
fn interior_field_of_a_saturating_cylinder_converges_from_0_1_to_10_saturation_fields() {
    let dir = tempfile::tempdir().unwrap();
    let laws = [
        (
            "frohlich-kennelly",
            Law::FrohlichKennelly { chi0: CHI0, ms: MS },
        ),
        ("langevin", Law::Langevin { chi0: CHI0, ms: MS }),
    ];
    for (name, law) in laws {
        for b0 in [0.1, 1.0, 10.0] {
            let want = exact(law, b0);
            let mut errors = Vec::new();
            for n in [32usize, 64] {
                let tag = format!("{name}-{b0}-{n}");
                let path =
                    common::write_case(dir.path(), &format!("{tag}.toml"), &case(name, b0, n));
                let out = dir.path().join(&tag);
                common::run_ok(2, &path, &out, &[]);
                let info = common::run_json(&out);
                let b = common::f64s(&info["particles"][0]["mean_b"]);
                let picard = &info["magnetic_picard"];
                let sweeps = picard["sweeps"].as_u64().unwrap();
                let residual = picard["residual"].as_f64().unwrap();
                assert!(sweeps >= 2 && residual <= 1e-10, "{tag}: {picard}");
                let err = (b[0] - want).abs() / want;
                println!(
                    "{name}, B0 = {b0} μ0 Ms, {} elements per diameter: B_in {:.6} (exact {want:.6}), error {err:.2e}, {sweeps} Picard sweeps",
                    n / 4,
                    b[0]
                );
                errors.push(err);
            }
            assert!(errors[1] < errors[0], "{name} at {b0}: {errors:?}");
            assert!(errors[1] < 5e-3, "{name} at {b0}: {errors:?}");
        }
    }
}

fn run(
    dir: &Path,
    name: &str,
    text: &str,
    petsc: &[&str],
) -> (std::process::Output, std::path::PathBuf) {
    let path = common::write_case(dir, &format!("{name}.toml"), text);
    let out = dir.join(name);
    (common::run_case(1, &path, &out, petsc), out)
}

#[test]
fn a_bad_law_exits_2_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let good = case("langevin", 1.0, 16);
    for (edit, key) in [
        (good.replace("chi0 = 3", "chi0 = 0"), "particles[0].chi0"),
        (good.replace("ms = 1", "ms = -1"), "particles[0].ms"),
        (
            good.replace("\"langevin\"", "\"brillouin\""),
            "particles[0].law",
        ),
        (
            good.replace("ms = 1\n", "ms = 1\nmu_r = 2\n"),
            "particles[0].mu_r",
        ),
        (good.replace("chi0 = 3\n", ""), "particles[0].chi0"),
    ] {
        let (o, out) = run(dir.path(), "bad", &edit, &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{key}: {err}");
        assert!(err.contains(&format!("`{key}`")), "{key}: {err}");
        assert!(!out.join("run.json").exists(), "{key}: output written");
    }
}

#[test]
fn a_picard_iteration_that_fails_at_a_later_step_exits_3_and_keeps_the_earlier_steps() {
    let dir = tempfile::tempdir().unwrap();
    // The field is off (on-off waveform) until t ≈ 1.73, then switched on: the sweeps that a
    // potential from zero needs exceed -magnetic_picard_max_it 2 at step 4 (t = 2).
    let text = case("frohlich-kennelly", 1.0, 16).replace(
        "b0 = [1, 0.0]",
        "b0 = [1, 0.0]\nfrequency = 0.25\nphase = 2.0\nwaveform = \"on-off\"",
    ) + "[time]\ndt = 0.5\nt_end = 3.0\n";
    assert!(text.contains("on-off"), "{text}");
    let (o, out) = run(
        dir.path(),
        "switch",
        &text,
        &["-magnetic_picard_max_it", "2"],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(err.contains("Picard") && err.contains("at step 4"), "{err}");
    for step in 0..4 {
        let a = common::read_dataset(&out, &format!("steps/{step}/A"));
        assert!(
            a.iter().all(|v| *v == 0.0),
            "step {step}: the field was off"
        );
    }
}
