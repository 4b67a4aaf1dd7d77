//! Bad input: every kind of broken case file (and bad options) exits with code 2, names the
//! offending key in the message, and leaves no output directory behind.
mod common;

const GOOD: &str = r#"
[domain]
kind = "circle"
center = [0.5, 0.5]
radius = 0.5
[mesh]
kind = "regular"
n = 120
[field]
kind = "rotating"
b0 = 1.0
omega = 1.0
[[particles]]
center = [0.3, 0.5]
radius = 0.025
mu_r = 2.0
[[particles]]
center = [0.6, 0.5]
radius = 0.025
mu_r = 2.0
[time]
dt = 0.02
t_end = 0.0
"#;

/// Apply `edit` (from → to) to the good case; panics if `from` is absent.
fn edited(from: &str, to: &str) -> String {
    assert!(
        GOOD.contains(from),
        "test bug: {from:?} not in the good case"
    );
    GOOD.replacen(from, to, 1)
}

fn assert_rejected(name: &str, text: &str, key: &str) {
    let dir = tempfile::tempdir().unwrap();
    let case = common::write_case(dir.path(), &format!("{name}.toml"), text);
    let out = dir.path().join("out");
    let o = common::magsim(1)
        .arg(&case)
        .arg("--output")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{name}: exit code, stderr: {err}");
    assert!(
        err.contains(key),
        "{name}: message does not name `{key}`: {err}"
    );
    assert!(
        err.contains(&format!("{name}.toml")),
        "{name}: message does not name the file: {err}"
    );
    assert!(!out.exists(), "{name}: output directory left behind");
}

#[test]
fn the_good_case_runs() {
    let dir = tempfile::tempdir().unwrap();
    let case = common::write_case(dir.path(), "good.toml", GOOD);
    let out = dir.path().join("out");
    common::run_ok(1, &case, &out, &[]);
    assert!(out.join("fields.h5").exists() && out.join("run.json").exists());
}

#[test]
fn broken_case_files_are_rejected_with_the_key_named() {
    let cases: Vec<(&str, String, &str)> = vec![
        ("unknown_top_key", format!("colour = 1\n{GOOD}"), "colour"),
        (
            "unknown_domain_key",
            edited("radius = 0.5", "radius = 0.5\nradus = 1"),
            "radus",
        ),
        (
            "unknown_field_key",
            edited("omega = 1.0", "omega = 1.0\nfrequency = 2"),
            "frequency",
        ),
        (
            "unknown_particle_key",
            edited("mu_r = 2.0", "mu_r = 2.0\nmass = 1"),
            "mass",
        ),
        (
            "negative_radius",
            edited("radius = 0.025", "radius = -0.025"),
            "particles[0].radius",
        ),
        (
            "overlap",
            edited("[0.6, 0.5]", "[0.32, 0.5]"),
            "particles[1]",
        ),
        (
            "outside_domain",
            edited("[0.3, 0.5]", "[0.99, 0.5]"),
            "particles[0]",
        ),
        ("too_coarse", edited("n = 120", "n = 40"), "mesh.n"),
        (
            "missing_section",
            GOOD.replace(
                "[domain]\nkind = \"circle\"\ncenter = [0.5, 0.5]\nradius = 0.5\n",
                "",
            ),
            "domain",
        ),
        ("wrong_type", edited("n = 120", "n = \"abc\""), "mesh.n"),
        ("not_a_number", edited("b0 = 1.0", "b0 = nan"), "field.b0"),
        ("zero_dt", edited("dt = 0.02", "dt = 0.0"), "time.dt"),
        (
            "unknown_field_kind",
            edited("kind = \"rotating\"", "kind = \"spinning\""),
            "field.kind",
        ),
        (
            "ogrid_not_multiple_of_4",
            edited("n = 120", "n = 122"),
            "mesh.n",
        ),
        (
            "rectangle_keys_on_circle",
            edited("n = 120", "n = 120\nnx = 10"),
            "mesh.nx",
        ),
        (
            "negative_mu_r",
            edited("mu_r = 2.0", "mu_r = -3.0"),
            "particles[0].mu_r",
        ),
        (
            "negative_magnetic_range",
            format!("{GOOD}[contact]\nmagnetic_range = -0.01\n"),
            "contact.magnetic_range",
        ),
    ];
    for (name, text, key) in &cases {
        assert_rejected(name, text, key);
    }
    println!(
        "{} broken case files rejected with exit code 2",
        cases.len()
    );
}

#[test]
fn missing_case_file_and_bad_options_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = common::magsim(1)
        .arg(dir.path().join("nope.toml"))
        .arg("--output")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("nope.toml"));
    let case = common::write_case(dir.path(), "good.toml", GOOD);
    let o = common::run_case(1, &case, &out, &["-magnetic_ksp_type", "nonsense"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("-magnetic_") && err.contains("solver.magnetic"),
        "{err}"
    );
    assert!(
        !out.exists(),
        "output directory left behind after bad options"
    );
    let o = common::magsim(1)
        .arg(&case)
        .arg("--no-such-flag")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let o = common::magsim(1)
        .arg(&case)
        .args(["--output", out.to_str().unwrap(), "--max-wall-time", "2h"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--max-wall-time") && err.contains("D-HH[:MM[:SS]]"),
        "{err}"
    );
    assert!(
        !out.exists(),
        "output directory left behind after a bad flag"
    );
}

#[test]
fn refuses_a_non_empty_output_directory_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let case = common::write_case(dir.path(), "good.toml", GOOD);
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("precious.txt"), "keep me").unwrap();
    let o = common::magsim(1)
        .arg(&case)
        .arg("--output")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--force"), "{err}");
    assert_eq!(
        std::fs::read_to_string(out.join("precious.txt")).unwrap(),
        "keep me"
    );
    assert_eq!(
        std::fs::read_dir(&out).unwrap().count(),
        1,
        "nothing written"
    );
}
