//! The pivot order of the coupled Stokes LDLᵀ: a nested dissection of the fluid unknowns,
//! computed once per run because the fluid blocks never change (the mesh is fixed), with the
//! rigid-ring unknowns (λ, U, ω) and the contact forces slotted in at each new pattern.
//!
//! Why not MUMPS's own ordering: on the shipped chains and suspensions this order's
//! factorisations take fewer flops and factor entries than AMF's, and METIS on the whole system
//! at every new pattern would cost more than it saves (`docs/performance.md`, "Solver choices").
//!
//! The insertion rule: each extra unknown goes right after the last fluid unknown it couples
//! to (directly, or through the extra unknowns before it), so it is eliminated as soon as its
//! fluid couplings allow, which keeps the ring couplings local to the separators they cross.
//! Appending them all after the fluid instead makes one dense block of them.

pub use crate::ffi::metis::{nested_dissection, OrderingError};
/// The place of every unknown in the pivot order: the first `fluid_position.len()` unknowns
/// at their fluid places; each later unknown v (in index order; `extra_neighbours[v - nf]`
/// its columns) anchored at the latest fluid place among its lower-indexed neighbours (their
/// anchors, for particle unknowns) and placed right after that fluid unknown, in index order
/// among those sharing an anchor (unanchored ones first). Returns a permutation of 0..n.
pub fn with_extras(fluid_position: &[usize], extra_neighbours: &[Vec<i32>]) -> Vec<usize> {
    let nf = fluid_position.len();
    let n = nf + extra_neighbours.len();
    // Sort keys (anchor + 1, fluid before extra, index); 0 = no anchor.
    let mut anchor: Vec<usize> = fluid_position.iter().map(|&p| p + 1).collect();
    for (e, cols) in extra_neighbours.iter().enumerate() {
        let v = nf + e;
        let a = cols
            .iter()
            .map(|&c| c as usize)
            .filter(|&c| c < v)
            .map(|c| anchor[c])
            .max()
            .unwrap_or(0);
        anchor.push(a);
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&v| (anchor[v], v >= nf, v));
    let mut position = vec![0; n];
    for (place, &v) in order.iter().enumerate() {
        position[v] = place;
    }
    position
}

#[cfg(test)]
mod tests {
    use super::*;

    fn is_permutation(p: &[usize]) -> bool {
        let mut seen = vec![false; p.len()];
        p.iter()
            .all(|&q| q < p.len() && !std::mem::replace(&mut seen[q], true))
    }

    /// The 5-point graph of a k × k grid, CSR.
    fn grid(k: usize) -> (Vec<i32>, Vec<i32>) {
        let (mut xadj, mut adj) = (vec![0], Vec::new());
        for j in 0..k {
            for i in 0..k {
                let mut push = |ii: usize, jj: usize| adj.push((jj * k + ii) as i32);
                if i > 0 {
                    push(i - 1, j)
                }
                if i + 1 < k {
                    push(i + 1, j)
                }
                if j > 0 {
                    push(i, j - 1)
                }
                if j + 1 < k {
                    push(i, j + 1)
                }
                xadj.push(adj.len() as i32);
            }
        }
        (xadj, adj)
    }

    /// Entries of the Cholesky factor of the graph's matrix in the order `position`
    /// (symbolic elimination with a dense reach set; fine for small graphs).
    fn factor_entries(xadj: &[i32], adj: &[i32], position: &[usize]) -> usize {
        let n = position.len();
        // sets[p]: the places coupled to the unknown at place p.
        let mut sets = vec![std::collections::BTreeSet::new(); n];
        for v in 0..n {
            for k in xadj[v]..xadj[v + 1] {
                sets[position[v]].insert(position[adj[k as usize] as usize]);
            }
        }
        let mut total = 0;
        for p in 0..n {
            let later: Vec<usize> = sets[p].iter().copied().filter(|&q| q > p).collect();
            total += later.len() + 1;
            for &a in &later {
                for &b in &later {
                    if a != b {
                        sets[a].insert(b);
                    }
                }
            }
        }
        total
    }

    #[test]
    fn nested_dissection_beats_the_natural_order_on_a_grid() {
        // A 30 × 30 grid: the natural (banded) order fills the band, k³-like; nested
        // dissection fills O(N log N).
        let (xadj, adj) = grid(30);
        let nd = nested_dissection(&xadj, &adj).unwrap();
        assert!(is_permutation(&nd));
        let natural: Vec<usize> = (0..900).collect();
        let (f_nd, f_nat) = (
            factor_entries(&xadj, &adj, &nd),
            factor_entries(&xadj, &adj, &natural),
        );
        assert!(
            (f_nd as f64) < 0.6 * f_nat as f64,
            "nested dissection {f_nd} against natural {f_nat}"
        );
    }

    #[test]
    fn extras_follow_their_last_neighbour() {
        // Fluid 0..4 placed in reverse; extra 4 couples to fluid 1 and 3 (places 2 and 0),
        // extra 5 to extra 4 and fluid 0 (place 3), extra 6 to nothing earlier.
        let fluid = [3, 2, 1, 0];
        let extras = vec![vec![1, 3, 5], vec![4, 0], vec![6]];
        let p = with_extras(&fluid, &extras);
        assert!(is_permutation(&p));
        // Order: f3, f2, f1, e4, f0, e5 — with e6 (no earlier neighbour) first.
        assert_eq!(p, vec![5, 3, 2, 1, 4, 6, 0]);
    }
}
