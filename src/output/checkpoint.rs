//! Checkpoints: the full state a run needs to continue after step k exactly as if it had not
//! stopped — positions and angles after the step-k motion, the velocities AB2 needs, the
//! contact model and statistics, and the magnetic potential with the earlier ones its next
//! solve's initial guess uses. Written by rank 0 as `checkpoints/step-<k>.json` atomically (temporary
//! file, fsync, rename); the newest two are kept. Floating-point values round-trip exactly
//! (serde_json prints the shortest representation that parses back to the same f64).
use super::{write_atomic, OutputError};
use crate::particles::contact::ContactModel;
use crate::particles::motion::RigidVelocity;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Checkpoints kept in the directory.
const KEEP: usize = 2;

/// The state after the output of step `step` and the motion to step `step + 1`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// The last step whose output is complete; the run continues with `step + 1`.
    pub step: usize,
    /// Particle centres and angles at step + 1.
    pub centers: Vec<[f64; 2]>,
    pub theta: Vec<f64>,
    /// Rigid velocities of step `step` (the AB2 history), and of step - 1 if any.
    pub velocity: Vec<RigidVelocity>,
    pub previous: Option<Vec<RigidVelocity>>,
    /// Magnetic force and torque of step `step`.
    pub magnetic: Vec<[f64; 3]>,
    pub contact: Option<ContactModel>,
    /// Smallest gap now and over the run; None stands for "no pair" (infinite).
    pub gap: Option<f64>,
    pub min_gap: Option<f64>,
    pub projections: usize,
    /// Nodal magnetic potential A of step `step`, natural node order.
    pub potential: Vec<f64>,
    /// The earlier potentials the next magnetic solve's initial guess is projected on
    /// (`magnetics::guess`), newest first, natural node order; none in older checkpoints.
    #[serde(default)]
    pub earlier_potentials: Vec<Vec<f64>>,
    /// Rank count of the run that wrote it (a restart may use another).
    pub ranks: i32,
    /// The particles' ids (`centers` in the same order), the injections made, and per
    /// particle the time held against a wall, whether captured, and whether its next step
    /// is an Euler step (it entered since the last); empty in runs without `[flow]`.
    #[serde(default)]
    pub ids: Vec<usize>,
    #[serde(default)]
    pub injected: usize,
    #[serde(default)]
    pub held: Vec<f64>,
    #[serde(default)]
    pub captured: Vec<bool>,
    #[serde(default)]
    pub fresh: Vec<bool>,
    /// Particles that entered, left and were captured so far.
    #[serde(default)]
    pub tally: super::runinfo::EventTally,
}

/// `dir/checkpoints`.
fn folder(dir: &Path) -> PathBuf {
    dir.join("checkpoints")
}

/// Steps of the checkpoints in `dir`, ascending.
fn steps_in(dir: &Path) -> Vec<usize> {
    let mut steps: Vec<usize> = std::fs::read_dir(folder(dir))
        .map(|entries| {
            entries
                .filter_map(|e| e.ok())
                .filter_map(|e| {
                    let name = e.file_name().into_string().ok()?;
                    name.strip_prefix("step-")?
                        .strip_suffix(".json")?
                        .parse()
                        .ok()
                })
                .collect()
        })
        .unwrap_or_default();
    steps.sort_unstable();
    steps
}

fn file_of(dir: &Path, step: usize) -> PathBuf {
    folder(dir).join(format!("step-{step:08}.json"))
}

impl Checkpoint {
    /// Write atomically into `dir/checkpoints`, then delete all but the newest [`KEEP`].
    pub fn write(&self, dir: &Path) -> Result<(), OutputError> {
        let f = folder(dir);
        std::fs::create_dir_all(&f).map_err(|source| OutputError::Io { path: f, source })?;
        let json = serde_json::to_vec(self).expect("a checkpoint serialises");
        write_atomic(&file_of(dir, self.step), &json)?;
        let steps = steps_in(dir);
        for &old in &steps[..steps.len().saturating_sub(KEEP)] {
            let _ = std::fs::remove_file(file_of(dir, old));
        }
        Ok(())
    }

    /// The newest checkpoint in `dir`, or None if there is none.
    pub fn newest(dir: &Path) -> Result<Option<Checkpoint>, OutputError> {
        let Some(&step) = steps_in(dir).last() else {
            return Ok(None);
        };
        let path = file_of(dir, step);
        let bytes = std::fs::read(&path).map_err(|source| OutputError::Io {
            path: path.clone(),
            source,
        })?;
        serde_json::from_slice(&bytes)
            .map(Some)
            .map_err(|e| OutputError::Corrupt {
                path,
                message: e.to_string(),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(step: usize) -> Checkpoint {
        Checkpoint {
            step,
            centers: vec![[0.1, 1.0 / 3.0]],
            theta: vec![std::f64::consts::PI],
            velocity: vec![[1e-300, -2.5e-17, 7.0]],
            previous: None,
            magnetic: vec![[0.0; 3]],
            contact: None,
            gap: None,
            min_gap: Some(0.1 + 0.2),
            projections: 3,
            potential: vec![1.0 / 7.0, -0.0, 123456.789e-10],
            earlier_potentials: vec![vec![2.0 / 3.0, 1e-300, -5.5]],
            ranks: 2,
            ids: vec![4],
            injected: 3,
            held: vec![0.1 + 0.2],
            captured: vec![true],
            fresh: vec![false],
            tally: Default::default(),
        }
    }

    #[test]
    fn round_trip_is_exact_and_only_the_newest_two_are_kept() {
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(Checkpoint::newest(dir.path()).unwrap(), None);
        for step in [5, 10, 15] {
            sample(step).write(dir.path()).unwrap();
        }
        let back = Checkpoint::newest(dir.path()).unwrap().unwrap();
        assert_eq!(back, sample(15), "bit-exact round trip");
        assert_eq!(steps_in(dir.path()), vec![10, 15]);
    }
}
