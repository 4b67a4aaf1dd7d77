//! The case-file reference (the table under "## Case files" in README.md) and the serde
//! structs of `magsim::case` name the same keys, so the reference cannot drift.
//!
//! Three sources of keys, none of them a hand-kept list:
//! - the reference: every backticked key in the first column of the README table;
//! - the structs: the field names serde's derive passes to `deserialize_struct` (read by
//!   the probe deserializer below) for every section of [`Case`]; `Domain` and `Field`
//!   deserialise through their flat raw structs, so every key of every `kind` is listed;
//! - the parser: maximal cases (one per domain and field kind) that set every key, parsed
//!   by [`Case::from_str`] and serialised back to TOML, flattened to dotted keys.
//!
//! The tests check that the three agree, that the parser reads each reference key (a value
//! of the wrong type is rejected at exactly that key, not as unknown) and that an unknown
//! key is rejected in every section.
//!
//! Run: `cargo test --release --test case_reference`.

use std::collections::BTreeSet;
use std::fmt;
use std::path::Path;

use magsim::case::{
    Capture, Case, ContactSpec, Domain, Field, FlowSpec, Fluid, Injection, MeshSpec, Output,
    ParticleSpec, Side, Solver, Source, StokesSpec, Time,
};
use serde::de::{self, DeserializeOwned, Deserializer, Visitor};
use serde::Serialize;

// ---------------------------------------------------------------------------------------
// The reference: README.md, "## Case files"
// ---------------------------------------------------------------------------------------

/// The dotted keys of the README table: `domain.x`, `domain.y` in one cell are two keys,
/// and `[[particles]]` `center` is `particles.center`.
fn reference_keys() -> BTreeSet<String> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/README.md");
    let readme = std::fs::read_to_string(path).expect("README.md is readable");
    let section: Vec<&str> = readme
        .lines()
        .skip_while(|l| l.trim_end() != "## Case files")
        .skip(1)
        .take_while(|l| !l.starts_with("## "))
        .collect();
    assert!(
        !section.is_empty(),
        "README.md has no \"## Case files\" section"
    );
    let mut keys = BTreeSet::new();
    for row in section.iter().filter(|l| l.starts_with('|')) {
        let cell = row[1..].split('|').next().unwrap_or("");
        let mut table: Option<&str> = None;
        // Backticked tokens are the odd pieces between backticks.
        for token in cell.split('`').skip(1).step_by(2) {
            if let Some(name) = token.strip_prefix("[[").and_then(|t| t.strip_suffix("]]")) {
                table = Some(name);
                continue;
            }
            let key = match (token.contains('.'), table) {
                (true, _) => token.to_string(),
                (false, Some(t)) => format!("{t}.{token}"),
                (false, None) => panic!("README row {row:?}: key `{token}` has no section"),
            };
            let plain = key
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || "._".contains(c));
            assert!(plain, "README row {row:?}: `{key}` is not a dotted key");
            assert!(keys.insert(key.clone()), "README lists `{key}` twice");
        }
    }
    assert!(!keys.is_empty(), "no keys in the README case-file table");
    keys
}

// ---------------------------------------------------------------------------------------
// The structs: field names from serde's derive
// ---------------------------------------------------------------------------------------

/// The error of [`Probe`]: the field names of the struct it was asked for, if any.
#[derive(Debug)]
struct Probed(Option<&'static [&'static str]>);

impl fmt::Display for Probed {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "probed fields {:?}", self.0)
    }
}

impl std::error::Error for Probed {}

impl de::Error for Probed {
    fn custom<T: fmt::Display>(_: T) -> Self {
        Probed(None)
    }
}

/// A deserializer with no data: it fails at once, and a derived struct's request
/// `deserialize_struct(name, FIELDS, ..)` fails with `FIELDS`.
struct Probe;

impl<'de> Deserializer<'de> for Probe {
    type Error = Probed;

    fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Probed> {
        Err(Probed(None))
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        _: V,
    ) -> Result<V::Value, Probed> {
        Err(Probed(Some(fields)))
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
        option unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier
        ignored_any
    }
}

/// The keys serde accepts for `T` (a struct, or a type deserialised through one).
fn fields_of<T: DeserializeOwned>() -> &'static [&'static str] {
    match T::deserialize(Probe) {
        Err(Probed(Some(fields))) => fields,
        _ => panic!(
            "{} does not deserialise as a struct",
            std::any::type_name::<T>()
        ),
    }
}

/// Compile-time check that a section type serialises (the round trip below needs it).
fn serializable<T: Serialize>() {}

/// Every dotted key the structs accept: `<section>.<field>` for every section of `Case`.
fn struct_keys() -> BTreeSet<String> {
    serializable::<Case>();
    let mut keys = BTreeSet::new();
    for &section in fields_of::<Case>() {
        let fields = match section {
            "domain" => fields_of::<Domain>(),
            "mesh" => fields_of::<MeshSpec>(),
            "fluid" => fields_of::<Fluid>(),
            "field" => fields_of::<Field>(),
            "particles" => fields_of::<ParticleSpec>(),
            "time" => fields_of::<Time>(),
            "output" => fields_of::<Output>(),
            "solver" => fields_of::<Solver>(),
            "stokes" => fields_of::<StokesSpec>(),
            "contact" => fields_of::<ContactSpec>(),
            "injection" => fields_of::<Injection>(),
            "capture" => fields_of::<Capture>(),
            "flow" => {
                // One inline table per side, each with the keys of a side.
                for &side in fields_of::<FlowSpec>() {
                    let keys_of_side = fields_of::<Side>().iter();
                    keys.extend(keys_of_side.map(|f| format!("flow.{side}.{f}")));
                }
                continue;
            }
            other => panic!(
                "Case has a new section `{other}`: add its type here and its keys to the \
                 README case-file table"
            ),
        };
        keys.extend(fields.iter().map(|f| format!("{section}.{f}")));
    }
    // `[[field.sources]]`: one table per source, with the keys of its own raw struct.
    assert!(keys.remove("field.sources"), "[field] has no `sources`");
    keys.extend(
        fields_of::<Source>()
            .iter()
            .map(|f| format!("field.sources.{f}")),
    );
    serializable::<Domain>();
    serializable::<Field>();
    keys
}

// ---------------------------------------------------------------------------------------
// The parser: maximal cases
// ---------------------------------------------------------------------------------------

/// The tables only a case with an inflow has.
const CHANNEL_TABLES: [&str; 2] = ["injection", "capture"];

/// The tables written `[[name]]`, one per element.
const ARRAYS: [&str; 2] = ["particles", "field.sources"];

/// One table of a case file: `[name]` (or `[[name]]` if `array`) and its `key = value`s.
#[derive(Clone)]
struct Table {
    name: &'static str,
    array: bool,
    entries: Vec<(&'static str, &'static str)>,
}

fn table(name: &'static str, entries: &[(&'static str, &'static str)]) -> Table {
    Table {
        name,
        array: ARRAYS.contains(&name),
        entries: entries.to_vec(),
    }
}

fn render(tables: &[Table]) -> String {
    let mut text = String::new();
    for t in tables {
        let (open, close) = if t.array { ("[[", "]]") } else { ("[", "]") };
        text.push_str(&format!("{open}{}{close}\n", t.name));
        for (k, v) in &t.entries {
            text.push_str(&format!("{k} = {v}\n"));
        }
    }
    text
}

/// Valid cases that together set every key: each domain kind, each field kind (rotating
/// both with `b0`/`omega` and with `mason`), and every optional key of every section.
fn maximal_cases() -> Vec<(&'static str, Vec<Table>)> {
    let rectangle = [
        table(
            "domain",
            &[
                ("kind", "\"rectangle\""),
                ("x", "[0.0, 2.0]"),
                ("y", "[0.0, 1.0]"),
            ],
        ),
        table(
            "mesh",
            &[
                ("kind", "\"regular\""),
                ("nx", "80"),
                ("ny", "40"),
                ("cut_subdivisions", "2"),
                ("permeability", "\"sampled\""),
            ],
        ),
    ];
    let circle = [
        table(
            "domain",
            &[
                ("kind", "\"circle\""),
                ("center", "[0.5, 0.5]"),
                ("radius", "0.5"),
            ],
        ),
        table(
            "mesh",
            &[
                ("kind", "\"regular\""),
                ("n", "80"),
                ("cut_subdivisions", "8"),
                ("permeability", "\"smoothed\""),
            ],
        ),
    ];
    // Particle centres that fit both domains: radius 0.05 spans 8 elements of either mesh.
    let particles = [
        table(
            "particles",
            &[
                ("center", "[0.3, 0.5]"),
                ("radius", "0.05"),
                ("mu_r", "2.0"),
                ("force", "[0.1, -0.2]"),
                ("torque", "0.3"),
            ],
        ),
        table(
            "particles",
            &[
                ("center", "[0.7, 0.5]"),
                ("radius", "0.05"),
                ("law", "\"langevin\""),
                ("chi0", "1.0"),
                ("ms", "0.5"),
            ],
        ),
    ];
    let rest = [
        // The Mason-number run needs η = μ0 = 1.
        table("fluid", &[("viscosity", "1.0"), ("permeability", "1.0")]),
        table("time", &[("dt", "0.01"), ("t_end", "0.1")]),
        table(
            "output",
            &[
                ("dir", "\"out/case_reference\""),
                ("every", "2"),
                ("checkpoint_every", "5"),
            ],
        ),
        table(
            "solver",
            &[
                ("magnetic", "\"-ksp_type cg\""),
                ("stokes", "\"-ksp_type fgmres\""),
                ("stokes_method", "\"ring-schur\""),
            ],
        ),
        table(
            "stokes",
            &[
                ("enabled", "false"),
                ("collocation_density", "3.0"),
                ("collocation_points", "12"),
                ("ring_shift", "0.1"),
                ("constraint", "\"ring\""),
                ("magnetic_load", "\"volume\""),
            ],
        ),
        table(
            "contact",
            &[
                ("kind", "\"soft\""),
                ("disabled", "true"),
                ("range", "0.01"),
                ("strength", "2.0"),
                ("chain_gap", "0.02"),
                ("magnetic_range", "0.03"),
                ("min_gap", "0.005"),
            ],
        ),
    ];
    let uniform = table("field", &[("kind", "\"uniform\""), ("b0", "[0.0, 1.0]")]);
    let rotating = table(
        "field",
        &[("kind", "\"rotating\""), ("b0", "1.0"), ("omega", "2.0")],
    );
    let mason = table(
        "field",
        &[
            ("kind", "\"rotating\""),
            ("omega", "1.0"),
            ("mason", "0.002"),
        ],
    );
    let wire = table(
        "field",
        &[
            ("kind", "\"wire\""),
            ("position", "[3.0, 0.5]"),
            ("current", "1.0"),
            ("images", "true"),
        ],
    );
    let magnet = table(
        "field",
        &[
            ("kind", "\"magnet\""),
            ("corners", "[[-1.0, 0.2], [-0.5, 0.8]]"),
            ("magnetization", "[1.0, 0.0]"),
            ("amplitude", "0.5"),
            ("frequency", "2.0"),
            ("phase", "0.1"),
            ("waveform", "\"on-off\""),
        ],
    );
    // The list form: an empty [field] (so that an unknown key can be added to it), a
    // rotating source with a phase, a magnet and a switched wire.
    let sources = vec![
        table("field", &[]),
        table(
            "field.sources",
            &[
                ("kind", "\"rotating\""),
                ("b0", "0.5"),
                ("omega", "1.0"),
                ("phase", "0.3"),
            ],
        ),
        table(
            "field.sources",
            &[
                ("kind", "\"magnet\""),
                ("corners", "[[2.5, 0.0], [3.0, 1.0]]"),
                ("magnetization", "[0.0, 1.0]"),
            ],
        ),
        table(
            "field.sources",
            &[
                ("kind", "\"wire\""),
                ("position", "[-1.0, 0.5]"),
                ("current", "1.0"),
                ("images", "true"),
                ("amplitude", "2.0"),
                ("frequency", "0.5"),
                ("waveform", "\"square\""),
            ],
        ),
    ];
    let listed_mason = vec![
        table("field", &[]),
        table(
            "field.sources",
            &[
                ("kind", "\"rotating\""),
                ("omega", "1.0"),
                ("mason", "0.002"),
            ],
        ),
    ];

    // Open sides: every side key is set by one of the two channels.
    let side = |name, entries: &[(&'static str, &'static str)]| table(name, entries);
    let channel_x = vec![
        uniform.clone(),
        side(
            "flow.left",
            &[
                ("kind", "\"inflow\""),
                ("mean", "1.0"),
                ("profile", "\"uniform\""),
            ],
        ),
        side("flow.right", &[("kind", "\"outflow\"")]),
        side(
            "flow.bottom",
            &[("kind", "\"moving-wall\""), ("velocity", "[0.5, 0.0]")],
        ),
        side(
            "flow.top",
            &[("kind", "\"moving-wall\""), ("velocity", "[-0.5, 0.0]")],
        ),
        table(
            "injection",
            &[
                ("rate", "2.0"),
                ("band", "[0.2, 0.8]"),
                ("radius", "0.05"),
                ("mu_r", "2.0"),
                ("seed", "7"),
            ],
        ),
        table("capture", &[("hold_time", "0.5"), ("remove", "true")]),
    ];
    let channel_y = vec![
        uniform.clone(),
        side(
            "flow.bottom",
            &[
                ("kind", "\"inflow\""),
                ("mean", "1.0"),
                ("profile", "\"parabolic\""),
            ],
        ),
        side("flow.top", &[("kind", "\"outflow\"")]),
        side(
            "flow.left",
            &[("kind", "\"moving-wall\""), ("velocity", "[0.0, 0.5]")],
        ),
        side(
            "flow.right",
            &[("kind", "\"moving-wall\""), ("velocity", "[0.0, -0.5]")],
        ),
        table(
            "injection",
            &[
                ("times", "[0.0, 0.5]"),
                ("band", "[0.5, 1.5]"),
                ("radius", "0.05"),
                ("law", "\"langevin\""),
                ("chi0", "1.0"),
                ("ms", "0.5"),
            ],
        ),
    ];
    let inflow = |name| {
        let entries = [
            ("kind", "\"inflow\""),
            ("mean", "0.5"),
            ("profile", "\"uniform\""),
        ];
        side(name, &entries)
    };
    let two_inflows = vec![
        uniform.clone(),
        inflow("flow.right"),
        inflow("flow.top"),
        side("flow.left", &[("kind", "\"outflow\"")]),
        side("flow.bottom", &[("kind", "\"outflow\"")]),
    ];
    [
        ("rectangle + uniform", &rectangle, vec![uniform]),
        ("rectangle + channel along x", &rectangle, channel_x),
        ("rectangle + channel along y", &rectangle, channel_y),
        ("rectangle + two inflows", &rectangle, two_inflows),
        ("circle + rotating", &circle, vec![rotating]),
        ("circle + rotating (mason)", &circle, vec![mason]),
        ("rectangle + wire (images)", &rectangle, vec![wire]),
        ("rectangle + magnet", &rectangle, vec![magnet]),
        ("rectangle + three sources", &rectangle, sources),
        ("circle + one listed source (mason)", &circle, listed_mason),
    ]
    .into_iter()
    .map(|(name, domain, field)| {
        let mut tables = domain.to_vec();
        tables.extend(field);
        tables.extend(particles.iter().cloned());
        tables.extend(rest.iter().cloned());
        (name, tables)
    })
    .collect()
}

fn parse(text: &str) -> Result<Case, magsim::case::CaseError> {
    Case::from_str(text, Path::new("cases/case_reference.toml"))
}

/// Dotted keys of a serialised case: tables recurse, an array of tables contributes its
/// tables' keys under the array's name, anything else (numbers, pairs, strings) is a leaf.
fn flatten(prefix: &str, value: &toml::Value, out: &mut BTreeSet<String>) {
    let join = |k: &str| {
        if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        }
    };
    match value {
        toml::Value::Table(t) => {
            for (k, v) in t {
                flatten(&join(k), v, out);
            }
        }
        toml::Value::Array(a) if !a.is_empty() && a.iter().all(toml::Value::is_table) => {
            for v in a {
                flatten(prefix, v, out);
            }
        }
        _ => {
            out.insert(prefix.to_string());
        }
    }
}

/// The keys a case text sets, as dotted keys (`particles.<key>` for `[[particles]]`).
fn text_keys(tables: &[Table]) -> BTreeSet<String> {
    tables
        .iter()
        .flat_map(|t| {
            t.entries
                .iter()
                .map(move |(k, _)| format!("{}.{k}", t.name))
        })
        .collect()
}

fn listed(keys: &BTreeSet<String>) -> String {
    let v: Vec<&str> = keys.iter().map(String::as_str).collect();
    format!("[{}]", v.join(", "))
}

// ---------------------------------------------------------------------------------------
// Tests
// ---------------------------------------------------------------------------------------

#[test]
fn reference_lists_exactly_the_struct_keys() {
    let (reference, structs) = (reference_keys(), struct_keys());
    let undocumented: BTreeSet<String> = structs.difference(&reference).cloned().collect();
    let stale: BTreeSet<String> = reference.difference(&structs).cloned().collect();
    assert!(
        undocumented.is_empty() && stale.is_empty(),
        "README case-file table ({} keys) and the structs ({} keys) differ.\n  \
         accepted but not in the README: {}\n  in the README but not accepted: {}",
        reference.len(),
        structs.len(),
        listed(&undocumented),
        listed(&stale),
    );
}

#[test]
fn maximal_cases_parse_and_serialise_to_every_key() {
    let (reference, structs) = (reference_keys(), struct_keys());
    let mut all = BTreeSet::new();
    for (name, tables) in maximal_cases() {
        let text = render(&tables);
        let case = parse(&text).unwrap_or_else(|e| panic!("{name}: {e}\n{text}"));
        let value = toml::Value::try_from(&case).unwrap_or_else(|e| panic!("{name}: {e}"));
        let mut keys = BTreeSet::new();
        flatten("", &value, &mut keys);
        // Every key the text sets survives the round trip (nothing is skipped as "unset"),
        // and serialisation adds none (a Mason-number run writes no `b0`).
        let set = text_keys(&tables);
        let extra: BTreeSet<String> = keys.difference(&set).cloned().collect();
        let lost: BTreeSet<String> = set.difference(&keys).cloned().collect();
        assert!(
            lost.is_empty() && extra.is_empty(),
            "{name}: serialised keys differ from the keys set: lost {}, added {}",
            listed(&lost),
            listed(&extra)
        );
        assert!(
            keys.contains("domain.kind"),
            "{name}: `domain.kind` not serialised"
        );
        let field_kind = ["field.kind", "field.sources.kind"];
        assert!(
            field_kind.iter().any(|k| keys.contains(*k)),
            "{name}: no field kind serialised"
        );
        all.extend(keys);
    }
    let missing: BTreeSet<String> = structs.difference(&all).cloned().collect();
    let unknown: BTreeSet<String> = all.difference(&structs).cloned().collect();
    assert!(
        missing.is_empty() && unknown.is_empty(),
        "maximal cases: struct keys never set {}; serialised keys that are not struct \
         fields {}",
        listed(&missing),
        listed(&unknown)
    );
    let undocumented: BTreeSet<String> = all.difference(&reference).cloned().collect();
    assert!(
        undocumented.is_empty(),
        "serialised keys missing from the README table: {}",
        listed(&undocumented)
    );
}

#[test]
fn every_reference_key_is_read_by_the_parser() {
    let cases = maximal_cases();
    for key in reference_keys() {
        let (section, name) = key.rsplit_once('.').expect("dotted key");
        // The first maximal case (and table) that sets the key: its kind uses the key.
        let found = cases.iter().find_map(|(case, tables)| {
            let i = tables
                .iter()
                .position(|t| t.name == section && t.entries.iter().any(|(k, _)| *k == name))?;
            Some((case, tables, i))
        });
        let Some((case, tables, i)) = found else {
            panic!("no maximal case sets `{key}`: add it to maximal_cases()");
        };
        let mut bad = tables.clone();
        for entry in bad[i].entries.iter_mut().filter(|(k, _)| *k == name) {
            entry.1 = "[true]"; // the wrong type for every key
        }
        let text = render(&bad);
        let e = match parse(&text) {
            Ok(_) => panic!("{case}: `{key} = [true]` was accepted\n{text}"),
            Err(e) => e,
        };
        let expected = if ARRAYS.contains(&section) {
            let before = tables[..i].iter().filter(|t| t.name == section).count();
            format!("{section}[{before}].{name}")
        } else {
            key.clone()
        };
        assert_eq!(e.key, expected, "{case}: {e}");
        assert!(
            !e.message.contains("unknown field"),
            "{case}: `{key}` is not a key the parser knows: {e}"
        );
    }
}

#[test]
fn unknown_keys_are_rejected_in_every_section() {
    let sections: BTreeSet<String> = struct_keys()
        .iter()
        .filter_map(|k| k.rsplit_once('.').map(|(s, _)| s.to_string()))
        .collect();
    for (case, tables) in maximal_cases() {
        let top = format!("no_such_section = 1\n{}", render(&tables));
        let e = parse(&top).expect_err("unknown top-level key");
        assert_eq!(e.key, "no_such_section", "{case}: {e}");
        assert!(e.message.contains("unknown field"), "{case}: {e}");
        for section in &sections {
            let Some(i) = tables.iter().position(|t| t.name == section) else {
                // A sub-table only the list form or a channel has, or a channel's table.
                assert!(
                    section.contains('.') || CHANNEL_TABLES.contains(&section.as_str()),
                    "{case}: maximal case lacks [{section}]"
                );
                continue;
            };
            let mut bad = tables.clone();
            bad[i].entries.push(("no_such_key", "1"));
            let e = parse(&render(&bad)).expect_err("unknown key");
            let expected = if ARRAYS.contains(&section.as_str()) {
                format!("{section}[0].no_such_key")
            } else {
                format!("{section}.no_such_key")
            };
            assert_eq!(e.key, expected, "{case}: {e}");
            assert!(e.message.contains("unknown field"), "{case}: {e}");
        }
    }
}
