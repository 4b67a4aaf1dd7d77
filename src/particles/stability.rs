//! Detecting a time step beyond the explicit stability limit (eq. 28 integrated by Euler/AB2).
//! Inertialess particles have no dynamics of their own: an unstable step shows up as rigid
//! velocities that reverse direction and grow from step to step (typically a stiff contact or
//! near-contact magnetic force overshooting), or as a displacement per step comparable to the
//! particle itself (after the overlap projection, which legitimately stops particles pressed
//! into contact). Either stops the run (exit code 3) with a smaller dt proposed.
use super::motion::RigidVelocity;

/// Displacement per step, as a fraction of the radius, beyond which a step is rejected.
const MAX_STEP_FRACTION: f64 = 0.5;
/// Growth per step of a reversing velocity that counts toward a blow-up.
const GROWTH: f64 = 1.5;
/// Consecutive growing reversals that make a blow-up.
const STREAK: usize = 3;
/// Velocities moving a particle less than this fraction of its radius per step are noise.
const NOISE_FRACTION: f64 = 1e-4;
/// So are velocities below this fraction of the fastest particle's: the centre of a rotating
/// chain is nearly at rest, and its small velocity changes sign from step to step with the
/// mesh-scale noise of the forces without anything growing.
const RELATIVE_NOISE: f64 = 0.1;

/// Watches the rigid velocities of successive steps.
#[derive(Debug, Clone, Default)]
pub struct BlowUpMonitor {
    previous: Option<Vec<RigidVelocity>>,
    streak: usize,
}

impl BlowUpMonitor {
    /// Check this step's velocities `v` of particles with `radii`: finite, and not reversing
    /// while growing. On a blow-up, a message proposing a dt.
    pub fn check(&mut self, v: &[RigidVelocity], radii: &[f64], dt: f64) -> Result<(), String> {
        let mut growing = false;
        let fastest = v.iter().map(|u| u[0].hypot(u[1])).fold(0.0, f64::max);
        for (i, (u, &a)) in v.iter().zip(radii).enumerate() {
            if !u.iter().all(|c| c.is_finite()) {
                return Err(format!("particle {i} has a non-finite velocity {u:?}; try dt = {:.3e} or check the contact settings", dt / 4.0));
            }
            if let Some(p) = &self.previous {
                let speed = u[0].hypot(u[1]);
                let reversed = u[0] * p[i][0] + u[1] * p[i][1] < 0.0;
                let grew = speed > GROWTH * p[i][0].hypot(p[i][1]);
                let signal = dt * speed > NOISE_FRACTION * a && speed > RELATIVE_NOISE * fastest;
                growing |= reversed && grew && signal;
            }
        }
        self.streak = if growing { self.streak + 1 } else { 0 };
        self.previous = Some(v.to_vec());
        if self.streak >= STREAK {
            return Err(format!(
                "particle velocities reverse and grow by more than {GROWTH}× per step for {STREAK} steps: dt = {dt} is beyond the explicit stability limit; try dt = {:.3e}",
                dt / 4.0
            ));
        }
        Ok(())
    }
}

/// The step from `before` to `after` (positions after the overlap projection, which stops
/// particles pressed into contact) must move no particle more than half its radius.
pub fn check_displacement(
    before: &[[f64; 2]],
    after: &[[f64; 2]],
    radii: &[f64],
    dt: f64,
) -> Result<(), String> {
    for (i, ((b, x), &a)) in before.iter().zip(after).zip(radii).enumerate() {
        let step = (x[0] - b[0]).hypot(x[1] - b[1]);
        if step > MAX_STEP_FRACTION * a || !step.is_finite() {
            let proposal = dt * 0.25 * a / step;
            return Err(format!(
                "particle {i} moved {step:.3e} in one step (more than {MAX_STEP_FRACTION} of its radius {a}): dt = {dt} is beyond the explicit stability limit; try dt = {proposal:.3e}"
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steady_or_smoothly_accelerating_motion_passes() {
        let mut m = BlowUpMonitor::default();
        for n in 0..50 {
            let s = 1e-3 * (1.0 + 0.1 * n as f64);
            assert!(m.check(&[[s, 0.5 * s, 0.0]], &[1.0], 1.0).is_ok());
        }
    }

    #[test]
    fn a_growing_oscillation_is_caught_on_its_third_growing_reversal() {
        let mut m = BlowUpMonitor::default();
        let mut u = 1e-3;
        let mut caught = None;
        for n in 0..10 {
            if m.check(&[[u, 0.0, 0.0]], &[1.0], 1.0).is_err() {
                caught = Some(n);
                break;
            }
            u *= -2.0;
        }
        assert_eq!(caught, Some(3));
    }

    #[test]
    fn a_flickering_slow_particle_beside_fast_ones_is_noise() {
        // The centre of a rotating chain: 1 % of the ends' speed, sign flipping and growing.
        let mut m = BlowUpMonitor::default();
        let mut u = 1e-3;
        for _ in 0..10 {
            let v = [[0.0, 1.0, 0.0], [u, 0.0, 0.0], [0.0, -1.0, 0.0]];
            assert!(m.check(&v, &[1.0; 3], 1.0).is_ok());
            u *= -1.6;
            u = u.clamp(-0.09, 0.09);
        }
    }

    #[test]
    fn a_step_of_half_a_radius_and_nan_are_rejected_with_a_smaller_dt() {
        let mut m = BlowUpMonitor::default();
        let e = check_displacement(&[[0.0; 2]], &[[0.0, 0.6]], &[1.0], 1.0).unwrap_err();
        assert!(e.contains("try dt = 4.167e-1"), "{e}");
        assert!(check_displacement(&[[0.0; 2]], &[[0.0, 0.4]], &[1.0], 1.0).is_ok());
        let e = m.check(&[[f64::NAN, 0.0, 0.0]], &[1.0], 1.0).unwrap_err();
        assert!(e.contains("non-finite"), "{e}");
    }
}
