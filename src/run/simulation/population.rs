//! Particles that come and go (channels, `[flow]`): at the start of each step, the ones whose
//! centre has crossed an outflow leave, the ones a wall has held for `capture.hold_time` are
//! captured (and removed if `capture.remove`), and the injections now due enter through the
//! inflow. A changed list rebuilds the coupled system's layout (its rigid-ring block), which
//! costs one set-up, not a refactorisation per step.
use super::{new_flow, Simulation};
use crate::case::{Case, Injection, SideName};
use crate::particles::unilateral::UnilateralContacts;
use crate::particles::Disk;
use crate::petsc::Petsc;
use crate::run::RunError;

/// What happened to a particle (`events.csv`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventKind {
    Entered,
    Left,
    Captured,
}

impl EventKind {
    pub fn name(self) -> &'static str {
        match self {
            EventKind::Entered => "entered",
            EventKind::Left => "left",
            EventKind::Captured => "captured",
        }
    }
}

/// The events of one update, and whether the particle list (and so the layout) changed.
pub struct PopulationUpdate {
    pub events: Vec<Event>,
    pub changed: bool,
}

/// One event at step `step` (time `t`), where particle `id` was.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Event {
    pub step: usize,
    pub t: f64,
    pub id: usize,
    pub kind: EventKind,
    pub at: [f64; 2],
}

impl<'p> Simulation<'p> {
    /// Update the particle list at the start of step `step` (time `t`, step `dt`); returns
    /// this step's events. Replicated: every rank takes the same decisions. Collective when
    /// the list changes (the coupled system is set up again).
    pub fn update_population(
        &mut self,
        petsc: &'p Petsc<'_>,
        case: &Case,
        step: usize,
        t: f64,
    ) -> Result<PopulationUpdate, RunError> {
        let mut events = Vec::new();
        let keep = self.departures(case, step, t, &mut events);
        let added = self.arrivals(case, &keep, step, t, &mut events);
        for e in &events {
            let count = match e.kind {
                EventKind::Entered => &mut self.tally.entered,
                EventKind::Left => &mut self.tally.left,
                EventKind::Captured => &mut self.tally.captured,
            };
            *count += 1;
        }
        let changed = !(keep.iter().all(|&k| k) && added.is_empty());
        if changed {
            self.particles.change(&keep, added);
            self.rebuild_flow(petsc, case)?;
            self.record_gap();
        }
        Ok(PopulationUpdate { events, changed })
    }

    /// Which particles stay: not across an outflow, not captured and removed.
    fn departures(
        &mut self,
        case: &Case,
        step: usize,
        t: f64,
        events: &mut Vec<Event>,
    ) -> Vec<bool> {
        let p = &mut self.particles;
        let mut keep = vec![true; p.disks.len()];
        let event = |i: usize, kind, p: &crate::run::particles::Particles| Event {
            step,
            t,
            id: p.ids[i],
            kind,
            at: p.disks[i].center,
        };
        for i in 0..p.disks.len() {
            if self.walls.beyond_open_side(p.disks[i].center).is_some() {
                events.push(event(i, EventKind::Left, p));
                keep[i] = false;
                continue;
            }
            let Some(capture) = &case.capture else {
                continue;
            };
            // Held: within min_gap of a wall (to 1 %, the projection's own margin).
            let held = self.walls.gap(&p.disks[i]).0 <= 1.01 * self.hard_gap + 1e-12;
            p.held[i] = if held && step > 0 {
                p.held[i] + case.time.dt
            } else {
                0.0
            };
            if p.held[i] >= capture.hold_time * (1.0 - 1e-9) && !p.captured[i] {
                p.captured[i] = true;
                events.push(event(i, EventKind::Captured, p));
                keep[i] = !capture.remove;
            }
        }
        keep
    }

    /// The injections due by `t` that fit: placed on the inlet, clear of every staying
    /// particle by twice `contact.min_gap`; one that does not fit waits for a later step.
    fn arrivals(
        &mut self,
        case: &Case,
        keep: &[bool],
        step: usize,
        t: f64,
        events: &mut Vec<Event>,
    ) -> Vec<(Disk, usize)> {
        let Some(inj) = &case.injection else {
            return Vec::new();
        };
        let p = &mut self.particles;
        let mut present: Vec<Disk> = (0..keep.len())
            .filter(|&i| keep[i])
            .map(|i| p.disks[i])
            .collect();
        let mut added = Vec::new();
        let tol = 1e-9 * case.time.dt;
        while let Some(tk) = inj.time(p.injected).filter(|&tk| tk <= t + tol) {
            let disk = injected_disk(case, inj, p.injected, self.hard_gap, self.mesh.h);
            let clear = 2.0 * self.hard_gap;
            if overlaps(&present, &disk, clear) {
                tracing::debug!(
                    injection = p.injected,
                    due = tk,
                    "inlet occupied: injection waits"
                );
                break;
            }
            let id = case.particles.len() + p.injected;
            events.push(Event {
                step,
                t,
                id,
                kind: EventKind::Entered,
                at: disk.center,
            });
            present.push(disk);
            added.push((disk, id));
            p.injected += 1;
        }
        added
    }

    /// The particle list of a checkpoint: particle `ids[i]` at `centers[i]` (a case
    /// particle, or an injected one); its other state is set by the caller. Collective.
    pub fn restore_population(
        &mut self,
        petsc: &'p Petsc<'_>,
        case: &Case,
        ids: &[usize],
        centers: &[[f64; 2]],
    ) -> Result<(), RunError> {
        let listed = case.particles.len();
        let spec = |id: usize, c: [f64; 2]| match (id < listed, &case.injection) {
            (true, _) => crate::case::ParticleSpec {
                center: c,
                ..case.particles[id].clone()
            },
            (false, Some(inj)) => inj.particle(c),
            (false, None) => unreachable!("an id past the case's particles is an injection"),
        };
        let specs: Vec<crate::case::ParticleSpec> = (ids.iter().zip(centers))
            .map(|(&id, &c)| spec(id, c))
            .collect();
        let added = (specs.iter().zip(ids))
            .map(|(s, &id)| (crate::run::disk(s), id))
            .collect();
        let p = &mut self.particles;
        p.change(&vec![false; p.disks.len()], added);
        p.external = (specs.iter())
            .map(|s| [s.force[0], s.force[1], s.torque])
            .collect();
        self.rebuild_flow(petsc, case)
    }

    /// Set the coupled system up again for the changed particle list (collective).
    fn rebuild_flow(&mut self, petsc: &'p Petsc<'_>, case: &Case) -> Result<(), RunError> {
        if let Some(old) = self.flow.take() {
            // Free the old system first, keeping its work counts.
            self.retired = self.retired.plus(old.system.stats());
        }
        let disks = &self.particles.disks;
        let flow = new_flow(
            petsc,
            case,
            &self.mesh,
            &self.dist,
            None,
            disks,
            &self.shared,
        )?;
        self.particles.unilateral =
            (flow.dofs.contact_slots > 0).then(|| UnilateralContacts::new(self.hard_gap));
        self.flow = Some(flow);
        self.stability = Default::default();
        Ok(())
    }
}

/// The disk of injection `k`: on the inflow side, a radius plus a clearance of
/// max(2 min_gap, h) in from it, across the band at the hashed fraction.
fn injected_disk(case: &Case, inj: &Injection, k: usize, gap: f64, h: f64) -> Disk {
    let crate::case::Domain::Rectangle { x, y } = case.domain else {
        unreachable!("injection needs a rectangle (validated)");
    };
    let side = (case.flow.inflows().next()).expect("injection needs an inflow (validated)");
    let s = inj.band[0] + inj.fraction(k) * (inj.band[1] - inj.band[0]);
    let inset = inj.radius + (2.0 * gap).max(h);
    let center = match side {
        SideName::Left => [x[0] + inset, s],
        SideName::Right => [x[1] - inset, s],
        SideName::Bottom => [s, y[0] + inset],
        SideName::Top => [s, y[1] - inset],
    };
    crate::run::disk(&inj.particle(center))
}

/// True if `disk` comes closer than `clear` to any of `present` (O(N) per injection).
fn overlaps(present: &[Disk], disk: &Disk, clear: f64) -> bool {
    let gap = |d: &Disk| {
        let r = [d.center[0] - disk.center[0], d.center[1] - disk.center[1]];
        r[0].hypot(r[1]) - d.radius - disk.radius
    };
    present.iter().any(|d| gap(d) < clear)
}
