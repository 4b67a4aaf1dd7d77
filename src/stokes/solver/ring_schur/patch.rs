//! Patch preconditioner for the rigid-ring Schur complement S = C K⁻¹ Cᵀ (`solver::ring_schur`).
//!
//! Why: S is a first-kind (single-layer-like) operator. Its mesh-scale part depends on where
//! each collocation point sits in its cell, and touching particles couple through it strongly.
//! A rotation-averaged block per particle misses both, and its CG iterations grew under
//! refinement and in touching chains (tried and dropped). Here the particles are grouped into clusters (gaps below one mean
//! radius, and particles in contact), and each cluster gets the coupled Stokes problem of eqs.
//! 33–35 restricted to a patch of cells within `margin` radii of its particles, with no-slip on
//! the patch boundary, and the cluster's hard-contact rows H (`discrete::contact_rows`):
//!
//! ```text
//! [ K_p  C_pᵀ  0    0  ] [u]   [ 0  ]
//! [ C_p  0    -G    0  ] [λ] = [-r_λ]      ⇒  (λ, μ): the reduced patch problem
//! [ 0   -Gᵀ    0   -Hᵀ ] [W]   [ 0  ]          [S_p 0; 0 0] + Bᵀ W = r on B (λ, μ) = 0
//! [ 0    0    -H    0  ] [μ]   [-r_μ]
//! ```
//!
//! Its Schur complement has the near field of S exactly (the same cells, the same points);
//! what it misses, the far field beyond the patch, is smooth on the rings, so the preconditioned
//! spectrum has a few outliers per cluster and no mesh-scale ones. Each patch is factorised
//! (MUMPS LDLᵀ, options prefix `stokes_patch_`) once per step on the last rank, which holds
//! the multipliers.
use crate::fem::geometry::for_each_point;
use crate::fem::stokes::{StokesElement, NP, NU};
use crate::mesh::Mesh;
use crate::particles::groups::Groups;
use crate::particles::unilateral::ContactConstraint;
use crate::particles::{Disk, DiskBins};
use crate::petsc::{Ksp, KspDefaults, Matrix, Petsc, Result, Vector};
use crate::stokes::StepContext;
use std::collections::HashMap;

/// Options prefix of the patch solves.
pub const PATCH_PREFIX: &str = "stokes_patch_";

/// Default patch width beyond each particle, in radii.
pub const DEFAULT_MARGIN: f64 = 2.0;

/// Particles whose gap is below this many mean radii share a patch (their near fields couple).
const CLUSTER_GAP: f64 = 1.0;

/// Default patch solver: one MUMPS LDLᵀ per patch.
pub fn patch_defaults() -> KspDefaults {
    KspDefaults {
        ksp_type: "preonly",
        pc_type: "cholesky",
        rtol: 1e-12,
        atol: 1e-50,
        max_it: 1,
        factor_solver: Some("mumps"),
    }
}

/// A patch without contacts is kept for later steps while its cluster and active points stay
/// the same and no point has moved more than this fraction of h since it was factorised (CG
/// needs only a fixed SPD preconditioner). Larger moves let the kept patch drift from S and the iterations grow; a
/// slow particle keeps its patch for several steps.
const REUSE_SHIFT: f64 = 0.02;

/// One factorised patch problem.
struct Patch<'p> {
    /// The cluster's particles.
    cluster: Vec<usize>,
    /// Positions x_k = X_i + r_k of the active points when the patch was factorised.
    built_at: Vec<[f64; 2]>,
    /// Global point indices j of the patch's active points, in local λ order.
    points: Vec<usize>,
    /// First λ row of the local system (after velocities and pressures).
    lam0: usize,
    /// The cluster's active contacts (indices into the step's contact list), and the local
    /// row of the first one's force (after λ and W).
    contacts: Vec<usize>,
    mu0: usize,
    ksp: Ksp<'p>,
    _matrix: Matrix<'p>,
    rhs: Vector<'p>,
    sol: Vector<'p>,
}

/// The patches of one step (empty on ranks other than the last).
pub struct RingPatches<'p> {
    patches: Vec<Patch<'p>>,
    spec: PatchSpec,
    /// Multipliers λ of the step (2 per point); the contact forces follow them.
    lambda_len: usize,
    /// Local system sizes of the last step (largest), for the log.
    pub largest: usize,
    /// Patches factorised and patches kept from an earlier step, over the run.
    pub factorised: usize,
    pub reused: usize,
}

/// Group particles whose gap is below `CLUSTER_GAP` mean radii (union–find over the pairs
/// that `bins` finds near each disk), and particles in contact.
fn clusters(disks: &[Disk], bins: &DiskBins, contacts: &[ContactConstraint]) -> Vec<Vec<usize>> {
    let mut groups = Groups::new(disks.len());
    let largest = disks.iter().map(|d| d.radius).fold(0.0, f64::max);
    for (i, a) in disks.iter().enumerate() {
        // Boundaries of the partners within a_i + gap of X_i, gap ≤ CLUSTER_GAP (a_i + a_max)/2.
        let reach = a.radius + 0.5 * CLUSTER_GAP * (a.radius + largest);
        bins.for_each_near(a.center, reach, |j| {
            let b = &disks[j];
            let d = (a.center[0] - b.center[0]).hypot(a.center[1] - b.center[1]);
            if j > i && d - a.radius - b.radius < CLUSTER_GAP * 0.5 * (a.radius + b.radius) {
                groups.join(i, j);
            }
        });
    }
    groups.join_pairs(contacts.iter().map(|c| (c.i, c.j)));
    groups.members()
}

/// The local system of one patch, as (row, column, value) triplets in local numbering:
/// free velocities (2 per node, interleaved), pressures, λ (2 per active point), W (3 per
/// particle), μ (1 per contact).
struct LocalSystem {
    size: usize,
    triplets: Vec<(usize, usize, f64)>,
    points: Vec<usize>,
    lam0: usize,
    /// The cluster's contacts: index in the step's list, and the constraint.
    contacts: Vec<(usize, ContactConstraint)>,
}

impl LocalSystem {
    /// Row of the first contact force: after λ and the W of `particles` particles.
    fn mu0(&self, particles: usize) -> usize {
        self.lam0 + 2 * self.points.len() + 3 * particles
    }

    fn add_sym(&mut self, i: usize, j: usize, v: f64) {
        self.triplets.push((i, j, v));
        self.triplets.push((j, i, v));
    }

    /// Compressed rows with duplicates summed (row pointers, columns, values).
    fn csr(mut self) -> (Vec<usize>, Vec<i32>, Vec<f64>) {
        self.triplets.sort_unstable_by_key(|t| (t.0, t.1));
        let mut ptr = vec![0usize; self.size + 1];
        let (mut cols, mut vals): (Vec<i32>, Vec<f64>) = (Vec::new(), Vec::new());
        let mut last = (usize::MAX, usize::MAX);
        for (r, c, v) in self.triplets {
            if (r, c) == last {
                *vals.last_mut().expect("a previous entry") += v;
                continue;
            }
            last = (r, c);
            ptr[r + 1] += 1;
            cols.push(c as i32);
            vals.push(v);
        }
        for r in 0..self.size {
            ptr[r + 1] += ptr[r];
        }
        (ptr, cols, vals)
    }
}

/// Cells of the patch of `cluster`: centres within max((1 + margin) a_i, a_i + 3h) of each
/// particle's centre; sorted, without repeats.
fn patch_cells(scene: &StepContext, cluster: &[usize], margin: f64) -> Vec<usize> {
    let h = scene.mesh.h;
    let mut cells = Vec::new();
    for &i in cluster {
        let a = scene.disks[i].radius;
        let reach = ((1.0 + margin) * a).max(a + 3.0 * h);
        let centre = scene.disks[i].center;
        scene
            .locator
            .cells_near(scene.mesh, centre, reach, &mut cells);
    }
    cells.sort_unstable();
    cells.dedup();
    cells
}

/// Local numbers of a patch's unknowns.
struct Numbering {
    /// Free velocity node → its x row (y is the next).
    vel: HashMap<usize, usize>,
    /// Global pressure → its row.
    pres: HashMap<i32, usize>,
}

/// Local numbers of the free velocity nodes (not on the wall, all cells around them in the
/// patch: nodes on the patch boundary carry no-slip) and of the pressures.
fn number_unknowns(
    scene: &StepContext,
    node_cells: &(Vec<usize>, Vec<usize>),
    cells: &[usize],
) -> Numbering {
    let (ptr, around) = node_cells;
    let mut vel = HashMap::new();
    for &c in cells {
        for &n in &scene.mesh.cells[c] {
            if scene.dofs.boundary.prescribed[n] || vel.contains_key(&n) {
                continue;
            }
            let inside = around[ptr[n]..ptr[n + 1]]
                .iter()
                .all(|k| cells.binary_search(k).is_ok());
            if inside {
                vel.insert(n, 2 * vel.len());
            }
        }
    }
    let base = 2 * vel.len();
    let mut pres = HashMap::new();
    for &c in cells {
        for g in scene.dofs.cell_pressure(c, &scene.mesh.cells[c]) {
            let next = base + pres.len();
            pres.entry(g).or_insert(next);
        }
    }
    Numbering { vel, pres }
}

/// [K_p] of the patch: the element blocks of eqs. 33–34 on free unknowns, one pressure pinned
/// (the global pin if it lies in the patch: the patch's pressure is otherwise free up to a
/// constant, since every patch boundary velocity is zero).
fn add_fluid(
    sys: &mut LocalSystem,
    scene: &StepContext,
    cells: &[usize],
    numbering: &Numbering,
    eta: f64,
) {
    let (vel, pres) = (&numbering.vel, &numbering.pres);
    let pin = pres
        .iter()
        .filter(|(g, _)| scene.dofs.is_pinned(**g))
        .map(|(_, &l)| l)
        .next()
        .unwrap_or_else(|| *pres.values().min().expect("a patch has pressures"));
    for &c in cells {
        let cell = scene.mesh.cells[c];
        let coords = cell.map(|n| scene.mesh.nodes[n]);
        let mut e = StokesElement::zero();
        for_each_point(&coords, 1, |p| {
            e.add_point(p, eta, scene.dofs.boundary.form)
        });
        let mut idx = [None; NU + NP];
        for (a, n) in cell.iter().enumerate() {
            if let Some(&l) = vel.get(n) {
                idx[2 * a] = Some(l);
                idx[2 * a + 1] = Some(l + 1);
            }
        }
        for (q, g) in scene.dofs.cell_pressure(c, &cell).into_iter().enumerate() {
            idx[NU + q] = pres.get(&g).copied().filter(|&l| l != pin);
        }
        for i in 0..NU {
            let Some(li) = idx[i] else { continue };
            for j in 0..NU {
                if let Some(lj) = idx[j] {
                    sys.triplets.push((li, lj, e.a[i][j]));
                }
            }
            for q in 0..NP {
                if let Some(lq) = idx[NU + q] {
                    sys.add_sym(li, lq, e.b[q][i]);
                }
            }
        }
    }
    sys.triplets.push((pin, pin, 1.0));
}

/// C_p and G of the cluster's active points (rows as in the monolithic `matrix::set_ring`), and the
/// explicit zero diagonals of every non-velocity row that MUMPS's LDLᵀ pivots on.
fn add_rings(
    sys: &mut LocalSystem,
    scene: &StepContext,
    cluster: &[usize],
    vel: &HashMap<usize, usize>,
    first_pressure: usize,
) {
    let w0 = sys.lam0 + 2 * sys.points.len();
    let slot: HashMap<usize, usize> = cluster.iter().enumerate().map(|(q, &i)| (i, q)).collect();
    let points = std::mem::take(&mut sys.points);
    for (l, &j) in points.iter().enumerate() {
        let p = &scene.points[j];
        let q = slot[&p.particle];
        let lam = sys.lam0 + 2 * l;
        for (a, n) in scene.mesh.cells[p.cell].iter().enumerate() {
            if let Some(&v) = vel.get(n) {
                sys.add_sym(lam, v, p.n[a]);
                sys.add_sym(lam + 1, v + 1, p.n[a]);
            }
        }
        let w = w0 + 3 * q;
        sys.add_sym(lam, w, -1.0);
        sys.add_sym(lam + 1, w + 1, -1.0);
        sys.add_sym(lam, w + 2, p.r[1]);
        sys.add_sym(lam + 1, w + 2, -p.r[0]);
    }
    sys.points = points;
    // Contact rows as in `discrete::contact_rows`: -n·U_i + n·U_j, and the force ∓μ n.
    let mu0 = sys.mu0(cluster.len());
    let contacts = std::mem::take(&mut sys.contacts);
    for (l, (_, c)) in contacts.iter().enumerate() {
        for (p, sign) in std::iter::once((c.i, -1.0)).chain(c.j.map(|j| (j, 1.0))) {
            let w = w0 + 3 * slot[&p];
            sys.add_sym(mu0 + l, w, sign * c.n[0]);
            sys.add_sym(mu0 + l, w + 1, sign * c.n[1]);
        }
    }
    sys.contacts = contacts;
    for r in first_pressure..sys.size {
        sys.triplets.push((r, r, 0.0));
    }
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Current positions x_k = X_i + r_k of `points`.
fn positions(scene: &StepContext, points: &[usize]) -> Vec<[f64; 2]> {
    points.iter().map(|&j| scene.point_position(j)).collect()
}

/// What every patch of a run shares.
struct PatchSpec {
    /// Cells around each node (`Mesh::node_cells`), computed once.
    node_cells: (Vec<usize>, Vec<usize>),
    /// Viscosity η of the fluid operator.
    eta: f64,
    /// Patch width beyond each particle, in radii.
    margin: f64,
}

/// The local system of one cluster's patch (cells, numbering, K_p, C_p, G, H).
fn local_system(
    spec: &PatchSpec,
    scene: &StepContext,
    cluster: &[usize],
    points: Vec<usize>,
    contacts: Vec<(usize, ContactConstraint)>,
) -> LocalSystem {
    let cells = patch_cells(scene, cluster, spec.margin);
    let numbering = number_unknowns(scene, &spec.node_cells, &cells);
    let first_pressure = 2 * numbering.vel.len();
    let lam0 = first_pressure + numbering.pres.len();
    let mut sys = LocalSystem {
        size: lam0 + 2 * points.len() + 3 * cluster.len() + contacts.len(),
        triplets: Vec::new(),
        points,
        lam0,
        contacts,
    };
    add_fluid(&mut sys, scene, &cells, &numbering, spec.eta);
    add_rings(&mut sys, scene, cluster, &numbering.vel, first_pressure);
    sys
}

impl<'p> RingPatches<'p> {
    /// The mesh-fixed part (node–cell adjacency) for viscosity `eta`; patches come with
    /// `update`.
    pub fn new(mesh: &Mesh, eta: f64, margin: f64) -> Self {
        RingPatches {
            patches: Vec::new(),
            lambda_len: 0,
            spec: PatchSpec {
                node_cells: mesh.node_cells(),
                eta,
                margin,
            },
            largest: 0,
            factorised: 0,
            reused: 0,
        }
    }

    /// Build and factorise this step's patches for the active `contacts` (call on the rank
    /// that holds λ only).
    pub fn update(
        &mut self,
        petsc: &'p Petsc<'_>,
        scene: &StepContext,
        contacts: &[ContactConstraint],
    ) -> Result<()> {
        let mut old = std::mem::take(&mut self.patches);
        self.largest = 0;
        self.lambda_len = 2 * scene.points.len();
        let mut of_particle: Vec<Vec<usize>> = vec![Vec::new(); scene.disks.len()];
        for (j, p) in scene.points.iter().enumerate() {
            if p.active {
                of_particle[p.particle].push(j);
            }
        }
        let limit = REUSE_SHIFT * scene.mesh.h;
        for cluster in clusters(scene.disks, scene.bins, contacts) {
            let points: Vec<usize> = cluster
                .iter()
                .flat_map(|&i| of_particle[i].clone())
                .collect();
            let held: Vec<(usize, ContactConstraint)> = (contacts.iter().copied().enumerate())
                .filter(|(_, c)| cluster.binary_search(&c.i).is_ok())
                .collect();
            let at = positions(scene, &points);
            // A patch with contacts is not kept: their normals and slots change every step.
            let keep = old.iter().position(|p| {
                p.cluster == cluster
                    && p.points == points
                    && p.contacts.is_empty()
                    && held.is_empty()
                    && p.built_at
                        .iter()
                        .zip(&at)
                        .all(|(a, b)| dist(*a, *b) < limit)
            });
            if let Some(k) = keep {
                self.patches.push(old.swap_remove(k));
                self.reused += 1;
                continue;
            }
            let sys = local_system(&self.spec, scene, &cluster, points, held);
            self.largest = self.largest.max(sys.size);
            self.patches
                .push(Patch::factorise(petsc, sys, cluster, at)?);
            self.factorised += 1;
        }
        tracing::debug!(
            patches = self.patches.len(),
            largest = self.largest,
            factorised = self.factorised,
            reused = self.reused,
            "ring-Schur patches"
        );
        Ok(())
    }

    /// y = (block-diagonal over clusters) inverse of the patch's reduced operator, applied
    /// to x = (λ, μ) on the constraint-free subspace; entries of points in no patch
    /// (inactive) are left zero.
    pub fn apply(&mut self, x: &[f64], y: &mut [f64]) -> Result<()> {
        y.fill(0.0);
        let nl = self.lambda_len;
        for p in &mut self.patches {
            let (lam0, pts, mu0, held) = (p.lam0, &p.points, p.mu0, &p.contacts);
            p.rhs.write(|v| {
                v.fill(0.0);
                for (l, &j) in pts.iter().enumerate() {
                    v[lam0 + 2 * l] = -x[2 * j];
                    v[lam0 + 2 * l + 1] = -x[2 * j + 1];
                }
                for (l, &c) in held.iter().enumerate() {
                    v[mu0 + l] = -x[nl + c];
                }
            })?;
            p.ksp.solve(&p.rhs, &mut p.sol)?;
            p.sol.read(|v| {
                for (l, &j) in pts.iter().enumerate() {
                    y[2 * j] = v[lam0 + 2 * l];
                    y[2 * j + 1] = v[lam0 + 2 * l + 1];
                }
                for (l, &c) in held.iter().enumerate() {
                    y[nl + c] = v[mu0 + l];
                }
            })?;
        }
        Ok(())
    }

    /// Drop the kept patches (the next `update` factorises every patch anew).
    pub fn forget(&mut self) {
        self.patches.clear();
    }

    /// Number of patches (clusters) of the last step.
    pub fn len(&self) -> usize {
        self.patches.len()
    }

    pub fn is_empty(&self) -> bool {
        self.patches.is_empty()
    }
}

impl<'p> Patch<'p> {
    fn factorise(
        petsc: &'p Petsc<'_>,
        sys: LocalSystem,
        cluster: Vec<usize>,
        built_at: Vec<[f64; 2]>,
    ) -> Result<Self> {
        let (points, lam0, size) = (sys.points.clone(), sys.lam0, sys.size);
        let contacts: Vec<usize> = sys.contacts.iter().map(|c| c.0).collect();
        let mu0 = sys.mu0(cluster.len());
        let (ptr, cols, vals) = sys.csr();
        let matrix = Matrix::seq_csr(petsc, &ptr, &cols, &vals)?;
        let ksp = Ksp::new_local(petsc, PATCH_PREFIX, &patch_defaults())?;
        ksp.set_operator(&matrix)?;
        Ok(Patch {
            cluster,
            built_at,
            points,
            lam0,
            contacts,
            mu0,
            ksp,
            _matrix: matrix,
            rhs: Vector::seq(petsc, size)?,
            sol: Vector::seq(petsc, size)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clusters_join_near_particles_only() {
        // Gaps: 0 → 1 is 0.5a (joined), 1 → 2 is 3a (apart).
        // 3 → 4: radii 1 and 0.5, gap 0.7 < 0.75 (joined).
        let disk = |x: f64, radius: f64| Disk {
            center: [x, 0.0],
            radius,
            mu_r: 2.0,
            law: crate::particles::Law::Linear,
        };
        let disks = [
            disk(0.0, 1.0),
            disk(2.5, 1.0),
            disk(7.5, 1.0),
            disk(12.0, 1.0),
            disk(13.7, 0.5),
        ];
        let groups = clusters(&disks, &DiskBins::new(&disks), &[]);
        assert_eq!(groups, vec![vec![0, 1], vec![2], vec![3, 4]]);
    }

    #[test]
    fn csr_sums_repeated_entries_and_keeps_rows_sorted() {
        let sys = LocalSystem {
            size: 3,
            triplets: vec![
                (2, 0, 1.0),
                (0, 1, 2.0),
                (0, 1, 0.5),
                (1, 1, 4.0),
                (0, 0, 3.0),
            ],
            points: Vec::new(),
            lam0: 0,
            contacts: Vec::new(),
        };
        let (ptr, cols, vals) = sys.csr();
        assert_eq!(ptr, vec![0, 2, 3, 4]);
        assert_eq!(cols, vec![0, 1, 1, 0]);
        assert_eq!(vals, vec![3.0, 2.5, 4.0, 1.0]);
    }
}
