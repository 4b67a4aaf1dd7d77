//! Checking one input of the case-file properties (`tests/fuzz_case.rs`): reading it without
//! a panic, checking either outcome (a valid case against [`promises`], an error for the file,
//! a key, a message and a fix), the valid / rejected tallies and the proptest runner.
use std::io::Write;
use std::panic::catch_unwind;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use crate::promises::promises;
use magsim::case::{Case, CaseError};
use proptest::prelude::*;
use proptest::test_runner::TestRunner;

/// The top-level sections of [`Case`].
pub const SECTIONS: [&str; 10] = [
    "domain",
    "mesh",
    "fluid",
    "field",
    "particles",
    "time",
    "output",
    "solver",
    "stokes",
    "contact",
];

/// Valid / rejected tallies of one property.
#[derive(Default)]
pub struct Tally {
    valid: AtomicUsize,
    rejected: AtomicUsize,
    /// Inputs whose exact outcome was known in advance and checked.
    pub exact: AtomicUsize,
}

impl Tally {
    pub fn add(&self, ok: bool) {
        let counter = if ok { &self.valid } else { &self.rejected };
        counter.fetch_add(1, Ordering::Relaxed);
    }

    /// Print the tallies. Written to the stderr handle directly, which the test harness does
    /// not capture, so the counts show in a plain `cargo test` run.
    pub fn report(&self, property: &str, cases: u32, start: std::time::Instant) {
        let (valid, rejected) = (
            self.valid.load(Ordering::Relaxed),
            self.rejected.load(Ordering::Relaxed),
        );
        let _ = writeln!(
            std::io::stderr().lock(),
            "{property}: {cases} cases, {} inputs: {valid} valid, {rejected} rejected \
             ({} with the exact outcome checked), {:.2} s",
            valid + rejected,
            self.exact.load(Ordering::Relaxed),
            start.elapsed().as_secs_f64()
        );
    }
}

/// Read `text` with `Case::from_str`, turning a panic into a test failure.
pub fn read_str(text: &str, path: &Path) -> Result<Result<Case, CaseError>, TestCaseError> {
    catch_unwind(|| Case::from_str(text, path))
        .map_err(|_| TestCaseError::fail(format!("Case::from_str panicked on:\n{text}")))
}

/// Read `path` with `Case::from_file`, turning a panic into a test failure.
pub fn read_file(path: &Path) -> Result<Result<Case, CaseError>, TestCaseError> {
    catch_unwind(|| Case::from_file(path))
        .map_err(|_| TestCaseError::fail(format!("Case::from_file panicked on {path:?}")))
}

/// Check either outcome of reading `text` from `path`; `Ok(true)` for a valid case.
pub fn check_outcome(
    result: &Result<Case, CaseError>,
    text: &str,
    path: &Path,
) -> Result<bool, TestCaseError> {
    let problem = match result {
        Ok(case) => promises(case).err(),
        Err(e) => error_shape(e, text, path).err(),
    };
    match problem {
        None => Ok(result.is_ok()),
        Some(p) => Err(TestCaseError::fail(format!(
            "{p}\nresult: {result:#?}\ninput:\n{text}"
        ))),
    }
}

/// The error names the file, a key, what is wrong and a fix.
pub fn error_shape(e: &CaseError, text: &str, path: &Path) -> Result<(), String> {
    let shown = e.to_string();
    if e.file != path {
        return Err(format!("error names file {:?}, not {path:?}", e.file));
    }
    if e.key.trim().is_empty() || e.message.trim().is_empty() || e.fix.trim().is_empty() {
        return Err(format!("empty key, message or fix: {e:?}"));
    }
    if !shown.contains(&path.display().to_string()) || !shown.contains(&format!("`{}`", e.key)) {
        return Err(format!("Display lacks the file or the key: {shown}"));
    }
    if e.key == "(file)" {
        return Ok(());
    }
    let first = e.key.split(['.', '[']).next().unwrap_or("");
    // A key outside every section can only be one the input wrote itself (an unknown
    // top-level key or the left-hand side of a broken top-level line).
    if SECTIONS.contains(&first) || (!first.is_empty() && text.contains(first)) {
        Ok(())
    } else {
        Err(format!(
            "key `{}` names no section of the case: {shown}",
            e.key
        ))
    }
}

/// A test runner with `cases` cases and no failure files written into the source tree.
pub fn runner(cases: u32) -> TestRunner {
    TestRunner::new(ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    })
}
