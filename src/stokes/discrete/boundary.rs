//! The velocity on the domain boundary: which nodes have a prescribed velocity (walls, moving
//! walls, inflow) and its value, which are left free (an outflow), and what that implies for
//! the discretisation: the gradient viscous form and no pressure pin where a side is open.
//!
//! Prescribed nodes are eliminated from the coupled system as the no-slip nodes always were;
//! a non-zero value enters the right-hand side as the lifting -K_{:,D} g (`lift`), fixed for
//! the run like the fluid operator itself.
use crate::case::{FlowSpec, Profile, Side, SideName};
use crate::fem::stokes::ViscousForm;
use crate::mesh::Mesh;

/// The boundary condition of the velocity, node by node.
#[derive(Debug, Clone)]
pub struct FlowBoundary {
    /// Per node: the velocity is prescribed (eliminated).
    pub prescribed: Vec<bool>,
    /// Per node: the prescribed velocity (zero where free).
    pub value: Vec<[f64; 2]>,
    /// Per node: the side whose condition it takes (None off the rectangle's sides, and on
    /// every node of a mesh that is not a rectangle).
    pub side: Vec<Option<SideName>>,
    /// The kind of each side (left, right, bottom, top), for run.json.
    pub kinds: [&'static str; 4],
    /// The viscous form of the fixed blocks.
    pub form: ViscousForm,
    /// Whether a pressure is pinned (the pressure is defined up to a constant unless an
    /// outflow fixes it).
    pub pin_pressure: bool,
}

impl FlowBoundary {
    /// No slip on every boundary node of `mesh` (the closed cavity of the paper).
    pub fn no_slip(mesh: &Mesh) -> FlowBoundary {
        FlowBoundary {
            prescribed: mesh.on_wall.clone(),
            value: vec![[0.0; 2]; mesh.num_nodes()],
            side: vec![None; mesh.num_nodes()],
            kinds: ["wall"; 4],
            form: ViscousForm::Symmetric,
            pin_pressure: true,
        }
    }

    /// The conditions of `flow` on the sides of a rectangular `mesh`. A corner takes the
    /// condition of a wall before an inflow, and of the bottom or top wall before the left or
    /// right one; it is free only between two outflows.
    pub fn new(mesh: &Mesh, flow: &FlowSpec) -> FlowBoundary {
        if flow.is_closed_cavity() {
            return FlowBoundary::no_slip(mesh);
        }
        let bounds = Bounds::of(mesh);
        let nn = mesh.num_nodes();
        let mut b = FlowBoundary {
            prescribed: vec![false; nn],
            value: vec![[0.0; 2]; nn],
            side: vec![None; nn],
            kinds: SideName::ALL.map(|s| flow.side(s).kind_name()),
            form: ViscousForm::Symmetric,
            pin_pressure: !flow.has_outflow(),
        };
        if flow.has_outflow() {
            b.form = ViscousForm::Gradient;
        }
        for (n, x) in mesh.nodes.iter().enumerate() {
            let on: Vec<SideName> = bounds.sides_of(*x);
            let Some(&s) = on.iter().min_by_key(|&&s| precedence(s, flow.side(s))) else {
                continue;
            };
            b.side[n] = Some(s);
            let side = flow.side(s);
            if side.is_prescribed() {
                b.prescribed[n] = true;
                b.value[n] = bounds.velocity(s, side, *x);
            }
        }
        b
    }

    /// True if some prescribed velocity is not zero (the right-hand side needs a lifting).
    pub fn is_inhomogeneous(&self) -> bool {
        self.value.iter().any(|v| v[0] != 0.0 || v[1] != 0.0)
    }
}

/// Which side's condition a corner node takes: walls first (bottom and top before left and
/// right), then inflows, then outflows.
fn precedence(s: SideName, side: &Side) -> u8 {
    let horizontal = matches!(s, SideName::Bottom | SideName::Top) as u8;
    match side {
        Side::Wall | Side::MovingWall { .. } => 1 - horizontal,
        Side::Inflow { .. } => 2,
        Side::Outflow => 3,
    }
}

/// The rectangle spanned by the mesh nodes.
struct Bounds {
    x: [f64; 2],
    y: [f64; 2],
    tol: f64,
}

impl Bounds {
    fn of(mesh: &Mesh) -> Bounds {
        let fold = |c: usize| {
            let v = mesh.nodes.iter().map(|x| x[c]);
            [
                v.clone().fold(f64::INFINITY, f64::min),
                v.fold(f64::NEG_INFINITY, f64::max),
            ]
        };
        let (x, y) = (fold(0), fold(1));
        let tol = 1e-9 * (x[1] - x[0]).max(y[1] - y[0]);
        Bounds { x, y, tol }
    }

    fn sides_of(&self, p: [f64; 2]) -> Vec<SideName> {
        let near = |a: f64, b: f64| (a - b).abs() <= self.tol;
        let mut on = Vec::new();
        for (s, hit) in [
            (SideName::Left, near(p[0], self.x[0])),
            (SideName::Right, near(p[0], self.x[1])),
            (SideName::Bottom, near(p[1], self.y[0])),
            (SideName::Top, near(p[1], self.y[1])),
        ] {
            if hit {
                on.push(s);
            }
        }
        on
    }

    /// The velocity `side` prescribes at `p` on side `s`.
    fn velocity(&self, s: SideName, side: &Side, p: [f64; 2]) -> [f64; 2] {
        match *side {
            Side::Wall | Side::Outflow => [0.0; 2],
            Side::MovingWall { velocity } => velocity,
            Side::Inflow { mean, profile } => {
                // Along the side: t in [0, 1]; into the domain: -n.
                let axis = s.along_axis();
                let (range, along) = ([self.x, self.y][axis], p[axis]);
                let t = (along - range[0]) / (range[1] - range[0]);
                let speed = match profile {
                    Profile::Parabolic => 6.0 * mean * t * (1.0 - t),
                    Profile::Uniform => mean,
                };
                let n = s.normal();
                [-speed * n[0], -speed * n[1]]
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn channel() -> FlowSpec {
        FlowSpec {
            left: Side::Inflow {
                mean: 2.0,
                profile: Profile::Parabolic,
            },
            right: Side::Outflow,
            ..FlowSpec::default()
        }
    }

    #[test]
    fn channel_sides_and_corners() {
        let mesh = crate::mesh::rectangle([0.0, 3.0], [-1.0, 1.0], 6, 4);
        let b = FlowBoundary::new(&mesh, &channel());
        assert_eq!(b.form, ViscousForm::Gradient);
        assert!(!b.pin_pressure);
        for (n, x) in mesh.nodes.iter().enumerate() {
            let wall = x[1].abs() == 1.0;
            if wall {
                assert!(
                    b.prescribed[n] && b.value[n] == [0.0; 2],
                    "corners are walls"
                );
            } else if x[0] == 0.0 {
                // 6 · 2 · t(1 - t) with t = (y + 1)/2: 3(1 - y²).
                let want = 3.0 * (1.0 - x[1] * x[1]);
                assert!(b.prescribed[n] && (b.value[n][0] - want).abs() < 1e-14);
            } else if x[0] == 3.0 {
                assert!(!b.prescribed[n], "outflow nodes are free");
                assert_eq!(b.side[n], Some(SideName::Right));
            } else {
                assert!(!b.prescribed[n] && b.side[n].is_none());
            }
        }
        let closed = FlowBoundary::new(&mesh, &FlowSpec::default());
        assert_eq!(closed.prescribed, mesh.on_wall);
        assert!(closed.pin_pressure && !closed.is_inhomogeneous());
    }
}
