//! Particle kinematics (eq. 28): dX/dt = U, dθ/dt = ω, integrated with explicit Euler on the
//! first step and second-order Adams–Bashforth afterwards (paper §3.2).

/// Rigid-body velocity of one particle: (U_x, U_y, ω).
pub type RigidVelocity = [f64; 3];

/// Replicated particle state: identical on every rank.
#[derive(Debug, Clone, PartialEq)]
pub struct Kinematics {
    /// Velocities of the previous step, for AB2 (None before the first step).
    pub previous: Option<Vec<RigidVelocity>>,
    /// Particles whose next step is an Euler step although others have a history: the ones
    /// that entered since the last step (empty: none).
    pub fresh: Vec<bool>,
}

impl Kinematics {
    /// Fresh state: the next step is an Euler step.
    pub fn new() -> Self {
        Kinematics {
            previous: None,
            fresh: Vec::new(),
        }
    }

    /// Follow a change of the particle list: `kept[i]` is the old index of new particle i,
    /// or None for one that entered (it starts with an Euler step).
    pub fn reindex(&mut self, kept: &[Option<usize>]) {
        let Some(prev) = &self.previous else {
            return;
        };
        self.previous = Some(
            kept.iter()
                .map(|k| k.map_or([0.0; 3], |i| prev[i]))
                .collect(),
        );
        let was = |i: usize| self.fresh.get(i).copied().unwrap_or(false);
        self.fresh = kept.iter().map(|k| k.is_none_or(was)).collect();
    }

    /// Advance positions `x` and angles `theta` over `dt` with the current velocities `v`:
    /// Euler first, then X += dt (3/2 U^n - 1/2 U^{n-1}).
    pub fn advance(&mut self, x: &mut [[f64; 2]], theta: &mut [f64], v: &[RigidVelocity], dt: f64) {
        for i in 0..x.len() {
            let fresh = self.fresh.get(i).copied().unwrap_or(false);
            let rate = match &self.previous {
                Some(p) if !fresh => std::array::from_fn(|c| 1.5 * v[i][c] - 0.5 * p[i][c]),
                _ => v[i],
            };
            x[i][0] += dt * rate[0];
            x[i][1] += dt * rate[1];
            theta[i] += dt * rate[2];
        }
        self.previous = Some(v.to_vec());
        self.fresh.clear();
    }
}

impl Default for Kinematics {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ab2_is_second_order_on_a_circular_orbit() {
        // dX/dt = (-Y, X): exact solution a rotation; error at t = 1 must fall ~4× per halving.
        let err = |steps: usize| {
            let dt = 1.0 / steps as f64;
            let mut x = [[1.0, 0.0]];
            let mut th = [0.0];
            let mut k = Kinematics::new();
            for _ in 0..steps {
                let v = [[-x[0][1], x[0][0], 1.0]];
                k.advance(&mut x, &mut th, &v, dt);
            }
            assert!((th[0] - 1.0).abs() < 1e-12);
            (x[0][0] - 1f64.cos()).hypot(x[0][1] - 1f64.sin())
        };
        let (e1, e2, e3) = (err(50), err(100), err(200));
        let r1 = (e1 / e2).log2();
        let r2 = (e2 / e3).log2();
        assert!(r1 > 1.9 && r2 > 1.9, "rates {r1} {r2}");
    }
}
