//! Property tests of the case-file reader: 11,000 generated case files, never a panic, always
//! either a valid case or an error naming the field.
//!
//! Three properties (run: `cargo test --release --test fuzz_case`; the tallies go to stderr):
//! - `generated_cases_are_valid_or_name_the_key` (6,000 cases): whole scenes with random
//!   values at scales from 1e-300 to 1e300, then up to three hostile edits (a value replaced
//!   by a token of the wrong type, nan, inf, a huge or empty array, a key or section deleted,
//!   duplicated or unknown, particles overlapping or pushed out of the domain). After a single
//!   edit of a valid scene the error must name the edited key exactly.
//! - `mutated_shipped_cases_are_valid_or_name_the_key` (3,000 cases): `cases/*.toml` with
//!   lines deleted, duplicated or swapped, values replaced, text inserted or truncated, read
//!   with `Case::from_str`.
//! - `byte_mutated_files_are_valid_or_name_the_key` (2,000 cases): the same files with raw
//!   bytes inserted (invalid UTF-8 among them) or cut inside a multi-byte character, written
//!   to a file and read with `Case::from_file`.
//!
//! Every `Ok` is checked against the validator's promises, restated here by brute force, so a
//! validation hole fails the test; every `Err` must carry the file, a key that is `(file)` or
//! starts with a section of `Case` (or is the unknown key the input itself wrote), a message
//! and a fix.
//!
//! The helpers are modules under `tests/fuzz/`: `check` (reading and checking one input),
//! `promises` (what a valid case promises), `tokens` (replacement values), `doc` and `scene`
//! (generated case files), `edit` (hostile edits of them) and `shipped` (text and byte
//! mutations of the shipped cases).

use std::path::Path;
use std::sync::atomic::Ordering;

use magsim::case::Case;
use magsim::petsc::prefix_options;
use proptest::prelude::*;

#[path = "fuzz/check.rs"]
mod check;
#[path = "fuzz/doc.rs"]
mod doc;
#[path = "fuzz/edit.rs"]
mod edit;
#[path = "fuzz/promises.rs"]
mod promises;
#[path = "fuzz/scene.rs"]
mod scene;
#[path = "fuzz/shipped.rs"]
mod shipped;
#[path = "fuzz/tokens.rs"]
mod tokens;

use check::{check_outcome, read_file, read_str, runner, Tally};
use edit::{apply, check_expect, edit, Expect};
use promises::promises;
use scene::{build, scene};
use shipped::{apply_bytes, apply_text, byte_edit, shipped, split_chars, text_edit};
use tokens::{num, pair};

// ---------------------------------------------------------------------------------------
// Property 1: generated scenes with hostile edits
// ---------------------------------------------------------------------------------------

#[test]
fn generated_cases_are_valid_or_name_the_key() {
    let cases = 6_000;
    let tally = Tally::default();
    let start = std::time::Instant::now();
    let path = Path::new("fuzz/generated case.toml");
    let strategy = (scene(), prop::collection::vec(edit(), 0..=3));
    runner(cases)
        .run(&strategy, |(scene, edits)| {
            let mut doc = build(&scene);
            let text = doc.render();
            let base = read_str(&text, path)?;
            tally.add(check_outcome(&base, &text, path)?);
            if edits.is_empty() {
                return Ok(());
            }
            let expects: Vec<Option<Expect>> = edits.iter().map(|e| apply(&mut doc, e)).collect();
            let edited = doc.render();
            let result = read_str(&edited, path)?;
            tally.add(check_outcome(&result, &edited, path)?);
            if let (Ok(base), [Some(expect)]) = (&base, expects.as_slice()) {
                tally.exact.fetch_add(1, Ordering::Relaxed);
                check_expect(expect, base, &result).map_err(|m| {
                    TestCaseError::fail(format!("{m}\nafter {edits:?} of\n{text}\n->\n{edited}"))
                })?;
            }
            Ok(())
        })
        .unwrap();
    tally.report("generated cases", cases, start);
}

// ---------------------------------------------------------------------------------------
// Properties 2 and 3: mutations of the shipped cases
// ---------------------------------------------------------------------------------------

#[test]
fn mutated_shipped_cases_are_valid_or_name_the_key() {
    let files = shipped();
    for (path, text) in &files {
        let case = Case::from_str(text, path);
        assert!(case.is_ok(), "shipped case does not validate: {case:?}");
        promises(case.as_ref().unwrap()).unwrap_or_else(|m| panic!("{path:?}: {m}"));
    }
    let cases = 3_000;
    let tally = Tally::default();
    let start = std::time::Instant::now();
    let strategy = (0..files.len(), prop::collection::vec(text_edit(), 1..=3));
    runner(cases)
        .run(&strategy, |(file, edits)| {
            let (path, original) = &files[file];
            let mut text = original.clone();
            let expects: Vec<Option<String>> =
                edits.iter().map(|e| apply_text(&mut text, e)).collect();
            let result = read_str(&text, path)?;
            tally.add(check_outcome(&result, &text, path)?);
            if let [Some(key)] = expects.as_slice() {
                tally.exact.fetch_add(1, Ordering::Relaxed);
                match &result {
                    Err(e) if e.key == *key => {}
                    _ => {
                        return Err(TestCaseError::fail(format!(
                            "expected an error at `{key}` after {edits:?}, got {result:#?}"
                        )))
                    }
                }
            }
            Ok(())
        })
        .unwrap();
    tally.report("mutated shipped cases", cases, start);
}

#[test]
fn byte_mutated_files_are_valid_or_name_the_key() {
    let files = shipped();
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("mutated caf\u{e9} case.toml");
    // Cutting inside a multi-byte character (the shipped cases have "—", "≈", "°").
    let (p0, text0, cut) = (files.iter())
        .find_map(|(p, text)| split_chars(text).next().map(|cut| (p, text, cut)))
        .expect("a shipped case with a multi-byte character");
    std::fs::write(&path, &text0.as_bytes()[..cut]).expect("write");
    let e = Case::from_file(&path).expect_err(&format!("{p0:?} cut inside a character"));
    assert_eq!(e.key, "(file)", "{e}");

    let cases = 2_000;
    let tally = Tally::default();
    let start = std::time::Instant::now();
    let strategy = (0..files.len(), prop::collection::vec(byte_edit(), 1..=3));
    runner(cases)
        .run(&strategy, |(file, edits)| {
            let mut bytes = files[file].1.clone().into_bytes();
            for e in &edits {
                apply_bytes(&mut bytes, e);
            }
            std::fs::write(&path, &bytes).map_err(|e| TestCaseError::fail(e.to_string()))?;
            let result = read_file(&path)?;
            let text = String::from_utf8_lossy(&bytes);
            tally.add(check_outcome(&result, &text, &path)?);
            tally.exact.fetch_add(1, Ordering::Relaxed);
            match std::str::from_utf8(&bytes) {
                // Valid UTF-8: the file reads as its text does.
                Ok(text) => {
                    let same = read_str(text, &path)?;
                    prop_assert_eq!(&result, &same);
                }
                Err(_) => {
                    let Err(e) = &result else {
                        return Err(TestCaseError::fail("invalid UTF-8 read as a valid case"));
                    };
                    prop_assert_eq!(e.key.as_str(), "(file)", "{}", e);
                    prop_assert!(e.message.contains("UTF-8"), "{}", e);
                }
            }
            Ok(())
        })
        .unwrap();
    tally.report("byte-mutated files", cases, start);
}

// ---------------------------------------------------------------------------------------
// Regressions and PETSc option strings
// ---------------------------------------------------------------------------------------

/// The key of the error reading `text` (which must not be a valid case).
fn key_of(text: &str) -> String {
    match Case::from_str(text, Path::new("regression.toml")) {
        Ok(case) => panic!("expected an error, read {case:?}"),
        Err(e) => e.key,
    }
}

/// `[domain]` … `[field]` of a unit square at length scale `l`, meshed n x n, uniform field.
fn square(l: f64, n: usize) -> String {
    format!(
        "[domain]\nkind = \"rectangle\"\nx = [0.0, {}]\ny = [0.0, {}]\n[mesh]\nnx = {n}\n\
         ny = {n}\n[field]\nkind = \"uniform\"\nb0 = [1.0, 0.0]\n",
        num(l),
        num(l)
    )
}

fn particle(l: f64, x: f64, y: f64, r: f64, mu_r: &str) -> String {
    let (c, r) = (pair([x * l, y * l]), num(r * l));
    format!("[[particles]]\ncenter = {c}\nradius = {r}\nmu_r = {mu_r}\n")
}

#[test]
fn overlaps_are_found_at_any_length_scale() {
    // The overlap test compared squared distances, which underflow to 0 (so 0 < 0: "no
    // overlap") below lengths of about 1e-162 and overflow above 1e154.
    for l in [1.0, 1e-200, 1e-300, 1e200, 1e300] {
        let two = |d: f64| {
            let p = particle(l, 0.3, 0.5, 0.1, "2") + &particle(l, 0.3 + d, 0.5, 0.1, "2");
            Case::from_str(&(square(l, 40) + &p), Path::new("t.toml"))
        };
        assert_eq!(
            two(0.15).map_err(|e| e.key),
            Err("particles[1].center".into()),
            "{l}"
        );
        assert!(two(0.2).is_ok(), "touching particles at scale {l}");
    }
}

#[test]
fn domain_sizes_that_overflow_or_underflow_are_rejected() {
    // The width 2e308 overflows to inf (element size inf, mesh coordinates NaN); a circle of
    // radius 5e-324 has element size 0.
    let wide = square(1.0, 8).replace("x = [0.0, 1.0]", "x = [-1e308, 1e308]");
    assert_eq!(key_of(&wide), "domain");
    let circle = |r: &str| {
        format!(
            "[domain]\nkind = \"circle\"\ncenter = [0, 0]\nradius = {r}\n[mesh]\nn = 8\n\
             [field]\nkind = \"uniform\"\nb0 = [1, 0]\n"
        )
    };
    assert_eq!(key_of(&circle("1e308")), "domain");
    assert_eq!(key_of(&circle("5e-324")), "domain");
    let ok = |t: &str| Case::from_str(t, Path::new("t.toml")).map(|_| ());
    assert_eq!(ok(&circle("1e300")), Ok(()));
    assert_eq!(ok(&circle("1e-300")), Ok(()));
}

/// A Mason-number run with three touching particles of `mu_r`s.
fn mason(ma: &str, mu_r: [&str; 3]) -> String {
    let mut text = square(1.0, 100).replace(
        "kind = \"uniform\"\nb0 = [1.0, 0.0]",
        &format!("kind = \"rotating\"\nmason = {ma}"),
    );
    for (k, mu) in mu_r.iter().enumerate() {
        text += &particle(1.0, 0.3 + 0.2 * k as f64, 0.5, 0.1, mu);
    }
    text
}

#[test]
fn mason_errors_name_the_particle_and_the_overflow() {
    // The mu_r check always named particles[0].
    assert_eq!(
        key_of(&mason("0.01", ["2", "2", "nan"])),
        "particles[2].mu_r"
    );
    assert_eq!(key_of(&mason("0.01", ["2", "3", "2"])), "particles[1].mu_r");
    assert_eq!(
        key_of(&mason("0.01", ["inf", "2", "2"])),
        "particles[0].mu_r"
    );
    assert_eq!(
        key_of(&mason("0.01", ["0.5", "0.5", "0.5"])),
        "particles[0].mu_r"
    );
    // |B0| = 1/sqrt(χ Ma) was inf for a subnormal Ma.
    assert_eq!(key_of(&mason("5e-324", ["2", "2", "2"])), "field.mason");
    let c = Case::from_str(&mason("1e-300", ["2", "2", "2"]), Path::new("t.toml"));
    assert!(
        c.expect("a tiny but representable Ma")
            .mason_field()
            .unwrap()
            > 1e149
    );
}

#[test]
fn unknown_array_table_is_named_once() {
    // `[[colour]]` was reported as `colour[0].colour`.
    assert_eq!(
        key_of(&format!("{}[[colour]]\na = 1\n", square(1.0, 8))),
        "colour[0]"
    );
    assert_eq!(
        key_of(&format!("{}[colour]\na = 1\n", square(1.0, 8))),
        "colour"
    );
}

/// A Mason-number case writes `mason` without `b0` and parses back to itself.
#[test]
fn mason_case_round_trips() {
    let case = Case::from_str(&mason("0.01", ["2", "2", "2"]), Path::new("t.toml")).unwrap();
    let text = toml::to_string(&case).unwrap();
    assert_eq!(Case::from_str(&text, Path::new("t.toml")), Ok(case));
}

#[test]
fn deeply_nested_values_are_errors_not_stack_overflows() {
    let path = Path::new("deep.toml");
    for open in ["[", "{a="] {
        let text = format!("[mesh]\nn = {}\n", open.repeat(100_000));
        let e = Case::from_str(&text, path).expect_err("nested garbage");
        assert_eq!(e.key, "mesh.n", "{e}");
    }
}

#[test]
fn malformed_petsc_option_strings_are_bad_input() {
    let p = |s: &str| prefix_options(s, "magnetic_");
    // Nothing in, nothing out: whitespace of any kind is only a separator.
    assert_eq!(p(""), "");
    assert_eq!(p("   \t\n "), "");
    assert_eq!(p("\t-ksp_type\ncg\r\n"), "-magnetic_ksp_type cg");
    // Negative numbers and other non-names after a dash are values, kept as they are.
    assert_eq!(
        p("-ksp_rtol -1e-3 -pc_factor_shift_amount -.5 -x +2 -y -0"),
        "-magnetic_ksp_rtol -1e-3 -magnetic_pc_factor_shift_amount -.5 -magnetic_x +2 \
         -magnetic_y -0"
    );
    // A lone dash, a double dash and a non-ASCII name are not prefixed (PETSc reports them).
    assert_eq!(p("- -- --ksp_type"), "- -- --ksp_type");
    assert_eq!(p("-\u{e9}t\u{e9} 1"), "-\u{e9}t\u{e9} 1");
    // Quoted values keep their quotes; a flag without a value stays a flag.
    assert_eq!(
        p("-ksp_monitor -options_title \"a b\" -x 'y'"),
        "-magnetic_ksp_monitor -magnetic_options_title \"a b\" -magnetic_x 'y'"
    );
    // An empty prefix changes nothing but the spacing.
    assert_eq!(prefix_options(" -ksp_type  cg ", ""), "-ksp_type cg");
    // Every token survives, in order.
    let odd = "-a=1 -b\u{0}c -- -1 \"-d -e\" -f";
    let out = p(odd);
    assert_eq!(
        out.split(' ').count(),
        odd.split_whitespace().count(),
        "{out}"
    );
}
