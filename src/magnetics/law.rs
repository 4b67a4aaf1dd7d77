//! Magnetisation laws of the particles: linear (the paper's μ_r), and the saturating
//! Fröhlich–Kennelly and Langevin curves of superparamagnetic beads. Isotropic: M ∥ H, so a
//! law is the scalar curve M(H) with H, M in units of H and b = |B|/μ0 = H + M(H).
//!
//! For the A formulation the solver needs H from b (the curve inverted), the secant
//! permeability μ_r = b/H (the Picard coefficient of eq. 31), and for the force the
//! co-energy density w'(H) = μ0 (H²/2 + ∫₀^H M dh): the Maxwell stress of a nonlinear
//! isotropic material is T = H B − w' I, divergence-free where curl H = 0 and div B = 0 (it
//! reduces to eq. 16 when M = χ H).

/// One particle's law beyond the linear μ_r.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Law {
    /// M = (μ_r − 1) H with the disk's μ_r.
    #[default]
    Linear,
    /// M = χ0 Ms H / (Ms + χ0 H).
    FrohlichKennelly { chi0: f64, ms: f64 },
    /// M = Ms L(3 χ0 H / Ms), L(x) = coth x − 1/x (initial susceptibility χ0).
    Langevin { chi0: f64, ms: f64 },
}

/// Langevin's L(x) and L'(x), with their series where the closed forms cancel.
fn langevin(x: f64) -> (f64, f64) {
    if x.abs() < 0.1 {
        // Taylor series to x⁹ (the next term is below 1e-16 relative here).
        let x2 = x * x;
        let l = x
            * (1.0 / 3.0
                - x2 * (1.0 / 45.0
                    - x2 * (2.0 / 945.0 - x2 * (1.0 / 4725.0 - x2 * 2.0 / 93555.0))));
        let dl = 1.0 / 3.0
            - x2 * (1.0 / 15.0 - x2 * (10.0 / 945.0 - x2 * (7.0 / 4725.0 - x2 * 18.0 / 93555.0)));
        (l, dl)
    } else {
        let s = x.sinh();
        (1.0 / x.tanh() - 1.0 / x, 1.0 / (x * x) - 1.0 / (s * s))
    }
}

/// ln(sinh x / x) = ∫₀^x L(u) du for x >= 0.
fn log_sinhc(x: f64) -> f64 {
    if x < 0.1 {
        let x2 = x * x;
        x2 * (1.0 / 6.0 - x2 * (1.0 / 180.0 - x2 / 2835.0))
    } else {
        // ln sinh x = x + ln(1 − e^(−2x)) − ln 2
        x + (-(-2.0 * x).exp()).ln_1p() - std::f64::consts::LN_2 - x.ln()
    }
}

impl Law {
    /// True for the saturating laws (the magnetic solve is then a Picard iteration).
    pub fn is_nonlinear(&self) -> bool {
        !matches!(self, Law::Linear)
    }

    /// M(H) for H >= 0 (a nonlinear law).
    pub fn magnetization(&self, h: f64) -> f64 {
        match *self {
            Law::Linear => f64::NAN,
            Law::FrohlichKennelly { chi0, ms } => chi0 * ms * h / (ms + chi0 * h),
            Law::Langevin { chi0, ms } => ms * langevin(3.0 * chi0 * h / ms).0,
        }
    }

    /// H >= 0 with H + M(H) = b (b = |B|/μ0 >= 0).
    pub fn field_of(&self, b: f64) -> f64 {
        match *self {
            Law::Linear => f64::NAN,
            Law::FrohlichKennelly { chi0, ms } => {
                // χ0 H² + p H − b Ms = 0, p = Ms(1 + χ0) − χ0 b: the positive root, written
                // without the cancellation of −p + sqrt(…) when p > 0.
                let p = ms * (1.0 + chi0) - chi0 * b;
                let q = (p * p + 4.0 * chi0 * b * ms).sqrt();
                if p > 0.0 {
                    2.0 * b * ms / (p + q)
                } else {
                    (q - p) / (2.0 * chi0)
                }
            }
            Law::Langevin { chi0, ms } => {
                // Newton, safeguarded by the bracket b/(1 + χ0) <= H <= b (0 <= M <= χ0 H).
                let (mut lo, mut hi) = (b / (1.0 + chi0), b);
                let mut h = lo;
                for _ in 0..100 {
                    let (l, dl) = langevin(3.0 * chi0 * h / ms);
                    let f = h + ms * l - b;
                    if f.abs() <= 1e-15 * b {
                        break;
                    }
                    if f < 0.0 {
                        lo = h;
                    } else {
                        hi = h;
                    }
                    let next = h - f / (1.0 + 3.0 * chi0 * dl);
                    h = if next > lo && next < hi {
                        next
                    } else {
                        0.5 * (lo + hi)
                    };
                }
                h
            }
        }
    }

    /// The secant permeability μ_r = b / H at b = |B|/μ0 (1 + χ0 at b = 0).
    pub fn secant_mu_r(&self, b: f64) -> f64 {
        match *self {
            Law::Linear => f64::NAN,
            Law::FrohlichKennelly { chi0, .. } | Law::Langevin { chi0, .. } if b <= 0.0 => {
                1.0 + chi0
            }
            _ => b / self.field_of(b),
        }
    }

    /// The co-energy density over μ0, H²/2 + ∫₀^H M dh.
    pub fn coenergy(&self, h: f64) -> f64 {
        let integral = match *self {
            Law::Linear => f64::NAN,
            Law::FrohlichKennelly { chi0, ms } => ms * h - ms * ms / chi0 * (chi0 * h / ms).ln_1p(),
            Law::Langevin { chi0, ms } => ms * ms / (3.0 * chi0) * log_sinhc(3.0 * chi0 * h / ms),
        };
        0.5 * h * h + integral
    }

    /// Maxwell stress T = H B − w' I of the nonlinear material at flux density `b`, with
    /// μ0 = `mu0` (eq. 16 generalised).
    pub fn stress(&self, b: [f64; 2], mu0: f64) -> [[f64; 2]; 2] {
        let bn = b[0].hypot(b[1]) / mu0;
        let mu = mu0 * self.secant_mu_r(bn);
        let w = mu0 * self.coenergy(bn * mu0 / mu);
        [
            [b[0] * b[0] / mu - w, b[0] * b[1] / mu],
            [b[1] * b[0] / mu, b[1] * b[1] / mu - w],
        ]
    }

    /// The energy density ∫₀^B H dB = B·H − w' (for the virtual-work check at fixed flux).
    pub fn energy(&self, b: [f64; 2], mu0: f64) -> f64 {
        let bn = b[0].hypot(b[1]) / mu0;
        let h = bn / self.secant_mu_r(bn);
        mu0 * (bn * h - self.coenergy(h))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LAWS: [Law; 2] = [
        Law::FrohlichKennelly { chi0: 3.0, ms: 2.0 },
        Law::Langevin { chi0: 3.0, ms: 2.0 },
    ];

    #[test]
    fn the_field_inverts_the_curve_from_the_linear_range_to_deep_saturation() {
        for law in LAWS {
            for h in [1e-9, 1e-3, 0.1, 0.7, 2.0, 10.0, 1e3, 1e6] {
                let b = h + law.magnetization(h);
                let back = law.field_of(b);
                assert!((back - h).abs() <= 1e-12 * h, "{law:?}: H {h} → {back}");
            }
            // Low field: χ = χ0; high field: M → Ms.
            let m = law.magnetization(1e-8) / 1e-8;
            assert!((m - 3.0).abs() < 1e-6, "{law:?}: {m}");
            assert!((law.magnetization(1e8) - 2.0).abs() < 1e-6);
            assert!((law.secant_mu_r(0.0) - 4.0).abs() < 1e-15);
        }
    }

    #[test]
    fn coenergy_integrates_b_and_the_stress_is_eq_16_in_the_linear_limit() {
        for law in LAWS {
            // d w'/dH = b = H + M(H), by central differences.
            for h in [0.05, 0.8, 3.0, 40.0] {
                let e = 1e-5 * h;
                let d = (law.coenergy(h + e) - law.coenergy(h - e)) / (2.0 * e);
                let b = h + law.magnetization(h);
                assert!((d - b).abs() < 1e-8 * b, "{law:?} at {h}: {d} vs {b}");
            }
            // At low field the stress is eq. 16's with μ = μ0 (1 + χ0).
            let (b, mu0) = ([3e-7, -4e-7], 1.3);
            let t = law.stress(b, mu0);
            let lin = crate::magnetics::field::maxwell_stress(b, mu0 * 4.0);
            for (i, j) in [(0, 0), (0, 1), (1, 1)] {
                assert!(
                    (t[i][j] - lin[i][j]).abs() < 1e-6 * lin[0][1].abs(),
                    "{law:?}"
                );
            }
            // The energy density is the Legendre dual: w + w' = B H.
            let bb = [0.9f64, 2.5];
            let bn = bb[0].hypot(bb[1]) / mu0;
            let h = law.field_of(bn);
            let sum = law.energy(bb, mu0) + mu0 * law.coenergy(h);
            assert!((sum - mu0 * bn * h).abs() < 1e-12 * sum);
        }
    }
}
