//! The test suite's own bookkeeping:
//! - every program the tests (`Command::new("…")`, `"/usr/bin/…"`) and the scripts
//!   (`scripts/*`, `scripts/lib/*.py`) run is in `scripts/setup`'s PROGRAMS list, which installs
//!   its Debian package and fails naming it when it is missing (a minimal Debian has no
//!   `procps`, so no `kill`/`pkill`);
//! - every entry of `tests/reference.toml` is read by some test, and every name a test reads
//!   is an entry.
mod common;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// Files under `dir` (recursively) whose name ends with `ext` (`""`: every file), but this one
/// (its scanner's own patterns are no calls).
fn files(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(files(&p, ext));
        } else if p.to_string_lossy().ends_with(ext) && !p.ends_with(file!()) {
            out.push(p);
        }
    }
    out.sort();
    out
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The string literals that follow each `open` in `text` (`open` ends just before the `"`).
fn literals_after<'a>(text: &'a str, open: &str) -> Vec<&'a str> {
    text.match_indices(open)
        .filter_map(|(i, _)| {
            let rest = text[i + open.len()..].strip_prefix('"')?;
            Some(&rest[..rest.find('"')?])
        })
        .collect()
}

/// `scripts/setup`'s PROGRAMS=(program:package ...) as (program, package).
fn setup_programs() -> Vec<(String, String)> {
    let text = read(&Path::new(ROOT).join("scripts/setup"));
    let start = text
        .find("PROGRAMS=(")
        .expect("PROGRAMS=( in scripts/setup")
        + 10;
    let body = &text[start..start + text[start..].find(')').expect("closing )")];
    body.split_whitespace()
        .map(|e| {
            let (prog, pkg) = e
                .split_once(':')
                .unwrap_or_else(|| panic!("{e}: no :package"));
            (prog.to_string(), pkg.to_string())
        })
        .collect()
}

/// Programs the Rust tests run: `Command::new("x")` and absolute `"/usr/bin/x"` literals.
fn test_programs() -> BTreeSet<String> {
    let mut found = BTreeSet::new();
    for f in files(&Path::new(ROOT).join("tests"), ".rs") {
        let text = read(&f);
        found.extend(
            literals_after(&text, "Command::new(")
                .into_iter()
                .map(String::from),
        );
        for (i, _) in text.match_indices("\"/usr/bin/") {
            let rest = &text[i + 1..];
            found.insert(rest[..rest.find('"').unwrap()].to_string());
        }
    }
    found
}

/// Programs a Python script runs: the first element of `subprocess.*([` lists and of
/// module-level command prefixes such as `MPIRUN = ["mpirun", ...]` used as `MPIRUN + [...]`.
fn python_programs(text: &str) -> Vec<String> {
    let mut found: Vec<&str> = Vec::new();
    for call in ["run", "Popen", "call", "check_call", "check_output"] {
        found.extend(literals_after(text, &format!("subprocess.{call}([")));
    }
    for line in text.lines() {
        if let Some((name, _)) = line.split_once(" = [") {
            let constant = name.chars().all(|c| c.is_ascii_uppercase() || c == '_');
            if !name.is_empty() && constant && text.contains(&format!("{name} + [")) {
                found.extend(literals_after(line, " = ["));
            }
        }
    }
    found.into_iter().map(String::from).collect()
}

/// Bash keywords, builtins and command prefixes: not programs.
const SHELL_WORDS: &[&str] = &[
    "if", "then", "else", "elif", "fi", "for", "while", "until", "do", "done", "case", "esac",
    "in", "function", "time", "exec", "!", "{", "}", "[", "[[", "]]", "echo", "printf", "cd",
    "source", ".", "set", "export", "shift", "break", "continue", "exit", "return", "local",
    "read", "trap", "type", "command", "declare", "true", "false", ":", "wait", "test",
];

/// Words that may stand before the program of a simple command.
fn is_prefix(word: &str) -> bool {
    ["if", "then", "else", "elif", "while", "until", "do", "time", "exec", "!", "{"]
        .contains(&word)
        || word.starts_with('$') // $SUDO
        || (word.contains('=') && !word.starts_with('=')) // VAR=value
}

/// The code of a bash line: quoted text dropped (but for a `$(…)` inside double quotes, which
/// is code again, kept between `;`s), comments and array bodies `=(…)` dropped; `in_array`
/// carries a multi-line array body over to the next lines.
fn bash_code(line: &str, in_array: &mut bool) -> String {
    enum Ctx {
        Code(usize), // open parentheses
        Single,
        Double,
    }
    let mut code = String::new();
    let chars: Vec<char> = line.chars().collect();
    let mut i = 0;
    if *in_array {
        match chars.iter().position(|&c| c == ')') {
            Some(k) => {
                *in_array = false;
                i = k + 1;
            }
            None => return code,
        }
    }
    let mut stack = vec![Ctx::Code(0)];
    while i < chars.len() {
        let (c, next) = (chars[i], chars.get(i + 1).copied());
        let nested = stack.len() > 1;
        let in_single = matches!(stack.last(), Some(Ctx::Single));
        if !in_single && chars[i..].starts_with(&['$', '(', '(']) {
            // Arithmetic $(( … )): no commands in it.
            let end = (i + 3..chars.len()).find(|&k| chars[k..].starts_with(&[')', ')']));
            i = end.map_or(chars.len(), |k| k + 2);
            code.push('0');
            continue;
        }
        match stack.last_mut().unwrap() {
            Ctx::Single => {
                if c == '\'' {
                    stack.pop();
                }
            }
            Ctx::Double => match (c, next) {
                ('"', _) => {
                    stack.pop();
                }
                ('\\', _) => i += 1,
                ('$', Some('(')) => {
                    stack.push(Ctx::Code(1));
                    code.push(';');
                    i += 1;
                }
                _ => {}
            },
            Ctx::Code(depth) => match (c, next) {
                ('\'', _) => stack.push(Ctx::Single),
                ('"', _) => stack.push(Ctx::Double),
                ('#', _) if i == 0 || chars[i - 1].is_whitespace() => break,
                ('=', Some('(')) if !nested => {
                    code.push('=');
                    match chars[i..].iter().position(|&c| c == ')') {
                        Some(k) => i += k,
                        None => {
                            *in_array = true;
                            break;
                        }
                    }
                }
                (')', _) => {
                    *depth = depth.saturating_sub(1);
                    code.push(c);
                    if *depth == 0 && nested {
                        stack.pop();
                        code.push(';');
                    }
                }
                _ => {
                    *depth += usize::from(c == '(');
                    code.push(c);
                }
            },
        }
        i += 1;
    }
    code
}

/// Programs a bash script runs: the word at each command position (line start, after `|`,
/// `&&`, `||`, `;`, `$(`) that is not a shell word, a variable or a path into the repository.
/// Heredoc bodies, quoted text, comments and array bodies are skipped.
fn bash_programs(text: &str) -> Vec<String> {
    let mut found = Vec::new();
    let mut heredoc: Option<String> = None;
    let mut in_array = false;
    for line in text.lines() {
        if let Some(end) = &heredoc {
            if line.trim() == end {
                heredoc = None;
            }
            continue;
        }
        if let Some(i) = line.find("<<") {
            let tag = line[i + 2..]
                .trim()
                .trim_matches(|c| c == '\'' || c == '"' || c == '-');
            heredoc = Some(tag.to_string());
        }
        let code = bash_code(line, &mut in_array)
            .replace("$(", ";")
            .replace("&&", ";")
            .replace("||", ";");
        for segment in code.split([';', '|', '(', ')']) {
            let mut words = segment.split_whitespace().skip_while(|w| is_prefix(w));
            let Some(word) = words.next() else { continue };
            let word = word.trim_matches('"');
            let program = if let Some(name) = word.strip_prefix("/usr/bin/") {
                format!("/usr/bin/{name}")
            } else if word.contains('/') || word.is_empty() {
                continue; // scripts/…, target/release/…: the repository's own
            } else {
                word.to_string()
            };
            let first = program.chars().next().unwrap();
            if SHELL_WORDS.contains(&program.as_str())
                || !(first.is_ascii_alphabetic() || first == '/')
                || program.contains(['$', '=', '"', '*'])
            {
                continue;
            }
            found.push(program);
        }
    }
    found
}

#[test]
fn every_program_the_scripts_and_tests_run_is_installed_by_setup() {
    let listed: BTreeSet<String> = setup_programs().into_iter().map(|(p, _)| p).collect();
    let mut called: BTreeSet<(String, String)> = test_programs()
        .into_iter()
        .map(|p| (p, "tests/".to_string()))
        .collect();
    for f in files(&Path::new(ROOT).join("scripts"), "") {
        let text = read(&f);
        let name = f.strip_prefix(ROOT).unwrap().display().to_string();
        let programs = if name.ends_with(".py") {
            python_programs(&text)
        } else if text.starts_with("#!/usr/bin/env bash") {
            std::iter::once("bash".to_string())
                .chain(bash_programs(&text))
                .collect()
        } else {
            continue;
        };
        called.extend(programs.into_iter().map(|p| (p, name.clone())));
    }
    // The repository's own programs and the Rust toolchain (rustup, checked by setup).
    let own = ["cargo", "magsim-mpi"];
    let unlisted: Vec<String> = called
        .iter()
        .filter(|(p, _)| !listed.contains(p) && !own.contains(&p.as_str()))
        .map(|(p, file)| format!("{p} (called in {file})"))
        .collect();
    let programs: BTreeSet<&String> = called.iter().map(|(p, _)| p).collect();
    println!("programs called: {programs:?}");
    for p in ["mpirun", "kill", "pkill", "setsid", "python3", "git"] {
        assert!(programs.contains(&p.to_string()), "the scan misses {p}");
    }
    assert_eq!(
        unlisted.len(),
        0,
        "not in scripts/setup's PROGRAMS (add program:package): {unlisted:?}"
    );
}

#[test]
fn every_reference_entry_is_read_and_every_read_entry_exists() {
    let table = common::reference::table();
    let entries: BTreeSet<String> = table
        .iter()
        .flat_map(|(group, keys)| keys.keys().map(move |k| format!("{group}.{k}")))
        .collect();
    let mut read = BTreeSet::new();
    for f in files(&Path::new(ROOT).join("tests"), ".rs") {
        let text = std::fs::read_to_string(&f).unwrap();
        for open in ["reference(", "tol("] {
            read.extend(
                literals_after(&text, open)
                    .into_iter()
                    .filter(|name| name.contains('.'))
                    .map(String::from),
            );
        }
    }
    let unused: Vec<&String> = entries.difference(&read).collect();
    let missing: Vec<&String> = read.difference(&entries).collect();
    println!("{} entries in tests/reference.toml", entries.len());
    assert!(entries.len() > 50, "{entries:?}");
    assert_eq!(unused.len(), 0, "entries no test reads: {unused:?}");
    assert_eq!(missing.len(), 0, "read but not in the file: {missing:?}");
    for (group, keys) in table {
        for (k, r) in keys {
            assert!(
                r.value.is_finite() && r.tol.is_finite() && r.tol > 0.0,
                "{group}.{k}: {r:?}"
            );
        }
    }
}
