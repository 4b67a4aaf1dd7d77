//! Dirichlet data for the vector potential A on the cavity wall Γ_w.
use crate::case::{Case, Field};

/// The applied field, evaluated on the wall.
#[derive(Debug, Clone, PartialEq)]
pub enum WallPotential {
    /// Uniform or rotating field: A = A1 x + A2 y with A1 = -B0y, A2 = B0x (eq. 15, A0 = 0);
    /// a rotating field has B0(t) = |B0| (cos ωt, sin ωt) (eq. 43).
    Uniform { b0: [f64; 2], omega: f64 },
    /// Line current I at `position`: A = -μ0 I ln r / 2π (eq. 38, A0 = 0), optionally with
    /// the images that make it the exact field outside a permeable cylinder.
    Wire {
        position: [f64; 2],
        c: f64,
        images: Option<CylinderImages>,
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

fn ln_dist(x: [f64; 2], p: [f64; 2]) -> f64 {
    (x[0] - p[0]).hypot(x[1] - p[1]).ln()
}

impl WallPotential {
    /// From a case: its `[field]`, μ0 = the fluid's permeability, and for a wire with
    /// `images = true` the first particle as the imaged cylinder.
    pub fn from_case(case: &Case) -> WallPotential {
        let mut w = Self::from_field(&case.field, case.fluid.permeability);
        if let (Some(b), WallPotential::Uniform { b0, .. }) = (case.mason_field(), &mut w) {
            *b0 = [b, 0.0];
        }
        if let (
            Field::Wire { images: true, .. },
            WallPotential::Wire {
                position, images, ..
            },
        ) = (&case.field, &mut w)
        {
            *images = case
                .particles
                .first()
                .map(|p| CylinderImages::new(*position, p.center, p.radius, p.mu_r));
        }
        w
    }

    /// From a `[field]` alone, with μ0 = `permeability` (no images).
    pub fn from_field(field: &Field, permeability: f64) -> WallPotential {
        match *field {
            Field::Uniform { b0 } => WallPotential::Uniform { b0, omega: 0.0 },
            Field::Rotating { b0, omega, .. } => WallPotential::Uniform {
                b0: [b0, 0.0],
                omega,
            },
            Field::Wire {
                position, current, ..
            } => WallPotential::Wire {
                position,
                c: permeability * current / (2.0 * std::f64::consts::PI),
                images: None,
            },
        }
    }

    /// The applied flux density B0 at time `t` (uniform fields only; a wire has none).
    pub fn applied_b(&self, t: f64) -> Option<[f64; 2]> {
        match *self {
            WallPotential::Uniform { b0, omega } => {
                let (s, c) = (omega * t).sin_cos();
                Some([b0[0] * c - b0[1] * s, b0[0] * s + b0[1] * c])
            }
            WallPotential::Wire { .. } => None,
        }
    }

    /// True if the wall data depends on time (so the magnetic solve must be redone).
    pub fn is_time_dependent(&self) -> bool {
        matches!(*self, WallPotential::Uniform { omega, .. } if omega != 0.0)
    }

    /// A(x) on the wall at time `t` [field units × length].
    pub fn value(&self, x: [f64; 2], t: f64) -> f64 {
        match *self {
            WallPotential::Uniform { .. } => {
                let b = self.applied_b(t).unwrap_or([0.0; 2]);
                -b[1] * x[0] + b[0] * x[1]
            }
            WallPotential::Wire {
                position,
                c,
                images,
            } => {
                let image = images.map_or(0.0, |m| {
                    m.beta * (ln_dist(x, m.inverse) - ln_dist(x, m.center))
                });
                -c * (ln_dist(x, position) + image)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// B = curl A = (∂A/∂y, -∂A/∂x) by central differences.
    fn curl(w: &WallPotential, x: [f64; 2], t: f64) -> [f64; 2] {
        let e = 1e-6;
        let dy = (w.value([x[0], x[1] + e], t) - w.value([x[0], x[1] - e], t)) / (2.0 * e);
        let dx = (w.value([x[0] + e, x[1]], t) - w.value([x[0] - e, x[1]], t)) / (2.0 * e);
        [dy, -dx]
    }

    #[test]
    fn uniform_and_rotating_potentials_have_the_applied_curl() {
        let u = WallPotential::from_field(&Field::Uniform { b0: [0.3, -1.2] }, 1.0);
        let b = curl(&u, [0.4, 2.0], 0.0);
        assert!((b[0] - 0.3).abs() < 1e-8 && (b[1] + 1.2).abs() < 1e-8);
        let r = WallPotential::from_field(
            &Field::Rotating {
                b0: 2.0,
                omega: 0.5,
                mason: None,
            },
            1.0,
        );
        let t = 1.3;
        let b = curl(&r, [0.1, 0.7], t);
        assert!((b[0] - 2.0 * (0.5 * t).cos()).abs() < 1e-8);
        assert!((b[1] - 2.0 * (0.5 * t).sin()).abs() < 1e-8);
        assert!(r.is_time_dependent() && !u.is_time_dependent());
    }

    #[test]
    fn wire_field_is_biot_savart() {
        // |B| = μ0 I / (2π r) (eq. 36), circumferential.
        let (mu0, i) = (1.5, 4.0);
        let w = WallPotential::from_field(
            &Field::Wire {
                position: [1.0, -1.0],
                current: i,
                images: false,
            },
            mu0,
        );
        let x = [3.0, 0.5];
        let r = (2.0f64).hypot(1.5);
        let b = curl(&w, x, 0.0);
        let want = mu0 * i / (2.0 * std::f64::consts::PI * r);
        assert!((b[0].hypot(b[1]) - want).abs() < 1e-8);
        assert!((b[0] * 2.0 + b[1] * 1.5).abs() < 1e-8, "B ⟂ r");
    }
}
