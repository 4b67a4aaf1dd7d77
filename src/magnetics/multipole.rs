//! Exact 2D magnetostatics of permeable circular cylinders in an applied field, by multipole
//! expansion (Rayleigh's method), for the near-contact magnetic forces the mesh cannot resolve
//! (`magnetics::near_contact`).
//!
//! With H = -∇φ and the complex potential Ω = φ - iA/μ0 (analytic in the fluid; A the z vector
//! potential of eq. 15), H_x - iH_y = -Ω'. Around cylinder k (centre c_k, radius a_k, contrast
//! β_k = (μ_k - 1)/(μ_k + 1)), with w = z - c_k, the potential in the fluid is
//! Ω = Σ_m C_km w^m (applied field + the other cylinders) + Σ_n A_kn w^-n (its own response),
//! and the interface conditions give A_km = -β_k a_k^2m conj(C_km). The other cylinders' terms
//! re-expand about c_k with 1/(w + d)^n = Σ_m C(n+m-1, m) (-w)^m / d^(n+m), d = c_k - c_j.
//! The Maxwell-stress force (eq. 16) on cylinder k, the residue of (Ω')² on a contour in the
//! fluid around it, is F_x - iF_y = -2π μ0 Σ_n n(n+1) C_k,n+1 A_kn.
//!
//! Coefficients are scaled, α_kn = A_kn / a_k^n and γ_km = C_km a_k^m, so every transfer factor
//! is a power of a/|d| ≤ 1/2 and nothing under- or overflows.
use nalgebra::Complex;

type C64 = Complex<f64>;

/// A permeable cylinder: centre [length], radius [length], relative permeability μ_r.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cylinder {
    pub center: [f64; 2],
    pub radius: f64,
    pub mu_r: f64,
}

/// The applied (particle-free) field as a complex potential Ω_ext.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AppliedField {
    /// Uniform H0 = B0/μ0 [field units / μ0]: Ω_ext = -(H0x - iH0y) z.
    Uniform { h: [f64; 2] },
    /// Line current: A = -c ln|z - z0| (eq. 38 with c = μ0 I / 2π), Ω_ext = i (c/μ0) ln(z - z0).
    Line { position: [f64; 2], c_over_mu0: f64 },
    /// Straight current sheet from `start` to `end` (a magnet's side), c = μ0 K / 2π per unit
    /// length: Ω_ext = i (c/μ0) ∫ ln(z - ζ(s)) ds.
    Sheet {
        start: [f64; 2],
        end: [f64; 2],
        c_over_mu0: f64,
    },
}

impl AppliedField {
    /// Scaled regular coefficients γ_m = C_m a^m, m = 1..=order (index 0 unused), of Ω_ext
    /// about `center` for a cylinder of radius `a`.
    fn regular(&self, center: [f64; 2], a: f64, order: usize) -> Vec<C64> {
        let mut g = vec![C64::new(0.0, 0.0); order + 1];
        match *self {
            AppliedField::Uniform { h } => g[1] = -C64::new(h[0], -h[1]) * a,
            AppliedField::Line {
                position,
                c_over_mu0,
            } => {
                // ln(w + d) = ln d + Σ (-1)^(m+1) (w/d)^m / m, d = c_k - z0.
                let ratio =
                    C64::new(a, 0.0) / C64::new(center[0] - position[0], center[1] - position[1]);
                let mut p = C64::new(1.0, 0.0);
                for (m, gm) in g.iter_mut().enumerate().skip(1) {
                    p *= ratio;
                    let sign = if m % 2 == 1 { 1.0 } else { -1.0 };
                    *gm = C64::new(0.0, c_over_mu0) * p * (sign / m as f64);
                }
            }
            AppliedField::Sheet {
                start,
                end,
                c_over_mu0,
            } => sheet_regular(&mut g, center, a, start, end, c_over_mu0),
        }
        g
    }
}

/// The sheet's terms: ∫ ln(w + d(s)) ds with d(s) = d0 - s e (d0 = c_k - start, e the unit
/// tangent) gives γ_m = i (c/μ0) (-1)^(m+1)/m · I_m, I_m = ∫ (a/d(s))^m ds in closed form:
/// I_1 = (a/e) Ln(d0/d1), I_m = a/(e (m-1)) [(a/d1)^(m-1) - (a/d0)^(m-1)], d1 = c_k - end.
/// The segment lies outside the cylinder, so d(s) never crosses 0 and Ln needs no branch care.
fn sheet_regular(g: &mut [C64], center: [f64; 2], a: f64, start: [f64; 2], end: [f64; 2], c: f64) {
    let d0 = C64::new(center[0] - start[0], center[1] - start[1]);
    let d1 = C64::new(center[0] - end[0], center[1] - end[1]);
    let t = d0 - d1;
    let e = t / t.norm();
    let (r0, r1) = (C64::new(a, 0.0) / d0, C64::new(a, 0.0) / d1);
    let (mut p0, mut p1) = (C64::new(1.0, 0.0), C64::new(1.0, 0.0));
    for (m, gm) in g.iter_mut().enumerate().skip(1) {
        let integral = if m == 1 {
            (d0 / d1).ln() * a / e
        } else {
            p0 *= r0;
            p1 *= r1;
            (p1 - p0) * (a / (m - 1) as f64) / e
        };
        let sign = if m % 2 == 1 { 1.0 } else { -1.0 };
        *gm += C64::new(0.0, c) * integral * (sign / m as f64);
    }
}

/// Cylinder j's response re-expanded about cylinder k (kept in k's links): γ_k += T α_j.
struct Transfer {
    j: usize,
    /// Row-major (order × order): T[m-1][n-1] = C(n+m-1, m) (-1)^m (a_k/d)^m (a_j/d)^n.
    t: Vec<C64>,
}

/// Binomial coefficients C(i, j) for i, j ≤ n (as f64; exact to 2^53, ample for n ≤ 64).
fn binomials(n: usize) -> Vec<Vec<f64>> {
    let mut c = vec![vec![0.0; n + 1]; n + 1];
    for i in 0..=n {
        c[i][0] = 1.0;
        for j in 1..=i {
            c[i][j] = c[i - 1][j - 1] + if j < i { c[i - 1][j] } else { 0.0 };
        }
    }
    c
}

fn transfer(cyl: &[Cylinder], k: usize, j: usize, order: usize, binom: &[Vec<f64>]) -> Transfer {
    let (ck, cj) = (cyl[k].center, cyl[j].center);
    let d = C64::new(ck[0] - cj[0], ck[1] - cj[1]);
    let powers = |r: C64| {
        let mut p = vec![C64::new(1.0, 0.0); order + 1];
        for i in 1..=order {
            p[i] = p[i - 1] * r;
        }
        p
    };
    let u = powers(-C64::new(cyl[k].radius, 0.0) / d);
    let v = powers(C64::new(cyl[j].radius, 0.0) / d);
    let mut t = Vec::with_capacity(order * order);
    for m in 1..=order {
        for n in 1..=order {
            t.push(u[m] * v[n] * binom[n + m - 1][m]);
        }
    }
    Transfer { j, t }
}

/// Truncation and stopping rule of the multipole solve.
#[derive(Debug, Clone, Copy)]
pub struct MultipoleOptions {
    /// Highest multipole order (32: 1e-6 relative at contact for μ_r ≤ 5).
    pub order: usize,
    /// Stop when no coefficient changed by more than `tol` × the largest.
    pub tol: f64,
    pub max_sweeps: usize,
}

impl Default for MultipoleOptions {
    fn default() -> Self {
        MultipoleOptions {
            order: 32,
            tol: 1e-13,
            max_sweeps: 1000,
        }
    }
}

/// Forces (F_x, F_y) per unit length on every cylinder [μ0 H² × length], with `mu0` the
/// fluid's permeability, and the sweeps used. `pairs` lists the interacting (k, j), k ≠ j,
/// each unordered pair once: the cylinders' mutual induction is solved only along them (the
/// caller truncates far pairs). Gauss–Seidel on α_k = -β_k conj(γ_k); converges for β < 1.
pub fn cylinder_forces(
    cyl: &[Cylinder],
    pairs: &[(usize, usize)],
    applied: &[AppliedField],
    mu0: f64,
    opt: &MultipoleOptions,
) -> (Vec<[f64; 2]>, usize) {
    let n = opt.order;
    let binom = binomials(2 * n);
    let mut links: Vec<Vec<Transfer>> = (0..cyl.len()).map(|_| Vec::new()).collect();
    for &(k, j) in pairs {
        links[k].push(transfer(cyl, k, j, n, &binom));
        links[j].push(transfer(cyl, j, k, n, &binom));
    }
    let ext: Vec<Vec<C64>> = cyl
        .iter()
        .map(|c| {
            applied
                .iter()
                .fold(vec![C64::new(0.0, 0.0); n + 1], |mut sum, f| {
                    let g = f.regular(c.center, c.radius, n);
                    sum.iter_mut().zip(&g).for_each(|(s, g)| *s += g);
                    sum
                })
        })
        .collect();
    let beta: Vec<f64> = cyl
        .iter()
        .map(|c| (c.mu_r - 1.0) / (c.mu_r + 1.0))
        .collect();
    let mut alpha = vec![vec![C64::new(0.0, 0.0); n + 1]; cyl.len()];
    let mut gamma = ext.clone();
    let mut sweeps = 0;
    while sweeps < opt.max_sweeps {
        sweeps += 1;
        let (mut change, mut size) = (0.0f64, 0.0f64);
        for k in 0..cyl.len() {
            gamma[k].clone_from(&ext[k]);
            for l in &links[k] {
                for m in 1..=n {
                    let row = &l.t[(m - 1) * n..m * n];
                    let s: C64 = row.iter().zip(&alpha[l.j][1..]).map(|(t, a)| t * a).sum();
                    gamma[k][m] += s;
                }
            }
            for m in 1..=n {
                let new = -gamma[k][m].conj() * beta[k];
                change = change.max((new - alpha[k][m]).norm());
                size = size.max(new.norm());
                alpha[k][m] = new;
            }
        }
        if change <= opt.tol * size {
            break;
        }
    }
    let forces = (0..cyl.len())
        .map(|k| {
            let s: C64 = (1..n)
                .map(|i| gamma[k][i + 1] * alpha[k][i] * (i * (i + 1)) as f64)
                .sum();
            let f = -s * (2.0 * std::f64::consts::PI * mu0 / cyl[k].radius);
            [f.re, -f.im]
        })
        .collect();
    (forces, sweeps)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn pair(gap: f64, angle: f64, mu_r: f64) -> [Cylinder; 2] {
        let d = 2.0 + gap;
        [
            Cylinder {
                center: [0.0, 0.0],
                radius: 1.0,
                mu_r,
            },
            Cylinder {
                center: [d * angle.cos(), d * angle.sin()],
                radius: 1.0,
                mu_r,
            },
        ]
    }

    fn force(c: &[Cylinder], h: [f64; 2]) -> Vec<[f64; 2]> {
        let pairs: Vec<(usize, usize)> = (0..c.len())
            .flat_map(|k| (k + 1..c.len()).map(move |j| (k, j)))
            .collect();
        let applied = AppliedField::Uniform { h };
        cylinder_forces(c, &pairs, &[applied], 1.0, &MultipoleOptions::default()).0
    }

    #[test]
    fn far_pair_tends_to_the_line_dipole_force() {
        // Line dipoles m = 2π β a² H: F = -4π β² a⁴ H² (cos 2θ, sin 2θ)/d³ in the frame of the
        // line of centres (radial, tangential); mutual induction is O((a/d)²).
        let (beta, d) = (1.0 / 3.0, 40.0);
        for theta in [0.0, 0.3, PI / 4.0, 1.2, PI / 2.0] {
            let c = pair(d - 2.0, theta, 2.0);
            let f = force(&c, [1.0, 0.0])[1];
            let e = [theta.cos(), theta.sin()];
            let radial = f[0] * e[0] + f[1] * e[1];
            let tangential = -f[0] * e[1] + f[1] * e[0];
            let scale = 4.0 * PI * beta * beta / d.powi(3);
            assert!(
                (radial + scale * (2.0 * theta).cos()).abs() < 2e-3 * scale,
                "{theta}"
            );
            assert!((tangential + scale * (2.0 * theta).sin()).abs() < 2e-3 * scale);
        }
    }

    #[test]
    fn forces_balance_and_scale_with_field_squared_and_radius() {
        let c = pair(0.1, 0.4, 3.0);
        let f = force(&c, [0.6, -0.8]);
        assert!((f[0][0] + f[1][0]).abs() < 1e-12 && (f[0][1] + f[1][1]).abs() < 1e-12);
        // F ∝ μ0 H² a: doubling H quadruples F; scaling all lengths by s scales F by s.
        let g = force(&c, [1.2, -1.6]);
        assert!((g[1][0] - 4.0 * f[1][0]).abs() < 1e-12 * g[1][0].abs().max(1.0));
        let s = 0.025;
        let small: Vec<Cylinder> = c
            .iter()
            .map(|x| Cylinder {
                center: [s * x.center[0], s * x.center[1]],
                radius: s,
                ..*x
            })
            .collect();
        let h = force(&small, [0.6, -0.8]);
        assert!((h[1][1] - s * f[1][1]).abs() < 1e-10 * f[1][1].abs());
    }

    #[test]
    fn touching_pair_converges_in_the_order_and_attracts_along_the_field() {
        let c = pair(0.0, 0.0, 2.0);
        let applied = AppliedField::Uniform { h: [1.0, 0.0] };
        let at = |order| {
            let opt = MultipoleOptions {
                order,
                ..Default::default()
            };
            cylinder_forces(&c, &[(0, 1)], &[applied], 1.0, &opt).0[1][0]
        };
        let (f16, f32, f48) = (at(16), at(32), at(48));
        assert!(f32 < 0.0, "attracts: {f32}");
        assert!((f32 - f48).abs() < 1e-6 * f48.abs() && (f16 - f48).abs() < 1e-3 * f48.abs());
        // Mutual induction strengthens the touching pair 1.6× over line dipoles (π/18 = 0.1745).
        assert!(
            (f48 / -(PI / 18.0) - 1.6054).abs() < 1e-3,
            "{}",
            f48 / -(PI / 18.0)
        );
    }

    #[test]
    fn near_contact_force_is_conservative_and_turns_the_pair_into_the_field() {
        // In a fixed applied field the force is the gradient of the magnetic co-energy, so the
        // force on cylinder 2 as a function of its centre is curl-free: ∂F_x/∂y = ∂F_y/∂x. A
        // wrong tangential part near contact (where the line-dipole test cannot see it) would
        // break that. Gap 0.05a, line of centres 0.3 rad off the field.
        let at = |x: f64, y: f64| {
            let mut c = pair(0.0, 0.0, 2.0);
            c[1].center = [x, y];
            force(&c, [1.0, 0.0])[1]
        };
        let (d, phi, e) = (2.05f64, 0.3f64, 1e-5);
        let (x, y) = (d * phi.cos(), d * phi.sin());
        let dfx_dy = (at(x, y + e)[0] - at(x, y - e)[0]) / (2.0 * e);
        let dfy_dx = (at(x + e, y)[1] - at(x - e, y)[1]) / (2.0 * e);
        let scale = dfx_dy.abs().max(dfy_dx.abs());
        assert!(
            scale > 0.0 && (dfx_dy - dfy_dx).abs() < 1e-5 * scale,
            "{dfx_dy} {dfy_dx}"
        );
        // Close to the field's direction the tangential force turns the pair towards it.
        for phi in [0.02f64, 0.3] {
            let f = at(d * phi.cos(), d * phi.sin());
            let tangential = -f[0] * phi.sin() + f[1] * phi.cos();
            assert!(tangential < 0.0, "phi = {phi}: tangential {tangential}");
        }
    }

    #[test]
    fn symmetric_chain_middle_is_force_free_and_wire_matches_its_uniform_limit() {
        let c: Vec<Cylinder> = (0..3)
            .map(|i| Cylinder {
                center: [2.1 * i as f64, 0.0],
                radius: 1.0,
                mu_r: 2.0,
            })
            .collect();
        let f = force(&c, [0.6, 0.8]);
        assert!(f[1][0].abs() < 1e-14 && f[1][1].abs() < 1e-14);
        // A wire far away is locally a uniform field H = c/(μ0 r) along e_z × e_r... with a
        // gradient of relative size a/r: the pair force agrees to O(a/r).
        let r = 1e4;
        let line = AppliedField::Line {
            position: [1.05, -r],
            c_over_mu0: r,
        };
        let p = pair(0.2, 0.0, 2.0);
        let fl = cylinder_forces(&p, &[(0, 1)], &[line], 1.0, &MultipoleOptions::default()).0;
        let fu = force(&p, [1.0, 0.0]);
        assert!(
            (fl[1][0] - fu[1][0]).abs() < 1e-3 * fu[1][0].abs(),
            "{fl:?} {fu:?}"
        );
    }

    #[test]
    fn a_sheet_is_the_sum_of_the_line_currents_along_it() {
        // A magnet's side near a pair: its closed-form expansion against 4000 midpoint wires.
        let p = pair(0.3, 0.7, 3.0);
        let (start, end, c) = ([-1.5, -2.5], [4.0, -1.8], 0.9);
        let sheet = AppliedField::Sheet {
            start,
            end,
            c_over_mu0: c,
        };
        let n = 4000;
        let len = (end[0] - start[0]).hypot(end[1] - start[1]);
        let wires: Vec<AppliedField> = (0..n)
            .map(|i| {
                let t = (i as f64 + 0.5) / n as f64;
                AppliedField::Line {
                    position: [
                        start[0] + t * (end[0] - start[0]),
                        start[1] + t * (end[1] - start[1]),
                    ],
                    c_over_mu0: c * len / n as f64,
                }
            })
            .collect();
        let opt = MultipoleOptions::default();
        let fs = cylinder_forces(&p, &[(0, 1)], &[sheet], 1.0, &opt).0;
        let fw = cylinder_forces(&p, &[(0, 1)], &wires, 1.0, &opt).0;
        for k in 0..2 {
            let scale = fw[k][0].hypot(fw[k][1]);
            for i in 0..2 {
                assert!((fs[k][i] - fw[k][i]).abs() < 1e-5 * scale, "{fs:?} {fw:?}");
            }
        }
    }
}
