//! Wall time per phase of a run, each phase also a PETSc log stage so `-log_view` splits the
//! time the same way.
use crate::petsc::log::Stage;
use crate::petsc::Result;
use mpi::collective::SystemOperation;
use mpi::traits::*;
use std::collections::BTreeMap;
use std::time::Instant;

/// Phase names, in the order of a time step.
pub const PHASES: [&str; 9] = [
    "mesh",
    "partition",
    "population",
    "magnetic_assembly",
    "magnetic_solve",
    "stokes_assembly",
    "stokes_solve",
    "particles",
    "output",
];

/// Accumulated seconds per phase on this rank.
pub struct Phases {
    stages: BTreeMap<&'static str, (Stage, f64)>,
}

impl Phases {
    /// Register one PETSc log stage per phase (collective, once per run).
    pub fn register() -> Result<Phases> {
        let mut stages = BTreeMap::new();
        for name in PHASES {
            stages.insert(name, (Stage::register(name)?, 0.0));
        }
        Ok(Phases { stages })
    }

    /// Run `f` inside phase `name`, adding its wall time.
    pub fn time<R>(&mut self, name: &'static str, f: impl FnOnce() -> R) -> R {
        let entry = self.stages.get_mut(name).expect("phase registered");
        let guard = entry.0.enter().ok();
        let start = Instant::now();
        let r = f();
        entry.1 += start.elapsed().as_secs_f64();
        drop(guard);
        r
    }

    /// Seconds per phase, maximum over ranks (collective).
    pub fn max_over_ranks<C: Communicator>(&self, comm: &C) -> BTreeMap<String, f64> {
        let local: Vec<f64> = self.stages.values().map(|s| s.1).collect();
        let mut max = vec![0.0; local.len()];
        comm.all_reduce_into(&local[..], &mut max[..], SystemOperation::max());
        self.stages
            .keys()
            .zip(max)
            .map(|(k, v)| (k.to_string(), v))
            .collect()
    }
}
