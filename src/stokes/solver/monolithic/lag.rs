//! When the monolithic solve reuses an earlier step's factorisation (see
//! `Monolithic::solve_lagged`): the bookkeeping of a lagged preconditioner, apart from
//! PETSc so that it can be tested alone.
//!
//! The mesh never moves, so a step's coupled matrix differs from an earlier one only in the
//! rigid-ring rows, by O(|U| dt / h), and the earlier factorisation preconditions FGMRES in a
//! few iterations. Where the ring points cross a cell per step (the rotating chain) it cannot
//! win, and each failed try costs [`MAX_LAGGED_ITERATIONS`] triangular solves; so a try is not
//! made once the points have drifted more than [`MAX_LAG_DRIFT`] element lengths since the
//! factorisation, and a failed try across steps makes the next ones wait 1, 2, 4, … up to
//! [`MAX_LAG_BACKOFF`] steps. A re-solve
//! within a step (its contact set changed) tries the factorisation the step's first solve used
//! or made, whose matrix differs from this one mostly in the contact rows, unless a slow solve
//! asked for a refresh; it says nothing about the next step, so it neither counts as a step of
//! waiting nor changes the wait.

/// A lagged factorisation is refreshed after a solve that needed more iterations than this.
pub const REFRESH_ITERATIONS: i32 = 6;

/// Iteration cap of a lagged solve; beyond it the step is refactorised and solved again.
pub const MAX_LAGGED_ITERATIONS: i32 = 10;

/// Longest wait (steps) between lagged tries after repeated failures.
pub const MAX_LAG_BACKOFF: usize = 64;

/// Default largest drift of the collocation points since the lagged factorisation, in
/// element lengths, at which a lagged solve is tried. The rows of C change by O(drift/h): the
/// tries on the shipped cases won below about 0.01 h and failed beyond about 0.06 h
/// (`docs/performance.md`, "Solver choices").
pub const MAX_LAG_DRIFT: f64 = 0.03;

/// Most hard-contact rows that differ from the factorised matrix's (a pair added or dropped,
/// or moved to another slot by a new pattern) at which a lagged solve is tried. Each is a new
/// row and column of the contact constraints, and FGMRES needs about two more iterations for
/// each, so beyond 4 a try needs about as many triangular solves as [`MAX_LAGGED_ITERATIONS`]
/// allows.
pub const MAX_LAG_CONTACT_CHANGES: usize = 4;

/// A hard-contact row as the lag sees it: its slot in the matrix, and particle i against
/// particle j or against the wall.
pub type ContactRow = (usize, usize, Option<usize>);

/// What a factorisation was made from: the collocation points x_k [length] and the
/// contact rows of its matrix.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RingState {
    points: Vec<[f64; 2]>,
    contacts: Vec<ContactRow>,
}

/// How far a step's matrix is from the factorised one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Difference {
    /// Largest move of a collocation point [element lengths]; infinite when the rings differ
    /// (another particle count or ring size) or there is no factorisation.
    pub drift: f64,
    /// Contact rows in one matrix and not the other (a pair in another slot counts twice).
    pub contact_changes: usize,
}

impl RingState {
    pub fn new(points: Vec<[f64; 2]>, contacts: impl IntoIterator<Item = ContactRow>) -> Self {
        let mut contacts: Vec<ContactRow> = contacts.into_iter().collect();
        contacts.sort_unstable();
        contacts.dedup();
        RingState { points, contacts }
    }

    /// `now` against this state, the drift in units of `h` [length].
    pub fn difference(&self, now: &RingState, h: f64) -> Difference {
        let drift = if self.points.len() != now.points.len() || now.points.is_empty() {
            f64::INFINITY
        } else {
            let moves = self.points.iter().zip(&now.points);
            moves
                .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
                .fold(0.0, f64::max)
                / h
        };
        let common = sorted_common(&self.contacts, &now.contacts);
        Difference {
            drift,
            contact_changes: self.contacts.len() + now.contacts.len() - 2 * common,
        }
    }
}

/// Number of elements two deduplicated slices share (`b` sorted).
fn sorted_common(a: &[ContactRow], b: &[ContactRow]) -> usize {
    a.iter().filter(|r| b.binary_search(r).is_ok()).count()
}

/// How one solve was done.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// By the lagged factorisation.
    Lagged,
    /// The lagged factorisation was tried and FGMRES did not converge; the step was then
    /// refactorised and solved.
    LagFailed,
    /// By a factorisation of this matrix.
    Fresh,
}

/// State kept between solves.
#[derive(Debug, Clone, PartialEq)]
pub struct LagPolicy {
    /// Refactorise at the next solve (the last one needed more than [`REFRESH_ITERATIONS`]).
    refresh: bool,
    /// Steps (first solves) still to skip before the next lagged try, and how many a failure
    /// skips.
    wait: usize,
    backoff: usize,
    /// Largest drift of the collocation points (element lengths) at which a lag is tried.
    max_drift: f64,
}

impl Default for LagPolicy {
    fn default() -> Self {
        LagPolicy {
            refresh: true,
            wait: 0,
            backoff: 1,
            max_drift: MAX_LAG_DRIFT,
        }
    }
}

impl LagPolicy {
    /// Start a solve; returns whether it should try the lagged factorisation (given that one
    /// exists). `resolve`: a re-solve within the step. A step's first solve counts one step of
    /// waiting.
    /// `d`: how far this step's matrix is from the lagged factorisation's; beyond `max_drift`
    /// element lengths of drift, or [`MAX_LAG_CONTACT_CHANGES`] changed contact rows, the try
    /// is predicted to fail and not made.
    pub fn begin_solve(&mut self, resolve: bool, d: Difference) -> bool {
        let near = d.drift <= self.max_drift && d.contact_changes <= MAX_LAG_CONTACT_CHANGES;
        if resolve {
            return !self.refresh && near;
        }
        let waiting = self.wait > 0;
        self.wait = self.wait.saturating_sub(1);
        !self.refresh && !waiting && near
    }

    /// Record how the solve was done, and in how many iterations (of its last Krylov solve).
    pub fn record(&mut self, resolve: bool, outcome: Outcome, iterations: i32) {
        match outcome {
            Outcome::LagFailed if !resolve => {
                self.wait = self.backoff;
                self.backoff = (2 * self.backoff).min(MAX_LAG_BACKOFF);
            }
            Outcome::Lagged if !resolve && iterations <= REFRESH_ITERATIONS => {
                self.backoff = 1; // lagging won across steps
            }
            _ => {}
        }
        self.refresh = iterations > REFRESH_ITERATIONS;
    }

    /// A policy that tries a lag only while the points drifted at most `max_drift` element
    /// lengths (`-stokes_lag_max_drift`).
    pub fn with_max_drift(max_drift: f64) -> Self {
        LagPolicy {
            max_drift,
            ..LagPolicy::default()
        }
    }

    /// Forget the history: the next solve refactorises (a checkpoint, see `restart_point`).
    pub fn reset(&mut self) {
        *self = LagPolicy::with_max_drift(self.max_drift);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A step whose points drifted `drift` element lengths, with the same contacts.
    fn at(drift: f64) -> Difference {
        Difference {
            drift,
            contact_changes: 0,
        }
    }

    /// The steps (first solves) at which a policy that always fails tries the lag.
    fn tries_when_lagging_always_fails(steps: usize) -> Vec<usize> {
        let mut p = LagPolicy::default();
        let mut tries = Vec::new();
        for step in 0..steps {
            let outcome = if p.begin_solve(false, at(0.0)) {
                tries.push(step);
                Outcome::LagFailed
            } else {
                Outcome::Fresh
            };
            p.record(false, outcome, 1);
        }
        tries
    }

    #[test]
    fn failed_tries_wait_one_two_four_steps_up_to_the_cap() {
        // Step 0 refactorises (nothing to lag); then gaps of 1, 2, 4, 8, … skipped steps.
        assert_eq!(
            tries_when_lagging_always_fails(64),
            vec![1, 3, 6, 11, 20, 37]
        );
        let long = tries_when_lagging_always_fails(2000);
        let gaps: Vec<usize> = long.windows(2).map(|w| w[1] - w[0] - 1).collect();
        assert_eq!(*gaps.iter().max().unwrap(), MAX_LAG_BACKOFF);
        assert!(long.len() < 40, "{} tries", long.len());
    }

    /// A step's first solve with the given outcome when it tried (else a fresh one); returns
    /// whether it tried.
    fn step(p: &mut LagPolicy, (lagged, iterations): (Outcome, i32)) -> bool {
        let tried = p.begin_solve(false, at(0.0));
        let (outcome, iterations) = if tried { (lagged, iterations) } else { FRESH };
        p.record(false, outcome, iterations);
        tried
    }

    const FRESH: (Outcome, i32) = (Outcome::Fresh, 1);
    const FAIL: (Outcome, i32) = (Outcome::LagFailed, 1);

    #[test]
    fn resolves_try_the_lag_but_do_not_change_the_wait() {
        let mut p = LagPolicy::default();
        assert!(!step(&mut p, FAIL)); // first step: a fresh factorisation
        assert!(step(&mut p, FAIL));
        // Re-solves of that step try the lag, win in 4 or fail, and change nothing.
        assert!(p.begin_solve(true, at(0.0)));
        p.record(true, Outcome::Lagged, 4);
        assert!(p.begin_solve(true, at(0.0)));
        p.record(true, FAIL.0, FAIL.1);
        // The next step still waits (backoff 1: one step skipped), then tries again.
        assert!(!step(&mut p, FAIL));
        assert!(step(&mut p, FAIL));
        // The backoff doubled: two steps skipped now, re-solves or not.
        assert!(!step(&mut p, FAIL));
        p.begin_solve(true, at(0.0));
        p.record(true, Outcome::Lagged, 2);
        assert!(!step(&mut p, FAIL));
        assert!(step(&mut p, FAIL));
        // A slow re-solve asks for a refresh: the next re-solve does not lag.
        p.begin_solve(true, at(0.0));
        p.record(true, Outcome::Lagged, 9);
        assert!(!p.begin_solve(true, at(0.0)));
    }

    #[test]
    fn a_winning_lag_resets_the_backoff_and_a_slow_one_refreshes() {
        let mut p = LagPolicy::default();
        step(&mut p, FAIL);
        assert!(step(&mut p, FAIL));
        assert!(!step(&mut p, FAIL));
        // The lag wins in 3 (backoff back to 1), then in 8: refreshed at the next step.
        assert!(step(&mut p, (Outcome::Lagged, 3)));
        assert!(step(&mut p, (Outcome::Lagged, 8)));
        assert!(
            !step(&mut p, FAIL),
            "refreshed after more than REFRESH_ITERATIONS"
        );
        assert!(step(&mut p, FAIL));
        // Backoff 1 after the win: one step skipped.
        assert!(!step(&mut p, FAIL));
        assert!(step(&mut p, FAIL));
        // Two skipped now; a fresh solve in 2 iterations during them is no win, so after the
        // next failure four are skipped, not one.
        assert!(!p.begin_solve(false, at(0.0)));
        p.record(false, Outcome::Fresh, 2);
        assert!(!step(&mut p, FAIL));
        assert!(step(&mut p, FAIL));
        for _ in 0..4 {
            assert!(!step(&mut p, FAIL));
        }
        assert!(step(&mut p, FAIL));
    }

    #[test]
    fn no_try_beyond_the_drift_limit_and_no_change_to_the_wait() {
        let mut p = LagPolicy::with_max_drift(0.03);
        assert!(!p.begin_solve(false, at(0.0)), "nothing to lag yet");
        p.record(false, Outcome::Fresh, 1);
        // Drifted too far: a fresh factorisation, re-solves included; the wait stays 0.
        assert!(!p.begin_solve(false, at(0.2)));
        assert!(!p.begin_solve(true, at(0.2)));
        p.record(false, Outcome::Fresh, 1);
        assert!(p.begin_solve(false, at(0.03)), "at the limit it tries");
        p.record(false, Outcome::Lagged, 5);
        assert!(p.begin_solve(true, at(0.01)));
        // A reset keeps the limit.
        p.reset();
        assert_eq!(p, LagPolicy::with_max_drift(0.03));
        // The default limit is MAX_LAG_DRIFT.
        let mut d = LagPolicy::default();
        d.record(false, Outcome::Fresh, 1);
        assert!(!d.begin_solve(false, at(2.0 * MAX_LAG_DRIFT)));
        assert!(d.begin_solve(false, at(MAX_LAG_DRIFT)));
    }

    #[test]
    fn reset_forgets_the_history() {
        let mut p = LagPolicy::default();
        for _ in 0..10 {
            step(&mut p, FAIL);
        }
        p.reset();
        assert_eq!(p, LagPolicy::default());
        assert!(
            !p.begin_solve(false, at(0.0)),
            "the first solve after a reset refactorises"
        );
    }

    #[test]
    fn difference_is_the_largest_move_and_the_changed_contact_rows() {
        let then = RingState::new(
            vec![[0.0, 0.0], [1.0, 1.0], [2.0, 0.5]],
            [(0, 0, Some(1)), (1, 2, None), (0, 0, Some(1))],
        );
        let now = RingState::new(
            vec![[0.0, 0.1], [1.3, 1.4], [2.0, 0.5]],
            [(1, 1, Some(2)), (0, 0, Some(1))],
        );
        let d = then.difference(&now, 0.25);
        assert!((d.drift - 2.0).abs() < 1e-14, "{d:?}"); // 0.5 / 0.25
        assert_eq!(
            d.contact_changes, 2,
            "(2, wall) dropped from slot 1, (1, 2) added"
        );
        let moved = RingState::new(vec![[0.0, 0.0]; 3], [(2, 0, Some(1)), (1, 2, None)]);
        assert_eq!(
            then.difference(&moved, 1.0).contact_changes,
            2,
            "(0, 1) in another slot"
        );
        assert_eq!(
            then.difference(&then, 1.0),
            Difference {
                drift: 0.0,
                contact_changes: 0
            }
        );
        let fewer = RingState::new(vec![[0.0, 0.0]], []);
        assert_eq!(then.difference(&fewer, 1.0).drift, f64::INFINITY);
        assert_eq!(then.difference(&fewer, 1.0).contact_changes, 2);
        let none = RingState::default();
        assert_eq!(none.difference(&none, 1.0).drift, f64::INFINITY);
    }

    #[test]
    fn changed_contacts_beyond_the_limit_are_not_lagged() {
        let mut p = LagPolicy::default();
        p.record(false, Outcome::Fresh, 1);
        let changes = |contact_changes| Difference {
            drift: 0.0,
            contact_changes,
        };
        assert!(p.begin_solve(true, changes(MAX_LAG_CONTACT_CHANGES)));
        assert!(!p.begin_solve(true, changes(MAX_LAG_CONTACT_CHANGES + 1)));
    }
}
