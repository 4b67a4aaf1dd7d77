//! The replicated particle state and the contact laws derived for it (paper §5.1 and
//! Glowinski et al. 2001 for the repulsion; `particles::unilateral` for hard contacts).
use crate::case::Case;
use crate::particles::contact::ContactModel;
use crate::particles::motion::{Kinematics, RigidVelocity};
use crate::particles::unilateral::UnilateralContacts;
use crate::particles::{Disk, DiskBins};

/// What bounds a stable contact stiffness: element size, time step, viscosity, and the
/// domain's extent.
#[derive(Debug, Clone, Copy)]
pub struct ContactScales {
    pub h: f64,
    pub dt: f64,
    pub eta: f64,
    pub extent: f64,
}

/// Replicated state of all particles.
#[derive(Debug, Clone)]
pub struct Particles {
    pub disks: Vec<Disk>,
    /// Rotation angles θ_i.
    pub theta: Vec<f64>,
    /// Rigid velocities (U_x, U_y, ω) of the last solve.
    pub velocity: Vec<RigidVelocity>,
    /// Magnetic force and torque (F_x, F_y, τ) of the last solve.
    pub magnetic: Vec<[f64; 3]>,
    /// Prescribed external force and torque per particle.
    pub external: Vec<[f64; 3]>,
    pub kinematics: Kinematics,
    /// The repulsion, fixed at the first solve (None: not yet derived, or disabled).
    pub contact: Option<ContactModel>,
    /// Smallest gap now and over the run, and how often the overlap projection acted.
    pub gap: f64,
    pub min_gap: f64,
    pub projections: usize,
    /// Hard contacts solved with the flow (`particles::unilateral`); None: repulsion only.
    pub unilateral: Option<UnilateralContacts>,
    /// The mesh's magnetic forces of the last solve, before the near-contact replacement.
    pub resolved_magnetic: Option<Vec<[f64; 3]>>,
    /// Each particle's id: its index in the case's `[[particles]]`, or, for injection k,
    /// the case's particle count + k. Never reused.
    pub ids: Vec<usize>,
    /// Injections made so far.
    pub injected: usize,
    /// Per particle: how long it has been held against a wall, and whether it counts as
    /// captured (`[capture]`).
    pub held: Vec<f64>,
    pub captured: Vec<bool>,
}

impl Particles {
    /// At rest, before the first solve: the case's `disks` (after `projections` moves of the
    /// overlap projection) with its prescribed external loads.
    pub(super) fn new(
        case: &Case,
        disks: Vec<Disk>,
        projections: usize,
        unilateral: Option<UnilateralContacts>,
    ) -> Self {
        let n = disks.len();
        let external = case
            .particles
            .iter()
            .map(|p| [p.force[0], p.force[1], p.torque])
            .collect();
        Particles {
            disks,
            theta: vec![0.0; n],
            velocity: vec![[0.0; 3]; n],
            magnetic: vec![[0.0; 3]; n],
            external,
            kinematics: Kinematics::new(),
            contact: None,
            gap: f64::INFINITY,
            min_gap: f64::INFINITY,
            projections,
            unilateral,
            resolved_magnetic: None,
            ids: (0..n).collect(),
            injected: 0,
            held: vec![0.0; n],
            captured: vec![false; n],
        }
    }

    /// Keep the particles with `keep[i]` and append `added` (disk, id): every per-particle
    /// list follows; an added particle starts at rest with no history.
    pub(super) fn change(&mut self, keep: &[bool], added: Vec<(Disk, usize)>) {
        let mut kept: Vec<Option<usize>> = (0..keep.len()).filter(|&i| keep[i]).map(Some).collect();
        kept.extend(added.iter().map(|_| None));
        fn pick<T: Clone>(v: &[T], kept: &[Option<usize>], new: T) -> Vec<T> {
            kept.iter()
                .map(|k| k.map_or(new.clone(), |i| v[i].clone()))
                .collect()
        }
        let old = |i: &Option<usize>| i.expect("the kept come first");
        let n_kept = kept.len() - added.len();
        let kept_disks = kept[..n_kept].iter().map(|i| self.disks[old(i)]);
        self.disks = kept_disks.chain(added.iter().map(|a| a.0)).collect();
        let kept_ids = kept[..n_kept].iter().map(|i| self.ids[old(i)]);
        self.ids = kept_ids.chain(added.iter().map(|a| a.1)).collect();
        self.theta = pick(&self.theta, &kept, 0.0);
        self.velocity = pick(&self.velocity, &kept, [0.0; 3]);
        self.magnetic = pick(&self.magnetic, &kept, [0.0; 3]);
        self.external = pick(&self.external, &kept, [0.0; 3]);
        self.held = pick(&self.held, &kept, 0.0);
        self.captured = pick(&self.captured, &kept, false);
        self.resolved_magnetic = None;
        self.kinematics.reindex(&kept);
    }

    /// The magnetic part of particle i's load on its rigid-body rows: its whole magnetic force
    /// with `rigid_magnetic`; else, where the near-contact forces replaced the mesh's (which
    /// act through the body force of eq. 33), the difference; else nothing.
    pub(super) fn magnetic_load(&self, i: usize, rigid_magnetic: bool) -> [f64; 3] {
        let m = self.magnetic[i];
        match (rigid_magnetic, &self.resolved_magnetic) {
            (true, _) => m,
            (false, Some(r)) => std::array::from_fn(|c| m[c] - r[i][c]),
            (false, None) => [0.0; 3],
        }
    }

    /// The prescribed external loads plus the soft repulsion's forces. The repulsion is
    /// derived at the first solve from the magnetic forces, unless contacts are off or hard.
    /// The mesh's magnetic forces act through the body force of eq. (33): where the
    /// near-contact forces replaced them, the loads carry the difference. With
    /// `rigid_magnetic` the loads carry the whole magnetic force and torque instead.
    pub(super) fn loads(
        &mut self,
        spec: &crate::case::ContactSpec,
        scales: &ContactScales,
        bins: &DiskBins,
        walls: &crate::particles::Walls,
        rigid_magnetic: bool,
    ) -> Vec<[f64; 3]> {
        if self.contact.is_none() && !spec.disabled && self.unilateral.is_none() {
            let model = derive_contact(spec, &self.disks, &self.magnetic, scales);
            tracing::info!(contact = ?model, "contact repulsion (Glowinski et al. 2001)");
            self.contact = Some(model);
        }
        let mut loads = self.external.clone();
        if let Some(model) = &self.contact {
            for (l, c) in loads.iter_mut().zip(model.forces(&self.disks, bins, walls)) {
                l[0] += c[0];
                l[1] += c[1];
            }
        }
        for (i, l) in loads.iter_mut().enumerate() {
            let m = self.magnetic_load(i, rigid_magnetic);
            (0..3).for_each(|c| l[c] += m[c]);
        }
        loads
    }
}

/// The repulsion's range ρ and strength F0 (force at zero gap), unless the case sets them:
/// ρ = min(h/2, a/4); F0 = the largest magnetic force at t = 0, capped by the explicit stability
/// limit of the time step. The law F0 ((ρ - g)/ρ)² has stiffness 2F0/ρ at contact; an
/// explicit step of a particle with mobility M is stable if dt M 2F0/ρ < 1. M is bounded by a
/// 2-D disk's mobility in a cavity of the domain's extent L, ln(L/a)/(2π η). Without the cap,
/// a stiff repulsion makes touching particles oscillate under the explicit step.
pub(super) fn derive_contact(
    spec: &crate::case::ContactSpec,
    disks: &[Disk],
    magnetic: &[[f64; 3]],
    scales: &ContactScales,
) -> ContactModel {
    let ContactScales { h, dt, eta, extent } = *scales;
    let a_min = disks.iter().map(|d| d.radius).fold(f64::INFINITY, f64::min);
    let f_max = magnetic
        .iter()
        .map(|f| f[0].hypot(f[1]))
        .fold(0.0, f64::max);
    let range = contact_range(spec, h, disks);
    let mobility = (extent / a_min).ln().max(1.0) / (2.0 * std::f64::consts::PI * eta);
    let stable = range / (2.0 * dt * mobility);
    ContactModel {
        range,
        strength: spec.strength.unwrap_or(f_max.min(stable).max(1e-12)),
    }
}

/// The default contact range ρ = min(h/2, a_min/4), or the case's.
pub(super) fn contact_range(spec: &crate::case::ContactSpec, h: f64, disks: &[Disk]) -> f64 {
    let a_min = disks.iter().map(|d| d.radius).fold(f64::INFINITY, f64::min);
    spec.range.unwrap_or((0.5 * h).min(0.25 * a_min))
}

/// `contact.min_gap`, by default the range ρ (0 without particles).
pub(super) fn hard_gap(spec: &crate::case::ContactSpec, h: f64, disks: &[Disk]) -> f64 {
    match disks.is_empty() {
        true => 0.0,
        false => spec
            .min_gap
            .unwrap_or_else(|| contact_range(spec, h, disks)),
    }
}

/// Largest extent of the domain (rectangle: longer side; circle: diameter).
pub(super) fn domain_extent(d: &crate::case::Domain) -> f64 {
    match d {
        crate::case::Domain::Rectangle { x, y } => (x[1] - x[0]).max(y[1] - y[0]),
        crate::case::Domain::Circle { radius, .. } => 2.0 * radius,
    }
}
