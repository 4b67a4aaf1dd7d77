//! When the monolithic solve reuses an earlier step's factorisation (see
//! `coupled::StokesSystem::solve`): the bookkeeping of a lagged preconditioner, apart from
//! PETSc so that it can be tested alone.
//!
//! The mesh never moves, so a step's coupled matrix differs from an earlier one only in the
//! rigid-ring rows, by O(|U| dt / h), and the earlier factorisation preconditions FGMRES in a
//! few iterations. Where the ring points cross a cell per step (the rotating chain) it cannot
//! win, and each failed try costs [`MAX_LAGGED_ITERATIONS`] triangular solves; so a failed try
//! across steps makes the next ones wait 1, 2, 4, … up to [`MAX_LAG_BACKOFF`] steps. A re-solve
//! within a step (its contact set changed) always tries the step's own factorisation, whose
//! matrix differs only in the contact rows, and says nothing about the next step: it neither
//! waits nor resets the wait. (When re-solves reset it, 14 of the chain's first 200 steps paid
//! a failed try; now 9.)

/// A lagged factorisation is refreshed after a solve that needed more iterations than this.
pub const REFRESH_ITERATIONS: i32 = 6;

/// Iteration cap of a lagged solve; beyond it the step is refactorised and solved again.
pub const MAX_LAGGED_ITERATIONS: i32 = 10;

/// Longest wait (steps) between lagged tries after repeated failures.
pub const MAX_LAG_BACKOFF: usize = 64;

/// What became of one solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// The lagged factorisation was tried and FGMRES did not converge; the step was then
    /// refactorised and solved in `iterations`.
    LagFailed { iterations: i32 },
    /// Solved in `iterations`, by the lagged factorisation or a fresh one.
    Solved { iterations: i32 },
}

/// State kept between solves.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LagPolicy {
    /// Refactorise at the next solve (the last one needed more than [`REFRESH_ITERATIONS`]).
    refresh: bool,
    /// Steps (first solves) left before the next lagged try, and the wait after a failure.
    wait: usize,
    backoff: usize,
}

impl Default for LagPolicy {
    fn default() -> Self {
        LagPolicy {
            refresh: true,
            wait: 0,
            backoff: 1,
        }
    }
}

impl LagPolicy {
    /// Whether this solve should try the lagged factorisation (given that one exists).
    /// `resolve`: a re-solve within the step. A step's first solve counts one step of waiting.
    pub fn try_lagged(&mut self, resolve: bool) -> bool {
        if !resolve {
            self.wait = self.wait.saturating_sub(1);
        }
        !self.refresh && (resolve || self.wait == 0)
    }

    /// Record the solve's outcome.
    pub fn record(&mut self, resolve: bool, outcome: Outcome) {
        let iterations = match outcome {
            Outcome::LagFailed { iterations } if !resolve => {
                // Counted down from the next step: `backoff` steps skipped.
                self.wait = self.backoff + 1;
                self.backoff = (2 * self.backoff).min(MAX_LAG_BACKOFF);
                iterations
            }
            Outcome::LagFailed { iterations } | Outcome::Solved { iterations } => iterations,
        };
        if !resolve && (2..=REFRESH_ITERATIONS).contains(&iterations) {
            self.backoff = 1; // a lagged solve that won across steps
        }
        self.refresh = iterations > REFRESH_ITERATIONS;
    }

    /// Forget the history: the next solve refactorises (a checkpoint, see `restart_point`).
    pub fn reset(&mut self) {
        *self = LagPolicy::default();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The steps (first solves) at which a policy that always fails tries the lag.
    fn tries_when_lagging_always_fails(steps: usize) -> Vec<usize> {
        let mut p = LagPolicy::default();
        let mut tries = Vec::new();
        for step in 0..steps {
            let outcome = match p.try_lagged(false) {
                true => {
                    tries.push(step);
                    Outcome::LagFailed { iterations: 1 }
                }
                false => Outcome::Solved { iterations: 1 },
            };
            p.record(false, outcome);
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

    #[test]
    fn resolves_try_the_lag_but_do_not_reset_the_wait() {
        let mut p = LagPolicy::default();
        assert!(!p.try_lagged(false)); // first step: a fresh factorisation
        p.record(false, Outcome::Solved { iterations: 1 });
        assert!(p.try_lagged(false));
        p.record(false, Outcome::LagFailed { iterations: 1 });
        // A re-solve of the same step tries this step's factorisation and wins in 4.
        assert!(p.try_lagged(true));
        p.record(true, Outcome::Solved { iterations: 4 });
        // The next step still waits (backoff 1: one step skipped), then tries again.
        assert!(!p.try_lagged(false));
        p.record(false, Outcome::Solved { iterations: 1 });
        assert!(p.try_lagged(false));
        p.record(false, Outcome::LagFailed { iterations: 1 });
        // The backoff doubled: two steps skipped now.
        for _ in 0..2 {
            assert!(!p.try_lagged(false));
            p.record(false, Outcome::Solved { iterations: 1 });
        }
        assert!(p.try_lagged(false));
    }

    #[test]
    fn a_winning_lag_resets_the_backoff_and_a_slow_one_refreshes() {
        let mut p = LagPolicy::default();
        p.try_lagged(false);
        p.record(false, Outcome::Solved { iterations: 1 });
        p.try_lagged(false);
        p.record(false, Outcome::LagFailed { iterations: 1 });
        p.try_lagged(false);
        p.record(false, Outcome::Solved { iterations: 1 });
        assert!(p.try_lagged(false));
        p.record(false, Outcome::Solved { iterations: 3 }); // the lag won
        assert!(p.try_lagged(false));
        p.record(false, Outcome::Solved { iterations: 8 }); // won, but slowly
        assert!(
            !p.try_lagged(false),
            "refreshed after more than REFRESH_ITERATIONS"
        );
        p.record(false, Outcome::Solved { iterations: 1 });
        assert!(p.try_lagged(false));
        p.record(false, Outcome::LagFailed { iterations: 1 });
        // Backoff was reset to 1 by the win: one step skipped.
        assert!(!p.try_lagged(false));
        p.record(false, Outcome::Solved { iterations: 1 });
        assert!(p.try_lagged(false));
    }
}
