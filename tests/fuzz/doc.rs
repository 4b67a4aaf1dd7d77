//! A case file as sections of typed `key = value` lines, which the generated scenes are
//! built as and the hostile edits work on; rendered to TOML text.
use crate::tokens::{parse_pair, Ty};
use magsim::case::Domain;

#[derive(Debug, Clone)]
pub struct Line {
    pub key: &'static str,
    pub value: String,
    pub ty: Ty,
    /// Deleting it must be reported at this key.
    pub required: bool,
}

#[derive(Debug, Clone)]
pub struct Section {
    pub name: &'static str,
    /// `[[name]]` (an array of tables) rather than `[name]`.
    pub array: bool,
    pub lines: Vec<Line>,
}

#[derive(Debug, Clone, Default)]
pub struct Doc {
    pub sections: Vec<Section>,
}

impl Section {
    pub fn new(name: &'static str) -> Section {
        Section {
            name,
            array: name == "particles",
            lines: Vec::new(),
        }
    }

    pub fn with(mut self, key: &'static str, value: String, ty: Ty, required: bool) -> Section {
        self.lines.push(Line {
            key,
            value,
            ty,
            required,
        });
        self
    }

    pub fn maybe(self, key: &'static str, value: Option<String>, ty: Ty) -> Section {
        match value {
            Some(v) => self.with(key, v, ty, false),
            None => self,
        }
    }

    pub fn value(&self, key: &str) -> Option<&str> {
        let line = self.lines.iter().find(|l| l.key == key)?;
        Some(line.value.as_str())
    }

    pub fn set(&mut self, key: &str, value: String) {
        if let Some(l) = self.lines.iter_mut().find(|l| l.key == key) {
            l.value = value;
        }
    }
}

impl Doc {
    /// Dotted path of section `s`: `particles[2]` for the third `[[particles]]`.
    pub fn path(&self, s: usize) -> String {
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

    pub fn render(&self) -> String {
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
    pub fn particles(&self) -> Vec<usize> {
        (0..self.sections.len())
            .filter(|&s| self.sections[s].name == "particles" && self.sections[s].array)
            .collect()
    }

    /// Centre and radius of particle section `s`, if both are still plain numbers.
    pub fn particle(&self, s: usize) -> Option<([f64; 2], f64)> {
        let sec = &self.sections[s];
        Some((
            parse_pair(sec.value("center")?)?,
            sec.value("radius")?.parse().ok()?,
        ))
    }

    /// The domain, if it is still intact.
    pub fn domain(&self) -> Option<Domain> {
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
