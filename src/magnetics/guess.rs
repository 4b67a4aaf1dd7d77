//! The initial guess of each step's magnetic solve, projected onto the earlier steps'
//! solutions (Fischer, "Projection techniques for iterative solution of Ax = b with successive
//! right-hand sides", Comput. Methods Appl. Mech. Engrg. 163, 1998).
//!
//! Between two steps the particles move a little and a rotating field (eq. 15) turns by
//! ω_H Δt, so the last potential A_{n-1} alone misses by O(ω_H Δt): a uniform field's
//! potential is linear in its direction, and the old direction is not the new one. The span of
//! the last few solutions holds the new direction (cos φ_n = 2 cos δ cos φ_{n-1} - cos φ_{n-2}
//! for a steady turn δ) and the linear extrapolation of the particles' motion. Since K is
//! symmetric positive definite (the Dirichlet rows are eliminated symmetrically), the
//! Galerkin combination x = Q Qᵀ b over a K-orthonormal basis Q of that span is the best guess
//! in the energy norm, never worse than A_{n-1} (which is in the span), for one product with K
//! per kept solution. PETSc's CG then stops at rtol times the preconditioned right-hand side
//! (a nonzero initial guess), so a closer guess saves iterations.
use crate::petsc::{Matrix, Result, Vector};
use std::collections::VecDeque;

/// A basis vector whose K-norm after orthogonalisation falls below this fraction of its
/// original K-norm adds nothing the basis does not hold (a repeated solution, a static scene).
const DEPENDENT: f64 = 1e-10;

/// The last `depth` solutions of a sequence of SPD solves with slowly changing K and b.
pub struct SolutionHistory<'p> {
    depth: usize,
    /// Earlier solutions, newest first.
    past: VecDeque<Vector<'p>>,
}

/// A K-orthonormal basis under construction: q_i and K q_i.
struct Basis<'p> {
    q: Vec<Vector<'p>>,
    kq: Vec<Vector<'p>>,
}

impl<'p> Basis<'p> {
    /// Add `v` (with `kv` = K v) after orthogonalising it twice against the basis in the
    /// K inner product ("twice is enough": one pass loses orthogonality on nearly
    /// dependent solutions); dropped if nothing independent remains.
    fn add(&mut self, mut v: Vector<'p>, mut kv: Vector<'p>) -> Result<()> {
        let norm0 = v.dot(&kv)?.max(0.0).sqrt();
        for _pass in 0..2 {
            for (q, kq) in self.q.iter().zip(&self.kq) {
                let a = q.dot(&kv)?;
                v.axpy(-a, q)?;
                kv.axpy(-a, kq)?;
            }
        }
        let norm = v.dot(&kv)?.max(0.0).sqrt();
        if norm <= DEPENDENT * norm0 || norm == 0.0 {
            return Ok(());
        }
        v.scale(1.0 / norm)?;
        kv.scale(1.0 / norm)?;
        self.q.push(v);
        self.kq.push(kv);
        Ok(())
    }
}

impl<'p> SolutionHistory<'p> {
    /// Keep `depth` solutions (0: the plain warm start from the last solution).
    pub fn new(depth: usize) -> Self {
        SolutionHistory {
            depth,
            past: VecDeque::with_capacity(depth),
        }
    }

    /// Forget the kept solutions (the next guess is the plain warm start).
    pub fn clear(&mut self) {
        self.past.clear();
    }

    /// The kept solutions the next guess will use besides the current one, newest first (the
    /// oldest is dropped when the current solution joins them): what a checkpoint needs for
    /// the continued run to start its solves from the same guesses.
    pub fn earlier(&self) -> impl Iterator<Item = &Vector<'p>> {
        self.past.iter().take(self.depth.saturating_sub(1))
    }

    /// Keep `solutions` (newest first, as [`SolutionHistory::earlier`] gave them).
    pub fn restore(&mut self, solutions: Vec<Vector<'p>>) {
        self.past = solutions.into_iter().take(self.depth).collect();
    }

    /// Keep `x` (the last solution, the plain warm start) with the earlier ones, then replace
    /// it by the Galerkin solution of K x = b in the span of the kept solutions (collective).
    /// Returns the size of the basis used (0: `x` left as it was).
    pub fn guess(&mut self, k: &Matrix<'p>, b: &Vector<'p>, x: &mut Vector<'p>) -> Result<usize> {
        if self.depth == 0 {
            return Ok(0);
        }
        let mut kept = match self.past.len() < self.depth {
            true => x.duplicate()?,
            false => self.past.pop_back().expect("depth > 0 solutions kept"),
        };
        kept.copy_from(x)?;
        self.past.push_front(kept);
        let mut basis = Basis {
            q: Vec::new(),
            kq: Vec::new(),
        };
        for v in &self.past {
            let mut copy = v.duplicate()?;
            copy.copy_from(v)?;
            let mut kv = v.duplicate()?;
            k.mult(&copy, &mut kv)?;
            basis.add(copy, kv)?;
        }
        if basis.q.is_empty() {
            return Ok(0); // only zero solutions so far: the zero guess stays
        }
        x.set_all(0.0)?;
        for q in &basis.q {
            x.axpy(q.dot(b)?, q)?;
        }
        Ok(basis.q.len())
    }
}
