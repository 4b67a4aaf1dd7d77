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

use std::io::Write;
use std::panic::catch_unwind;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use magsim::case::{Case, CaseError, Domain, Field, MeshKind};
use magsim::petsc::prefix_options;
use proptest::prelude::*;
use proptest::test_runner::TestRunner;

/// The top-level sections of [`Case`].
const SECTIONS: [&str; 10] = [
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

// ---------------------------------------------------------------------------------------
// Checking one input
// ---------------------------------------------------------------------------------------

/// Valid / rejected tallies of one property.
#[derive(Default)]
struct Tally {
    valid: AtomicUsize,
    rejected: AtomicUsize,
    /// Inputs whose exact outcome was known in advance and checked.
    exact: AtomicUsize,
}

impl Tally {
    fn add(&self, ok: bool) {
        let counter = if ok { &self.valid } else { &self.rejected };
        counter.fetch_add(1, Ordering::Relaxed);
    }

    /// Print the tallies. Written to the stderr handle directly, which the test harness does
    /// not capture, so the counts show in a plain `cargo test` run.
    fn report(&self, property: &str, cases: u32, start: std::time::Instant) {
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
fn read_str(text: &str, path: &Path) -> Result<Result<Case, CaseError>, TestCaseError> {
    catch_unwind(|| Case::from_str(text, path))
        .map_err(|_| TestCaseError::fail(format!("Case::from_str panicked on:\n{text}")))
}

/// Read `path` with `Case::from_file`, turning a panic into a test failure.
fn read_file(path: &Path) -> Result<Result<Case, CaseError>, TestCaseError> {
    catch_unwind(|| Case::from_file(path))
        .map_err(|_| TestCaseError::fail(format!("Case::from_file panicked on {path:?}")))
}

/// Check either outcome of reading `text` from `path`; `Ok(true)` for a valid case.
fn check_outcome(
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
fn error_shape(e: &CaseError, text: &str, path: &Path) -> Result<(), String> {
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

/// Fail with `what` unless `cond`.
fn ensure(cond: bool, what: impl FnOnce() -> String) -> Result<(), String> {
    if cond {
        Ok(())
    } else {
        Err(what())
    }
}

fn finite(v: f64, key: &str) -> Result<(), String> {
    ensure(v.is_finite(), || format!("valid case with {key} = {v}"))
}

fn positive(v: f64, key: &str) -> Result<(), String> {
    ensure(v.is_finite() && v > 0.0, || {
        format!("valid case with {key} = {v}")
    })
}

/// The element counts of the mesh kind and domain kind, and only those.
fn mesh_promises(case: &Case) -> Result<(), String> {
    let m = &case.mesh;
    let o_grid = |n: Option<usize>| matches!(n, Some(n) if n >= 8 && n % 4 == 0);
    let ok = match (m.kind, &case.domain) {
        (MeshKind::Regular, Domain::Rectangle { .. }) => {
            m.n.is_none() && m.nx.is_some_and(|n| n >= 1) && m.ny.is_some_and(|n| n >= 1)
        }
        (MeshKind::Regular, Domain::Circle { .. }) | (MeshKind::Fitted, _) => {
            o_grid(m.n) && m.nx.is_none() && m.ny.is_none()
        }
    };
    ensure(ok, || format!("valid case with mesh {m:?}"))?;
    if m.kind == MeshKind::Regular {
        ensure((1..=16).contains(&m.cut_subdivisions), || {
            format!(
                "valid case with mesh.cut_subdivisions = {}",
                m.cut_subdivisions
            )
        })?;
    }
    // The mesh spacing the mesher divides the domain into: finite and not zero.
    positive(case.element_size(), "the element size")
}

/// Signed distance from `p` to the boundary, positive inside (restated from the docs).
fn inside_by(domain: &Domain, p: [f64; 2]) -> f64 {
    match *domain {
        Domain::Rectangle { x, y } => [p[0] - x[0], x[1] - p[0], p[1] - y[0], y[1] - p[1]]
            .into_iter()
            .fold(f64::INFINITY, f64::min),
        Domain::Circle { center, radius } => radius - (p[0] - center[0]).hypot(p[1] - center[1]),
    }
}

fn field_promises(case: &Case) -> Result<(), String> {
    match case.field {
        Field::Uniform { b0 } => b0.iter().try_for_each(|&b| finite(b, "field.b0")),
        Field::Rotating {
            b0,
            omega,
            mason: None,
        } => {
            finite(omega, "field.omega")?;
            ensure(b0.is_finite() && b0 >= 0.0, || format!("field.b0 = {b0}"))
        }
        Field::Rotating {
            omega,
            mason: Some(ma),
            ..
        } => {
            positive(ma, "field.mason")?;
            let units = [omega, case.fluid.viscosity, case.fluid.permeability];
            ensure(units == [1.0; 3], || format!("mason run with {units:?}"))?;
            let mu0 = case.particles.first().map_or(2.0, |p| p.mu_r);
            let same = case.particles.iter().all(|p| p.mu_r == mu0);
            ensure(mu0 > 1.0 && same, || "mason run with unequal mu_r".into())?;
            // |B0| = 1/sqrt(χ Ma): 0 once χ Ma overflows (as b0 = 0, allowed), never inf.
            let b = case.mason_field().unwrap_or(f64::NAN);
            ensure(b.is_finite() && b >= 0.0, || {
                format!("mason run with |B0| = {b}")
            })
        }
        Field::Wire {
            position, current, ..
        } => {
            finite(current, "field.current")?;
            position
                .iter()
                .try_for_each(|&v| finite(v, "field.position"))?;
            let d = inside_by(&case.domain, position);
            ensure(d < 0.0, || format!("wire {d} inside the domain"))
        }
    }
}

fn particle_promises(case: &Case) -> Result<(), String> {
    let ps = &case.particles;
    for (i, p) in ps.iter().enumerate() {
        let key = |k: &str| format!("particles[{i}].{k}");
        p.center
            .iter()
            .chain(&p.force)
            .chain([&p.torque])
            .try_for_each(|&v| finite(v, &key("center/force/torque")))?;
        positive(p.radius, &key("radius"))?;
        positive(p.mu_r, &key("mu_r"))?;
        let gap = inside_by(&case.domain, p.center);
        ensure(gap >= p.radius * (1.0 - 1e-9), || {
            format!(
                "valid case with particle {i} (r = {}) {gap} from the wall",
                p.radius
            )
        })?;
        for (j, q) in ps[..i].iter().enumerate() {
            let d = (p.center[0] - q.center[0]).hypot(p.center[1] - q.center[1]);
            ensure(d >= (p.radius + q.radius) * (1.0 - 1e-9), || {
                format!("valid case with particles {j} and {i} overlapping: distance {d:e}")
            })?;
        }
    }
    if case.mesh.kind == MeshKind::Regular {
        if let Some(r) = ps.iter().map(|p| p.radius).reduce(f64::min) {
            let spans = 2.0 * r / case.element_size();
            ensure(spans >= 4.0 * (1.0 - 1e-6), || {
                format!("valid case with the smallest diameter spanning {spans} elements")
            })?;
        }
    }
    Ok(())
}

fn fitted_promises(case: &Case) -> Result<(), String> {
    let [p] = case.particles.as_slice() else {
        return Err(format!("fitted with {} particles", case.particles.len()));
    };
    let (center, half) = match case.domain {
        Domain::Rectangle { x, y } => {
            let (w, h) = (x[1] - x[0], y[1] - y[0]);
            ensure((w - h).abs() <= 1e-6 * w, || format!("fitted {w} x {h}"))?;
            ([0.5 * (x[0] + x[1]), 0.5 * (y[0] + y[1])], 0.5 * w)
        }
        Domain::Circle { center, radius } => (center, radius),
    };
    let off = (p.center[0] - center[0]).hypot(p.center[1] - center[1]);
    ensure(off <= 1e-6 * half && p.radius < 0.5 * half, || {
        format!("fitted particle {p:?} in a cavity at {center:?}, half-width {half}")
    })?;
    ensure(case.time.t_end == 0.0, || "fitted with t_end > 0".into())
}

/// What a validated case promises, restated independently of `validate.rs`.
fn promises(case: &Case) -> Result<(), String> {
    match case.domain {
        Domain::Rectangle { x, y } => {
            for (v, key) in [(x, "domain.x"), (y, "domain.y")] {
                finite(v[0], key)?;
                finite(v[1], key)?;
                ensure(v[0] < v[1], || format!("{key} = {v:?}"))?;
            }
        }
        Domain::Circle { center, radius } => {
            finite(center[0], "domain.center")?;
            finite(center[1], "domain.center")?;
            positive(radius, "domain.radius")?;
        }
    }
    mesh_promises(case)?;
    positive(case.fluid.viscosity, "fluid.viscosity")?;
    positive(case.fluid.permeability, "fluid.permeability")?;
    field_promises(case)?;
    positive(case.time.dt, "time.dt")?;
    let t_end = case.time.t_end;
    ensure(t_end.is_finite() && t_end >= 0.0, || {
        format!("t_end = {t_end}")
    })?;
    ensure(case.output.every >= 1, || "output.every = 0".into())?;
    ensure(!case.output.dir.trim().is_empty(), || {
        "blank output.dir".into()
    })?;
    particle_promises(case)?;
    positive(
        case.stokes.collocation_density,
        "stokes.collocation_density",
    )?;
    let points = case.stokes.collocation_points;
    ensure(points.is_none_or(|n| n >= 3), || {
        format!("{points:?} points")
    })?;
    let c = &case.contact;
    for (v, key) in [
        (c.range, "range"),
        (c.strength, "strength"),
        (c.chain_gap, "gap"),
    ] {
        v.map_or(Ok(()), |v| positive(v, key))?;
    }
    if case.mesh.kind == MeshKind::Fitted {
        fitted_promises(case)?;
    }
    // A valid case survives a serialise / re-read round trip unchanged. Not checked for
    // Mason-number runs: `Field` serialises their placeholder `b0 = 0.0` next to `mason`,
    // which the reader rejects ("give either `b0` or `mason`"); see
    // `mason_case_round_trip_is_a_known_gap`.
    if matches!(case.field, Field::Rotating { mason: Some(_), .. }) {
        return Ok(());
    }
    let text = toml::to_string(case).map_err(|e| format!("cannot serialise: {e}"))?;
    match Case::from_str(&text, Path::new("round-trip.toml")) {
        Ok(back) if back == *case => Ok(()),
        other => Err(format!("round trip of\n{text}\ngave {other:?}")),
    }
}

// ---------------------------------------------------------------------------------------
// Value tokens
// ---------------------------------------------------------------------------------------

/// What a replacement value token is, as TOML.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Tok {
    /// A non-negative integer that fits in usize.
    Count,
    /// Any other finite number.
    Number,
    /// nan or inf.
    NonFinite,
    /// An array of two finite numbers.
    Pair,
    /// An array of two numbers, not both finite.
    PairNonFinite,
    /// A blank string.
    Blank,
    /// A string with text in it.
    Str,
    Bool,
    /// A well-formed value of another type: wrong-length or mixed arrays, tables, dates.
    Other,
    /// Not a well-formed value (the error may be reported at a later line), or one whose
    /// reading depends on the parser.
    Syntax,
}

const TOKENS: &[(&str, Tok)] = &[
    ("0", Tok::Count),
    ("1", Tok::Count),
    ("7", Tok::Count),
    ("1_000", Tok::Count),
    ("0x1F", Tok::Count),
    ("0o17", Tok::Count),
    ("0b1000", Tok::Count),
    ("9223372036854775807", Tok::Count),
    ("-1", Tok::Number),
    ("-9223372036854775808", Tok::Number),
    ("0.0", Tok::Number),
    ("-0.0", Tok::Number),
    ("2.5", Tok::Number),
    ("-3.5e-7", Tok::Number),
    ("+12.0", Tok::Number),
    ("1e308", Tok::Number),
    ("-1e308", Tok::Number),
    ("1.7976931348623157e308", Tok::Number),
    ("5e-324", Tok::Number),
    ("1e-310", Tok::Number),
    ("1e-300", Tok::Number),
    ("nan", Tok::NonFinite),
    ("+nan", Tok::NonFinite),
    ("-nan", Tok::NonFinite),
    ("inf", Tok::NonFinite),
    ("+inf", Tok::NonFinite),
    ("-inf", Tok::NonFinite),
    ("[0, 1]", Tok::Pair),
    ("[0.25, -3]", Tok::Pair),
    ("[ 1 , 2 , ]", Tok::Pair),
    ("[-1e308, 1e308]", Tok::Pair),
    ("[1e308, 1.7976931348623157e308]", Tok::Pair),
    ("[0.0, 5e-324]", Tok::Pair),
    ("[5e-324, 1e-300]", Tok::Pair),
    ("[1e300, 1e300]", Tok::Pair),
    ("[nan, 0]", Tok::PairNonFinite),
    ("[0, inf]", Tok::PairNonFinite),
    ("[-inf, nan]", Tok::PairNonFinite),
    ("[]", Tok::Other),
    ("[1.0]", Tok::Other),
    ("[1, 2, 3]", Tok::Other),
    ("[[1, 2]]", Tok::Other),
    ("[1, \"a\"]", Tok::Other),
    ("[\"a\", \"b\"]", Tok::Other),
    ("[true, false]", Tok::Other),
    ("{}", Tok::Other),
    ("{ a = 1 }", Tok::Other),
    ("{ center = [0, 0] }", Tok::Other),
    ("1979-05-27", Tok::Other),
    ("1979-05-27T07:32:00Z", Tok::Other),
    ("07:32:00", Tok::Other),
    ("\"abc\"", Tok::Str),
    ("'literal'", Tok::Str),
    ("\"1.0\"", Tok::Str),
    ("\"circle\"", Tok::Str),
    ("\"rectangle\"", Tok::Str),
    ("\"uniform\"", Tok::Str),
    ("\"rotating\"", Tok::Str),
    ("\"wire\"", Tok::Str),
    ("\"regular\"", Tok::Str),
    ("\"fitted\"", Tok::Str),
    ("\"Circle\"", Tok::Str),
    ("\"-ksp_type cg -ksp_rtol -1e-3\"", Tok::Str),
    ("\"caf\\u00e9 \\\"q\\\"\"", Tok::Str),
    ("\"a\\u0000b\"", Tok::Str),
    ("\"\"\"multi\nline\"\"\"", Tok::Str),
    ("\"\"", Tok::Blank),
    ("\"   \"", Tok::Blank),
    ("''", Tok::Blank),
    ("\"\\t\\n\"", Tok::Blank),
    ("true", Tok::Bool),
    ("false", Tok::Bool),
    ("1e999", Tok::Syntax),
    ("18446744073709551616", Tok::Syntax),
    ("NaN", Tok::Syntax),
    ("Infinity", Tok::Syntax),
    ("--1", Tok::Syntax),
    ("1.", Tok::Syntax),
    (".5", Tok::Syntax),
    ("1e", Tok::Syntax),
    ("0x", Tok::Syntax),
    ("01", Tok::Syntax),
    ("1 2", Tok::Syntax),
    ("[1 2]", Tok::Syntax),
    ("[1,", Tok::Syntax),
    ("\"unterminated", Tok::Syntax),
    ("'", Tok::Syntax),
    ("", Tok::Syntax),
    ("= 1", Tok::Syntax),
    ("abc", Tok::Syntax),
    (
        "[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[",
        Tok::Syntax,
    ),
    (
        "{ a = { b = { c = { d = { e = { f = 1 } } } } } }",
        Tok::Other,
    ),
];

/// The type a case key expects.
#[derive(Debug, Clone, Copy)]
enum Ty {
    Float,
    Pair,
    Count,
    /// `field.b0` of a rotating field: a number.
    B0Scalar,
    /// `field.b0` of a uniform field: a pair.
    B0Vector,
    /// `output.dir`: a non-blank string.
    Dir,
    /// A PETSc option string: any string.
    Options,
    Bool,
    Kind(&'static [&'static str]),
}

/// Whether `tok` is certain to be rejected at the key it replaces (`Some(true)`), certain
/// to be read there (`Some(false)`; it may still be invalid elsewhere), or neither (`None`).
fn rejected_at_key(ty: Ty, tok: &str, class: Tok) -> Option<bool> {
    use Tok::*;
    let number = matches!(class, Count | Number);
    Some(match (ty, class) {
        (_, Syntax) => return None,
        (Ty::Float | Ty::B0Scalar, _) => !number,
        (Ty::Pair | Ty::B0Vector, _) => class != Pair,
        (Ty::Count, _) => class != Count,
        (Ty::Dir, _) => class != Str,
        (Ty::Options, _) => !matches!(class, Str | Blank),
        (Ty::Bool, _) => class != Bool,
        (Ty::Kind(names), _) => !names.iter().any(|n| tok == format!("\"{n}\"")),
    })
}

/// Format `v` as a TOML float.
fn num(v: f64) -> String {
    if v.is_nan() {
        "nan".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.into()
    } else {
        format!("{v:?}")
    }
}

fn pair(v: [f64; 2]) -> String {
    format!("[{}, {}]", num(v[0]), num(v[1]))
}

/// Parse a value written by [`num`] / [`pair`] back (`None` once a hostile token replaced it).
fn parse_pair(s: &str) -> Option<[f64; 2]> {
    let (a, b) = s.strip_prefix('[')?.strip_suffix(']')?.split_once(',')?;
    Some([a.trim().parse().ok()?, b.trim().parse().ok()?])
}

// ---------------------------------------------------------------------------------------
// Property 1: generated scenes with hostile edits
// ---------------------------------------------------------------------------------------

#[derive(Debug, Clone)]
struct Line {
    key: &'static str,
    value: String,
    ty: Ty,
    /// Deleting it must be reported at this key.
    required: bool,
}

#[derive(Debug, Clone)]
struct Section {
    name: &'static str,
    /// `[[name]]` (an array of tables) rather than `[name]`.
    array: bool,
    lines: Vec<Line>,
}

#[derive(Debug, Clone, Default)]
struct Doc {
    sections: Vec<Section>,
}

impl Section {
    fn new(name: &'static str) -> Section {
        Section {
            name,
            array: name == "particles",
            lines: Vec::new(),
        }
    }

    fn with(mut self, key: &'static str, value: String, ty: Ty, required: bool) -> Section {
        self.lines.push(Line {
            key,
            value,
            ty,
            required,
        });
        self
    }

    fn maybe(self, key: &'static str, value: Option<String>, ty: Ty) -> Section {
        match value {
            Some(v) => self.with(key, v, ty, false),
            None => self,
        }
    }

    fn value(&self, key: &str) -> Option<&str> {
        let line = self.lines.iter().find(|l| l.key == key)?;
        Some(line.value.as_str())
    }

    fn set(&mut self, key: &str, value: String) {
        if let Some(l) = self.lines.iter_mut().find(|l| l.key == key) {
            l.value = value;
        }
    }
}

impl Doc {
    /// Dotted path of section `s`: `particles[2]` for the third `[[particles]]`.
    fn path(&self, s: usize) -> String {
        let sec = &self.sections[s];
        if !sec.array {
            return sec.name.to_string();
        }
        let before = self.sections[..s]
            .iter()
            .filter(|o| o.name == sec.name)
            .count();
        format!("{}[{before}]", sec.name)
    }

    fn render(&self) -> String {
        let mut out = String::new();
        for s in &self.sections {
            if s.array {
                out.push_str(&format!("[[{}]]\n", s.name));
            } else {
                out.push_str(&format!("[{}]\n", s.name));
            }
            for l in &s.lines {
                out.push_str(&format!("{} = {}\n", l.key, l.value));
            }
        }
        out
    }

    /// Indices of the `[[particles]]` sections.
    fn particles(&self) -> Vec<usize> {
        (0..self.sections.len())
            .filter(|&s| self.sections[s].name == "particles" && self.sections[s].array)
            .collect()
    }

    /// Centre and radius of particle section `s`, if both are still plain numbers.
    fn particle(&self, s: usize) -> Option<([f64; 2], f64)> {
        let sec = &self.sections[s];
        Some((
            parse_pair(sec.value("center")?)?,
            sec.value("radius")?.parse().ok()?,
        ))
    }

    /// The domain, if it is still intact.
    fn domain(&self) -> Option<Domain> {
        let sec = self.sections.iter().find(|s| s.name == "domain")?;
        match sec.value("kind")? {
            "\"rectangle\"" => Some(Domain::Rectangle {
                x: parse_pair(sec.value("x")?)?,
                y: parse_pair(sec.value("y")?)?,
            }),
            "\"circle\"" => Some(Domain::Circle {
                center: parse_pair(sec.value("center")?)?,
                radius: sec.value("radius")?.parse().ok()?,
            }),
            _ => None,
        }
    }
}

#[derive(Debug, Clone)]
struct ParticleKnob {
    /// Position in the domain, as fractions.
    at: [f64; 2],
    /// Radius relative to the smaller domain size.
    size: f64,
    mu_r: f64,
    load: Option<([f64; 2], f64)>,
}

#[derive(Debug, Clone)]
enum FieldKnob {
    Uniform([f64; 2]),
    Rotating(f64, f64),
    Mason(f64, f64),
    Wire {
        distance: f64,
        angle: f64,
        current: f64,
        images: Option<bool>,
    },
}

#[derive(Debug, Clone)]
struct Scene {
    scale: f64,
    offset: [f64; 2],
    circle: bool,
    size: [f64; 2],
    fitted: Option<usize>,
    chain: bool,
    particles: Vec<ParticleKnob>,
    fineness: f64,
    free_counts: [usize; 2],
    cut_subdivisions: Option<usize>,
    field: FieldKnob,
    fluid: Option<[f64; 2]>,
    time: Option<(Option<f64>, Option<f64>)>,
    output: Option<(usize, Option<usize>)>,
    solver: Option<(Option<usize>, Option<usize>)>,
    stokes: Option<(Option<bool>, Option<f64>, Option<usize>)>,
    contact: Option<ContactKnob>,
}

/// `[contact]`: disabled, range, strength, chain_gap (each optional).
type ContactKnob = (Option<bool>, Option<f64>, Option<f64>, Option<f64>);

const DIRS: [&str; 5] = [
    "out",
    "out/run 1",
    "r\u{e9}sultats",
    "./a/b/c",
    "\\\\server\\\\x",
];
const OPTIONS: [&str; 5] = [
    "",
    "-ksp_type cg -pc_type hypre",
    "-ksp_rtol -1e-3 -ksp_monitor",
    "  -  --x  ",
    "-fluid_pc_type fieldsplit\\t-ring_ksp_rtol 1e-12",
];

fn particle_knob() -> impl Strategy<Value = ParticleKnob> {
    let load = proptest::option::weighted(0.2, ([-5.0..5.0f64, -5.0..5.0f64], -5.0..5.0f64));
    (
        [0.0..1.0f64, 0.0..1.0f64],
        0.01..0.12f64,
        0.2..10.0f64,
        load,
    )
        .prop_map(|(at, size, mu_r, load)| ParticleKnob {
            at,
            size,
            mu_r,
            load,
        })
}

fn field_knob() -> impl Strategy<Value = FieldKnob> {
    prop_oneof![
        [-10.0..10.0f64, -10.0..10.0f64].prop_map(FieldKnob::Uniform),
        (0.0..50.0f64, -5.0..5.0f64).prop_map(|(b, w)| FieldKnob::Rotating(b, w)),
        (1e-4..1.0f64, 1.1..5.0f64).prop_map(|(ma, mu)| FieldKnob::Mason(ma, mu)),
        (
            1.05..3.0f64,
            0.0..6.3f64,
            -100.0..100.0f64,
            any::<Option<bool>>()
        )
            .prop_map(|(distance, angle, current, images)| FieldKnob::Wire {
                distance,
                angle,
                current,
                images,
            }),
    ]
}

fn scene() -> impl Strategy<Value = Scene> {
    let scale = prop_oneof![
        8 => Just(1.0),
        1 => Just(1e-3),
        1 => Just(1e3),
        1 => Just(1e-200),
        1 => Just(1e200),
        1 => Just(1e-300),
        1 => Just(1e300),
    ];
    let geometry = (
        scale,
        [-5.0..5.0f64, -5.0..5.0f64],
        any::<bool>(),
        [0.5..4.0f64, 0.5..4.0f64],
        proptest::option::weighted(0.1, (2usize..=16).prop_map(|k| 4 * k)),
        proptest::bool::weighted(0.3),
        prop::collection::vec(particle_knob(), 0..=6),
        0.8..2.5f64,
        [1usize..300, 1usize..300],
        proptest::option::weighted(0.2, 0usize..20),
    );
    let physics = (
        field_knob(),
        proptest::option::of([0.1..10.0f64, 0.1..10.0f64]),
        proptest::option::of((
            proptest::option::of(1e-4..0.5f64),
            proptest::option::of(0.0..10.0f64),
        )),
        proptest::option::of((0..DIRS.len(), proptest::option::of(1usize..50))),
        proptest::option::of((
            proptest::option::of(0..OPTIONS.len()),
            proptest::option::of(0..OPTIONS.len()),
        )),
        proptest::option::weighted(
            0.3,
            (
                any::<Option<bool>>(),
                proptest::option::of(0.5..4.0f64),
                proptest::option::of(3usize..40),
            ),
        ),
        proptest::option::weighted(
            0.3,
            (
                any::<Option<bool>>(),
                proptest::option::of(1e-3..0.1f64),
                proptest::option::of(0.1..100.0f64),
                proptest::option::of(1e-3..0.2f64),
            ),
        ),
    );
    (geometry, physics).prop_map(|(g, p)| Scene {
        scale: g.0,
        offset: g.1,
        circle: g.2,
        size: g.3,
        fitted: g.4,
        chain: g.5,
        particles: g.6,
        fineness: g.7,
        free_counts: g.8,
        cut_subdivisions: g.9,
        field: p.0,
        fluid: p.1,
        time: p.2,
        output: p.3,
        solver: p.4,
        stokes: p.5,
        contact: p.6,
    })
}

/// Positions and radii (relative units, domain origin at 0) of the scene's particles.
fn place(s: &Scene, w: f64, h: f64) -> Vec<([f64; 2], f64)> {
    if let (Some(k), Some(_)) = (s.particles.first(), s.fitted) {
        let half = if s.circle { w } else { 0.5 * w };
        let c = if s.circle {
            [0.0, 0.0]
        } else {
            [0.5 * w, 0.5 * w]
        };
        return vec![(c, half * (0.02 + 3.0 * k.size))];
    }
    let min_dim = if s.circle { 2.0 * w } else { w.min(h) };
    if s.chain && !s.particles.is_empty() {
        // Touching particles along a horizontal line through the middle.
        let r = s.particles[0].size * min_dim;
        let n = s.particles.len() as f64;
        let (cx, cy) = if s.circle {
            (0.0, 0.0)
        } else {
            (0.5 * w, 0.5 * h)
        };
        return (0..s.particles.len())
            .map(|k| ([cx - (n - 1.0) * r + 2.0 * r * k as f64, cy], r))
            .collect();
    }
    s.particles
        .iter()
        .map(|k| {
            let r = k.size * min_dim;
            let c = if s.circle {
                let (rho, phi) = (k.at[0].sqrt() * (w - r), std::f64::consts::TAU * k.at[1]);
                [rho * phi.cos(), rho * phi.sin()]
            } else {
                [r + k.at[0] * (w - 2.0 * r), r + k.at[1] * (h - 2.0 * r)]
            };
            (c, r)
        })
        .collect()
}

/// `[mesh]`; a fitted mesh without particles is generated too (rejected at `mesh.kind`).
fn mesh_section(s: &Scene, w: f64, h: f64, radii: &[f64]) -> Section {
    let mut mesh = Section::new("mesh");
    if let Some(n) = s.fitted {
        let kind = Ty::Kind(&["regular", "fitted"]);
        return mesh.with("kind", "\"fitted\"".into(), kind, false).with(
            "n",
            n.to_string(),
            Ty::Count,
            true,
        );
    }
    let r_min = radii.iter().copied().reduce(f64::min);
    // The counts the resolution rule asks for (h <= r / 2), times the fineness.
    let need = |len: f64| r_min.map(|r| (s.fineness * 2.0 * len / r).ceil() as usize);
    if s.circle {
        let n = need(2.0 * w).unwrap_or(s.free_counts[0]).max(8).div_ceil(4) * 4;
        mesh = mesh.with("n", n.to_string(), Ty::Count, true);
    } else {
        let nx = need(w).unwrap_or(s.free_counts[0]);
        let ny = need(h).unwrap_or(s.free_counts[1]);
        mesh = mesh.with("nx", nx.to_string(), Ty::Count, true).with(
            "ny",
            ny.to_string(),
            Ty::Count,
            true,
        );
    }
    mesh.maybe(
        "cut_subdivisions",
        s.cut_subdivisions.map(|n| n.to_string()),
        Ty::Count,
    )
}

fn field_section(s: &Scene, center: [f64; 2], reach: f64) -> Section {
    let kind = Ty::Kind(&["uniform", "rotating", "wire"]);
    let field = Section::new("field");
    let with_kind = |k: &str| field.clone().with("kind", format!("\"{k}\""), kind, true);
    match s.field {
        FieldKnob::Uniform(b0) => with_kind("uniform").with("b0", pair(b0), Ty::B0Vector, true),
        FieldKnob::Rotating(b0, omega) => with_kind("rotating")
            .with("b0", num(b0), Ty::B0Scalar, true)
            .with("omega", num(omega), Ty::Float, true),
        FieldKnob::Mason(ma, _) => with_kind("rotating").with("mason", num(ma), Ty::Float, false),
        FieldKnob::Wire {
            distance,
            angle,
            current,
            images,
        } => {
            let d = distance * reach;
            let at = [center[0] + d * angle.cos(), center[1] + d * angle.sin()];
            with_kind("wire")
                .with("position", pair(at), Ty::Pair, true)
                .with("current", num(current), Ty::Float, true)
                .maybe("images", images.map(|b| b.to_string()), Ty::Bool)
        }
    }
}

/// The optional sections after the particles.
fn tail_sections(s: &Scene, fitted: bool) -> Vec<Section> {
    let mut out = Vec::new();
    if let Some((dt, t_end)) = s.time {
        let t_end = if fitted { t_end.map(|_| 0.0) } else { t_end };
        out.push(
            Section::new("time")
                .maybe("dt", dt.map(num), Ty::Float)
                .maybe("t_end", t_end.map(num), Ty::Float),
        );
    }
    if let Some((dir, every)) = s.output {
        out.push(
            Section::new("output")
                .with("dir", format!("\"{}\"", DIRS[dir]), Ty::Dir, false)
                .maybe("every", every.map(|n| n.to_string()), Ty::Count),
        );
    }
    if let Some((magnetic, stokes)) = s.solver {
        let opt = |i: Option<usize>| i.map(|i| format!("\"{}\"", OPTIONS[i]));
        out.push(
            Section::new("solver")
                .maybe("magnetic", opt(magnetic), Ty::Options)
                .maybe("stokes", opt(stokes), Ty::Options),
        );
    }
    if let Some((enabled, density, points)) = s.stokes {
        out.push(
            Section::new("stokes")
                .maybe("enabled", enabled.map(|b| b.to_string()), Ty::Bool)
                .maybe("collocation_density", density.map(num), Ty::Float)
                .maybe(
                    "collocation_points",
                    points.map(|n| n.to_string()),
                    Ty::Count,
                ),
        );
    }
    if let Some((disabled, range, strength, gap)) = s.contact {
        let length = |v: Option<f64>| v.map(|v| num(v * s.scale));
        out.push(
            Section::new("contact")
                .maybe("disabled", disabled.map(|b| b.to_string()), Ty::Bool)
                .maybe("range", length(range), Ty::Float)
                .maybe("strength", strength.map(num), Ty::Float)
                .maybe("chain_gap", length(gap), Ty::Float),
        );
    }
    out
}

/// The case file of a scene.
fn build(s: &Scene) -> Doc {
    let fitted = s.fitted.is_some();
    let (w, h) = if fitted && !s.circle {
        (s.size[0], s.size[0])
    } else {
        (s.size[0], s.size[1])
    };
    let l = s.scale;
    let o = [s.offset[0] * l, s.offset[1] * l];
    let kind = Ty::Kind(&["rectangle", "circle"]);
    let (domain, center, reach) = if s.circle {
        let d = Section::new("domain")
            .with("kind", "\"circle\"".into(), kind, true)
            .with("center", pair(o), Ty::Pair, true)
            .with("radius", num(w * l), Ty::Float, true);
        (d, o, w * l)
    } else {
        let d = Section::new("domain")
            .with("kind", "\"rectangle\"".into(), kind, true)
            .with("x", pair([o[0], o[0] + w * l]), Ty::Pair, true)
            .with("y", pair([o[1], o[1] + h * l]), Ty::Pair, true);
        let c = [o[0] + 0.5 * w * l, o[1] + 0.5 * h * l];
        (d, c, 0.5 * w.hypot(h) * l)
    };
    let placed = place(s, w, h);
    let radii: Vec<f64> = placed.iter().map(|p| p.1).collect();
    let mut sections = vec![domain, mesh_section(s, w, h, &radii)];
    let mason = matches!(s.field, FieldKnob::Mason(..));
    if let Some([eta, mu0]) = s.fluid {
        let (eta, mu0) = if mason { (1.0, 1.0) } else { (eta, mu0) };
        sections.push(
            Section::new("fluid")
                .with("viscosity", num(eta), Ty::Float, false)
                .with("permeability", num(mu0), Ty::Float, false),
        );
    }
    sections.push(field_section(s, center, reach));
    for (k, (c, r)) in s.particles.iter().zip(&placed) {
        let mu_r = match s.field {
            FieldKnob::Mason(_, mu) => mu,
            _ => k.mu_r,
        };
        let at = [o[0] + c[0] * l, o[1] + c[1] * l];
        let p = Section::new("particles")
            .with("center", pair(at), Ty::Pair, true)
            .with("radius", num(r * l), Ty::Float, true)
            .with("mu_r", num(mu_r), Ty::Float, true)
            .maybe("force", k.load.map(|(f, _)| pair(f)), Ty::Pair)
            .maybe("torque", k.load.map(|(_, t)| num(t)), Ty::Float);
        sections.push(p);
    }
    sections.extend(tail_sections(s, fitted));
    Doc { sections }
}

#[derive(Debug, Clone)]
enum Edit {
    SetValue {
        section: usize,
        line: usize,
        token: usize,
    },
    DeleteKey {
        section: usize,
        line: usize,
    },
    UnknownKey {
        section: usize,
        name: usize,
    },
    DeleteSection {
        section: usize,
    },
    DuplicateSection {
        section: usize,
    },
    UnknownSection {
        name: usize,
    },
    WrongBrackets {
        section: usize,
    },
    MoveToEnd {
        section: usize,
    },
    Overlap {
        a: usize,
        b: usize,
        frac: f64,
        angle: f64,
    },
    Outside {
        p: usize,
        depth: f64,
        angle: f64,
    },
}

const UNKNOWN_KEYS: [&str; 6] = ["colour", "Radius", "n_x", "steps", "mu", "\"quoted key\""];
const UNKNOWN_SECTIONS: [&str; 5] = ["colour", "Domain", "particle", "meshes", "fluids"];

fn edit() -> impl Strategy<Value = Edit> {
    let i = || 0usize..1000;
    prop_oneof![
        6 => (i(), i(), 0..TOKENS.len())
            .prop_map(|(section, line, token)| Edit::SetValue { section, line, token }),
        2 => (i(), i()).prop_map(|(section, line)| Edit::DeleteKey { section, line }),
        1 => (i(), 0..UNKNOWN_KEYS.len())
            .prop_map(|(section, name)| Edit::UnknownKey { section, name }),
        1 => i().prop_map(|section| Edit::DeleteSection { section }),
        1 => i().prop_map(|section| Edit::DuplicateSection { section }),
        1 => (0..UNKNOWN_SECTIONS.len()).prop_map(|name| Edit::UnknownSection { name }),
        1 => i().prop_map(|section| Edit::WrongBrackets { section }),
        1 => i().prop_map(|section| Edit::MoveToEnd { section }),
        2 => (i(), i(), 0.0..0.99f64, 0.0..6.3f64)
            .prop_map(|(a, b, frac, angle)| Edit::Overlap { a, b, frac, angle }),
        2 => (i(), -0.9..3.0f64, 0.0..6.3f64)
            .prop_map(|(p, depth, angle)| Edit::Outside { p, depth, angle }),
    ]
}

/// What a single edit of a valid case must lead to.
#[derive(Debug, PartialEq)]
enum Expect {
    /// An error at exactly this key.
    Key(String),
    /// An error at a key in this section.
    Section(&'static str),
    /// The same valid case.
    Same,
}

/// Apply `e` to `doc`; `Some` with what it must lead to if the edit was applied and its
/// effect is certain.
fn apply(doc: &mut Doc, e: &Edit) -> Option<Expect> {
    let n = doc.sections.len();
    if n == 0 && !matches!(e, Edit::UnknownSection { .. }) {
        return None;
    }
    match *e {
        Edit::SetValue {
            section,
            line,
            token,
        } => {
            let s = section % n.max(1);
            let path = doc.path(s);
            let lines = &mut doc.sections.get_mut(s)?.lines;
            let k = line % lines.len().max(1);
            let l = lines.get_mut(k)?;
            let (tok, class) = TOKENS[token];
            l.value = tok.to_string();
            rejected_at_key(l.ty, tok, class)?.then(|| Expect::Key(format!("{path}.{}", l.key)))
        }
        Edit::DeleteKey { section, line } => {
            let s = section % n.max(1);
            let path = doc.path(s);
            let lines = &mut doc.sections.get_mut(s)?.lines;
            let k = line % lines.len().max(1);
            let l = (k < lines.len()).then(|| lines.remove(k))?;
            l.required.then(|| Expect::Key(format!("{path}.{}", l.key)))
        }
        Edit::UnknownKey { section, name } => {
            let s = section % n.max(1);
            let path = doc.path(s);
            let key = UNKNOWN_KEYS[name];
            let sec = doc.sections.get_mut(s)?;
            sec.lines.push(Line {
                key,
                value: "1".into(),
                ty: Ty::Float,
                required: false,
            });
            Some(Expect::Key(format!("{path}.{}", key.trim_matches('"'))))
        }
        Edit::DeleteSection { section } => {
            let s = section % n.max(1);
            let name = doc.sections.get(s)?.name;
            doc.sections.remove(s);
            ["domain", "mesh", "field"]
                .contains(&name)
                .then(|| Expect::Key(name.to_string()))
        }
        Edit::DuplicateSection { section } => {
            let s = section % n.max(1);
            let copy = doc.sections.get(s)?.clone();
            doc.sections.insert(s + 1, copy);
            Some(if doc.sections[s].array {
                // The copy is read as one more particle, on top of the first.
                Expect::Key(format!("{}.center", doc.path(s + 1)))
            } else {
                Expect::Key(doc.sections[s].name.to_string())
            })
        }
        Edit::UnknownSection { name } => {
            let name = UNKNOWN_SECTIONS[name];
            doc.sections
                .push(Section::new(name).with("a", "1".into(), Ty::Float, false));
            Some(Expect::Key(name.to_string()))
        }
        Edit::WrongBrackets { section } => {
            let s = section % n.max(1);
            let sec = doc.sections.get_mut(s)?;
            sec.array = !sec.array;
            Some(Expect::Section(sec.name))
        }
        Edit::MoveToEnd { section } => {
            // Moving a [[particles]] table would reorder the particles.
            let s = section % n;
            let sec = doc.sections.remove(s);
            let same = !sec.array;
            doc.sections.push(sec);
            same.then_some(Expect::Same)
        }
        Edit::Overlap { a, b, frac, angle } => {
            let ps = doc.particles();
            if ps.len() < 2 {
                return None;
            }
            // Move the later particle j onto the earlier particle i: the error is at j.
            let (i, mut j) = (a % ps.len(), b % ps.len());
            if i == j {
                j = (i + 1) % ps.len();
            }
            let (i, j) = (i.min(j), i.max(j));
            let ((ci, ri), (_, rj)) = (doc.particle(ps[i])?, doc.particle(ps[j])?);
            let d = frac * (ri + rj);
            let at = [ci[0] + d * angle.cos(), ci[1] + d * angle.sin()];
            doc.sections[ps[j]].set("center", pair(at));
            Some(Expect::Key(format!("{}.center", doc.path(ps[j]))))
        }
        Edit::Outside { p, depth, angle } => {
            let ps = doc.particles();
            let s = *ps.get(p % ps.len().max(1))?;
            let (_, r) = doc.particle(s)?;
            let at = match doc.domain()? {
                Domain::Rectangle { x, y } => {
                    // Onto the right or top wall, `depth` radii beyond it.
                    let (cy, cx) = (0.5 * (y[0] + y[1]), 0.5 * (x[0] + x[1]));
                    if angle < std::f64::consts::PI {
                        [x[1] + depth * r, cy]
                    } else {
                        [cx, y[1] + depth * r]
                    }
                }
                Domain::Circle { center, radius } => {
                    let d = radius + depth * r;
                    [center[0] + d * angle.cos(), center[1] + d * angle.sin()]
                }
            };
            doc.sections[s].set("center", pair(at));
            Some(Expect::Key(format!("{}.center", doc.path(s))))
        }
    }
}

/// Check an edited valid case against what the edit must lead to.
fn check_expect(
    expect: &Expect,
    base: &Case,
    result: &Result<Case, CaseError>,
) -> Result<(), String> {
    match (expect, result) {
        (Expect::Same, Ok(c)) if c == base => Ok(()),
        (Expect::Key(k), Err(e)) if e.key == *k => Ok(()),
        (Expect::Section(s), Err(e)) if e.key.split(['.', '[']).next() == Some(s) => Ok(()),
        _ => Err(format!("expected {expect:?}, got {result:#?}")),
    }
}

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

/// `cases/*.toml`, sorted by name.
fn shipped() -> Vec<(PathBuf, String)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("cases/")
        .map(|e| e.expect("cases/ entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 10, "expected the shipped cases in {dir:?}");
    files
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).expect("read a shipped case");
            (p, text)
        })
        .collect()
}

#[derive(Debug, Clone)]
enum TextEdit {
    DeleteLine(usize),
    DuplicateLine(usize),
    SwapLines(usize, usize),
    ReplaceValue { line: usize, token: usize },
    Truncate(usize),
    Insert { at: usize, text: String },
}

fn text_edit() -> impl Strategy<Value = TextEdit> {
    let i = || 0usize..100_000;
    let special = prop::sample::select(vec![
        '[', ']', '=', '"', '\'', '#', '.', ',', '\n', '\r', '\t', ' ', '-', '{', '}', 'x', '1',
        '\u{0}', '\u{7f}', '\u{e9}', '\u{2014}', '\u{feff}',
    ]);
    let chars = prop_oneof![3 => special, 1 => any::<char>()];
    let text = prop::collection::vec(chars, 1..8).prop_map(|v| v.into_iter().collect());
    prop_oneof![
        2 => i().prop_map(TextEdit::DeleteLine),
        2 => i().prop_map(TextEdit::DuplicateLine),
        1 => (i(), i()).prop_map(|(a, b)| TextEdit::SwapLines(a, b)),
        4 => (i(), 0..TOKENS.len()).prop_map(|(line, token)| TextEdit::ReplaceValue { line, token }),
        1 => i().prop_map(TextEdit::Truncate),
        3 => (i(), text).prop_map(|(at, text)| TextEdit::Insert { at, text }),
    ]
}

/// The dotted key of `key = value` line `k` of `lines`, tracking the headers above it.
fn dotted_key(lines: &[&str], k: usize) -> Option<String> {
    let (mut table, mut particles) = (String::new(), 0usize);
    for l in &lines[..k] {
        let t = l.trim();
        if t == "[[particles]]" {
            table = format!("particles[{particles}]");
            particles += 1;
        } else if let Some(name) = t.strip_prefix('[').and_then(|t| t.strip_suffix(']')) {
            table = name.to_string();
        }
    }
    let key = lines[k].split_once('=')?.0.trim();
    Some(format!("{table}.{key}"))
}

/// The type of a key of the shipped cases, where it does not depend on the file.
fn shipped_ty(dotted: &str) -> Option<Ty> {
    let key = dotted.rsplit('.').next()?;
    Some(match key {
        "x" | "y" | "center" | "position" | "force" => Ty::Pair,
        "n" | "nx" | "ny" | "every" | "collocation_points" | "cut_subdivisions" => Ty::Count,
        "radius"
        | "viscosity"
        | "permeability"
        | "omega"
        | "mason"
        | "current"
        | "mu_r"
        | "dt"
        | "t_end"
        | "torque"
        | "collocation_density" => Ty::Float,
        "dir" => Ty::Dir,
        "images" => Ty::Bool,
        _ => return None,
    })
}

/// Apply `e`; `Some(key)` if the edit is certain to be rejected at that key.
fn apply_text(text: &mut String, e: &TextEdit) -> Option<String> {
    let boundary = |text: &str, at: usize| {
        let mut at = at % (text.len() + 1);
        while !text.is_char_boundary(at) {
            at -= 1;
        }
        at
    };
    match e {
        TextEdit::Truncate(at) => {
            text.truncate(boundary(text, *at));
            return None;
        }
        TextEdit::Insert { at, text: ins } => {
            text.insert_str(boundary(text, *at), ins);
            return None;
        }
        _ => {}
    }
    let mut lines: Vec<&str> = text.split_inclusive('\n').collect();
    let n = lines.len().max(1);
    let mut expect = None;
    let owned;
    match e {
        TextEdit::DeleteLine(k) => {
            if !lines.is_empty() {
                lines.remove(k % n);
            }
        }
        TextEdit::DuplicateLine(k) => {
            if let Some(&l) = lines.get(k % n) {
                lines.insert(k % n, l);
            }
        }
        TextEdit::SwapLines(a, b) => {
            if !lines.is_empty() {
                lines.swap(a % n, b % n);
            }
        }
        TextEdit::ReplaceValue { line, token } => {
            let candidates: Vec<usize> = (0..lines.len())
                .filter(|&k| !lines[k].trim_start().starts_with('#') && lines[k].contains('='))
                .collect();
            if let Some(&k) = candidates.get(line % candidates.len().max(1)) {
                let (tok, class) = TOKENS[*token];
                let key = dotted_key(&lines, k);
                let lhs = lines[k].split_once('=').map_or("", |(lhs, _)| lhs);
                owned = format!("{lhs}= {tok}\n");
                let ty = key.as_deref().and_then(shipped_ty);
                if let (Some(key), Some(ty)) = (key, ty) {
                    expect = rejected_at_key(ty, tok, class)
                        .unwrap_or(false)
                        .then_some(key);
                }
                lines[k] = &owned;
            }
        }
        TextEdit::Truncate(_) | TextEdit::Insert { .. } => {}
    }
    *text = lines.concat();
    expect
}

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

#[derive(Debug, Clone)]
enum ByteEdit {
    Insert { at: usize, bytes: Vec<u8> },
    Truncate(usize),
    Xor { at: usize, mask: u8 },
}

fn byte_edit() -> impl Strategy<Value = ByteEdit> {
    let i = || 0usize..100_000;
    let invalid: Vec<Vec<u8>> = vec![
        vec![0xff],
        vec![0xc3],
        vec![0xe2, 0x80],
        vec![0xed, 0xa0, 0x80],
        vec![0xf4, 0x90, 0x80, 0x80],
        vec![0xc0, 0xaf],
        vec![0xef, 0xbb, 0xbf],
        vec![0x00],
        vec![b'\r'],
    ];
    let bytes = prop_oneof![
        prop::sample::select(invalid),
        prop::collection::vec(any::<u8>(), 1..6),
    ];
    prop_oneof![
        3 => (i(), bytes).prop_map(|(at, bytes)| ByteEdit::Insert { at, bytes }),
        2 => i().prop_map(ByteEdit::Truncate),
        1 => (i(), 1u8..=255).prop_map(|(at, mask)| ByteEdit::Xor { at, mask }),
    ]
}

fn apply_bytes(bytes: &mut Vec<u8>, e: &ByteEdit) {
    match e {
        ByteEdit::Insert { at, bytes: ins } => {
            let at = at % (bytes.len() + 1);
            bytes.splice(at..at, ins.iter().copied());
        }
        ByteEdit::Truncate(at) => bytes.truncate(at % (bytes.len() + 1)),
        ByteEdit::Xor { at, mask } => {
            if !bytes.is_empty() {
                let k = at % bytes.len();
                bytes[k] ^= mask;
            }
        }
    }
}

/// Truncation points inside the multi-byte characters of the shipped cases, where `Truncate`
/// leaves invalid UTF-8 behind.
fn split_chars(text: &str) -> impl Iterator<Item = usize> + '_ {
    text.char_indices()
        .filter(|(_, c)| c.len_utf8() > 1)
        .map(|(i, _)| i + 1)
}

#[test]
fn byte_mutated_files_are_valid_or_name_the_key() {
    let files = shipped();
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("mutated caf\u{e9} case.toml");
    // Cutting inside a multi-byte character (the shipped cases have "—", "≈", "°").
    let (p0, text0) = &files[0];
    let cut = split_chars(text0).next().expect("a multi-byte character");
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

/// A test runner with `cases` cases and no failure files written into the source tree.
fn runner(cases: u32) -> TestRunner {
    TestRunner::new(ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    })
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

#[test]
#[ignore = "known gap: `Field` serialises `b0 = 0.0` beside `mason`; fix in src/case/mod.rs"]
fn mason_case_round_trip_is_a_known_gap() {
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
