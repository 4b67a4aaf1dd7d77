//! Q2 convergence of the distributed scalar solver (the magnetostatic operator of eq. 31):
//! manufactured solution with a smooth variable coefficient on the square and on the circular
//! O-grid, the wire potential A = -C ln r (eq. 38) and the sum of several sources (wires, a
//! magnet, a bias field) with no particle. L2 errors must fall at rate ≥ 2.8 over three
//! refinements. One MPI initialisation per process: `harness = false`.
use std::sync::LazyLock;

use magsim::case::{Field, SourceKind};
use magsim::fem::{geometry::Point, NN};
use magsim::magnetics::field::{all_sum, for_each_local_point};
use magsim::magnetics::scalar::{Coefficients, ScalarSystem};
use magsim::magnetics::WallPotential;
use magsim::mesh::{self, numbering::Distribution, partition::partition_cells, Mesh};
use magsim::petsc::{KspDefaults, Petsc};
#[path = "common/reference.rs"]
mod reference;
use reference::{reference, tol};

type Exact = fn([f64; 2]) -> f64;

/// u = e^x sin 2y with κ = 2 + sin(x + y): f = -∇·(κ∇u) = 3κu - cos(x+y) e^x (sin 2y + 2 cos 2y).
fn manufactured(x: [f64; 2]) -> f64 {
    x[0].exp() * (2.0 * x[1]).sin()
}

struct Smooth;
impl Coefficients for Smooth {
    fn at(&self, p: &Point) -> (f64, f64) {
        let [x, y] = p.x;
        let kappa = 2.0 + (x + y).sin();
        let u = manufactured(p.x);
        let f =
            3.0 * kappa * u - (x + y).cos() * x.exp() * ((2.0 * y).sin() + 2.0 * (2.0 * y).cos());
        (kappa, f)
    }
}

struct Laplace;
impl Coefficients for Laplace {
    fn at(&self, _: &Point) -> (f64, f64) {
        (1.0, 0.0)
    }
}

fn wire_exact(x: [f64; 2]) -> f64 {
    static WIRE: LazyLock<WallPotential> = LazyLock::new(|| WallPotential::wire([2.5, 0.3], 15.0));
    WIRE.value(x, 0.0)
}

/// Three wires with alternating currents under the square, a magnet beside it and a bias
/// field, at t = 0.3 with the AC factor of one wire (the list form of `[field]`): A is their
/// sum, harmonic in the domain.
fn sources_exact(x: [f64; 2]) -> f64 {
    static SOURCES: LazyLock<WallPotential> = LazyLock::new(|| {
        let text = r#"
            [[sources]]
            kind = "wire"
            position = [-0.6, -1.3]
            current = 20.0
            [[sources]]
            kind = "wire"
            position = [0.0, -1.2]
            current = -20.0
            frequency = 0.5
            [[sources]]
            kind = "wire"
            position = [0.6, -1.3]
            current = 20.0
            [[sources]]
            kind = "magnet"
            corners = [[1.2, -0.5], [1.6, 0.7]]
            magnetization = [0.0, 15.0]
            [[sources]]
            kind = "uniform"
            b0 = [0.5, 0.2]
        "#;
        let field: Field = toml::from_str(text).expect("a valid [field]");
        WallPotential::from_field(&field, 1.0)
    });
    SOURCES.value(x, 0.3)
}

/// CG + BoomerAMG to 1e-12: tight enough that solver error is far below the Q2 error.
const SOLVER: KspDefaults = KspDefaults {
    ksp_type: "cg",
    pc_type: "hypre",
    rtol: 1e-12,
    atol: 1e-50,
    max_it: 1000,
    factor_solver: None,
};

/// METIS partition of `mesh` over the world and this rank's share of it.
fn distribute(petsc: &Petsc, mesh: &Mesh) -> Distribution {
    let part = partition_cells(mesh, petsc.size() as usize).unwrap();
    Distribution::new(mesh, part, petsc.rank(), petsc.size())
}

/// Solve on `mesh` and return the L2 error against `exact`.
fn l2_error(petsc: &Petsc, mesh: &Mesh, coef: &impl Coefficients, exact: Exact) -> f64 {
    let dist = distribute(petsc, mesh);
    let mut sys =
        ScalarSystem::new(petsc, mesh, &dist, mesh.on_wall.clone(), "test_", &SOLVER).unwrap();
    sys.assemble(mesh, &dist, coef, exact).unwrap();
    sys.solve().unwrap();
    solution_error(petsc, mesh, &dist, &sys, exact)
}

/// L2 error of a solved system against `exact` (2×2 sub-divided Gauss rule per cell).
fn solution_error(
    petsc: &Petsc,
    mesh: &Mesh,
    dist: &Distribution,
    sys: &ScalarSystem,
    exact: Exact,
) -> f64 {
    let mut e2 = [0.0];
    sys.local_values(|u| {
        for_each_local_point(
            mesh,
            dist,
            u,
            |_| 2,
            |p: &Point, v: &[f64; NN]| {
                let uh: f64 = (0..NN).map(|a| p.n[a] * v[a]).sum();
                e2[0] += p.wdet * (uh - exact(p.x)).powi(2);
            },
        )
    })
    .unwrap();
    all_sum(petsc.world(), &mut e2);
    e2[0].sqrt()
}

struct Zero;
impl Coefficients for Zero {
    fn at(&self, _: &Point) -> (f64, f64) {
        (0.0, 0.0)
    }
}

/// Re-assembly must keep the pattern: first with κ = 0 (every off-diagonal entry an exact
/// zero), then with κ = 1, as happens when a particle moves into cells whose couplings were
/// zero before. The second assembly must succeed and solve the wire problem as accurately as a
/// fresh system does.
fn reassembly_keeps_the_pattern(petsc: &Petsc, solver: &KspDefaults) {
    let mesh = mesh::rectangle([-1.0, 1.0], [-1.0, 1.0], 16, 16);
    let dist = distribute(petsc, &mesh);
    let mut sys =
        ScalarSystem::new(petsc, &mesh, &dist, mesh.on_wall.clone(), "re_", solver).unwrap();
    sys.assemble(&mesh, &dist, &Zero, wire_exact).unwrap();
    sys.assemble(&mesh, &dist, &Laplace, wire_exact)
        .expect("second assembly with new non-zero values");
    sys.solve().unwrap();
    let fresh = l2_error(petsc, &mesh, &Laplace, wire_exact);
    let err = solution_error(petsc, &mesh, &dist, &sys, wire_exact);
    assert!(
        (err - fresh).abs() <= tol("poisson_convergence.reassembly_error") * fresh,
        "re-assembled {err:e} vs fresh {fresh:e}"
    );
    if petsc.rank() == 0 {
        println!(
            "re-assembly after all-zero values ({}): L2 error {err:.3e} (fresh system {fresh:.3e})",
            solver.pc_type
        );
    }
}

/// The peer's Poisson problem (bench-peer): κ = 1/2 in a disk of radius 0.1 at the centre of
/// the unit square, 1 outside, u = y on the wall.
struct Inclusion;
impl Coefficients for Inclusion {
    fn at(&self, p: &Point) -> (f64, f64) {
        let r2 = (p.x[0] - 0.5).powi(2) + (p.x[1] - 0.5).powi(2);
        (if r2 < 0.01 { 0.5 } else { 1.0 }, 0.0)
    }
}

/// A paramagnetic disk at μ_r = 1000 (κ = 1/μ_r) in the unit square.
struct Contrast;
impl Coefficients for Contrast {
    fn at(&self, p: &Point) -> (f64, f64) {
        let r2 = (p.x[0] - 0.4).powi(2) + (p.x[1] - 0.55).powi(2);
        (if r2 < 0.04 { 1e-3 } else { 1.0 }, 0.0)
    }
}

/// After a re-assembly with new coefficients, the two-level default rebuilds its coarse
/// operator, coarse AMG and smoother bounds: from a zero initial guess it needs exactly the
/// iterations of a fresh system and finds the same solution. (A coarse level left from the
/// first coefficients needs more: `Contrast` after `Laplace` changes κ by 1000 in the disk.)
fn reassembly_refreshes_the_coarse_level(petsc: &Petsc) {
    let m = mesh::rectangle([0.0, 1.0], [0.0, 1.0], 48, 48);
    let dist = distribute(petsc, &m);
    let defaults = magsim::magnetics::problem::defaults();
    let y = |x: [f64; 2]| x[1];
    let mut sys = ScalarSystem::new(petsc, &m, &dist, m.on_wall.clone(), "rc_", &defaults).unwrap();
    sys.assemble(&m, &dist, &Laplace, y).unwrap();
    sys.solve().unwrap();
    sys.assemble(&m, &dist, &Contrast, y).unwrap();
    sys.solution_mut().set_all(0.0).unwrap();
    let again = sys.solve().unwrap().iterations;
    let mut fresh =
        ScalarSystem::new(petsc, &m, &dist, m.on_wall.clone(), "rf_", &defaults).unwrap();
    fresh.assemble(&m, &dist, &Contrast, y).unwrap();
    let first = fresh.solve().unwrap().iterations;
    let mut d = 0.0f64;
    sys.local_values(|a| {
        fresh.local_values(|b| a.iter().zip(b).for_each(|(u, v)| d = d.max((u - v).abs())))
    })
    .unwrap()
    .unwrap();
    if petsc.rank() == 0 {
        println!("re-assembly to μ_r = 1000: {again} iterations, fresh system {first}, max difference {d:.1e}");
    }
    assert_eq!(
        again, first,
        "re-assembled system: {again} iterations, fresh {first}"
    );
    assert!(
        d < tol("poisson_convergence.coarse_refresh"),
        "re-assembled and fresh solutions differ by {d:e}"
    );
}

/// The magnetic solver's default, CG with the two-level preconditioner (`mesh::coarse`), needs
/// a bounded number of iterations under refinement (at most 13 on the finest mesh, at most one
/// more per refinement) on the square with the jump coefficient and on the O-grid, and agrees
/// with BoomerAMG on the whole Q2 matrix to 1e-7 of max |u| (both at rtol 1e-10).
fn two_level_iterations_stay_bounded(petsc: &Petsc) {
    let defaults = KspDefaults {
        rtol: 1e-10,
        ..magsim::magnetics::problem::defaults()
    };
    let amg = KspDefaults {
        rtol: 1e-10,
        ..SOLVER
    };
    let y = |x: [f64; 2]| x[1];
    for (name, meshes) in [
        (
            "square",
            [32, 64, 128, 256].map(|n| mesh::rectangle([0.0, 1.0], [0.0, 1.0], n, n)),
        ),
        (
            "O-grid",
            [16, 32, 64, 128].map(|n| mesh::circle([0.5, 0.5], 0.5, n)),
        ),
    ] {
        let (mut its, mut amg_its) = (Vec::new(), Vec::new());
        for m in &meshes {
            let dist = distribute(petsc, m);
            let fixed = m.on_wall.clone();
            let mut two =
                ScalarSystem::new(petsc, m, &dist, fixed.clone(), "tl_", &defaults).unwrap();
            two.assemble(m, &dist, &Inclusion, y).unwrap();
            its.push(two.solve().unwrap().iterations);
            let mut reference = ScalarSystem::new(petsc, m, &dist, fixed, "amg_", &amg).unwrap();
            reference.assemble(m, &dist, &Inclusion, y).unwrap();
            amg_its.push(reference.solve().unwrap().iterations);
            let mut d = [0.0, 0.0];
            two.local_values(|a| {
                reference.local_values(|b| {
                    for (u, v) in a.iter().zip(b) {
                        d[0] = f64::max(d[0], (u - v).abs());
                        d[1] = f64::max(d[1], v.abs());
                    }
                })
            })
            .unwrap()
            .unwrap();
            assert!(
                d[0] <= tol("poisson_convergence.two_level_vs_amg") * d[1],
                "{name}: two-level and AMG differ by {}",
                d[0]
            );
        }
        if petsc.rank() == 0 {
            println!("CG iterations, {name}: two-level {its:?}, BoomerAMG {amg_its:?}");
        }
        let grows = its.windows(2).all(|w| w[1] - w[0] <= 1);
        assert!(its[3] <= 13 && grows, "{name}: iterations {its:?}");
    }
}

/// The initial guess projected on the last two solutions (`magnetics::guess`): under a
/// uniform field turning by 0.1 rad per solve (eq. 15, the inclusion fixed) the third
/// potential is a combination of the first two, so its solve starts at the answer and CG
/// stops within one iteration, where the plain warm start (`-…_guess_history 0`) needs at
/// least five; both find the potential of a fresh solve to 1e-9 of max |A|.
fn projected_guess_follows_a_rotating_field(petsc: &Petsc) {
    let m = mesh::rectangle([0.0, 1.0], [0.0, 1.0], 48, 48);
    let dist = distribute(petsc, &m);
    let defaults = magsim::magnetics::problem::defaults();
    petsc.default_option("-warm_guess_history", "0").unwrap();
    let field = |phi: f64| move |x: [f64; 2]| x[0] * phi.sin() - x[1] * phi.cos();
    let mut results = Vec::new();
    for prefix in ["projected_", "warm_"] {
        let mut sys =
            ScalarSystem::new(petsc, &m, &dist, m.on_wall.clone(), prefix, &defaults).unwrap();
        let mut its = Vec::new();
        for k in 0..3 {
            sys.assemble(&m, &dist, &Inclusion, field(0.1 * k as f64))
                .unwrap();
            its.push(sys.solve().unwrap().iterations);
        }
        let mut fresh =
            ScalarSystem::new(petsc, &m, &dist, m.on_wall.clone(), "fresh_", &defaults).unwrap();
        fresh.assemble(&m, &dist, &Inclusion, field(0.2)).unwrap();
        fresh.solve().unwrap();
        let mut d = [0.0f64, 0.0];
        sys.local_values(|a| {
            fresh.local_values(|b| {
                for (u, v) in a.iter().zip(b) {
                    d = [d[0].max((u - v).abs()), d[1].max(v.abs())];
                }
            })
        })
        .unwrap()
        .unwrap();
        if petsc.rank() == 0 {
            println!(
                "rotating field, {prefix}: CG iterations {its:?}, against a fresh solve {:.1e}",
                d[0] / d[1]
            );
        }
        assert!(
            d[0] <= tol("poisson_convergence.projected_guess_vs_fresh") * d[1],
            "{prefix}: differs from a fresh solve by {d:?}"
        );
        results.push(its[2]);
    }
    assert!(
        results[0] <= 1 && results[1] >= 5,
        "third solve: {} iterations projected, {} warm-started",
        results[0],
        results[1]
    );
}

/// The magnetic assembly recomputes only the cells the particles cover or left and the wall
/// cells (`Coefficients::background`): after assemblies with the particles elsewhere and the
/// field turned, the system must be the one a fresh assembly makes. Solved from zero, both
/// take the same iterations to the same potential (to rounding: the same operations).
fn moved_particles_reassemble_only_their_cells(petsc: &Petsc) {
    use magsim::magnetics::Magnetostatics;
    use magsim::particles::{Disk, DiskBins};
    let m = mesh::circle([0.5, 0.5], 0.5, 40);
    let dist = distribute(petsc, &m);
    let rotating = SourceKind::Rotating {
        b0: 1.0,
        omega: 1.0,
        mason: None,
    };
    let wall = WallPotential::from_field(&Field::single(rotating), 1.0);
    let disks = |shift: f64| -> Vec<Disk> {
        (0..3)
            .map(|i| Disk {
                center: [0.3 + 0.2 * i as f64 + shift, 0.5 + shift],
                radius: 0.06,
                mu_r: 3.0,
                law: magsim::particles::Law::Linear,
            })
            .collect()
    };
    let solve = |mag: &mut Magnetostatics, d: &[Disk], t: f64| {
        mag.assemble(&m, &dist, d, &DiskBins::new(d), t).unwrap();
        mag.set_potential(|v| v.fill(0.0)).unwrap();
        mag.solve().unwrap().iterations
    };
    let mut moved = Magnetostatics::new(petsc, &m, &dist, wall.clone(), 1.0).unwrap();
    for (k, shift) in [0.0, 0.005, -0.1].into_iter().enumerate() {
        solve(&mut moved, &disks(shift), 0.1 * k as f64);
    }
    let its = solve(&mut moved, &disks(0.03), 0.3);
    let mut fresh = Magnetostatics::new(petsc, &m, &dist, wall, 1.0).unwrap();
    let fresh_its = solve(&mut fresh, &disks(0.03), 0.3);
    let (a, b) = (moved.potential(), fresh.potential());
    let (a, b) = (
        a.read(|x| x.to_vec()).unwrap(),
        b.read(|x| x.to_vec()).unwrap(),
    );
    let mut d = [0.0f64, 0.0];
    for (u, v) in a.iter().zip(&b) {
        d = [d[0].max((u - v).abs()), d[1].max(v.abs())];
    }
    if petsc.rank() == 0 {
        println!(
            "moved particles: {its} iterations (fresh assembly {fresh_its}), potentials differ by {:.1e}",
            d[0] / d[1]
        );
    }
    assert_eq!(its, fresh_its, "re-assembled {its}, fresh {fresh_its}");
    assert!(
        d[0] <= tol("poisson_convergence.moved_particles_vs_fresh") * d[1],
        "re-assembled and fresh potentials differ by {d:?}"
    );
}

fn check_rates(name: &str, rank: i32, errors: &[(usize, f64)]) {
    let r = reference("poisson_convergence.q2_l2_rate");
    let mut ok = true;
    for w in errors.windows(2) {
        let rate = (w[0].1 / w[1].1).ln() / (w[1].0 as f64 / w[0].0 as f64).ln();
        if rank == 0 {
            println!(
                "{name}: n = {:4} L2 error {:.3e}  rate {rate:.3}",
                w[1].0, w[1].1
            );
        }
        ok &= rate >= r.value - r.tol;
    }
    assert!(ok, "{name}: L2 rate below 2.8: {errors:?}");
}

fn main() {
    let universe = mpi::initialize().expect("MPI");
    let petsc = Petsc::initialize(&universe, &[]).expect("PETSc");
    let rank = petsc.rank();
    let ns = [8usize, 16, 32, 64];
    let square: Vec<_> = ns
        .iter()
        .map(|&n| {
            let m = mesh::rectangle([0.0, 1.0], [0.0, 1.0], n, n);
            (n, l2_error(&petsc, &m, &Smooth, manufactured))
        })
        .collect();
    check_rates("manufactured, square", rank, &square);
    let circle: Vec<_> = ns
        .iter()
        .map(|&n| {
            let m = mesh::circle([0.2, -0.1], 1.0, n);
            (n, l2_error(&petsc, &m, &Smooth, manufactured))
        })
        .collect();
    check_rates("manufactured, O-grid", rank, &circle);
    let wire: Vec<_> = ns
        .iter()
        .map(|&n| {
            let m = mesh::rectangle([-1.0, 1.0], [-1.0, 1.0], n, n);
            (n, l2_error(&petsc, &m, &Laplace, wire_exact))
        })
        .collect();
    check_rates("wire A = -C ln r, square", rank, &wire);
    let sources: Vec<_> = ns
        .iter()
        .map(|&n| {
            let m = mesh::rectangle([-1.0, 1.0], [-1.0, 1.0], n, n);
            (n, l2_error(&petsc, &m, &Laplace, sources_exact))
        })
        .collect();
    check_rates("3 wires + magnet + bias, square", rank, &sources);
    reassembly_keeps_the_pattern(&petsc, &SOLVER);
    // The two-level default rebuilds PᵀA P and its smoother's eigenvalue estimate from the new
    // values.
    reassembly_keeps_the_pattern(&petsc, &magsim::magnetics::problem::defaults());
    reassembly_refreshes_the_coarse_level(&petsc);
    two_level_iterations_stay_bounded(&petsc);
    projected_guess_follows_a_rotating_field(&petsc);
    moved_particles_reassemble_only_their_cells(&petsc);
    if rank == 0 {
        println!("poisson_convergence: all rates >= 2.8");
    }
}
