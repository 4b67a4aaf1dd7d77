//! The domain's boundary as the particles meet it: walls they touch (contact forces, the
//! overlap projection) and the open sides they pass through (an outflow). Inflows and moving
//! walls count as walls here: nothing leaves through them.
use super::Disk;
use crate::case::{Domain, FlowSpec, Side, SideName};

/// The walls of `domain`, and which sides of a rectangle are open (left, right, bottom, top).
#[derive(Debug, Clone, PartialEq)]
pub struct Walls {
    pub domain: Domain,
    pub open: [bool; 4],
}

impl Walls {
    /// Every side a wall.
    pub const fn closed(domain: Domain) -> Walls {
        Walls {
            domain,
            open: [false; 4],
        }
    }

    /// The sides `flow` leaves open (its outflows).
    pub fn new(domain: &Domain, flow: &FlowSpec) -> Walls {
        Walls {
            domain: domain.clone(),
            open: SideName::ALL.map(|s| *flow.side(s) == Side::Outflow),
        }
    }

    /// Distance from the boundary of `d` to the nearest wall (negative: crossing it), and the
    /// wall's outward unit normal; infinite if no side is a wall.
    pub fn gap(&self, d: &Disk) -> (f64, [f64; 2]) {
        match self.domain {
            Domain::Circle { center, radius } => {
                let r = [d.center[0] - center[0], d.center[1] - center[1]];
                let dist = r[0].hypot(r[1]);
                let n = if dist > 0.0 {
                    [r[0] / dist, r[1] / dist]
                } else {
                    [1.0, 0.0]
                };
                (radius - dist - d.radius, n)
            }
            Domain::Rectangle { x, y } => {
                let c = d.center;
                let sides = [
                    (c[0] - x[0], [-1.0, 0.0]),
                    (x[1] - c[0], [1.0, 0.0]),
                    (c[1] - y[0], [0.0, -1.0]),
                    (y[1] - c[1], [0.0, 1.0]),
                ];
                let (g, n) = (sides.into_iter().zip(self.open))
                    .filter(|(_, open)| !open)
                    .map(|(s, _)| s)
                    .min_by(|a, b| a.0.total_cmp(&b.0))
                    .unwrap_or((f64::INFINITY, [0.0; 2]));
                (g - d.radius, n)
            }
        }
    }

    /// The open side that the point `x` lies beyond, if any.
    pub fn beyond_open_side(&self, x: [f64; 2]) -> Option<SideName> {
        let Domain::Rectangle { x: xs, y: ys } = self.domain else {
            return None;
        };
        let beyond = [x[0] < xs[0], x[0] > xs[1], x[1] < ys[0], x[1] > ys[1]];
        (SideName::ALL.into_iter().zip(beyond).zip(self.open))
            .find(|((_, b), open)| *b && *open)
            .map(|((s, _), _)| s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_open_side_is_no_wall_and_can_be_crossed() {
        let domain = Domain::Rectangle {
            x: [0.0, 2.0],
            y: [0.0, 1.0],
        };
        let d = Disk {
            center: [1.95, 0.5],
            radius: 0.1,
            mu_r: 1.0,
            law: crate::particles::Law::Linear,
        };
        let closed = Walls::closed(domain.clone());
        assert!((closed.gap(&d).0 + 0.05).abs() < 1e-15);
        let mut open = closed.clone();
        open.open[1] = true;
        let (g, n) = open.gap(&d);
        assert!((g - 0.4).abs() < 1e-15 && n == [0.0, -1.0], "{g} {n:?}");
        assert_eq!(open.beyond_open_side([2.01, 0.5]), Some(SideName::Right));
        assert_eq!(open.beyond_open_side([-0.01, 0.5]), None);
        assert_eq!(closed.beyond_open_side([2.01, 0.5]), None);
    }
}
