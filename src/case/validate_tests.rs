//! Unit tests of the case validation: every rule rejects at its dotted key with a fix.
use super::*;
use crate::case::{Field, Fluid, LawKind, MeshSpec, Output, Solver, SourceKind, Time};

fn particle(x: f64, y: f64, r: f64) -> ParticleSpec {
    ParticleSpec {
        center: [x, y],
        radius: r,
        mu_r: Some(2.0),
        law: LawKind::Linear,
        chi0: None,
        ms: None,
        force: [0.0, 0.0],
        torque: 0.0,
    }
}

/// A rectangle [0, w] x [0, h] with an nx x ny mesh and a uniform field.
fn rect(w: f64, h: f64, nx: usize, ny: usize, particles: Vec<ParticleSpec>) -> Case {
    Case {
        domain: Domain::Rectangle {
            x: [0.0, w],
            y: [0.0, h],
        },
        mesh: MeshSpec {
            kind: MeshKind::Regular,
            n: None,
            nx: Some(nx),
            ny: Some(ny),
            cut_subdivisions: 4,
            permeability: Default::default(),
        },
        fluid: Fluid::default(),
        field: Field::single(SourceKind::Uniform { b0: [1.0, 0.0] }),
        particles,
        time: Time::default(),
        output: Output::default(),
        solver: Solver::default(),
        stokes: crate::case::StokesSpec::default(),
        contact: crate::case::ContactSpec::default(),
        flow: crate::case::FlowSpec::default(),
        injection: None,
        capture: None,
    }
}

fn key_of(case: &Case) -> Option<String> {
    check_all(case).err().map(|i| i.key)
}

#[test]
fn touching_is_allowed_overlap_is_not() {
    // Touching each other and the walls x = 0, y = 0, across a bin boundary.
    let ok = rect(
        1.0,
        1.0,
        40,
        40,
        vec![particle(0.1, 0.1, 0.1), particle(0.3, 0.1, 0.1)],
    );
    assert_eq!(key_of(&ok), None);
    let diag = 0.2 / 2f64.sqrt();
    let ok = rect(
        1.0,
        1.0,
        40,
        40,
        vec![
            particle(0.3, 0.3, 0.1),
            particle(0.3 + diag, 0.3 + diag, 0.1),
        ],
    );
    assert_eq!(key_of(&ok), None);
    let bad = rect(
        1.0,
        1.0,
        40,
        40,
        vec![particle(0.1, 0.1, 0.1), particle(0.2999, 0.1, 0.1)],
    );
    assert_eq!(key_of(&bad).as_deref(), Some("particles[1].center"));
    // Mixed sizes: the big one decides the bin size.
    let mixed = vec![
        particle(0.5, 0.5, 0.2),
        particle(0.5, 0.75, 0.06),
        particle(0.9, 0.1, 0.05),
    ];
    assert_eq!(
        key_of(&rect(1.0, 1.0, 100, 100, mixed)).as_deref(),
        Some("particles[1].center")
    );
}

#[test]
fn lattice_of_40000_is_linear() {
    let n = 200;
    let ps = (0..n * n)
        .map(|k| particle(0.5 + (k % n) as f64, 0.5 + (k / n) as f64, 0.5))
        .collect();
    let case = rect(n as f64, n as f64, 4 * n, 4 * n, ps);
    let start = std::time::Instant::now();
    assert_eq!(key_of(&case), None);
    assert!(start.elapsed().as_secs_f64() < 2.0, "{:?}", start.elapsed());
}

#[test]
fn rectangle_resolution_fix_names_failing_counts() {
    // r = 0.05: h must be <= 0.025, so nx >= 2 / 0.025 = 80, ny >= 40.
    let one = rect(2.0, 1.0, 40, 40, vec![particle(1.0, 0.5, 0.05)]);
    let i = check_all(&one).expect_err("too coarse in x");
    assert_eq!(i.key, "mesh.nx");
    assert!(i.fix.starts_with("set mesh.nx >= 80,"), "{}", i.fix);
    let both = rect(2.0, 1.0, 20, 20, vec![particle(1.0, 0.5, 0.05)]);
    let i = check_all(&both).expect_err("too coarse");
    assert!(
        i.fix.starts_with("set mesh.nx >= 80 and mesh.ny >= 40,"),
        "{}",
        i.fix
    );
    assert_eq!(
        key_of(&rect(2.0, 1.0, 80, 40, vec![particle(1.0, 0.5, 0.05)])),
        None
    );
}

#[test]
fn extreme_values_do_not_panic() {
    let tiny = rect(1.0, 1.0, 8, 8, vec![particle(0.5, 0.5, 1e-300)]);
    let i = check_all(&tiny).expect_err("too coarse");
    assert_eq!(i.key, "mesh.nx");
    let mut circle = tiny.clone();
    circle.domain = Domain::Circle {
        center: [0.5, 0.5],
        radius: 0.5,
    };
    circle.mesh = MeshSpec {
        kind: MeshKind::Regular,
        n: Some(8),
        nx: None,
        ny: None,
        cut_subdivisions: 4,
        permeability: Default::default(),
    };
    assert_eq!(key_of(&circle).as_deref(), Some("mesh.n"));
    let far = vec![
        particle(1e307, 1e307, 1e-300),
        particle(-1e307, 1e307, 1e-300),
    ];
    let mut huge = rect(1e308, 1e308, usize::MAX, usize::MAX, far);
    huge.domain = Domain::Rectangle {
        x: [-1e308, 1e308],
        y: [-1e308, 1e308],
    };
    let _ = check_all(&huge);
    assert_eq!(round_up_to_4(usize::MAX), usize::MAX);
    assert_eq!(count_at_least(f64::INFINITY), usize::MAX);
    assert_eq!(count_at_least(80.0 + 1e-12), 80);
}

#[test]
fn field_time_output_and_fitted_checks() {
    let mut c = rect(1.0, 1.0, 40, 40, vec![particle(0.5, 0.5, 0.1)]);
    c.field = Field::single(SourceKind::Wire {
        images: false,
        position: [1.0, 0.5],
        current: 1.0,
    });
    assert_eq!(
        key_of(&c).as_deref(),
        Some("field.position"),
        "wire on the boundary"
    );
    c.field = Field::single(SourceKind::Wire {
        images: false,
        position: [1.0 + 1e-9, 0.5],
        current: 1.0,
    });
    assert_eq!(key_of(&c), None);
    c.field = Field::single(SourceKind::Rotating {
        b0: -1.0,
        omega: 1.0,
        mason: None,
    });
    assert_eq!(key_of(&c).as_deref(), Some("field.b0"));
    c.field = Field::single(SourceKind::Rotating {
        b0: 0.0,
        omega: 2.0,
        mason: Some(0.002),
    });
    assert_eq!(key_of(&c).as_deref(), Some("field.omega"));
    c.field = Field::single(SourceKind::Rotating {
        b0: 0.0,
        omega: 1.0,
        mason: Some(-1.0),
    });
    assert_eq!(key_of(&c).as_deref(), Some("field.mason"));
    c.field = Field::single(SourceKind::Uniform { b0: [0.0, 0.0] });
    c.time.t_end = -1.0;
    assert_eq!(key_of(&c).as_deref(), Some("time.t_end"));
    c.time.t_end = 1.0;
    c.output.dir = "  ".into();
    assert_eq!(key_of(&c).as_deref(), Some("output.dir"));
    c.output.dir = "out".into();
    c.particles[0].mu_r = Some(0.5); // diamagnetic relative to the fluid: allowed
    assert_eq!(key_of(&c), None);
    c.mesh.kind = MeshKind::Fitted;
    // A fitted mesh counts `n` across the particle; nx/ny are foreign to it.
    assert_eq!(key_of(&c).as_deref(), Some("mesh.nx"));
    c.mesh.nx = Some(0);
    assert_eq!(key_of(&c).as_deref(), Some("mesh.nx"));
}

#[test]
fn the_ring_moves_at_most_half_an_element() {
    let mut case = rect(1.0, 1.0, 40, 40, vec![particle(0.5, 0.5, 0.1)]);
    for (shift, ok) in [
        (0.0, true),
        (0.5, true),
        (-0.5, true),
        (0.51, false),
        (f64::NAN, false),
    ] {
        case.stokes.ring_shift = Some(shift);
        let want = (!ok).then(|| "stokes.ring_shift".to_string());
        assert_eq!(key_of(&case), want, "ring_shift = {shift}");
    }
}
