//! Gauss–Legendre rules on the reference square [-1, 1]².

/// 3-point Gauss–Legendre abscissae and weights on [-1, 1] (exact to degree 5).
const G3: [(f64, f64); 3] = [
    (-0.774_596_669_241_483_4, 5.0 / 9.0),
    (0.0, 8.0 / 9.0),
    (0.774_596_669_241_483_4, 5.0 / 9.0),
];

/// Number of points of the 3×3 tensor rule used for every Q2 integral.
pub const NQ: usize = 9;

/// The 3×3 tensor Gauss rule: reference points and weights (exact for Q2×Q2 mass terms).
pub fn gauss3x3() -> [([f64; 2], f64); NQ] {
    let mut q = [([0.0; 2], 0.0); NQ];
    for (j, &(y, wy)) in G3.iter().enumerate() {
        for (i, &(x, wx)) in G3.iter().enumerate() {
            q[3 * j + i] = ([x, y], wx * wy);
        }
    }
    q
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrates_degree_five_exactly() {
        // ∫∫ x^a y^b over [-1,1]^2 = (2/(a+1))(2/(b+1)) for even a, b; zero for odd.
        let exact = |k: i32| {
            if k % 2 == 1 {
                0.0
            } else {
                2.0 / (k as f64 + 1.0)
            }
        };
        for a in 0..=5 {
            for b in 0..=5 {
                let s: f64 = gauss3x3()
                    .iter()
                    .map(|(p, w)| w * p[0].powi(a) * p[1].powi(b))
                    .sum();
                assert!((s - exact(a) * exact(b)).abs() < 1e-14, "x^{a} y^{b}: {s}");
            }
        }
    }
}
