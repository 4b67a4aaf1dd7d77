//! The source tree keeps the shape `docs/method.md` ("Code layout") describes:
//! - `unsafe` code only under `src/petsc/` and `src/ffi/`;
//! - no file in `src/` longer than 600 lines before its inline tests;
//! - no two modules of `src/stokes/` that refer to each other (the discretisation below the
//!   solvers, each solver on its own).
//!
//! Run: `cargo test --release --test layout`.
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("readable source directory") {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The code of a file before its `#[cfg(test)]` module, without `//` comment lines.
fn code(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap();
    let lines = text.lines().take_while(|l| !l.contains("#[cfg(test)]"));
    lines
        .filter(|l| !l.trim_start().starts_with("//"))
        .map(str::to_string)
        .collect()
}

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// An unsafe block, function, impl or extern block (not a lint name such as
/// `clippy::macro_metavars_in_unsafe`).
fn is_unsafe_code(line: &str) -> bool {
    line.match_indices("unsafe").any(|(i, _)| {
        let before = line[..i].chars().next_back();
        let after = line[i + "unsafe".len()..].trim_start();
        !before.is_some_and(|c| c.is_alphanumeric() || c == '_')
            && ["{", "fn", "impl", "extern", "trait"]
                .iter()
                .any(|k| after.starts_with(k))
    })
}

#[test]
fn unsafe_only_in_the_ffi_modules() {
    let mut files = Vec::new();
    rust_files(&src(), &mut files);
    let allowed = [src().join("petsc"), src().join("ffi")];
    let offenders: Vec<String> = files
        .iter()
        .filter(|f| !allowed.iter().any(|a| f.starts_with(a)))
        .filter(|f| code(f).iter().any(|l| is_unsafe_code(l)))
        .map(|f| f.display().to_string())
        .collect();
    assert!(
        offenders.is_empty(),
        "unsafe outside src/petsc and src/ffi: {offenders:?}"
    );
}

#[test]
fn no_file_over_600_lines_before_its_tests() {
    let mut files = Vec::new();
    rust_files(&src(), &mut files);
    let long: Vec<String> = files
        .iter()
        .filter_map(|f| {
            let text = std::fs::read_to_string(f).unwrap();
            let n = text
                .lines()
                .take_while(|l| !l.contains("#[cfg(test)]"))
                .count();
            (n > 600).then(|| format!("{} ({n})", f.display()))
        })
        .collect();
    assert!(long.is_empty(), "files over 600 lines: {long:?}");
}

/// `src/stokes/a/b.rs` → ["stokes", "a", "b"]; `mod.rs` names its directory.
fn module_of(file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src()).unwrap().with_extension("");
    let mut m: Vec<String> = rel
        .iter()
        .map(|s| s.to_string_lossy().into_owned())
        .collect();
    if m.last().is_some_and(|s| s == "mod") {
        m.pop();
    }
    m
}

/// The modules of `known` that `file` (module `me`) names in its code.
fn references(file: &Path, me: &[String], known: &BTreeSet<Vec<String>>) -> BTreeSet<Vec<String>> {
    let mut out = BTreeSet::new();
    for line in code(file) {
        let words = line.split(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'));
        for path in words.filter(|w| w.contains("::")) {
            let parts: Vec<&str> = path.split("::").filter(|s| !s.is_empty()).collect();
            let mut full: Vec<String> = match parts.first() {
                Some(&"crate") => Vec::new(),
                Some(&"super") | Some(&"self") => me.to_vec(),
                // A child module named from its parent's mod.rs.
                Some(first) if known.contains(&[me, &[first.to_string()]].concat()) => me.to_vec(),
                _ => continue,
            };
            for p in &parts {
                match *p {
                    "crate" | "self" => {}
                    "super" => {
                        full.pop();
                    }
                    name => full.push(name.to_string()),
                }
            }
            while !full.is_empty() && !known.contains(&full) {
                full.pop();
            }
            if !full.is_empty() && full != me {
                out.insert(full);
            }
        }
    }
    out
}

#[test]
fn no_two_stokes_modules_refer_to_each_other() {
    let mut files = Vec::new();
    rust_files(&src().join("stokes"), &mut files);
    let known: BTreeSet<Vec<String>> = files.iter().map(|f| module_of(f)).collect();
    assert!(
        known.len() > 10,
        "found only {} stokes modules",
        known.len()
    );
    let deps: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = files
        .iter()
        .map(|f| {
            let me = module_of(f);
            let refs = references(f, &me, &known);
            (me, refs)
        })
        .collect();
    let mut mutual = Vec::new();
    for (a, refs) in &deps {
        for b in refs.iter().filter(|b| a < *b) {
            if deps[b].contains(a) {
                mutual.push(format!("{} <-> {}", a.join("::"), b.join("::")));
            }
        }
    }
    assert!(
        mutual.is_empty(),
        "modules that refer to each other: {mutual:?}"
    );
}
