//! Hard cases (issue: hard cases). Each run must complete with finite values, no overlap,
//! particles inside the domain and the force balance satisfied to a stated tolerance:
//! 1. permeability contrast mu_r = 10, 100, 1000: the magnetic solve converges in a bounded
//!    number of iterations and the magnetic force converges under refinement (a single
//!    particle beside a wire, and the exact wire benchmark);
//! 2. near contact: two particles at gap 0.02 a, one particle at gap 0.05 a from the wall
//!    (force balance: the rigid-body rows Σλ = -F_contact to 1e-9 F0 and the power balance
//!    with the contact power to 1e-8; the contour drag F_h is printed, not asserted, because
//!    its cut-off reaches the wall and splits the narrow gap there);
//! 3. a particle straddling the METIS partition with its collocation points on mesh lines and
//!    nodes: 1 and 2 ranks agree;
//! 4. a time step beyond the explicit stability limit stops with exit code 3 and keeps the
//!    steps before it;
//! 5. a diverged solve (magnetic, Stokes, and a ring-Schur solve that fails only at step 1);
//! 6. (ignored, `scripts/verify-hard`) the coarse 17-particle chain for 2000 steps.
mod common;
use common::f64s;
use std::path::Path;
use std::process::Output;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn num(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// `[1.234e-5, ...]` with `digits` after the point.
fn sci(v: &[f64], digits: usize) -> String {
    let items: Vec<String> = v.iter().map(|x| format!("{x:.digits$e}")).collect();
    format!("[{}]", items.join(", "))
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `magsim-mpi case --output out --force [--steps N] [-- petsc...]` on `ranks` ranks.
fn launch(ranks: usize, case: &Path, out: &Path, steps: Option<usize>, petsc: &[&str]) -> Output {
    let mut cmd = common::magsim(ranks);
    cmd.arg(case).arg("--output").arg(out).arg("--force");
    if let Some(n) = steps {
        cmd.args(["--steps", &n.to_string()]);
    }
    if !petsc.is_empty() {
        cmd.arg("--").args(petsc);
    }
    cmd.output().expect("spawn magsim-mpi")
}

/// Write the case `name`.toml, run it and return run.json (panics unless it succeeded).
fn run(
    dir: &Path,
    name: &str,
    text: &str,
    ranks: usize,
    steps: Option<usize>,
) -> serde_json::Value {
    let case = common::write_case(dir, &format!("{name}.toml"), text);
    let out = dir.join(name);
    let o = launch(ranks, &case, &out, steps, &[]);
    assert!(
        o.status.success(),
        "{name} failed on {ranks} rank(s) (exit {:?}):\n{}",
        o.status.code(),
        stderr(&o)
    );
    common::run_json(&out)
}

/// Rows of `particles.csv` as numbers (header checked).
fn tracks(out: &Path) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(out.join("particles.csv")).expect("particles.csv");
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("step,t,id,x,y,theta,u,v,omega,fx,fy,torque")
    );
    lines
        .map(|l| l.split(',').map(|v| v.parse().expect("number")).collect())
        .collect()
}

/// The `gap` column of `contacts.csv`.
fn gaps(out: &Path) -> Vec<f64> {
    let text = std::fs::read_to_string(out.join("contacts.csv")).expect("contacts.csv");
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("step,t,gap,chains"));
    lines
        .map(|l| l.split(',').nth(2).unwrap().parse().expect("number"))
        .collect()
}

#[derive(Clone, Copy)]
enum Domain {
    Circle { center: [f64; 2], radius: f64 },
    Rect { x: [f64; 2], y: [f64; 2] },
}

impl Domain {
    /// Gap between a disk (centre `p`, radius `a`) and the wall, with the outward wall normal
    /// at the nearest wall point (negative gap: the disk crosses the wall).
    fn wall_gap(&self, p: [f64; 2], a: f64) -> (f64, [f64; 2]) {
        match *self {
            Domain::Circle { center, radius } => {
                let d = [p[0] - center[0], p[1] - center[1]];
                let r = d[0].hypot(d[1]);
                (radius - r - a, [d[0] / r, d[1] / r])
            }
            Domain::Rect { x, y } => [
                (p[0] - a - x[0], [-1.0, 0.0]),
                (x[1] - p[0] - a, [1.0, 0.0]),
                (p[1] - a - y[0], [0.0, -1.0]),
                (y[1] - p[1] - a, [0.0, 1.0]),
            ]
            .into_iter()
            .min_by(|u, v| u.0.total_cmp(&v.0))
            .unwrap(),
        }
    }
}

/// Every value of particles.csv finite, every particle inside the domain at every step,
/// every gap of contacts.csv finite and ≥ 0. Returns (rows, smallest wall clearance, smallest
/// contacts.csv gap).
fn assert_sane(out: &Path, domain: Domain, radii: &[f64]) -> (Vec<Vec<f64>>, f64, f64) {
    let rows = tracks(out);
    assert!(!rows.is_empty(), "particles.csv has no rows");
    let mut clearance = f64::INFINITY;
    for r in &rows {
        assert!(r.iter().all(|v| v.is_finite()), "non-finite row {r:?}");
        let a = radii[r[2] as usize];
        clearance = clearance.min(domain.wall_gap([r[3], r[4]], a).0);
    }
    assert!(
        clearance >= 0.0,
        "a particle crosses the wall: clearance {clearance:e}"
    );
    let g = gaps(out);
    assert!(
        g.iter().all(|v| v.is_finite() && *v >= 0.0),
        "contacts.csv gaps {g:?}"
    );
    let min_gap = g.iter().copied().fold(f64::INFINITY, f64::min);
    (rows, clearance, min_gap)
}

// ---------------------------------------------------------------------------------------------
// 1. Permeability contrast

/// cases/wire-single.toml (a = 2 in [-10, 10]², wire at (20, 0)) on an n × n mesh, one solve.
fn wire_single(mu_r: f64, n: usize) -> String {
    format!(
        r#"
[domain]
kind = "rectangle"
x = [-10.0, 10.0]
y = [-10.0, 10.0]
[mesh]
nx = {n}
ny = {n}
[field]
kind = "wire"
position = [20.0, 0.0]
current = 94.24777960769379
[[particles]]
center = [0.0, 0.0]
radius = 2.0
mu_r = {mu_r}
[time]
t_end = 0.0
"#
    )
}

/// Magnetic iterations (converged, < 100), the identities of a single particle away from
/// walls (power balance, drag = -magnetic force, Σλ = 0) and the magnetic force F_x.
fn contrast_solve(info: &serde_json::Value, what: &str) -> f64 {
    let ksp = &info["ksp"]["magnetic"];
    let (its, reason) = (
        ksp["iterations"].as_i64().unwrap(),
        ksp["reason"].as_i64().unwrap(),
    );
    let f = f64s(&info["particles"][0]["magnetic_force"]);
    let d = &info["diagnostics"];
    let (diss, pow) = (num(&d["dissipation"]), num(&d["magnetic_power"]));
    let drag = f64s(&d["hydrodynamic_force"][0]);
    let sum = f64s(&d["multiplier_sum"][0]);
    let power = ((diss - pow) / pow).abs();
    let balance = (drag[0] + f[0]).hypot(drag[1] + f[1]) / f[0].abs();
    let mult = sum[0].hypot(sum[1]) / f[0].abs();
    println!(
        "{what}: magnetic iterations {its} (reason {reason}), F_x = {:.8e}, power balance {power:.1e}, |F_h + F_mag|/F {balance:.1e}, |Σλ|/F {mult:.1e}",
        f[0]
    );
    assert!(reason > 0 && its < 100, "{what}: magnetic solve {ksp}");
    assert!(
        f.iter().all(|v| v.is_finite()) && f[0] > 0.0,
        "{what}: force {f:?}"
    );
    assert!(power < 1e-8, "{what}: power balance {power:e}");
    assert!(balance < 1e-8, "{what}: drag vs magnetic force {balance:e}");
    assert!(mult < 1e-8, "{what}: Σλ must vanish, {mult:e}");
    f[0]
}

#[test]
fn permeability_contrast_magnetic_force_converges_beside_a_wire() {
    let dir = tempfile::tempdir().unwrap();
    for mu_r in [10.0, 100.0, 1000.0] {
        let f: Vec<f64> = [20usize, 40, 80]
            .iter()
            .map(|&n| {
                let name = format!("wire-mu{mu_r}-n{n}");
                let info = run(dir.path(), &name, &wire_single(mu_r, n), 1, None);
                contrast_solve(&info, &format!("mu_r = {mu_r:6}, {n:2}×{n:2}"))
            })
            .collect();
        let d = [f[1] - f[0], f[2] - f[1]];
        println!(
            "mu_r = {mu_r}: F(20,40,80) = {}, differences {}, ratio {:.2}",
            sci(&f, 6),
            sci(&d, 2),
            d[1] / d[0]
        );
        assert!(
            d[1].abs() < d[0].abs(),
            "mu_r = {mu_r}: differences under refinement not decreasing {d:?}"
        );
        assert!(
            d[1].abs() < 0.01 * f[2],
            "mu_r = {mu_r}: finest change {:.2e} ≥ 1 %",
            d[1] / f[2]
        );
    }
}

#[test]
fn permeability_contrast_exact_benchmark_force_error_is_smallest_on_the_finest_mesh() {
    // F = μ0 β I² a² / (2π d (d² - a²)), β = (μ_r - 1)/(μ_r + 1) (tests/coupled.rs).
    let dir = tempfile::tempdir().unwrap();
    let (i, a, d) = (1.0f64, 1.0f64, 6.0f64);
    for mu_r in [10.0, 100.0, 1000.0] {
        let beta = (mu_r - 1.0) / (mu_r + 1.0);
        let exact = beta * i * i * a * a / (2.0 * std::f64::consts::PI * d * (d * d - a * a));
        let e: Vec<f64> = [32usize, 64, 128]
            .iter()
            .map(|&n| {
                let name = format!("exact-mu{mu_r}-n{n}");
                let info = run(
                    dir.path(),
                    &name,
                    &common::exact_benchmark(mu_r, n),
                    1,
                    None,
                );
                let f = contrast_solve(&info, &format!("exact mu_r = {mu_r:6}, n = {n:3}"));
                (f - exact) / exact
            })
            .collect();
        println!(
            "exact mu_r = {mu_r}: F = {exact:.6e}, errors at n = 32, 64, 128: {}",
            sci(&e, 3)
        );
        // Not asymptotic yet: at mu_r = 100 the error changes sign between n = 32 and 64
        // (measured +2.1e-4, -8.6e-4, -1.1e-4), so the finest mesh must be the best, not
        // every refinement better.
        assert!(
            e[2].abs() < e[0].abs() && e[2].abs() < e[1].abs(),
            "mu_r = {mu_r}: the finest mesh is not the most accurate {e:?}"
        );
        assert!(
            e.iter().all(|x| x.abs() < 1e-2) && e[2].abs() < 5e-3,
            "mu_r = {mu_r}: errors {e:?} (finest must be < 0.5 %)"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// 2. Near contact

const A: f64 = 0.025;
const CAVITY: Domain = Domain::Circle {
    center: [0.5, 0.5],
    radius: 0.5,
};

/// Uniform field B0 = (30, 0) in the circular cavity of the §5.1 cases (n = 80, 4 elements
/// per diameter), particles a = 0.025, mu_r = 2, at `centers`; `tail` appends sections.
fn cavity_case(centers: &[[f64; 2]], tail: &str) -> String {
    let mut s = String::from(
        "[domain]\nkind = \"circle\"\ncenter = [0.5, 0.5]\nradius = 0.5\n[mesh]\nn = 80\n\
         [field]\nkind = \"uniform\"\nb0 = [30.0, 0.0]\n",
    );
    for c in centers {
        s += &format!(
            "[[particles]]\ncenter = [{:?}, {:?}]\nradius = {A}\nmu_r = 2.0\n",
            c[0], c[1]
        );
    }
    s + tail
}

/// The Glowinski repulsion F0 ((ρ - g)/ρ)² (README "Contact") on every particle: pairs
/// along the line of centres, the wall along its normal.
fn contact_forces(centers: &[[f64; 2]], range: f64, strength: f64) -> Vec<[f64; 2]> {
    let push = |g: f64| {
        if g < range {
            strength * ((range - g) / range).powi(2)
        } else {
            0.0
        }
    };
    let mut f = vec![[0.0; 2]; centers.len()];
    for (i, c) in centers.iter().enumerate() {
        let (g, n) = CAVITY.wall_gap(*c, A);
        f[i][0] -= push(g) * n[0];
        f[i][1] -= push(g) * n[1];
        for (j, d) in centers.iter().enumerate().skip(i + 1) {
            let e = [d[0] - c[0], d[1] - c[1]];
            let r = e[0].hypot(e[1]);
            let p = push(r - 2.0 * A);
            for k in 0..2 {
                f[i][k] -= p * e[k] / r;
                f[j][k] += p * e[k] / r;
            }
        }
    }
    f
}

/// Five steps (dt = 0.02) of `centers` on 2 ranks, starting at gap `gap0` (asserted from
/// contacts.csv step 0); asserts finite values, gaps ≥ 0,
/// particles inside, the rigid-body rows (Σλ = -F_contact, to 1e-9 F0), the power balance
/// with the contact power (to 1e-8) and that the contact force acted.
fn near_contact(name: &str, centers: &[[f64; 2]], gap0: f64) {
    let dir = tempfile::tempdir().unwrap();
    // contact.min_gap = 0: the default hard core (ρ = 0.25 a here) would push the particles
    // to ρ before step 0, and the near-contact solve would never happen.
    let tail = "[contact]\nmin_gap = 0.0\n[time]\ndt = 0.02\nt_end = 0.1\n";
    let text = cavity_case(centers, tail);
    let info = run(dir.path(), name, &text, 2, None);
    let out = dir.path().join(name);
    let radii = vec![A; centers.len()];
    let (rows, clearance, min_csv) = assert_sane(&out, CAVITY, &radii);
    assert_eq!(rows.len(), 6 * centers.len(), "steps 0..=5");
    let g = gaps(&out);
    let contact = &info["contact"];
    let min_gap = num(&contact["min_gap"]);
    let (range, strength) = (
        num(&contact["model"]["range"]),
        num(&contact["model"]["strength"]),
    );
    println!(
        "{name}: gap per step {}; run.json min_gap {min_gap:.3e} ({:.3} a), wall clearance {clearance:.3e}, contact range {range:.3e}, strength {strength:.4e}, projections {}",
        sci(&g, 3),
        min_gap / A,
        contact["projections"]
    );
    assert!(
        ((g[0] - gap0) / gap0).abs() < 1e-9,
        "initial gap {} vs {gap0}",
        g[0]
    );
    assert!(min_gap >= 0.0, "overlap: min gap {min_gap:e}");
    assert!(
        min_gap <= min_csv * (1.0 + 1e-12),
        "run.json min_gap {min_gap:e} above contacts.csv {min_csv:e}"
    );
    // The rigid-body rows of the last solve: -Σλ_i = F_ext,i (the contact load), no torque.
    let parts = info["particles"].as_array().unwrap();
    let x: Vec<[f64; 2]> = parts
        .iter()
        .map(|p| {
            let c = f64s(&p["center"]);
            [c[0], c[1]]
        })
        .collect();
    let fc = contact_forces(&x, range, strength);
    let d = &info["diagnostics"];
    let mut ext_power = 0.0;
    let mut largest = 0.0f64;
    for (i, p) in parts.iter().enumerate() {
        let sum = f64s(&d["multiplier_sum"][i]);
        let (u, fm) = (f64s(&p["velocity"]), f64s(&p["magnetic_force"]));
        let fh = f64s(&d["hydrodynamic_force"][i]);
        let err = (sum[0] + fc[i][0]).hypot(sum[1] + fc[i][1]) / strength;
        // Reported, not asserted: F_h + F_mag + F_ext = 0 holds only when the cut-off ψ_i
        // (reach 2.5 h, src/magnetics/force.rs) neither touches the wall nor splits a gap
        // narrower than an element; here it does both (see the hard-cases report).
        let res: Vec<f64> = (0..2).map(|k| fh[k] + fm[k] + fc[i][k]).collect();
        println!(
            "{name}: particle {i}: U = {}, F_contact = {}, Σλ = {} (|Σλ + F_contact|/F0 = {err:.1e}, Σr×λ = {:.1e}); F_mag = {}, F_h = {}, F_h + F_mag + F_contact = {}",
            sci(&u, 4),
            sci(&fc[i], 4),
            sci(&sum[..2], 4),
            sum[2],
            sci(&fm[..2], 4),
            sci(&fh[..2], 4),
            sci(&res, 3)
        );
        assert!(u.iter().chain(&fm).chain(&fh).all(|v| v.is_finite()));
        assert!(
            err < 1e-9,
            "{name}: Σλ {sum:?} vs contact force {:?}",
            fc[i]
        );
        assert!(
            sum[2].abs() < 1e-9 * strength * A,
            "{name}: central contact force, no torque: {}",
            sum[2]
        );
        ext_power += fc[i][0] * u[0] + fc[i][1] * u[1];
        largest = largest.max(fc[i][0].hypot(fc[i][1]));
    }
    assert!(
        largest > 1e-3 * strength,
        "{name}: the contact force must act in the last solve (largest {largest:e})"
    );
    // ∫2ηD:D = -∫T:D(u) + Σ F_ext·U (eq. 33 tested with v = u).
    let (diss, pow) = (num(&d["dissipation"]), num(&d["magnetic_power"]));
    let balance = (diss - pow - ext_power) / diss;
    println!(
        "{name}: dissipation {diss:.10e} = magnetic power {pow:.10e} + contact power {ext_power:.4e}, relative residual {balance:.1e}"
    );
    assert!(balance.abs() < 1e-8, "{name}: power balance {balance:e}");
}

#[test]
fn two_particles_at_gap_0_02a_stay_apart_and_balance() {
    let g = 0.02 * A;
    let dx = A + 0.5 * g;
    near_contact("pair-0.02a", &[[0.5 - dx, 0.5], [0.5 + dx, 0.5]], g);
}

#[test]
fn particle_at_gap_0_05a_from_the_wall_stays_inside_and_balances() {
    let g = 0.05 * A;
    near_contact("wall-0.05a", &[[0.5, 1.0 - A - g]], g);
}

// ---------------------------------------------------------------------------------------------
// 3. Partition boundary, points on mesh lines

const NX: usize = 32;

/// The unit square, NX × NX, a wire at (2, 0.3), one particle (a = 4h, 6 collocation points).
fn square_case(center: [f64; 2], radius: f64, stokes: bool) -> String {
    format!(
        r#"
[domain]
kind = "rectangle"
x = [0.0, 1.0]
y = [0.0, 1.0]
[mesh]
nx = {NX}
ny = {NX}
[field]
kind = "wire"
position = [2.0, 0.3]
current = 10.0
[[particles]]
center = [{:?}, {:?}]
radius = {radius:?}
mu_r = 2.0
[stokes]
enabled = {stokes}
collocation_points = 6
[time]
dt = 0.05
t_end = 0.0
"#,
        center[0], center[1]
    )
}

/// The collocation points as src/particles/rigid_ring.rs places them at θ = 0:
/// angles (k + 1/2) 2π/N.
fn ring(center: [f64; 2], radius: f64, n: usize) -> Vec<[f64; 2]> {
    (0..n)
        .map(|k| {
            let phi = 2.0 * std::f64::consts::PI * (k as f64 + 0.5) / n as f64;
            [
                center[0] + radius * phi.cos(),
                center[1] + radius * phi.sin(),
            ]
        })
        .collect()
}

/// `/mesh/cells` (corner nodes only) and `/mesh/nodes` of fields.h5.
fn mesh_of(out: &Path) -> (Vec<[usize; 4]>, Vec<[f64; 2]>) {
    let f = hdf5::File::open(out.join("fields.h5")).expect("open fields.h5");
    let cells: Vec<i64> = f.dataset("mesh/cells").unwrap().read_raw().unwrap();
    let nodes: Vec<f64> = f.dataset("mesh/nodes").unwrap().read_raw().unwrap();
    (
        cells
            .chunks(9)
            .map(|c| [0, 1, 2, 3].map(|k| c[k] as usize))
            .collect(),
        nodes.chunks(2).map(|p| [p[0], p[1]]).collect(),
    )
}

/// Ranks of the cells whose closed square contains `x` (within the locator's 1e-10).
fn ranks_at(x: [f64; 2], cells: &[[usize; 4]], nodes: &[[f64; 2]], part: &[i32]) -> Vec<i32> {
    let mut r: Vec<i32> = cells
        .iter()
        .zip(part)
        .filter(|(c, _)| {
            (0..2).all(|k| {
                let lo = c.iter().map(|&n| nodes[n][k]).fold(f64::MAX, f64::min);
                let hi = c.iter().map(|&n| nodes[n][k]).fold(f64::MIN, f64::max);
                x[k] >= lo - 1e-10 && x[k] <= hi + 1e-10
            })
        })
        .map(|(_, &p)| p)
        .collect();
    r.sort();
    r.dedup();
    r
}

#[test]
fn particle_across_the_partition_with_points_on_mesh_lines_is_rank_independent() {
    let dir = tempfile::tempdir().unwrap();
    let h = 1.0 / NX as f64;
    let radius = 4.0 * h;
    // The partition depends on the mesh only: read it from a 2-rank magnetostatic run.
    let probe = dir.path().join("probe");
    let case = common::write_case(
        dir.path(),
        "probe.toml",
        &square_case([0.5, 0.5], radius, false),
    );
    common::run_ok(2, &case, &probe, &[]);
    let part = common::read_dataset_i32(&probe, "mesh/partition");
    let (cells, nodes) = mesh_of(&probe);
    assert_eq!(part.len(), NX * NX);
    assert!(part.contains(&0) && part.contains(&1));
    // Candidate centres: mesh vertices (i h, j h) at least a + 2h from the walls. Score: the
    // number of collocation points on an edge or node shared by cells of both ranks.
    let mut best: Option<(usize, f64, [f64; 2])> = None;
    for i in 6..=NX - 6 {
        for j in 6..=NX - 6 {
            let c = [i as f64 * h, j as f64 * h];
            let score = ring(c, radius, 6)
                .iter()
                .filter(|&&x| ranks_at(x, &cells, &nodes, &part).len() == 2)
                .count();
            let dist = (c[0] - 0.5).hypot(c[1] - 0.5);
            if best.is_none_or(|b| score > b.0 || (score == b.0 && dist < b.1)) {
                best = Some((score, dist, c));
            }
        }
    }
    let (score, _, center) = best.unwrap();
    let points = ring(center, radius, 6);
    // Every point on a mesh line (x or y a multiple of h), two of them on vertices.
    let off = |v: f64| (v / h - (v / h).round()).abs() * h;
    let mut on_vertex = 0;
    for x in &points {
        let (ox, oy) = (off(x[0]), off(x[1]));
        println!(
            "collocation point ({:.15}, {:.15}): distance to grid lines x {ox:.1e}, y {oy:.1e}, cells of ranks {:?}",
            x[0],
            x[1],
            ranks_at(*x, &cells, &nodes, &part)
        );
        assert!(ox.min(oy) < 1e-15, "point {x:?} not on a mesh line");
        on_vertex += (ox.max(oy) < 1e-15) as usize;
    }
    assert_eq!(on_vertex, 2, "points at ±90° on vertices");
    // The disk covers cells of both ranks.
    let mut covered = [0usize; 2];
    for (c, &p) in cells.iter().zip(&part) {
        let m = [0, 1].map(|k| c.iter().map(|&n| nodes[n][k]).sum::<f64>() / 4.0);
        if (m[0] - center[0]).hypot(m[1] - center[1]) < radius {
            covered[p as usize] += 1;
        }
    }
    println!(
        "particle at ({}, {}) = ({}h, {}h), a = 4h: cells inside on rank 0/1 {covered:?}, {score} of 6 points on the partition boundary",
        center[0],
        center[1],
        center[0] / h,
        center[1] / h
    );
    assert!(
        covered[0] > 0 && covered[1] > 0,
        "the disk must straddle the partition"
    );
    assert!(score >= 1, "no collocation point on the partition boundary");
    // One solve and two steps on 1 and 2 ranks.
    let case = common::write_case(
        dir.path(),
        "square.toml",
        &square_case(center, radius, true),
    );
    let mut runs = Vec::new();
    for ranks in [1usize, 2] {
        let out = dir.path().join(format!("r{ranks}"));
        // A is solved to 1e-15 so that the comparison sees the partition, not the AMG
        // tolerance (at the default 1e-12: velocities differ by 2.3e-10 relative).
        let o = launch(
            ranks,
            &case,
            &out,
            Some(2),
            &["-magnetic_ksp_rtol", "1e-15"],
        );
        assert!(o.status.success(), "{ranks} rank(s): {}", stderr(&o));
        let square = Domain::Rect {
            x: [0.0, 1.0],
            y: [0.0, 1.0],
        };
        let (rows, clearance, _) = assert_sane(&out, square, &[radius]);
        let info = common::run_json(&out);
        let d = &info["diagnostics"];
        let (diss, pow) = (num(&d["dissipation"]), num(&d["magnetic_power"]));
        println!(
            "{ranks} rank(s): U at step 0 = ({:.12e}, {:.12e}, {:.12e}), wall clearance {clearance:.3e}, power balance {:.1e}",
            rows[0][6],
            rows[0][7],
            rows[0][8],
            (diss - pow) / pow
        );
        assert!(((diss - pow) / pow).abs() < 1e-8, "power balance");
        let u = common::read_dataset(&out, "steps/0/u");
        assert!(u.iter().all(|v| v.is_finite()));
        runs.push((rows, u));
    }
    let (a, b) = (&runs[0], &runs[1]);
    assert_eq!(a.0.len(), 3, "steps 0, 1, 2");
    let speed = a.0[0][6].hypot(a.0[0][7]);
    assert!(speed > 0.0, "the wire must move the particle");
    let mut worst = [0.0f64; 3]; // position, velocity (u, v, ω a), force
    let fscale = a.0[0][9].hypot(a.0[0][10]);
    for (r1, r2) in a.0.iter().zip(&b.0) {
        for c in [3usize, 4] {
            worst[0] = worst[0].max((r1[c] - r2[c]).abs() / radius);
        }
        for (c, s) in [(6usize, 1.0), (7, 1.0), (8, radius)] {
            worst[1] = worst[1].max(s * (r1[c] - r2[c]).abs() / speed);
        }
        for c in [9usize, 10] {
            worst[2] = worst[2].max((r1[c] - r2[c]).abs() / fscale);
        }
    }
    let umax = a.1.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let ufield =
        a.1.iter()
            .zip(&b.1)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
            / umax;
    println!(
        "1 vs 2 ranks over steps 0..=2: positions {:.1e} a, velocities {:.1e} |U|, forces {:.1e} |F|, nodal u at step 0 {ufield:.1e} max|u|",
        worst[0], worst[1], worst[2]
    );
    assert!(worst[1] < 1e-9, "velocity differs by {:e}", worst[1]);
    assert!(worst[0] < 1e-9 && worst[2] < 1e-9, "{worst:?}");
    assert!(ufield < 1e-9, "nodal velocity differs by {ufield:e}");
}

// ---------------------------------------------------------------------------------------------
// 4. Stability limit

/// The pair at gap 0.5 a drawn together by B0 = (30, 0), with `contact` appended.
fn approaching_pair(dt: f64, contact: &str) -> String {
    let dx = A + 0.25 * A;
    cavity_case(
        &[[0.5 - dx, 0.5], [0.5 + dx, 0.5]],
        &format!("{contact}[time]\ndt = {dt}\nt_end = 10.0\n"),
    )
}

/// A stiff repulsion set by hand: F0 = 10 (≈ 3 max|F_mag|, the earlier default) and no hard
/// core. The default contact caps F0 at the explicit limit of dt and keeps the pair a range
/// apart, so it cannot go unstable; this one overshoots once the pair is within range.
const STIFF: &str = "[contact]\nmin_gap = 0.0\nstrength = 10.0\n";

/// The number after `key` in `text` (e.g. "at step 6" → 6).
fn number_after(text: &str, key: &str) -> Option<f64> {
    let rest = &text[text.find(key)? + key.len()..];
    let end = rest
        .find(|c: char| !(c.is_ascii_digit() || ".e-+".contains(c)))
        .unwrap_or(rest.len());
    rest[..end].trim_end_matches('.').parse().ok()
}

#[test]
fn dt_beyond_the_stability_limit_stops_with_exit_3_and_keeps_the_earlier_steps() {
    let dir = tempfile::tempdir().unwrap();
    let radii = [A, A];
    // Stable: dt = 0.02, ten steps, the pair closes smoothly.
    let case = common::write_case(dir.path(), "stable.toml", &approaching_pair(0.02, STIFF));
    let out = dir.path().join("stable");
    let o = launch(2, &case, &out, Some(10), &[]);
    assert!(
        o.status.success(),
        "dt = 0.02 must be stable: {}",
        stderr(&o)
    );
    let (_, clearance, min_gap) = assert_sane(&out, CAVITY, &radii);
    let g = gaps(&out);
    println!(
        "dt = 0.02: exit 0, gap {:.3e} → {:.3e}, min gap {min_gap:.3e}, wall clearance {clearance:.3e}",
        g[0],
        g[g.len() - 1]
    );
    // Smooth: the gap closes and never reopens by more than 1 % of the contact range (an
    // overshooting step throws the pair apart: at dt = 0.05 the gap went 2.8e-3 → 7.4e-3).
    let range = 0.5 / 80.0; // ρ = min(h/2, a/4)
    assert!(
        g[g.len() - 1] < g[0] && g.windows(2).all(|w| w[1] < w[0] + 0.01 * range),
        "smooth approach {g:?}"
    );
    // Unstable: dt = 0.1 overshoots into the repulsion within a few steps.
    let case = common::write_case(dir.path(), "unstable.toml", &approaching_pair(0.1, STIFF));
    let out = dir.path().join("unstable");
    let o = launch(2, &case, &out, Some(12), &[]);
    let err = stderr(&o);
    let msg = err
        .lines()
        .find(|l| l.contains("magsim-mpi: error"))
        .unwrap_or("");
    println!("dt = 0.1: exit {:?}: {msg}", o.status.code());
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(msg.contains("try dt"), "{err}");
    let step = number_after(msg, "at step ").expect("step number") as usize;
    let proposal = number_after(msg, "try dt = ").expect("proposed dt");
    assert!(
        (1..12).contains(&step),
        "the failure comes after good steps: step {step}"
    );
    assert!(proposal > 0.0 && proposal < 0.1, "proposed dt {proposal}");
    // The steps before the failure are kept, every one and nothing after it: the step named
    // is either the solve that gave the runaway velocities (not written) or the step whose
    // motion was rejected after its output (written), so the last kept row is step or step-1.
    let (rows, _, min_gap) = assert_sane(&out, CAVITY, &radii);
    let last = rows.last().unwrap()[0] as usize;
    let f = hdf5::File::open(out.join("fields.h5")).expect("fields.h5 opens");
    let u: Vec<f64> = f
        .dataset(&format!("steps/{last}/u"))
        .expect("last kept step")
        .read_raw()
        .unwrap();
    println!(
        "dt = 0.1: stopped at step {step}, proposed dt {proposal:.3e}; kept {} rows (steps 0..={last}), fields.h5 /steps/{last}/u ({} values), min gap {min_gap:.3e}",
        rows.len(),
        u.len()
    );
    assert!(
        last + 1 == step || last == step,
        "last kept step {last} vs failure at step {step}"
    );
    let steps: Vec<usize> = rows.iter().map(|r| r[0] as usize).collect();
    let expected: Vec<usize> = (0..=last).flat_map(|k| [k, k]).collect();
    assert_eq!(steps, expected, "two rows for every step 0..={last}");
    assert!(u.iter().all(|v| v.is_finite()));
    assert!(
        f.group(&format!("steps/{}", last + 1)).is_err(),
        "nothing written after the last kept step"
    );
}

// ---------------------------------------------------------------------------------------------
// 5. Solver failures

/// Runs `case` on 2 ranks with `petsc`; asserts exit code 3 and a message naming `solver`,
/// DIVERGED_ITS and the step; returns the step.
fn diverges(case: &Path, out: &Path, steps: usize, petsc: &[&str], solver: &str) -> usize {
    let o = launch(2, case, out, Some(steps), petsc);
    let err = stderr(&o);
    let msg = err
        .lines()
        .find(|l| l.contains("magsim-mpi: error"))
        .unwrap_or("");
    println!("{petsc:?}: exit {:?}: {msg}", o.status.code());
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(
        msg.contains(&format!("{solver} solve diverged")) && msg.contains("DIVERGED_ITS"),
        "{err}"
    );
    number_after(msg, "at step ").expect("step in the message") as usize
}

#[test]
fn diverged_solves_exit_3_with_the_reason_and_the_step() {
    let dir = tempfile::tempdir().unwrap();
    let case = common::write_case(dir.path(), "pair.toml", &approaching_pair(0.02, ""));
    // At step 0: nothing was written, so no output directory is left.
    for (k, (petsc, solver)) in [
        (&["-magnetic_ksp_max_it", "1"][..], "magnetic"),
        (
            &[
                "-stokes_ksp_type",
                "gmres",
                "-stokes_pc_type",
                "none",
                "-stokes_ksp_max_it",
                "3",
            ][..],
            "stokes",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let out = dir.path().join(format!("step0-{k}"));
        assert_eq!(diverges(&case, &out, 2, petsc, solver), 0);
        assert!(!out.join("particles.csv").exists(), "nothing to keep");
    }
    // After step 0: the ring-Schur CG needs more iterations as the pair closes. Measure
    // steps 0 and 1, then cap the iterations at step 0's count.
    let text = approaching_pair(0.02, "") + "[solver]\nstokes_method = \"ring-schur\"\n";
    let case = common::write_case(dir.path(), "ring.toml", &text);
    let out = dir.path().join("ring-measure");
    let o = common::magsim(2)
        .arg(&case)
        .arg("--output")
        .arg(&out)
        .args(["--steps", "1", "--", "-stokes_ring_ksp_converged_reason"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let its: Vec<usize> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .filter(|l| l.contains("stokes_ring_ solve converged"))
        .map(|l| number_after(l, "iterations ").unwrap() as usize)
        .collect();
    println!("ring-Schur CG iterations at steps 0, 1: {its:?}");
    assert_eq!(its.len(), 2);
    assert!(its[1] > its[0], "step 1 must need more iterations: {its:?}");
    let out = dir.path().join("ring-fail");
    let cap = its[0].to_string();
    let step = diverges(
        &case,
        &out,
        3,
        &["-stokes_ring_ksp_max_it", &cap],
        "stokes_ring",
    );
    assert_eq!(step, 1, "fails at the first step needing more than {cap}");
    let (rows, _, _) = assert_sane(&out, CAVITY, &[A, A]);
    let u = common::read_dataset(&out, "steps/0/u");
    println!(
        "ring-Schur failure at step 1: kept {} rows of step 0, fields.h5 /steps/0/u finite ({} values)",
        rows.len(),
        u.len()
    );
    assert_eq!(rows.len(), 2, "step 0 kept");
    assert!(rows.iter().all(|r| r[0] == 0.0));
    assert!(u.iter().all(|v| v.is_finite()));
}

// ---------------------------------------------------------------------------------------------
// 6. Long run (ignored; scripts/verify-hard)

/// Environment override of a long test's parameter.
fn env_or<T: std::str::FromStr>(key: &str, default: T) -> T {
    std::env::var(key)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

#[test]
#[ignore = "long: about 35 minutes on 2 ranks (1.0 s per step); run by scripts/verify-hard"]
fn coarse_chain_for_2000_steps_stays_finite_apart_and_inside() {
    // cases/chain-ma0.002.toml on the coarse mesh n = 80, fields every 500 steps.
    // HARD_CHAIN_STEPS (2000) and HARD_CHAIN_DT (the case's 0.02) override.
    let steps: usize = env_or("HARD_CHAIN_STEPS", 2000);
    let dt: f64 = env_or("HARD_CHAIN_DT", 0.02);
    let text = std::fs::read_to_string(Path::new(ROOT).join("cases/chain-ma0.002.toml"))
        .unwrap()
        .replace("n = 136", "n = 80")
        .replace("every = 10", "every = 500")
        .replace("dt = 0.02", &format!("dt = {dt:?}"));
    assert!(text.contains("n = 80") && text.contains("every = 500"));
    let dir = tempfile::tempdir().unwrap();
    let case = common::write_case(dir.path(), "chain.toml", &text);
    let out = dir.path().join("chain");
    let start = std::time::Instant::now();
    let o = launch(2, &case, &out, Some(steps), &[]);
    let wall = start.elapsed().as_secs_f64();
    assert!(
        o.status.success(),
        "chain (dt = {dt}) failed after {wall:.0} s, exit {:?}:\n{}",
        o.status.code(),
        stderr(&o)
    );
    let (rows, clearance, min_csv) = assert_sane(&out, CAVITY, &[A; 17]);
    let info = common::run_json(&out);
    let min_gap = num(&info["contact"]["min_gap"]);
    println!(
        "chain n = 80, dt = {dt}, {steps} steps on 2 ranks: {wall:.0} s ({:.2} s/step), min gap {min_gap:.3e} (contacts.csv {min_csv:.3e}), wall clearance {clearance:.3e}, chains at the end {}, projections {}",
        wall / steps as f64,
        info["contact"]["chains"],
        info["contact"]["projections"]
    );
    assert_eq!(rows.len(), (steps + 1) * 17);
    assert!(min_gap >= 0.0, "overlap: {min_gap:e}");
}
