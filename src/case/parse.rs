//! TOML → [`Case`]: raw serde structs and the conversion of toml errors into
//! [`CaseError`]s that name the dotted key and its line and column.
//!
//! `Domain` and `Field` are internally tagged enums, but serde buffers the content of an
//! internally tagged enum before choosing the variant, which loses the position of every
//! key inside it: a wrong type in `[domain]` would only point at the section header. They
//! are therefore deserialised through the flat structs [`DomainRaw`] / [`FieldRaw`] (with
//! `deny_unknown_fields`), and the variant is built by `TryFrom`, which also rejects keys
//! that belong to another `kind`. The messages of those conversions use serde's wording
//! (``unknown field `x` ``, ``missing field `x` ``) so the key can be recovered from them.

use std::collections::HashMap;
use std::fmt;
use std::path::Path;

use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::Deserialize;

use super::{
    Capture, Case, CaseError, ContactSpec, Domain, Field, FlowSpec, Fluid, Injection, MeshSpec,
    Output, ParticleSpec, Solver, StokesSpec, Time,
};

/// The whole file as parsed, before the required sections are checked for presence.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCase {
    domain: Option<Domain>,
    mesh: Option<MeshSpec>,
    #[serde(default)]
    fluid: Fluid,
    field: Option<Field>,
    #[serde(default)]
    particles: Vec<ParticleSpec>,
    #[serde(default)]
    time: Time,
    #[serde(default)]
    output: Output,
    #[serde(default)]
    solver: Solver,
    #[serde(default)]
    stokes: StokesSpec,
    #[serde(default)]
    contact: ContactSpec,
    #[serde(default)]
    flow: FlowSpec,
    injection: Option<Injection>,
    capture: Option<Capture>,
}

/// Parse `text` (no validation beyond types and key names). `path` is used in messages.
pub(super) fn parse(text: &str, path: &Path) -> Result<Case, CaseError> {
    let raw: RawCase = toml::from_str(text).map_err(|e| toml_error(&e, text, path))?;
    let missing = |section: &str, example: &str| {
        CaseError::new(
            path,
            section,
            format!("the required section [{section}] is missing"),
            format!("add a [{section}] section, for example {example}"),
        )
    };
    let domain = raw.domain.ok_or_else(|| {
        missing(
            "domain",
            "`[domain]` with `kind = \"rectangle\"`, `x = [0.0, 1.0]`, `y = [0.0, 1.0]`",
        )
    })?;
    let mesh = raw.mesh.ok_or_else(|| {
        missing(
            "mesh",
            "`[mesh]` with `n = 64` (circle) or `nx = 64`, `ny = 64` (rectangle)",
        )
    })?;
    let field = raw.field.ok_or_else(|| {
        missing(
            "field",
            "`[field]` with `kind = \"uniform\"`, `b0 = [1.0, 0.0]`",
        )
    })?;
    Ok(Case {
        domain,
        mesh,
        fluid: raw.fluid,
        field,
        particles: raw.particles,
        time: raw.time,
        output: raw.output,
        solver: raw.solver,
        stokes: raw.stokes,
        contact: raw.contact,
        flow: raw.flow,
        injection: raw.injection,
        capture: raw.capture,
    })
}

// ---------------------------------------------------------------------------------------
// Pairs [a, b] and the scalar-or-vector `field.b0`
// ---------------------------------------------------------------------------------------

/// Deserialise exactly two numbers `[a, b]` (serde's `[f64; 2]` would silently ignore a
/// third element with the toml deserializer).
pub(super) fn pair<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    d.deserialize_seq(PairVisitor)
}

struct PairVisitor;

impl<'de> Visitor<'de> for PairVisitor {
    type Value = [f64; 2];

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("an array of two numbers [a, b]")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<[f64; 2], A::Error> {
        let mut out = [0.0; 2];
        let mut len = 0usize;
        while let Some(v) = seq.next_element::<f64>()? {
            if let Some(slot) = out.get_mut(len) {
                *slot = v;
            }
            len += 1;
        }
        if len == 2 {
            Ok(out)
        } else {
            Err(de::Error::invalid_length(len, &self))
        }
    }
}

/// `[a, b]` as a standalone value, for optional keys of the raw structs.
pub(super) struct Pair(pub(super) [f64; 2]);

impl<'de> Deserialize<'de> for Pair {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        pair(d).map(Pair)
    }
}

/// `field.b0`: a number (rotating field) or a pair (uniform field).
pub(super) enum B0 {
    Scalar(f64),
    Vector([f64; 2]),
}

struct B0Visitor;

impl<'de> Visitor<'de> for B0Visitor {
    type Value = B0;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a number (rotating field) or an array [bx, by] (uniform field)")
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<B0, E> {
        Ok(B0::Scalar(v))
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<B0, E> {
        Ok(B0::Scalar(v as f64))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<B0, E> {
        Ok(B0::Scalar(v as f64))
    }
    fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<B0, A::Error> {
        PairVisitor.visit_seq(seq).map(B0::Vector)
    }
}

impl<'de> Deserialize<'de> for B0 {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(B0Visitor)
    }
}

// ---------------------------------------------------------------------------------------
// Flat raw forms of the tagged enums
// ---------------------------------------------------------------------------------------

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum DomainKind {
    Rectangle,
    Circle,
}

/// `[domain]` with every key of every kind optional; converted by `TryFrom`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct DomainRaw {
    kind: DomainKind,
    x: Option<Pair>,
    y: Option<Pair>,
    center: Option<Pair>,
    radius: Option<f64>,
}

/// Reject the first key in `present` that is set: it belongs to another `kind`.
pub(super) fn foreign(kind: &str, present: &[(&str, bool)], expected: &str) -> Result<(), String> {
    match present.iter().find(|(_, set)| *set) {
        Some((name, _)) => Err(format!(
            "unknown field `{name}` for kind = \"{kind}\", expected {expected}"
        )),
        None => Ok(()),
    }
}

/// A key that `kind` requires.
pub(super) fn required<T>(value: Option<T>, name: &str, kind: &str) -> Result<T, String> {
    value.ok_or_else(|| format!("missing field `{name}` (required for kind = \"{kind}\")"))
}

impl TryFrom<DomainRaw> for Domain {
    type Error = String;

    fn try_from(r: DomainRaw) -> Result<Self, String> {
        match r.kind {
            DomainKind::Rectangle => {
                let k = "rectangle";
                let others = [
                    ("center", r.center.is_some()),
                    ("radius", r.radius.is_some()),
                ];
                foreign(k, &others, "`x` and `y`")?;
                Ok(Domain::Rectangle {
                    x: required(r.x, "x", k)?.0,
                    y: required(r.y, "y", k)?.0,
                })
            }
            DomainKind::Circle => {
                let k = "circle";
                foreign(
                    k,
                    &[("x", r.x.is_some()), ("y", r.y.is_some())],
                    "`center` and `radius`",
                )?;
                Ok(Domain::Circle {
                    center: required(r.center, "center", k)?.0,
                    radius: required(r.radius, "radius", k)?,
                })
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// toml errors → CaseError
// ---------------------------------------------------------------------------------------

/// Convert a toml syntax / type error: the key is recovered from the error's span (the
/// table header above it and the `key =` on its line) and from a field named in the message.
fn toml_error(e: &toml::de::Error, text: &str, path: &Path) -> CaseError {
    let msg = e.message().trim().trim_end_matches('.').replace('\n', "; ");
    let (key, at) = match e.span() {
        Some(span) => {
            let offset = char_floor(text, span.start);
            let (line, col) = line_col(text, offset);
            (
                key_at(text, offset, &msg),
                format!(" (line {line}, column {col})"),
            )
        }
        None => (
            named_field(&msg).unwrap_or("(file)").to_string(),
            String::new(),
        ),
    };
    let fix = fix_for(&key, &msg);
    CaseError::new(path, key, format!("{msg}{at}"), fix)
}

/// The largest char boundary of `text` that is <= `offset`.
fn char_floor(text: &str, offset: usize) -> usize {
    let mut o = offset.min(text.len());
    while !text.is_char_boundary(o) {
        o -= 1;
    }
    o
}

/// 1-based line and column (in characters) of byte `offset` (a char boundary).
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset];
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let line = before.matches('\n').count() + 1;
    (line, before[line_start..].chars().count() + 1)
}

/// The field named in a serde message: ``unknown field `x` ``, ``missing field `x` ``, ….
fn named_field(msg: &str) -> Option<&str> {
    let start = msg.find("field `")? + "field `".len();
    let len = msg[start..].find('`')?;
    Some(&msg[start..start + len]).filter(|s| !s.is_empty())
}

/// A table header line (`[a.b]` → `Header::Table("a.b")`, `[[p]]` → `Header::Array("p")`).
enum Header {
    Table(String),
    Array(String),
}

/// Parse `line` as a table header; `None` if it is not one (e.g. an array continuation).
fn header(line: &str) -> Option<Header> {
    let t = line.trim_start();
    let (inner, array) = if let Some(rest) = t.strip_prefix("[[") {
        (&rest[..rest.find("]]")?], true)
    } else {
        let rest = t.strip_prefix('[')?;
        (&rest[..rest.find(']')?], false)
    };
    let name = clean_key(inner)?;
    Some(if array {
        Header::Array(name)
    } else {
        Header::Table(name)
    })
}

/// Normalise a TOML key (`a . "b"` → `a.b`); `None` if it does not look like a key.
fn clean_key(raw: &str) -> Option<String> {
    let ok = |c: char| c.is_alphanumeric() || "_-\"' ".contains(c);
    let parts: Option<Vec<&str>> = raw
        .split('.')
        .map(|p| {
            Some(p.trim().trim_matches(|c| c == '"' || c == '\''))
                .filter(|p| !p.is_empty() && p.chars().all(ok))
        })
        .collect();
    parts.map(|p| p.join("."))
}

/// The dotted key at byte `offset`: the current table path, then the `key =` of the line
/// unless the line is the header itself, then a field named in `msg` if not already last.
fn key_at(text: &str, offset: usize, msg: &str) -> String {
    // A conversion that knows the element's key says so: "`a.b[i]`: missing field `c` …".
    if let Some((table, rest)) = msg.strip_prefix('`').and_then(|m| m.split_once("`: ")) {
        return named_field(rest).map_or(table.to_string(), |f| join(table, f));
    }
    let line_start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let line_end = text[offset..].find('\n').map_or(text.len(), |i| offset + i);
    let mut table = String::new();
    let mut counts: HashMap<String, usize> = HashMap::new();
    for line in text[..line_start].lines() {
        table = match header(line) {
            Some(Header::Table(name)) => name,
            Some(Header::Array(name)) => indexed(&mut counts, name),
            None => continue,
        };
    }
    let line = &text[line_start..line_end];
    let mut key = match header(line) {
        Some(Header::Table(name)) => name,
        Some(Header::Array(name)) => indexed(&mut counts, name),
        None => {
            let lhs = line.split_once('=').and_then(|(lhs, _)| clean_key(lhs));
            join(&table, lhs.as_deref().unwrap_or(""))
        }
    };
    if let Some(field) = named_field(msg) {
        // The last segment without its index: `[[a]]` naming field `a` is `a[0]`, not `a[0].a`.
        let last = key.rsplit('.').next().unwrap_or("");
        if last.split('[').next() != Some(field) {
            key = join(&key, field);
        }
    }
    if key.is_empty() {
        "(file)".to_string()
    } else {
        key
    }
}

/// `name[i]` for the i-th (0-based) `[[name]]` header seen so far.
fn indexed(counts: &mut HashMap<String, usize>, name: String) -> String {
    let i = counts.entry(name.clone()).or_insert(0);
    let out = format!("{name}[{i}]");
    *i += 1;
    out
}

fn join(a: &str, b: &str) -> String {
    match (a.is_empty(), b.is_empty()) {
        (true, _) => b.to_string(),
        (_, true) => a.to_string(),
        _ => format!("{a}.{b}"),
    }
}

/// A fix for a toml error at `key`.
fn fix_for(key: &str, msg: &str) -> String {
    let reference = "the case-file reference in README.md";
    if msg.starts_with("unknown field") {
        let expected = msg
            .find("expected ")
            .map_or("", |i| &msg[i + "expected ".len()..]);
        return format!(
            "remove `{key}` or correct its spelling; valid keys here: {expected} (see {reference})"
        );
    }
    if key == "particles" && msg.contains("sequence") {
        return "write each particle as its own [[particles]] table (double brackets)".to_string();
    }
    format!(
        "check the name and type of `{key}` against {reference} (numbers unquoted, \
         points as [a, b], element counts as non-negative integers)"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> CaseError {
        match parse(text, Path::new("t.toml")) {
            Ok(c) => panic!("expected an error, parsed {c:?}"),
            Err(e) => e,
        }
    }

    const BASE: &str = "[mesh]\nn = 8\n[field]\nkind = \"uniform\"\nb0 = [1.0, 0.0]\n";

    #[test]
    fn key_from_span_and_message() {
        let e = err(&format!(
            "{BASE}[domain]\nkind = \"circle\"\ncenter = [0, 0]\nradius = \"x\"\n"
        ));
        assert_eq!(e.key, "domain.radius");
        assert!(e.message.contains("line 9, column 10"), "{}", e.message);
        let e = err(&format!("{BASE}[domain]\nkind = \"circle\"\nradius = 1\n"));
        assert_eq!(e.key, "domain.center");
        let e = err(&format!("{BASE}[domain]\nkind = \"hexagon\"\n"));
        assert_eq!(e.key, "domain.kind");
    }

    #[test]
    fn foreign_keys_of_other_kind_rejected() {
        let e = err(&format!(
            "{BASE}[domain]\nkind = \"rectangle\"\nx = [0, 1]\ny = [0, 1]\nradius = 1\n"
        ));
        assert_eq!(e.key, "domain.radius");
        let t = "[mesh]\nn = 8\n[domain]\nkind = \"circle\"\ncenter = [0, 0]\nradius = 1\n\
                 [field]\nkind = \"uniform\"\nb0 = [1, 0]\nomega = 2\n";
        assert_eq!(err(t).key, "field.omega");
        let t = "[mesh]\nn = 8\n[domain]\nkind = \"circle\"\ncenter = [0, 0]\nradius = 1\n\
                 [field]\nkind = \"rotating\"\nb0 = [1, 0]\nomega = 2\n";
        assert_eq!(err(t).key, "field.b0");
    }

    #[test]
    fn pairs_need_exactly_two_numbers() {
        let t = format!("{BASE}[domain]\nkind = \"circle\"\ncenter = [0, 0, 1]\nradius = 1\n");
        let e = err(&t);
        assert_eq!(e.key, "domain.center");
        assert!(e.message.contains("two numbers"), "{}", e.message);
    }

    #[test]
    fn inline_tables_and_array_tables() {
        let e = err("particles = [{center = [0, 0], radius = 1, mu_r = 2, q = 1}]\n");
        assert_eq!(e.key, "particles.q");
        let p = "[[particles]]\ncenter = [0, 0]\nradius = 1\nmu_r = 2\n";
        let e = err(&format!(
            "{p}{p}[[particles]]\ncenter = [0, 0]\nradius = true\nmu_r = 2\n"
        ));
        assert_eq!(e.key, "particles[2].radius");
        let e = err(&format!(
            "{p}[[particles]]\ncenter = [0, 0]\nradius = 1\nmu_r = \"2\"\n"
        ));
        assert_eq!(e.key, "particles[1].mu_r");
        let e = err("[particles]\ncenter = [0, 0]\n");
        assert_eq!(e.key, "particles");
        assert!(e.fix.contains("[[particles]]"));
    }

    #[test]
    fn syntax_errors_and_odd_text_do_not_panic() {
        assert_eq!(err("[mesh]\nn = 3 3\n").key, "mesh.n");
        assert_eq!(err("[mesh]\nn = 3\n[mesh]\nn = 4\n").key, "mesh");
        for t in [
            "[",
            "[[",
            "]]",
            "=",
            "\u{e9}=\u{e9}",
            "a.b.c = 1",
            "[a]\n[[a]]",
            "x = [\n[1,2],\n",
        ] {
            let e = err(t);
            assert!(!e.key.is_empty() && !e.message.is_empty(), "{t}: {e}");
        }
    }
}
