//! Checkpoint and restart (`output.checkpoint_every`, `--restart`): capture the replicated
//! particle state and the magnetic potential after a step, and put them back into a freshly
//! set-up simulation, so the continued run repeats the uninterrupted one.
use super::simulation::Simulation;
use super::writer::Writer;
use super::RunError;
use crate::case::Case;
use crate::output::{Checkpoint, OutputDir};
use crate::petsc::Petsc;

/// Write the checkpoint of step `step` (positions already advanced to step + 1). Collective:
/// the potential is gathered to rank 0, which writes.
pub fn write_checkpoint<'p>(
    petsc: &'p Petsc<'_>,
    sim: &mut Simulation<'p>,
    writer: &mut Writer<'p>,
    out_dir: &OutputDir,
    step: usize,
) -> Result<(), RunError> {
    if let Some(f) = sim.flow.as_mut() {
        f.system.restart_point()?;
    }
    if let Some(u) = sim.particles.unilateral.as_mut() {
        u.restart_point();
    }
    let potential = writer.gather_potential(sim)?;
    let earlier_potentials = writer.gather_earlier_potentials(sim)?;
    if petsc.rank() != 0 {
        return Ok(());
    }
    let p = &sim.particles;
    let finite = |g: f64| g.is_finite().then_some(g);
    let cp = Checkpoint {
        step,
        centers: p.disks.iter().map(|d| d.center).collect(),
        theta: p.theta.clone(),
        velocity: p.velocity.clone(),
        previous: p.kinematics.previous.clone(),
        magnetic: p.magnetic.clone(),
        contact: p.contact,
        gap: finite(p.gap),
        min_gap: finite(p.min_gap),
        projections: p.projections,
        potential,
        earlier_potentials,
        ranks: petsc.size(),
        ids: p.ids.clone(),
        injected: p.injected,
        held: p.held.clone(),
        captured: p.captured.clone(),
        fresh: p.kinematics.fresh.clone(),
        tally: sim.tally,
    };
    Ok(cp.write(&out_dir.path)?)
}

/// Put the checkpoint's state into `sim` (every rank, same checkpoint); true if its particle
/// list differs from the case's (particles came or went), so the coupled system was set up
/// again. Collective then.
pub fn restore<'p>(
    petsc: &'p Petsc<'_>,
    case: &Case,
    sim: &mut Simulation<'p>,
    cp: &Checkpoint,
) -> Result<bool, RunError> {
    let changed = !cp.ids.is_empty() && cp.ids != sim.particles.ids;
    if changed {
        sim.restore_population(petsc, case, &cp.ids, &cp.centers)?;
    }
    sim.tally = cp.tally;
    let p = &mut sim.particles;
    p.injected = cp.injected;
    if !cp.ids.is_empty() {
        (p.held, p.captured) = (cp.held.clone(), cp.captured.clone());
        p.kinematics.fresh = cp.fresh.clone();
    }
    if cp.centers.len() != p.disks.len() || cp.potential.len() != sim.mesh.num_nodes() {
        return Err(RunError::Input(format!(
            "the checkpoint of step {} holds {} particles and {} nodes, the case {} and {}: restart with the case file of that run",
            cp.step,
            cp.centers.len(),
            cp.potential.len(),
            p.disks.len(),
            sim.mesh.num_nodes()
        )));
    }
    for (d, c) in p.disks.iter_mut().zip(&cp.centers) {
        d.center = *c;
    }
    p.theta = cp.theta.clone();
    p.velocity = cp.velocity.clone();
    p.kinematics.previous = cp.previous.clone();
    p.magnetic = cp.magnetic.clone();
    p.contact = cp.contact;
    p.gap = cp.gap.unwrap_or(f64::INFINITY);
    p.min_gap = cp.min_gap.unwrap_or(f64::INFINITY);
    p.projections = cp.projections;
    let dist = &sim.dist;
    let r = dist.rank as usize;
    let owned = &dist.natural_of[dist.offsets[r]..dist.offsets[r + 1]];
    // This rank's owned entries of a nodal field in natural order.
    let mine = |all: &Vec<f64>| -> Vec<f64> { owned.iter().map(|&n| all[n]).collect() };
    let potential = mine(&cp.potential);
    (sim.magnetics).set_potential(|v| v.copy_from_slice(&potential))?;
    let earlier = cp
        .earlier_potentials
        .iter()
        .filter(|a| a.len() == cp.potential.len());
    (sim.magnetics).restore_earlier_potentials(earlier.map(mine).collect())?;
    Ok(changed)
}
