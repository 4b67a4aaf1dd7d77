//! Dirichlet data for the vector potential A on the cavity wall Γ_w: the superposition of the
//! case's field sources (A is linear in them), each scaled by its time factor.
use super::multipole::AppliedField;
use super::sources::segment_log_gradient;
use super::sources::{magnet_sheets, point_log, point_log_gradient, segment_log};
use crate::case::{Case, Field, SourceKind, TimeFactor};

/// The applied field, evaluated on the wall: a sum of terms.
#[derive(Debug, Clone, PartialEq)]
pub struct WallPotential {
    terms: Vec<Term>,
}

/// One source's term s(t) · A_k(x).
#[derive(Debug, Clone, PartialEq)]
struct Term {
    kind: TermKind,
    time: TimeFactor,
    /// Index of the case's source it comes from (a magnet gives four terms).
    source: usize,
}

#[derive(Debug, Clone, PartialEq)]
enum TermKind {
    /// Uniform or rotating field: A = -B0y x + B0x y (eq. 15, A0 = 0) with B0(t) = b0 turned
    /// by ωt + phase (eq. 43).
    Uniform {
        b0: [f64; 2],
        omega: f64,
        phase: f64,
    },
    /// Line current at `position`: A = -c ln r (eq. 38, c = μ0 I / 2π), optionally with the
    /// images that make it the exact field outside a permeable cylinder.
    Wire {
        position: [f64; 2],
        c: f64,
        images: Option<CylinderImages>,
    },
    /// Current sheet from `start` to `end` (a magnet's side): A = -c ∫ ln r ds, c = μ0 K / 2π.
    Sheet {
        start: [f64; 2],
        end: [f64; 2],
        c: f64,
    },
}

/// Image currents of a line current I outside a cylinder of radius a and relative
/// permeability μ_r centred at X0: β I at the inverse point X0 + a² (w - X0)/|w - X0|² and
/// -β I at X0, β = (μ_r - 1)/(μ_r + 1). With them on the wall the field around the cylinder is
/// the exact free-space one, which gives the closed-form force of the coupled benchmark.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CylinderImages {
    pub center: [f64; 2],
    pub inverse: [f64; 2],
    pub beta: f64,
}

impl CylinderImages {
    /// Images of a wire at `wire` for the cylinder (`center`, `radius`, `mu_r`).
    pub fn new(wire: [f64; 2], center: [f64; 2], radius: f64, mu_r: f64) -> Self {
        let d = [wire[0] - center[0], wire[1] - center[1]];
        let s = radius * radius / (d[0] * d[0] + d[1] * d[1]);
        CylinderImages {
            center,
            inverse: [center[0] + s * d[0], center[1] + s * d[1]],
            beta: (mu_r - 1.0) / (mu_r + 1.0),
        }
    }
}

impl WallPotential {
    /// From a case: its `[field]`, μ0 = the fluid's permeability, a Mason run's |B0|, and for
    /// a wire with `images = true` the first particle as the imaged cylinder.
    pub fn from_case(case: &Case) -> WallPotential {
        let mut w = Self::from_field(&case.field, case.fluid.permeability);
        for term in &mut w.terms {
            match (&mut term.kind, case.field.sources[term.source].kind) {
                (TermKind::Uniform { b0, .. }, SourceKind::Rotating { mason: Some(_), .. }) => {
                    *b0 = [case.mason_field().unwrap_or(0.0), 0.0];
                }
                (
                    TermKind::Wire {
                        position, images, ..
                    },
                    SourceKind::Wire { images: true, .. },
                ) => {
                    *images = case.particles.first().map(|p| {
                        CylinderImages::new(*position, p.center, p.radius, p.low_field_mu_r())
                    });
                }
                _ => {}
            }
        }
        w
    }

    /// From a `[field]` alone, with μ0 = `permeability` (no images; a magnet is its four
    /// sides).
    pub fn from_field(field: &Field, permeability: f64) -> WallPotential {
        let strength = permeability / (2.0 * std::f64::consts::PI);
        let mut terms = Vec::new();
        for (source, s) in field.sources.iter().enumerate() {
            let mut time = s.time;
            let kind = match s.kind {
                SourceKind::Uniform { b0 } => TermKind::Uniform {
                    b0,
                    omega: 0.0,
                    phase: 0.0,
                },
                SourceKind::Rotating { b0, omega, .. } => {
                    // It turns instead of swelling: the phase is an angle, the factor constant.
                    time.phase = 0.0;
                    TermKind::Uniform {
                        b0: [b0, 0.0],
                        omega,
                        phase: s.time.phase,
                    }
                }
                SourceKind::Wire {
                    position, current, ..
                } => TermKind::Wire {
                    position,
                    c: strength * current,
                    images: None,
                },
                SourceKind::Magnet {
                    corners,
                    magnetization,
                } => {
                    for (start, end, k) in magnet_sheets(corners, magnetization) {
                        let c = strength * k;
                        let kind = TermKind::Sheet { start, end, c };
                        terms.push(Term { kind, time, source });
                    }
                    continue;
                }
            };
            terms.push(Term { kind, time, source });
        }
        WallPotential { terms }
    }

    /// A constant uniform field B0 (tests and benchmarks).
    pub fn uniform(b0: [f64; 2]) -> WallPotential {
        Self::from_field(&Field::single(SourceKind::Uniform { b0 }), 1.0)
    }

    /// A line current of strength c = μ0 I / 2π at `position` (tests and benchmarks).
    pub fn wire(position: [f64; 2], c: f64) -> WallPotential {
        let current = 2.0 * std::f64::consts::PI * c;
        let images = false;
        let kind = SourceKind::Wire {
            position,
            current,
            images,
        };
        Self::from_field(&Field::single(kind), 1.0)
    }

    /// True if the wall data depends on time (so the magnetic solve must be redone).
    pub fn is_time_dependent(&self) -> bool {
        self.terms.iter().any(|t| {
            t.time.frequency != 0.0
                || matches!(t.kind, TermKind::Uniform { omega, .. } if omega != 0.0)
        })
    }

    /// A(x) on the wall at time `t` [field units × length].
    pub fn value(&self, x: [f64; 2], t: f64) -> f64 {
        self.terms.iter().map(|term| term.value(x, t)).sum()
    }

    /// The applied B = curl A at `x`, time `t`, in closed form.
    pub fn flux_density(&self, x: [f64; 2], t: f64) -> [f64; 2] {
        self.terms.iter().fold([0.0; 2], |b, term| {
            let g = term.gradient(x, t);
            [b[0] + g[1], b[1] - g[0]]
        })
    }

    /// The applied field at time `t` as complex potentials for the multipole solve, with
    /// H = B/μ0. A wire's images are left out: they stand for a particle's own response.
    pub fn applied(&self, t: f64, mu0: f64) -> Vec<AppliedField> {
        let terms = self.terms.iter();
        terms
            .map(|term| {
                let s = term.time.at(t) / mu0;
                match term.kind {
                    TermKind::Uniform { .. } => {
                        let b = term.uniform_b(t);
                        AppliedField::Uniform {
                            h: [b[0] / mu0, b[1] / mu0],
                        }
                    }
                    TermKind::Wire { position, c, .. } => AppliedField::Line {
                        position,
                        c_over_mu0: s * c,
                    },
                    TermKind::Sheet { start, end, c } => AppliedField::Sheet {
                        start,
                        end,
                        c_over_mu0: s * c,
                    },
                }
            })
            .collect()
    }
}

impl Term {
    /// s(t) B0(t) of a uniform term.
    fn uniform_b(&self, t: f64) -> [f64; 2] {
        let TermKind::Uniform { b0, omega, phase } = self.kind else {
            return [0.0; 2];
        };
        let (sin, cos) = (omega * t + phase).sin_cos();
        let s = self.time.at(t);
        [
            s * (b0[0] * cos - b0[1] * sin),
            s * (b0[0] * sin + b0[1] * cos),
        ]
    }

    fn value(&self, x: [f64; 2], t: f64) -> f64 {
        let s = self.time.at(t);
        match self.kind {
            TermKind::Uniform { .. } => {
                let b = self.uniform_b(t);
                -b[1] * x[0] + b[0] * x[1]
            }
            TermKind::Wire {
                position,
                c,
                images,
            } => {
                let image = images.map_or(0.0, |m| {
                    m.beta * (point_log(x, m.inverse) - point_log(x, m.center))
                });
                -s * c * (point_log(x, position) + image)
            }
            TermKind::Sheet { start, end, c } => -s * c * segment_log(x, start, end),
        }
    }

    /// ∇A of the term.
    fn gradient(&self, x: [f64; 2], t: f64) -> [f64; 2] {
        let s = self.time.at(t);
        let scaled = |g: [f64; 2], c: f64| [-s * c * g[0], -s * c * g[1]];
        match self.kind {
            TermKind::Uniform { .. } => {
                let b = self.uniform_b(t);
                [-b[1], b[0]]
            }
            TermKind::Wire {
                position,
                c,
                images,
            } => {
                let mut g = point_log_gradient(x, position);
                if let Some(m) = images {
                    let (gi, gc) = (
                        point_log_gradient(x, m.inverse),
                        point_log_gradient(x, m.center),
                    );
                    g = [
                        g[0] + m.beta * (gi[0] - gc[0]),
                        g[1] + m.beta * (gi[1] - gc[1]),
                    ];
                }
                scaled(g, c)
            }
            TermKind::Sheet { start, end, c } => scaled(segment_log_gradient(x, start, end), c),
        }
    }
}

#[cfg(test)]
mod tests;
