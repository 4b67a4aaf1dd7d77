//! Unilateral (hard, frictionless) contact as constraints of the coupled Stokes system.
//!
//! Two touching particles attract magnetically far more strongly than the resolved flow can
//! resist (the mesh cannot see a lubrication gap), so an explicit step drives them into each
//! other by many gaps. Undoing that afterwards by a geometric projection is not mobility
//! consistent: in a compressed, slightly bent chain each projection pushes along tilted lines
//! of centres and amplifies the bend (a zig-zag mode grew ×1.5 per step in the 17-particle
//! chain whatever the repulsion's range). Here instead each closing contact c between
//! particles i and j (unit normal n from j to i) carries a normal force μ_c ≥ 0 solved *with*
//! the flow: the constraint row
//!
//! ```text
//! n · (U_i - U_j) = s_c,     s_c = ((g* - g)/dt + ½ s_c^{n-1}) / (3/2)
//! ```
//!
//! makes the AB2 step (eq. 28) land the pair exactly at the target gap g* (Euler on the first
//! step: s_c = (g* - g)/dt), and ±μ_c n enters both force balances (eqs. 29–30); a wall
//! contact has no j. The active set is found within the step, as in an active-set method for
//! the complementarity conditions g ≥ g*, μ ≥ 0, μ (g - g*) = 0: after a solve, contacts
//! whose force is tensile (μ < 0) are dropped, free candidates that the step would carry
//! below g* are added, and the step is solved again until neither happens. (Releasing a
//! tensile contact only at the next step made the weakest contacts of a chain flip every
//! step, and that period-2 motion grew until the blow-up monitor stopped the run.)
use super::contact::for_each_close_pair;
use super::motion::RigidVelocity;
use super::walls::Walls;
use super::{Disk, DiskBins};

/// One active contact: particle `i` is pushed along `n` with force μ ≥ 0, particle `j` (None:
/// the wall) along -n. `rate` [length/time] is the prescribed separation rate n·(U_i - U_j).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactConstraint {
    pub i: usize,
    pub j: Option<usize>,
    pub n: [f64; 2],
    pub rate: f64,
}

impl ContactConstraint {
    /// Separation rate n·(U_i - U_j) of the rigid velocities `v`.
    pub fn separation_rate(&self, v: &[RigidVelocity]) -> f64 {
        let vj = self.j.map_or([0.0; 3], |j| v[j]);
        self.n[0] * (v[self.i][0] - vj[0]) + self.n[1] * (v[self.i][1] - vj[1])
    }
}

/// A pair (or particle and wall) close enough to touch within the step.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Candidate {
    /// The constraint it becomes when active (rate set to land on g*).
    constraint: ContactConstraint,
    gap: f64,
    /// Separation rate of the previous step's velocities (0 on the first step).
    before: f64,
    active: bool,
    /// Dropped in this step (tensile): not added again until the next step.
    dropped: bool,
}

/// The contact set of the current step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct UnilateralContacts {
    /// Target gap g* [length]: where an active contact holds the pair.
    pub target_gap: f64,
    /// Constraints of the current active set, and their normal forces μ after the solve.
    pub active: Vec<ContactConstraint>,
    pub forces: Vec<f64>,
    candidates: Vec<Candidate>,
    dt: f64,
    euler: bool,
    /// Solves of the current step so far.
    rounds: usize,
    /// The last step's final active set is the warm start of the next (false before the
    /// first step and after a checkpoint).
    warm: bool,
    /// Largest number of active contacts in one step, contacts dropped as tensile and
    /// re-solves over the run.
    most_active: usize,
    releases: usize,
    resolves: usize,
}

/// What run.json reports about the hard contacts.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct HardContactSummary {
    /// The gap an active contact holds [length].
    pub target_gap: f64,
    pub most_active: usize,
    pub releases: usize,
    pub resolves: usize,
}

/// A free pair becomes active when the step would carry it this fraction of g* below g*.
/// Whatever it is, a pair that the step carries to just above g* - slack lands there, and one
/// just below lands on g*: the outcome jumps by slack g*. So the slack only needs to exceed
/// the round-off of a released pair's landing gap (about 1e-16 absolute, 1e-14 of g*); at
/// 1e-3 the jumps (6e-6 on the coarse chain) made runs on 1 and 2 ranks part by 1e-6 within
/// 100 steps.
const ACTIVE_SET_SLACK: f64 = 1e-9;

/// Re-solves of one step at most; the last solve stands after that.
pub const MAX_ACTIVE_SET_ROUNDS: usize = 8;

impl UnilateralContacts {
    /// A contact set holding pairs at `target_gap`.
    pub fn new(target_gap: f64) -> Self {
        UnilateralContacts {
            target_gap,
            ..Default::default()
        }
    }

    /// Start a step: collect the pairs (and wall contacts) that can reach g* within `dt` and
    /// make active those that the previous velocities `previous` close below g*, and those at
    /// g* (within 5 %) that were active at the end of the last step. Without previous
    /// velocities the step is an Euler step.
    ///
    /// Why the last step's set and not every pair at g*: a pair released as tensile stays at
    /// g* for many steps while it separates slowly, and re-activating it at each step's start
    /// only to release it again cost a re-solve per step, and the changing contact rows
    /// defeated the lagged factorisation (counts: docs/performance.md). The active-set
    /// iteration still adds any pair the step would carry below g*, so the step's final set
    /// satisfies the same conditions. Before the first step and
    /// after a checkpoint ([`Self::restart_point`]) every pair at g* starts active.
    pub fn start_step(
        &mut self,
        disks: &[Disk],
        walls: &Walls,
        previous: Option<&[RigidVelocity]>,
        dt: f64,
    ) {
        let g_t = self.target_gap;
        let zero = vec![[0.0; 3]; disks.len()];
        let v = previous.unwrap_or(&zero);
        let speed = v.iter().map(|w| w[0].hypot(w[1])).fold(0.0, f64::max);
        let reach = 1.05 * g_t + 4.0 * dt * speed;
        let bins = DiskBins::new(disks);
        let slack = ACTIVE_SET_SLACK * g_t;
        let held: Option<std::collections::HashSet<(usize, Option<usize>)>> = self
            .warm
            .then(|| self.active.iter().map(|c| (c.i, c.j)).collect());
        let mut found = Vec::new();
        for_each_close_pair(disks, &bins, reach, |i, j, gap, n| {
            found.push((i, Some(j), gap, n));
        });
        for (i, d) in disks.iter().enumerate() {
            let (gap, n) = walls.gap(d);
            if gap < reach {
                found.push((i, None, gap, [-n[0], -n[1]]));
            }
        }
        (self.dt, self.euler, self.rounds) = (dt, previous.is_none(), 0);
        self.candidates = found
            .into_iter()
            .map(|(i, j, gap, n)| {
                let mut constraint = ContactConstraint { i, j, n, rate: 0.0 };
                let before = constraint.separation_rate(v);
                constraint.rate = self.landing_rate(gap, before);
                let was_held = held.as_ref().is_none_or(|h| h.contains(&(i, j)));
                // The slack of `update`: a released pair sits at g* up to round-off.
                let closes = gap + dt * before < g_t - slack;
                Candidate {
                    constraint,
                    gap,
                    before,
                    active: (gap < 1.05 * g_t && was_held) || closes,
                    dropped: false,
                }
            })
            .collect();
        self.collect_active();
        self.warm = true;
    }

    /// Forget the last step's active set: the next step starts from the pairs at g*, as a
    /// run restarted from a checkpoint does (called at checkpoints).
    pub fn restart_point(&mut self) {
        self.warm = false;
    }

    /// The separation rate this step that lands a pair at gap `gap` on g*.
    fn landing_rate(&self, gap: f64, before: f64) -> f64 {
        let close = (self.target_gap - gap) / self.dt;
        match self.euler {
            true => close,
            false => (close + 0.5 * before) / 1.5,
        }
    }

    /// Gap after this step if the solved velocities `v` hold.
    fn gap_after(&self, c: &Candidate, v: &[RigidVelocity]) -> f64 {
        let now = c.constraint.separation_rate(v);
        let rate = match self.euler {
            true => now,
            false => 1.5 * now - 0.5 * c.before,
        };
        c.gap + self.dt * rate
    }

    fn collect_active(&mut self) {
        self.active = self
            .candidates
            .iter()
            .filter(|c| c.active)
            .map(|c| c.constraint)
            .collect();
        self.forces = vec![0.0; self.active.len()];
        self.most_active = self.most_active.max(self.active.len());
    }

    /// After a solve with forces `forces` (of `active`, in order) and rigid velocities `v`:
    /// drop tensile contacts, add candidates the step would carry below g* (by more than
    /// [`ACTIVE_SET_SLACK`] g*).
    /// Returns true if the active set changed (solve again); after
    /// [`MAX_ACTIVE_SET_ROUNDS`] re-solves it only records the forces.
    pub fn update(&mut self, forces: &[f64], v: &[RigidVelocity]) -> bool {
        self.rounds += 1;
        if self.rounds > MAX_ACTIVE_SET_ROUNDS {
            self.forces = forces.to_vec();
            return false;
        }
        let mut changed = false;
        let mut k = 0;
        let slack = ACTIVE_SET_SLACK * self.target_gap;
        for idx in 0..self.candidates.len() {
            let c = self.candidates[idx];
            if c.active {
                if forces[k] < 0.0 {
                    let c = &mut self.candidates[idx];
                    (c.active, c.dropped, changed) = (false, true, true);
                    self.releases += 1;
                }
                k += 1;
            } else if !c.dropped && self.gap_after(&c, v) < self.target_gap - slack {
                self.candidates[idx].active = true;
                changed = true;
            }
        }
        self.forces = forces.to_vec();
        if changed {
            self.resolves += 1;
            self.collect_active();
        }
        changed
    }

    /// Figures for run.json.
    pub fn summary(&self) -> HardContactSummary {
        HardContactSummary {
            target_gap: self.target_gap,
            most_active: self.most_active,
            releases: self.releases,
            resolves: self.resolves,
        }
    }

    /// Contact force and torque (F_x, F_y, 0) on every one of `n` particles.
    pub fn loads(&self, n: usize) -> Vec<[f64; 3]> {
        let mut f = vec![[0.0; 3]; n];
        for (c, &mu) in self.active.iter().zip(&self.forces) {
            for k in 0..2 {
                f[c.i][k] += mu * c.n[k];
                if let Some(j) = c.j {
                    f[j][k] -= mu * c.n[k];
                }
            }
        }
        f
    }
}

/// Contact slots to reserve for `n` equal disks: at most three touching pairs per disk in a
/// plane packing, plus one wall contact each.
pub fn contact_slots(n: usize) -> usize {
    4 * n
}

#[cfg(test)]
mod tests {
    use super::super::contact::tests::{disk, DOMAIN};
    use super::*;

    #[test]
    fn closing_pairs_are_active_with_the_rate_that_lands_on_the_target_gap() {
        let disks = [disk(0.5, 0.5), disk(0.71, 0.5), disk(1.5, 0.5)];
        let mut set = UnilateralContacts::new(0.02);
        // Euler step: gap 0.01 < g* = 0.02, rate (0.02 - 0.01)/dt pushes the pair apart.
        set.start_step(&disks, &DOMAIN, None, 0.1);
        assert_eq!(set.active.len(), 1);
        let c = set.active[0];
        assert_eq!((c.i, c.j), (0, Some(1)));
        assert!((c.n[0] + 1.0).abs() < 1e-12 && (c.rate - 0.1).abs() < 1e-12);
        // AB2: gap + dt (3/2 s - 1/2 s_prev) = g* for the rate s.
        let prev = [[0.0; 3], [-0.5, 0.0, 0.0], [0.0; 3]];
        set.start_step(&disks, &DOMAIN, Some(&prev), 0.1);
        let c = set.active[0];
        let s_prev = c.separation_rate(&prev);
        let landed = 0.01 + 0.1 * (1.5 * c.rate - 0.5 * s_prev);
        assert!((landed - 0.02).abs() < 1e-12, "lands at {landed}");
        // A wide, opening pair is not active.
        let apart = [disk(0.5, 0.5), disk(0.75, 0.5)];
        let opening = [[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
        set.start_step(&apart, &DOMAIN, Some(&opening), 0.1);
        assert!(set.active.is_empty());
    }

    #[test]
    fn a_released_pair_is_not_reactivated_until_it_closes() {
        // Two pairs at g*: (0, 1) pulls and is released, (2, 3) pushes and is held.
        let disks = [
            disk(0.5, 0.5),
            disk(0.72, 0.5),
            disk(1.2, 0.5),
            disk(1.42, 0.5),
        ];
        let still = [[0.0; 3]; 4];
        let mut set = UnilateralContacts::new(0.02);
        set.start_step(&disks, &DOMAIN, Some(&still), 0.1);
        assert_eq!(set.active.len(), 2, "every pair at g* starts active");
        let first = set.active.iter().position(|c| c.i == 0).unwrap();
        let mut mu = vec![1.0; 2];
        mu[first] = -1.0;
        assert!(set.update(&mu, &still));
        assert!(!set.update(&[1.0], &still));
        // Next step, both still at g*: only the held pair starts active.
        set.start_step(&disks, &DOMAIN, Some(&still), 0.1);
        let pairs: Vec<_> = set.active.iter().map(|c| (c.i, c.j)).collect();
        assert_eq!(pairs, vec![(2, Some(3))]);
        // The released pair closing (previous velocities): active again at the start.
        let closing = [[0.1, 0.0, 0.0], [-0.1, 0.0, 0.0], [0.0; 3], [0.0; 3]];
        set.start_step(&disks, &DOMAIN, Some(&closing), 0.1);
        assert_eq!(set.active.len(), 2);
        // After a checkpoint every pair at g* starts active, as in a restarted run.
        assert!(set.update(&mu, &still));
        set.restart_point();
        set.start_step(&disks, &DOMAIN, Some(&still), 0.1);
        assert_eq!(set.active.len(), 2);
    }

    #[test]
    fn active_set_drops_tensile_and_adds_overlapping_contacts() {
        // Pair (0, 1) at g*, particle 2 near the wall x = 0, pair (3, 4) 0.03 apart.
        let disks = [
            disk(0.5, 0.5),
            disk(0.72, 0.5),
            disk(0.12, 0.2),
            disk(1.2, 0.5),
            disk(1.43, 0.5),
        ];
        let mut set = UnilateralContacts::new(0.02);
        // Last step (3, 4) opened at 0.1: a candidate, not active.
        let prev = [
            [0.0; 3],
            [0.0; 3],
            [0.0; 3],
            [-0.05, 0.0, 0.0],
            [0.05, 0.0, 0.0],
        ];
        set.start_step(&disks, &DOMAIN, Some(&prev), 0.1);
        assert_eq!(
            set.active.len(),
            2,
            "the pair at g* and particle 2 at the wall"
        );
        let wall = set.active.iter().position(|c| c.j.is_none()).unwrap();
        assert_eq!(
            set.active[wall].n,
            [1.0, 0.0],
            "the wall pushes into the domain"
        );
        // The pair pulls (μ < 0): dropped. Pair (3, 4) now closes at 0.2 (AB2 gap after
        // 0.03 - 0.035 < g*): added. The wall contact pushes: kept.
        let mut mu = vec![2.0; 2];
        mu[1 - wall] = -1.0;
        let v = [
            [0.0; 3],
            [0.0; 3],
            [0.0; 3],
            [0.1, 0.0, 0.0],
            [-0.1, 0.0, 0.0],
        ];
        assert!(set.update(&mu, &v));
        let pairs: Vec<_> = set.active.iter().map(|c| (c.i, c.j)).collect();
        assert!(pairs.contains(&(2, None)) && pairs.contains(&(3, Some(4))));
        assert_eq!(set.active.len(), 2, "{pairs:?}");
        // Forces of the new set: all compressive, nothing else closes: done.
        assert!(!set.update(&[1.0, 1.0], &v));
        let f = set.loads(5);
        assert!(
            (f[2][0] - 1.0).abs() < 1e-12,
            "the wall pushes particle 2 along +x"
        );
        assert!((f[3][0] + 1.0).abs() < 1e-12 && (f[4][0] - 1.0).abs() < 1e-12);
        assert_eq!(set.summary().releases, 1);
    }
}
