//! `[flow]`: the flow condition on each side of a rectangular domain. Every side defaults to a
//! no-slip wall, so a case without `[flow]` is the closed cavity of the paper.
//!
//! ```toml
//! [flow]
//! left = { kind = "inflow", mean = 1.0, profile = "parabolic" }
//! right = { kind = "outflow" }
//! ```
//!
//! A side deserialises through the flat [`SideRaw`] (as `[domain]` does), so that a key of
//! another `kind` is rejected at its own position.
use serde::{Deserialize, Serialize};

use super::parse::{foreign, required, Pair};

/// `[flow]` (optional): one condition per side.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FlowSpec {
    /// `flow.left`: the side x = x0.
    #[serde(skip_serializing_if = "Side::is_wall")]
    pub left: Side,
    /// `flow.right`: the side x = x1.
    #[serde(skip_serializing_if = "Side::is_wall")]
    pub right: Side,
    /// `flow.bottom`: the side y = y0.
    #[serde(skip_serializing_if = "Side::is_wall")]
    pub bottom: Side,
    /// `flow.top`: the side y = y1.
    #[serde(skip_serializing_if = "Side::is_wall")]
    pub top: Side,
}

/// Which side of the rectangle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SideName {
    Left,
    Right,
    Bottom,
    Top,
}

impl SideName {
    pub const ALL: [SideName; 4] = [
        SideName::Left,
        SideName::Right,
        SideName::Bottom,
        SideName::Top,
    ];

    /// The key of the side in `[flow]`.
    pub fn key(self) -> &'static str {
        match self {
            SideName::Left => "left",
            SideName::Right => "right",
            SideName::Bottom => "bottom",
            SideName::Top => "top",
        }
    }

    /// The outward unit normal.
    pub fn normal(self) -> [f64; 2] {
        match self {
            SideName::Left => [-1.0, 0.0],
            SideName::Right => [1.0, 0.0],
            SideName::Bottom => [0.0, -1.0],
            SideName::Top => [0.0, 1.0],
        }
    }

    /// The coordinate that runs along the side: y (1) for left and right, x (0) for bottom
    /// and top.
    pub fn along_axis(self) -> usize {
        match self {
            SideName::Left | SideName::Right => 1,
            SideName::Bottom | SideName::Top => 0,
        }
    }

    /// The side across the domain.
    pub fn opposite(self) -> SideName {
        match self {
            SideName::Left => SideName::Right,
            SideName::Right => SideName::Left,
            SideName::Bottom => SideName::Top,
            SideName::Top => SideName::Bottom,
        }
    }
}

impl FlowSpec {
    pub fn side(&self, s: SideName) -> &Side {
        match s {
            SideName::Left => &self.left,
            SideName::Right => &self.right,
            SideName::Bottom => &self.bottom,
            SideName::Top => &self.top,
        }
    }

    /// The sides and their conditions, in the order left, right, bottom, top.
    pub fn sides(&self) -> impl Iterator<Item = (SideName, &Side)> {
        SideName::ALL.into_iter().map(|s| (s, self.side(s)))
    }

    /// True if every side is a no-slip wall (the closed cavity).
    pub fn is_closed_cavity(&self) -> bool {
        self.sides().all(|(_, s)| s.is_wall())
    }

    /// The inflow sides, in the order left, right, bottom, top.
    pub fn inflows(&self) -> impl Iterator<Item = SideName> + '_ {
        (self.sides())
            .filter(|(_, s)| matches!(s, Side::Inflow { .. }))
            .map(|(n, _)| n)
    }

    /// True if some side is an outflow: the pressure is then fixed by the do-nothing
    /// condition and needs no pin.
    pub fn has_outflow(&self) -> bool {
        self.sides().any(|(_, s)| *s == Side::Outflow)
    }
}

/// `flow.<side>.profile`: the inflow's velocity across the side.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Profile {
    /// Poiseuille's parabola, zero at the corners. Default.
    #[default]
    Parabolic,
    /// The same speed across the side (plug flow).
    Uniform,
}

/// The condition on one side, selected by `kind`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", try_from = "SideRaw")]
pub enum Side {
    /// No slip (the default).
    #[default]
    Wall,
    /// A wall sliding along itself with `velocity = [u, v]` (tangential).
    MovingWall { velocity: [f64; 2] },
    /// Prescribed inflow of `mean` speed into the domain with the given profile.
    Inflow { mean: f64, profile: Profile },
    /// The do-nothing condition (η∇u − pI)·n = 0 of the gradient form.
    Outflow,
}

impl Side {
    pub fn is_wall(&self) -> bool {
        *self == Side::Wall
    }

    /// The kind's name as written in the case file.
    pub fn kind_name(&self) -> &'static str {
        match self {
            Side::Wall => "wall",
            Side::MovingWall { .. } => "moving-wall",
            Side::Inflow { .. } => "inflow",
            Side::Outflow => "outflow",
        }
    }

    /// True for a side whose velocity is prescribed (every kind but the outflow).
    pub fn is_prescribed(&self) -> bool {
        *self != Side::Outflow
    }
}

#[derive(Deserialize)]
#[serde(rename_all = "kebab-case")]
enum SideKind {
    Wall,
    MovingWall,
    Inflow,
    Outflow,
}

/// The flat form of a side: every key of every kind.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SideRaw {
    kind: SideKind,
    velocity: Option<Pair>,
    mean: Option<f64>,
    profile: Option<Profile>,
}

impl TryFrom<SideRaw> for Side {
    type Error = String;

    fn try_from(r: SideRaw) -> Result<Self, String> {
        let (v, m, p) = (r.velocity.is_some(), r.mean.is_some(), r.profile.is_some());
        match r.kind {
            SideKind::Wall => {
                foreign(
                    "wall",
                    &[("velocity", v), ("mean", m), ("profile", p)],
                    "no keys",
                )?;
                Ok(Side::Wall)
            }
            SideKind::Outflow => {
                let others = [("velocity", v), ("mean", m), ("profile", p)];
                foreign("outflow", &others, "no keys")?;
                Ok(Side::Outflow)
            }
            SideKind::MovingWall => {
                let others = [("mean", m), ("profile", p)];
                foreign("moving-wall", &others, "`velocity`")?;
                Ok(Side::MovingWall {
                    velocity: required(r.velocity, "velocity", "moving-wall")?.0,
                })
            }
            SideKind::Inflow => {
                foreign("inflow", &[("velocity", v)], "`mean` and `profile`")?;
                Ok(Side::Inflow {
                    mean: required(r.mean, "mean", "inflow")?,
                    profile: r.profile.unwrap_or_default(),
                })
            }
        }
    }
}
