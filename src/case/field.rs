//! `[field]`: the applied magnetic field as a list of sources superposed on the wall data of A.
//!
//! Two forms are read. The one-source form puts one source's keys in `[field]` itself
//! (`kind = "wire"`, `position`, `current`); the list form has only `sources`, one
//! `[[field.sources]]` table per source, each with its own `kind`. Both build the same
//! [`Field`]; it is written back in the form it was read in, so a round trip is exact.
//!
//! Like `[domain]`, every table is read through a flat raw struct with every key optional
//! (`deny_unknown_fields` keeps the key's position for the error) and converted by `TryFrom`,
//! which rejects keys of another `kind` with serde's wording.
use serde::{Deserialize, Serialize};

use super::parse::{foreign, required, Pair, B0};

/// `[field]`: the sources of the applied field, superposed (A is linear in them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "FieldRaw", into = "FieldOut")]
pub struct Field {
    /// The sources, in the order of the file (at least one).
    pub sources: Vec<Source>,
    /// True if read from `[[field.sources]]` (the list form), for error keys and round trips.
    pub listed: bool,
}

/// One field source and its time dependence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "SourceRaw", into = "SourceOut")]
pub struct Source {
    pub kind: SourceKind,
    pub time: TimeFactor,
}

/// What a source is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SourceKind {
    /// Constant field `b0 = [bx, by]`: A = -b0y x + b0x y (eq. 15).
    Uniform { b0: [f64; 2] },
    /// Field of magnitude `b0` rotating counter-clockwise at `omega` (rad per time unit),
    /// B(t) = b0 (cos(ωt + phase), sin(ωt + phase)) (eq. 43).
    Rotating {
        /// Magnitude |B0| >= 0; 0 and unused when `mason` is given.
        b0: f64,
        omega: f64,
        /// Mason number Ma = η ω / (μ0 χ_p H0²) (eq. 45) in place of `b0` (one source only):
        /// the run is nondimensional (eqs. 39–44), |B0| = 1/sqrt(χ_p Ma), times are t* = ω t.
        mason: Option<f64>,
    },
    /// Line current I at `position`, outside the domain: A = -μ0 I ln r / 2π (eq. 38).
    Wire {
        position: [f64; 2],
        current: f64,
        /// Add the image currents of a cylinder centred at the first particle (the exact
        /// free-space field of a wire outside a permeable cylinder; see `magnetics::wall`).
        images: bool,
    },
    /// Uniformly magnetised rectangle `corners = [[x0, y0], [x1, y1]]` outside the domain,
    /// magnetisation M in units of H (B_r = μ0 M): the field of its surface currents M × n.
    Magnet {
        corners: [[f64; 2]; 2],
        magnetization: [f64; 2],
    },
}

impl SourceKind {
    /// The TOML `kind`.
    pub fn name(&self) -> &'static str {
        match self {
            SourceKind::Uniform { .. } => "uniform",
            SourceKind::Rotating { .. } => "rotating",
            SourceKind::Wire { .. } => "wire",
            SourceKind::Magnet { .. } => "magnet",
        }
    }
}

/// The shape of a source's time factor w(θ), θ = 2π f t + phase.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Waveform {
    /// cos θ: an AC source.
    #[default]
    Cosine,
    /// sign(cos θ): a source switched between +1 and -1.
    Square,
    /// 1 while cos θ >= 0, else 0: a source switched on and off.
    OnOff,
}

/// A source's strength factor s(t) = amplitude · w(2π frequency t + phase). A rotating source
/// turns instead: its `phase` is the angle at t = 0 and it takes no `frequency`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeFactor {
    pub amplitude: f64,
    pub frequency: f64,
    pub phase: f64,
    pub waveform: Waveform,
}

impl Default for TimeFactor {
    fn default() -> Self {
        TimeFactor {
            amplitude: 1.0,
            frequency: 0.0,
            phase: 0.0,
            waveform: Waveform::Cosine,
        }
    }
}

impl TimeFactor {
    /// s(t) for a source that does not rotate.
    pub fn at(&self, t: f64) -> f64 {
        if self.frequency == 0.0 && self.phase == 0.0 {
            return self.amplitude;
        }
        let c = (2.0 * std::f64::consts::PI * self.frequency * t + self.phase).cos();
        self.amplitude
            * match self.waveform {
                Waveform::Cosine => c,
                Waveform::Square => c.signum(),
                Waveform::OnOff => f64::from(u8::from(c >= 0.0)),
            }
    }
}

impl Field {
    /// A field of one source with no time factor (the one-source form).
    pub fn single(kind: SourceKind) -> Field {
        Field {
            sources: vec![Source {
                kind,
                time: TimeFactor::default(),
            }],
            listed: false,
        }
    }

    /// The dotted key of source `i`'s `name` as the file spells it.
    pub fn key(&self, i: usize, name: &str) -> String {
        if self.listed {
            format!("field.sources[{i}].{name}")
        } else {
            format!("field.{name}")
        }
    }

    /// The only source's kind, if there is exactly one.
    pub fn only(&self) -> Option<&SourceKind> {
        match self.sources.as_slice() {
            [s] => Some(&s.kind),
            _ => None,
        }
    }

    /// The wires' positions (for plots).
    pub fn wires(&self) -> impl Iterator<Item = [f64; 2]> + '_ {
        self.sources.iter().filter_map(|s| match s.kind {
            SourceKind::Wire { position, .. } => Some(position),
            _ => None,
        })
    }
}

// ---------------------------------------------------------------------------------------
// Raw forms
// ---------------------------------------------------------------------------------------

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum Kind {
    Uniform,
    Rotating,
    Wire,
    Magnet,
}

/// The keys of one source, every one optional, declared once: `[[field.sources]]` has them
/// ([`SourceRaw`]), and the one-source `[field]` has them plus `sources` ([`FieldRaw`]), whose
/// `split` hands them on to the same conversion.
macro_rules! source_keys {
    ($($key:ident: $t:ty),* $(,)?) => {
        /// `[[field.sources]]`: one source.
        #[derive(Deserialize, Default)]
        #[serde(deny_unknown_fields)]
        pub(super) struct SourceRaw {
            $($key: Option<$t>),*
        }

        /// `[field]`: one source's keys, or `sources` alone.
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        pub(super) struct FieldRaw {
            $($key: Option<$t>,)*
            sources: Option<Vec<SourceRaw>>,
        }

        impl FieldRaw {
            /// The one-source keys, and the list.
            fn split(self) -> (SourceRaw, Option<Vec<SourceRaw>>) {
                (SourceRaw { $($key: self.$key),* }, self.sources)
            }
        }
    };
}

source_keys!(
    kind: Kind,
    b0: B0,
    omega: f64,
    mason: f64,
    position: Pair,
    current: f64,
    images: bool,
    corners: [Pair; 2],
    magnetization: Pair,
    amplitude: f64,
    frequency: f64,
    phase: f64,
    waveform: Waveform,
);

impl TryFrom<FieldRaw> for Field {
    type Error = String;

    fn try_from(r: FieldRaw) -> Result<Self, String> {
        let (one, sources) = r.split();
        match (sources, one.kind.is_some()) {
            (Some(_), true) => Err("unknown field `kind` next to `sources`: give either one \
                                    source's keys in [field] or a [[field.sources]] table per \
                                    source"
                .to_string()),
            (Some(sources), false) if sources.is_empty() => Err(
                "invalid field `sources`: the list is empty; give at least one source".to_string(),
            ),
            (Some(sources), false) => {
                // Converted here, not per element, so that the error can name its index (toml
                // reports a conversion error at the start of the array).
                let sources = sources
                    .into_iter()
                    .enumerate()
                    .map(|(i, r)| {
                        Source::try_from(r).map_err(|e| format!("`field.sources[{i}]`: {e}"))
                    })
                    .collect::<Result<_, _>>()?;
                Ok(Field {
                    sources,
                    listed: true,
                })
            }
            (None, _) => Ok(Field {
                sources: vec![Source::try_from(one)?],
                listed: false,
            }),
        }
    }
}

impl TryFrom<SourceRaw> for Source {
    type Error = String;

    fn try_from(r: SourceRaw) -> Result<Self, String> {
        let kind = match r.kind {
            Some(k) => k,
            None => return Err("missing field `kind`".to_string()),
        };
        let time = time_factor(&r, kind)?;
        let kind = match kind {
            Kind::Uniform => uniform(r)?,
            Kind::Rotating => rotating(r)?,
            Kind::Wire => wire(r)?,
            Kind::Magnet => magnet(r)?,
        };
        Ok(Source { kind, time })
    }
}

fn time_factor(r: &SourceRaw, kind: Kind) -> Result<TimeFactor, String> {
    if matches!(kind, Kind::Rotating) {
        let turning = [
            ("frequency", r.frequency.is_some()),
            ("waveform", r.waveform.is_some()),
        ];
        foreign("rotating", &turning, "`b0` and `omega` (it turns at omega)")?;
    }
    let d = TimeFactor::default();
    Ok(TimeFactor {
        amplitude: r.amplitude.unwrap_or(d.amplitude),
        frequency: r.frequency.unwrap_or(d.frequency),
        phase: r.phase.unwrap_or(d.phase),
        waveform: r.waveform.unwrap_or(d.waveform),
    })
}

/// The keys of the geometry of other kinds, for `foreign`.
fn set_keys(r: &SourceRaw) -> [(&'static str, bool); 8] {
    [
        ("b0", r.b0.is_some()),
        ("omega", r.omega.is_some()),
        ("mason", r.mason.is_some()),
        ("position", r.position.is_some()),
        ("current", r.current.is_some()),
        ("images", r.images.is_some()),
        ("corners", r.corners.is_some()),
        ("magnetization", r.magnetization.is_some()),
    ]
}

/// Reject every set key of `r` that `kind` does not take (`own` lists the ones it does).
fn only_own(r: &SourceRaw, kind: &str, own: &[&str], expected: &str) -> Result<(), String> {
    let others: Vec<(&str, bool)> = set_keys(r)
        .into_iter()
        .filter(|(k, _)| !own.contains(k))
        .collect();
    foreign(kind, &others, expected)
}

fn uniform(r: SourceRaw) -> Result<SourceKind, String> {
    let k = "uniform";
    only_own(&r, k, &["b0"], "`b0`")?;
    match required(r.b0, "b0", k)? {
        B0::Vector(b0) => Ok(SourceKind::Uniform { b0 }),
        B0::Scalar(_) => Err("invalid field `b0`: kind = \"uniform\" needs a vector \
                              b0 = [bx, by], found a number"
            .to_string()),
    }
}

fn rotating(r: SourceRaw) -> Result<SourceKind, String> {
    let k = "rotating";
    only_own(&r, k, &["b0", "omega", "mason"], "`b0` and `omega`")?;
    if let Some(ma) = r.mason {
        if r.b0.is_some() {
            return Err(
                "invalid field `mason`: give either `b0` (physical units) or \
                        `mason` (the nondimensional run of eqs. 39-45), not both"
                    .to_string(),
            );
        }
        return Ok(SourceKind::Rotating {
            b0: 0.0,
            omega: r.omega.unwrap_or(1.0),
            mason: Some(ma),
        });
    }
    let b0 = match required(r.b0, "b0", k)? {
        B0::Scalar(b0) => b0,
        B0::Vector(_) => {
            return Err(
                "invalid field `b0`: kind = \"rotating\" needs the magnitude \
                        b0 = |B0| as a number, found an array"
                    .to_string(),
            )
        }
    };
    Ok(SourceKind::Rotating {
        b0,
        omega: required(r.omega, "omega", k)?,
        mason: None,
    })
}

fn wire(r: SourceRaw) -> Result<SourceKind, String> {
    let k = "wire";
    only_own(
        &r,
        k,
        &["position", "current", "images"],
        "`position` and `current`",
    )?;
    Ok(SourceKind::Wire {
        position: required(r.position, "position", k)?.0,
        current: required(r.current, "current", k)?,
        images: r.images.unwrap_or(false),
    })
}

fn magnet(r: SourceRaw) -> Result<SourceKind, String> {
    let k = "magnet";
    only_own(
        &r,
        k,
        &["corners", "magnetization"],
        "`corners` and `magnetization`",
    )?;
    let [c0, c1] = required(r.corners, "corners", k)?;
    Ok(SourceKind::Magnet {
        corners: [c0.0, c1.0],
        magnetization: required(r.magnetization, "magnetization", k)?.0,
    })
}

// ---------------------------------------------------------------------------------------
// Written forms
// ---------------------------------------------------------------------------------------

/// `[field]` as written back: the one-source form flattened, or `sources`.
#[derive(Serialize)]
#[serde(untagged)]
pub(super) enum FieldOut {
    Single(Box<SourceOut>),
    Listed { sources: Vec<Source> },
}

impl From<Field> for FieldOut {
    fn from(f: Field) -> Self {
        match <[Source; 1]>::try_from(f.sources) {
            Ok([s]) if !f.listed => FieldOut::Single(Box::new(s.into())),
            Ok(one) => FieldOut::Listed {
                sources: one.into(),
            },
            Err(sources) => FieldOut::Listed { sources },
        }
    }
}

/// One source as written: only the keys its kind takes, and the time keys that differ from
/// their defaults (a Mason-number run writes `mason` and no `b0`).
#[derive(Serialize, Default)]
pub(super) struct SourceOut {
    kind: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    b0: Option<toml::Value>,
    #[serde(skip_serializing_if = "Option::is_none")]
    omega: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    mason: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    position: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    current: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    images: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    corners: Option<[[f64; 2]; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    magnetization: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    amplitude: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    frequency: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    phase: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    waveform: Option<Waveform>,
}

impl From<Source> for SourceOut {
    fn from(s: Source) -> Self {
        let d = TimeFactor::default();
        let differs = |v: f64, d: f64| (v != d).then_some(v);
        let mut out = SourceOut {
            kind: s.kind.name(),
            amplitude: differs(s.time.amplitude, d.amplitude),
            frequency: differs(s.time.frequency, d.frequency),
            phase: differs(s.time.phase, d.phase),
            waveform: (s.time.waveform != d.waveform).then_some(s.time.waveform),
            ..Default::default()
        };
        let pair = |p: [f64; 2]| toml::Value::Array(p.map(toml::Value::Float).to_vec());
        match s.kind {
            SourceKind::Uniform { b0 } => out.b0 = Some(pair(b0)),
            SourceKind::Rotating { b0, omega, mason } => {
                out.b0 = mason.is_none().then_some(toml::Value::Float(b0));
                out.omega = Some(omega);
                out.mason = mason;
            }
            SourceKind::Wire {
                position,
                current,
                images,
            } => {
                out.position = Some(position);
                out.current = Some(current);
                out.images = images.then_some(true);
            }
            SourceKind::Magnet {
                corners,
                magnetization,
            } => {
                out.corners = Some(corners);
                out.magnetization = Some(magnetization);
            }
        }
        out
    }
}
