//! Closed-form 2D fields of the sources outside the domain: line currents and straight
//! current sheets, and a uniformly magnetised rectangle as the four sheets of its surface
//! current K_z = M × n. Each is given per unit strength as L(x) = ∫ ln|x − ζ| (a point or a
//! segment) and its gradient; a source of strength c (= μ0 I / 2π, or μ0 K / 2π per unit
//! length) has A = −c L (eq. 38's sign) and B = curl A = −c (∂L/∂y, −∂L/∂x).

/// ln|x − p| of a line current at `p`.
pub fn point_log(x: [f64; 2], p: [f64; 2]) -> f64 {
    (x[0] - p[0]).hypot(x[1] - p[1]).ln()
}

/// ∇ ln|x − p| = (x − p)/|x − p|².
pub fn point_log_gradient(x: [f64; 2], p: [f64; 2]) -> [f64; 2] {
    let d = [x[0] - p[0], x[1] - p[1]];
    let r2 = d[0] * d[0] + d[1] * d[1];
    [d[0] / r2, d[1] / r2]
}

/// A segment from `a` to `b` in its own frame: x's coordinate ξ along the unit tangent e
/// from `a`, its signed distance η along n = (−e_y, e_x), and the length.
struct Frame {
    e: [f64; 2],
    xi: f64,
    eta: f64,
    len: f64,
}

fn frame(x: [f64; 2], a: [f64; 2], b: [f64; 2]) -> Frame {
    let t = [b[0] - a[0], b[1] - a[1]];
    let len = t[0].hypot(t[1]);
    let e = [t[0] / len, t[1] / len];
    let d = [x[0] - a[0], x[1] - a[1]];
    Frame {
        e,
        xi: d[0] * e[0] + d[1] * e[1],
        eta: e[0] * d[1] - e[1] * d[0],
        len,
    }
}

/// G(u, η) = ∫ ln sqrt(u² + η²) du = u ln r − u + η atan(u/η), with its limits at η = 0.
fn antiderivative(u: f64, eta: f64) -> f64 {
    let r = u.hypot(eta);
    let ulnr = if r > 0.0 { u * r.ln() } else { 0.0 };
    let turn = if eta != 0.0 {
        eta * (u / eta).atan()
    } else {
        0.0
    };
    ulnr - u + turn
}

/// ∫ ln|x − ζ(s)| ds over the segment from `a` to `b` (x off the segment).
pub fn segment_log(x: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let f = frame(x, a, b);
    antiderivative(f.xi, f.eta) - antiderivative(f.xi - f.len, f.eta)
}

/// ∇ of [`segment_log`]: ln(r_a / r_b) along e and atan(ξ/η) − atan((ξ − L)/η) along n.
pub fn segment_log_gradient(x: [f64; 2], a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let f = frame(x, a, b);
    let along = (f.xi.hypot(f.eta) / (f.xi - f.len).hypot(f.eta)).ln();
    let across = if f.eta != 0.0 {
        (f.xi / f.eta).atan() - ((f.xi - f.len) / f.eta).atan()
    } else {
        0.0 // on the segment's line, beyond its ends
    };
    let n = [-f.e[1], f.e[0]];
    [
        along * f.e[0] + across * n[0],
        along * f.e[1] + across * n[1],
    ]
}

/// The four sides of the rectangle `corners` as (start, end, K_z) with K_z = M × n for the
/// outward normal n: bottom −M_x, right −M_y, top M_x, left M_y (counter-clockwise).
pub fn magnet_sheets(corners: [[f64; 2]; 2], m: [f64; 2]) -> [([f64; 2], [f64; 2], f64); 4] {
    let [[x0, y0], [x1, y1]] = corners;
    [
        ([x0, y0], [x1, y0], -m[0]),
        ([x1, y0], [x1, y1], -m[1]),
        ([x1, y1], [x0, y1], m[0]),
        ([x0, y1], [x0, y0], m[1]),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Composite Simpson's rule of `f` on [0, 1] with 20000 panels: its error, about
    /// h⁴ max|f⁗| / 180, is below 1e-13 for points 0.1 side lengths or more from the sheet.
    fn simpson(f: &dyn Fn(f64) -> f64) -> f64 {
        let n = 20_000;
        let h = 1.0 / n as f64;
        let sum: f64 = (0..n)
            .map(|i| {
                let a = i as f64 * h;
                f(a) + 4.0 * f(a + 0.5 * h) + f(a + h)
            })
            .sum();
        sum * h / 6.0
    }

    /// Biot–Savart of the magnet's surface currents, side by side by quadrature:
    /// B = (μ0/2π) ∮ K ẑ × (x − ζ)/|x − ζ|² ds, here with μ0 = 1, and A = −(1/2π) ∮ K ln r ds.
    fn biot_savart(x: [f64; 2], corners: [[f64; 2]; 2], m: [f64; 2]) -> ([f64; 2], f64) {
        let (mut b, mut a_z) = ([0.0; 2], 0.0);
        let c = 1.0 / (2.0 * std::f64::consts::PI);
        for (s, e, k) in magnet_sheets(corners, m) {
            let at = |t: f64| [s[0] + t * (e[0] - s[0]), s[1] + t * (e[1] - s[1])];
            let len = (e[0] - s[0]).hypot(e[1] - s[1]);
            let comp = |i: usize| {
                move |t: f64| {
                    let z = at(t);
                    let d = [x[0] - z[0], x[1] - z[1]];
                    let r2 = d[0] * d[0] + d[1] * d[1];
                    [-d[1] / r2, d[0] / r2][i] * len
                }
            };
            b[0] += c * k * simpson(&comp(0));
            b[1] += c * k * simpson(&comp(1));
            a_z -= c * k * simpson(&|t| point_log(x, at(t)) * len);
        }
        (b, a_z)
    }

    #[test]
    fn magnet_closed_form_is_the_biot_savart_quadrature() {
        let corners = [[-0.4, -1.3], [0.6, -1.05]];
        let m = [0.7, -1.9];
        let c = 1.0 / (2.0 * std::f64::consts::PI);
        // Beside each side, off a corner, above the block and far away.
        for x in [
            [0.1, -0.9],
            [0.75, -1.2],
            [-0.55, -1.0],
            [0.8, -0.9],
            [0.0, 0.5],
            [9.0, 4.0],
        ] {
            let (mut b, mut a_z) = ([0.0; 2], 0.0);
            for (s, e, k) in magnet_sheets(corners, m) {
                let g = segment_log_gradient(x, s, e);
                b[0] -= c * k * g[1];
                b[1] += c * k * g[0];
                a_z -= c * k * segment_log(x, s, e);
            }
            let (want, want_a) = biot_savart(x, corners, m);
            let scale = want[0].hypot(want[1]);
            for i in 0..2 {
                assert!(
                    (b[i] - want[i]).abs() < 1e-10 * scale,
                    "{x:?}: {b:?} {want:?}"
                );
            }
            assert!(
                (a_z - want_a).abs() < 1e-10 * want_a.abs().max(1.0),
                "{x:?}: A {a_z} {want_a}"
            );
        }
    }

    #[test]
    fn a_short_sheet_is_a_line_current_and_its_gradient_is_the_derivative() {
        let (a, b) = ([1.0, 2.0], [1.0 + 1e-6, 2.0 + 2e-6]);
        let len = 1e-6 * 5f64.sqrt();
        let x = [-0.3, 0.4];
        let mid = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
        assert!((segment_log(x, a, b) / len - point_log(x, mid)).abs() < 1e-9);
        let (a, b) = ([0.0, -1.0], [2.0, 0.5]);
        let g = segment_log_gradient(x, a, b);
        let h = 1e-6;
        let fd = |i: usize| {
            let mut p = x;
            let mut q = x;
            p[i] += h;
            q[i] -= h;
            (segment_log(p, a, b) - segment_log(q, a, b)) / (2.0 * h)
        };
        assert!(
            (g[0] - fd(0)).abs() < 1e-8 && (g[1] - fd(1)).abs() < 1e-8,
            "{g:?}"
        );
    }
}
