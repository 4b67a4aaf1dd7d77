//! Hostile edits of a generated case: a value replaced by a token, a key or section deleted,
//! duplicated, unknown or moved, particles overlapping or pushed out of the domain; and what
//! a single edit of a valid case must lead to.
use crate::doc::{Doc, Line, Section};
use crate::tokens::{pair, rejected_at_key, Ty, TOKENS};
use magsim::case::{Case, CaseError, Domain};
use proptest::prelude::*;

#[derive(Debug, Clone)]
pub enum Edit {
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

pub const UNKNOWN_KEYS: [&str; 6] = ["colour", "Radius", "n_x", "steps", "mu", "\"quoted key\""];
pub const UNKNOWN_SECTIONS: [&str; 5] = ["colour", "Domain", "particle", "meshes", "fluids"];

pub fn edit() -> impl Strategy<Value = Edit> {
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
pub enum Expect {
    /// An error at exactly this key.
    Key(String),
    /// An error at a key in this section.
    Section(&'static str),
    /// The same valid case.
    Same,
}

/// Apply `e` to `doc`; `Some` with what it must lead to if the edit was applied and its
/// effect is certain.
pub fn apply(doc: &mut Doc, e: &Edit) -> Option<Expect> {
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
pub fn check_expect(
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
