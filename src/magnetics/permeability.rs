//! Relative permeability μ_r(x) from the signed distance to the particles (eqs. 6–7).
use super::field::maxwell_stress;
use crate::particles::{Disk, DiskBins};

/// Particles as the magnetic problem sees them.
#[derive(Debug, Clone, Copy)]
pub struct Permeability<'a> {
    pub disks: &'a [Disk],
    pub bins: &'a DiskBins,
}

impl Permeability<'_> {
    /// μ_r at x: the particle's μ_r where φ(x) ≤ 0, 1 in the fluid (eq. 6).
    pub fn mu_r(&self, x: [f64; 2]) -> f64 {
        self.disk_at(x).map_or(1.0, |d| d.mu_r)
    }

    /// The disk containing x (φ ≤ 0), if any.
    pub fn disk_at(&self, x: [f64; 2]) -> Option<&Disk> {
        self.inside(x).map(|i| &self.disks[i])
    }

    /// The Maxwell stress at x for flux density `b` and fluid permeability `mu0`: eq. 16 with
    /// the local μ, or a saturating particle's T = H B − w' I (`law`).
    pub fn stress(&self, x: [f64; 2], b: [f64; 2], mu0: f64) -> [[f64; 2]; 2] {
        match self.disk_at(x) {
            Some(d) if d.law.is_nonlinear() => d.law.stress(b, mu0),
            Some(d) => maxwell_stress(b, mu0 * d.mu_r),
            None => maxwell_stress(b, mu0),
        }
    }

    /// The field energy density ∫₀^B H·dB at x (B²/2μ for a linear material).
    pub fn energy(&self, x: [f64; 2], b: [f64; 2], mu0: f64) -> f64 {
        let linear = |mu: f64| 0.5 * (b[0] * b[0] + b[1] * b[1]) / mu;
        match self.disk_at(x) {
            Some(d) if d.law.is_nonlinear() => d.law.energy(b, mu0),
            Some(d) => linear(mu0 * d.mu_r),
            None => linear(mu0),
        }
    }

    /// Index of the disk containing x (φ ≤ 0), if any.
    pub fn inside(&self, x: [f64; 2]) -> Option<usize> {
        match self.bins.signed_distance(self.disks, x, 0.0) {
            (phi, Some(i)) if phi <= 0.0 => Some(i),
            _ => None,
        }
    }

    /// True if some particle boundary passes within `reach` of `x` (a cell of circumradius
    /// `reach` centred at x may be cut by it).
    pub fn boundary_near(&self, x: [f64; 2], reach: f64) -> bool {
        let mut near = false;
        self.bins.for_each_near(x, reach, |i| {
            near |= self.disks[i].signed_distance(x).abs() <= reach;
        });
        near
    }

    /// Quadrature sub-division for a cell with nodes `coords`: `sub` if a particle boundary
    /// may cross it, 1 otherwise.
    pub fn subdivisions(&self, coords: &[[f64; 2]; 9], sub: usize) -> usize {
        self.subdivisions_within(coords, sub, 0.0)
    }

    /// The same for a cell that may hold points of a smoothing band of half-width `band`.
    pub fn subdivisions_within(&self, coords: &[[f64; 2]; 9], sub: usize, band: f64) -> usize {
        let (c, reach) = circumcircle(coords);
        if self.boundary_near(c, reach + BAND_REACH * band) {
            sub
        } else {
            1
        }
    }

    /// The reluctivity κ = 1/μ_r at x smoothed across a linear particle's boundary over a band
    /// of half-width `w`: with f the part of the normal segment [ψ - w, ψ + w] inside the
    /// particle, κ = κ_n n⊗n + κ_t t⊗t with the harmonic mean κ_n of 1/μ_r and 1 (κ ∂A/∂n is
    /// continuous across the boundary) and the arithmetic mean κ_t (∂A/∂t is). This average
    /// has no first-order error in w (subpixel smoothing, Kottke, Farjadpour & Johnson, PRE
    /// 77, 2008). The band is centred at ψ = φ + w²/6a ([`area_shift`]), so that the particle
    /// keeps its area. None outside the band, for saturating particles, and where the bands of
    /// two particles overlap (a near contact: one boundary is no longer locally planar there),
    /// and for particles above `s.max_mu_r`.
    pub fn smoothed_reluctivity(&self, x: [f64; 2], s: Smoothing) -> Option<[[f64; 2]; 2]> {
        let w = s.half_width;
        // The (index, shifted signed distance) of the first two particles whose band holds x.
        let mut near = [None; 2];
        self.bins.for_each_near(x, BAND_REACH * w, |j| {
            let d = &self.disks[j];
            let phi = d.signed_distance(x) + area_shift(w, d.radius);
            if phi.abs() < w {
                near = [near[0].or(Some((j, phi))), near[0].and(Some((j, phi)))];
            }
        });
        let (Some((i, phi)), None) = (near[0], near[1]) else {
            return None;
        };
        let d = &self.disks[i];
        if !s.smooths(d) {
            return None;
        }
        let f = ((w - phi) / (2.0 * w)).clamp(0.0, 1.0);
        let kp = 1.0 / d.mu_r;
        let kt = f * kp + (1.0 - f);
        let kn = 1.0 / (f / kp + (1.0 - f));
        let r = [x[0] - d.center[0], x[1] - d.center[1]];
        let len = r[0].hypot(r[1]).max(f64::MIN_POSITIVE);
        let n = [r[0] / len, r[1] / len];
        Some(std::array::from_fn(|a| {
            std::array::from_fn(|b| (kn - kt) * n[a] * n[b] + if a == b { kt } else { 0.0 })
        }))
    }

    /// True if the cell with nodes `coords` lies wholly in the fluid (μ_r = 1 at all its
    /// points): no particle boundary crosses it and its centre is in no particle.
    pub fn fluid_only(&self, coords: &[[f64; 2]; 9]) -> bool {
        self.fluid_beyond(coords, 0.0)
    }

    /// True if the cell lies wholly in the fluid, beyond the smoothing band of half-width `band`
    /// of every particle.
    pub fn fluid_beyond(&self, coords: &[[f64; 2]; 9], band: f64) -> bool {
        let (c, reach) = circumcircle(coords);
        !self.boundary_near(c, reach + BAND_REACH * band) && self.inside(c).is_none()
    }
}

/// The smoothed permeability's band: half-width [length] and the largest μ_r it smooths.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Smoothing {
    pub half_width: f64,
    pub max_mu_r: f64,
}

impl Smoothing {
    /// True if the band smooths particle `d`: linear, and μ_r at most `max_mu_r` (saturating
    /// particles keep the sampled secant μ).
    pub fn smooths(&self, d: &Disk) -> bool {
        !d.law.is_nonlinear() && d.mu_r <= self.max_mu_r
    }

    /// The band's half-width, 0 without smoothing: how far beyond a boundary a cell may
    /// hold smoothed points.
    pub fn half_width_of(s: Option<Smoothing>) -> f64 {
        s.map_or(0.0, |s| s.half_width)
    }
}

/// How far from a boundary, in band half-widths, a smoothing band can reach (1 + the largest
/// [`area_shift`], w/6).
const BAND_REACH: f64 = 7.0 / 6.0;

/// How far inside the boundary of a disk of radius `a` a smoothing band of half-width `w` is
/// centred so that the disk keeps its area. With f falling linearly across the band, ∫f dA
/// over a disk's band exceeds the area inside the boundary by πw²/3 (the band's outer half is
/// the wider one), a radius error w²/6a: a second-order force error of +w²/3a² (0.5 % at 8
/// elements per diameter) that does not depend on the contrast. Centred at φ = -w²/6a, the
/// disk's area is π(a² + δ²), exact to O(w⁴). Capped at w/6 for disks narrower than the band.
fn area_shift(w: f64, a: f64) -> f64 {
    (w * w / (6.0 * a)).min(w / 6.0)
}

/// A circle about a Q2 cell's centre node holding the whole cell (5 % beyond its farthest
/// corner, for curved edges of mapped cells).
pub(crate) fn circumcircle(coords: &[[f64; 2]; 9]) -> ([f64; 2], f64) {
    let c = coords[8];
    let reach = coords[..4]
        .iter()
        .map(|p| (p[0] - c[0]).hypot(p[1] - c[1]))
        .fold(0.0, f64::max)
        * 1.05;
    (c, reach)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn linear_disk(center: [f64; 2], radius: f64, mu_r: f64) -> Disk {
        Disk {
            center,
            radius,
            mu_r,
            law: crate::particles::Law::Linear,
        }
    }

    /// A band of half-width `w` about every linear particle.
    fn everywhere(w: f64) -> Smoothing {
        Smoothing {
            half_width: w,
            max_mu_r: f64::INFINITY,
        }
    }

    #[test]
    fn permeability_jumps_at_the_boundary() {
        let disks = [
            linear_disk([0.0, 0.0], 1.0, 3.0),
            linear_disk([2.5, 0.0], 0.5, 5.0),
        ];
        let bins = DiskBins::new(&disks);
        let m = Permeability {
            disks: &disks,
            bins: &bins,
        };
        assert_eq!(m.mu_r([0.99, 0.0]), 3.0);
        assert_eq!(m.mu_r([1.01, 0.0]), 1.0);
        assert_eq!(m.mu_r([2.9, 0.0]), 5.0);
        assert_eq!(m.mu_r([0.0, 5.0]), 1.0);
        assert!(m.boundary_near([1.05, 0.0], 0.1) && !m.boundary_near([0.0, 0.0], 0.5));
        // Cells of side 0.2 centred at x: wholly outside, cut, and wholly inside the first disk.
        let cell = |x: f64| {
            let s = [
                [-1., -1.],
                [1., -1.],
                [1., 1.],
                [-1., 1.],
                [0., -1.],
                [1., 0.],
                [0., 1.],
                [-1., 0.],
                [0., 0.],
            ];
            s.map(|p| [x + 0.1 * p[0], 0.1 * p[1]])
        };
        assert!(m.fluid_only(&cell(1.5)));
        assert!(!m.fluid_only(&cell(1.0)) && !m.fluid_only(&cell(0.0)));
    }

    #[test]
    fn smoothed_reluctivity_averages_across_and_along_the_boundary() {
        let disks = [
            linear_disk([0.0, 0.0], 1.0, 2.0),
            linear_disk([2.05, 0.0], 1.0, 2.0),
        ];
        let bins = DiskBins::new(&disks);
        let m = Permeability {
            disks: &disks,
            bins: &bins,
        };
        // At the band's centre, w²/6a = 0.01/6 inside the boundary, half the band is inside:
        // κ_n = 1/(0.5·2 + 0.5) (harmonic mean of 1/2 and 1), κ_t = 0.5·0.5 + 0.5
        // (arithmetic); n = (0, 1) at the top.
        let (w, shift) = (0.1, 0.01 / 6.0);
        let band = everywhere(w);
        let k = m.smoothed_reluctivity([0.0, 1.0 - shift], band).unwrap();
        let (kn, kt) = (1.0 / 1.5, 0.75);
        assert!((k[1][1] - kn).abs() < 1e-14 && (k[0][0] - kt).abs() < 1e-14);
        assert!(k[0][1].abs() < 1e-14 && k[1][0].abs() < 1e-14);
        // At the band's edges it is the fluid's and the particle's own value.
        let out = m.smoothed_reluctivity([0.0, 1.0999 - shift], band).unwrap();
        assert!((out[1][1] - 1.0).abs() < 1e-3 && (out[0][0] - 1.0).abs() < 1e-3);
        let inside = m.smoothed_reluctivity([0.0, 0.9001 - shift], band).unwrap();
        assert!((inside[1][1] - 0.5).abs() < 1e-3 && (inside[0][0] - 0.5).abs() < 1e-3);
        assert!(m
            .smoothed_reluctivity([0.0, 1.1001 - shift], band)
            .is_none());
        // Outside the band, and where two particles' bands overlap (gap 0.05): none.
        assert!(m.smoothed_reluctivity([0.0, 1.2], band).is_none());
        assert!(m.smoothed_reluctivity([1.02, 0.0], band).is_none());
    }

    #[test]
    fn smoothed_particle_keeps_its_area() {
        // ∫f dA with f = (1 - κ_t)/(1 - 1/μ_r) the particle's share: πa² + πδ² for the
        // centred band (δ = w²/6a), against πa² + πw²/3 without the shift.
        let disks = [linear_disk([0.0, 0.0], 1.0, 2.0)];
        let bins = DiskBins::new(&disks);
        let m = Permeability {
            disks: &disks,
            bins: &bins,
        };
        let w = 0.25;
        let n = 20_000;
        let dr = 1.5 / n as f64;
        let area: f64 = (0..n)
            .map(|k| {
                let r = (k as f64 + 0.5) * dr;
                let f = match m.smoothed_reluctivity([r, 0.0], everywhere(w)) {
                    Some(kappa) => (1.0 - kappa[1][1]) / 0.5,
                    None => f64::from(u8::from(r < 1.0)),
                };
                f * 2.0 * std::f64::consts::PI * r * dr
            })
            .sum();
        let delta = w * w / 6.0;
        let expected = std::f64::consts::PI * (1.0 + delta * delta);
        assert!(
            (area - expected).abs() < 1e-6,
            "area {area} against {expected}"
        );
    }
}
