//! Nine-node biquadratic (Q2) Lagrange element on [-1, 1]², node order of XDMF
//! `Quadrilateral_9`: corners 0–3 counter-clockwise from (-1,-1), mid-edges 4 (0–1), 5 (1–2),
//! 6 (2–3), 7 (3–0), centre 8.

/// Nodes per element.
pub const NN: usize = 9;

/// Reference coordinates of the nine nodes.
pub const NODES: [[f64; 2]; NN] = [
    [-1.0, -1.0],
    [1.0, -1.0],
    [1.0, 1.0],
    [-1.0, 1.0],
    [0.0, -1.0],
    [1.0, 0.0],
    [0.0, 1.0],
    [-1.0, 0.0],
    [0.0, 0.0],
];

/// 1D quadratic Lagrange basis on {-1, 0, 1} at `t`, indexed by node coordinate -1/0/1 → 0/1/2,
/// and its derivative.
fn lagrange1d(t: f64) -> ([f64; 3], [f64; 3]) {
    (
        [0.5 * t * (t - 1.0), 1.0 - t * t, 0.5 * t * (t + 1.0)],
        [t - 0.5, -2.0 * t, t + 0.5],
    )
}

fn index1d(c: f64) -> usize {
    (c + 1.0).round() as usize
}

/// Shape values N_a(ξ) and reference gradients ∂N_a/∂ξ at the reference point `xi`.
pub fn shape(xi: [f64; 2]) -> ([f64; NN], [[f64; 2]; NN]) {
    let (lx, dx) = lagrange1d(xi[0]);
    let (ly, dy) = lagrange1d(xi[1]);
    let mut n = [0.0; NN];
    let mut g = [[0.0; 2]; NN];
    for (a, node) in NODES.iter().enumerate() {
        let (i, j) = (index1d(node[0]), index1d(node[1]));
        n[a] = lx[i] * ly[j];
        g[a] = [dx[i] * ly[j], lx[i] * dy[j]];
    }
    (n, g)
}

/// Q1 (bilinear) shape values on the four corner nodes, for the pressure space.
pub fn shape_q1(xi: [f64; 2]) -> [f64; 4] {
    let mut n = [0.0; 4];
    for (a, node) in NODES[..4].iter().enumerate() {
        n[a] = 0.25 * (1.0 + node[0] * xi[0]) * (1.0 + node[1] * xi[1]);
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kronecker_property_and_partition_of_unity() {
        for (b, xb) in NODES.iter().enumerate() {
            let (n, g) = shape(*xb);
            for (a, na) in n.iter().enumerate() {
                let want = if a == b { 1.0 } else { 0.0 };
                assert!((na - want).abs() < 1e-15);
            }
            let gs = g.iter().fold([0.0, 0.0], |s, v| [s[0] + v[0], s[1] + v[1]]);
            assert!(gs[0].abs() < 1e-14 && gs[1].abs() < 1e-14);
        }
    }

    #[test]
    fn gradients_match_finite_differences() {
        let p = [0.3, -0.45];
        let eps = 1e-6;
        let (_, g) = shape(p);
        for d in 0..2 {
            let mut pp = p;
            let mut pm = p;
            pp[d] += eps;
            pm[d] -= eps;
            let (np, _) = shape(pp);
            let (nm, _) = shape(pm);
            for a in 0..NN {
                let fd = (np[a] - nm[a]) / (2.0 * eps);
                assert!((fd - g[a][d]).abs() < 1e-9, "node {a} dir {d}");
            }
        }
    }

    #[test]
    fn reproduces_biquadratic_polynomials() {
        let f = |x: f64, y: f64| 1.0 + 2.0 * x - y + 0.5 * x * y + x * x * y * y - 3.0 * y * y;
        let p = [0.17, 0.61];
        let (n, _) = shape(p);
        let interp: f64 = (0..NN).map(|a| n[a] * f(NODES[a][0], NODES[a][1])).sum();
        assert!((interp - f(p[0], p[1])).abs() < 1e-14);
        let q1 = shape_q1(p);
        let lin = |x: f64, y: f64| 2.0 - x + 3.0 * y + x * y;
        let i1: f64 = (0..4).map(|a| q1[a] * lin(NODES[a][0], NODES[a][1])).sum();
        assert!((i1 - lin(p[0], p[1])).abs() < 1e-14);
    }
}
