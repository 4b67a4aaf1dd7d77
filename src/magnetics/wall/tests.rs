use super::*;
use crate::case::{Source, Waveform};

/// B = curl A = (∂A/∂y, -∂A/∂x) by central differences.
fn curl(w: &WallPotential, x: [f64; 2], t: f64) -> [f64; 2] {
    let e = 1e-6;
    let dy = (w.value([x[0], x[1] + e], t) - w.value([x[0], x[1] - e], t)) / (2.0 * e);
    let dx = (w.value([x[0] + e, x[1]], t) - w.value([x[0] - e, x[1]], t)) / (2.0 * e);
    [dy, -dx]
}

fn source(kind: SourceKind, time: TimeFactor) -> Source {
    Source { kind, time }
}

fn listed(sources: Vec<Source>) -> Field {
    Field {
        sources,
        listed: true,
    }
}

#[test]
fn uniform_and_rotating_potentials_have_the_applied_curl() {
    let u = WallPotential::uniform([0.3, -1.2]);
    let b = curl(&u, [0.4, 2.0], 0.0);
    assert!((b[0] - 0.3).abs() < 1e-8 && (b[1] + 1.2).abs() < 1e-8);
    let rotating = SourceKind::Rotating {
        b0: 2.0,
        omega: 0.5,
        mason: None,
    };
    let phase = 0.4;
    let time = TimeFactor {
        phase,
        amplitude: 1.5,
        ..TimeFactor::default()
    };
    let r = WallPotential::from_field(&listed(vec![source(rotating, time)]), 1.0);
    let t = 1.3;
    let b = curl(&r, [0.1, 0.7], t);
    assert!((b[0] - 3.0 * (0.5 * t + phase).cos()).abs() < 1e-8);
    assert!((b[1] - 3.0 * (0.5 * t + phase).sin()).abs() < 1e-8);
    assert!(r.is_time_dependent() && !u.is_time_dependent());
}

#[test]
fn wire_field_is_biot_savart() {
    // |B| = μ0 I / (2π r) (eq. 36), circumferential.
    let (mu0, i) = (1.5, 4.0);
    let kind = SourceKind::Wire {
        position: [1.0, -1.0],
        current: i,
        images: false,
    };
    let w = WallPotential::from_field(&Field::single(kind), mu0);
    let x = [3.0, 0.5];
    let r = (2.0f64).hypot(1.5);
    let b = curl(&w, x, 0.0);
    let want = mu0 * i / (2.0 * std::f64::consts::PI * r);
    assert!((b[0].hypot(b[1]) - want).abs() < 1e-8);
    assert!((b[0] * 2.0 + b[1] * 1.5).abs() < 1e-8, "B ⟂ r");
}

/// A bias field, an AC wire, a switched magnet and a wire with images.
fn mixed() -> WallPotential {
    let ac = TimeFactor {
        frequency: 0.7,
        phase: 0.2,
        ..TimeFactor::default()
    };
    let switched = TimeFactor {
        frequency: 0.25,
        waveform: Waveform::OnOff,
        amplitude: 2.0,
        ..TimeFactor::default()
    };
    let field = listed(vec![
        source(
            SourceKind::Uniform { b0: [0.1, 0.3] },
            TimeFactor::default(),
        ),
        source(
            SourceKind::Wire {
                position: [0.5, -0.4],
                current: 1.7,
                images: false,
            },
            ac,
        ),
        source(
            SourceKind::Magnet {
                corners: [[1.2, 0.0], [1.6, 1.0]],
                magnetization: [0.4, -0.9],
            },
            switched,
        ),
    ]);
    let mut w = WallPotential::from_field(&field, 1.3);
    w.terms[1].kind = TermKind::Wire {
        position: [0.5, -0.4],
        c: 0.3,
        images: Some(CylinderImages::new([0.5, -0.4], [0.5, 0.5], 0.1, 3.0)),
    };
    w
}

#[test]
fn closed_form_flux_density_is_the_curl_of_the_potential() {
    let w = mixed();
    for t in [0.0, 0.9, 2.6] {
        for x in [[0.0, 0.0], [0.9, 0.95], [0.3, 1.0], [1.0, 0.2]] {
            let (b, want) = (w.flux_density(x, t), curl(&w, x, t));
            let scale = want[0].hypot(want[1]);
            assert!(
                (b[0] - want[0]).abs() < 1e-7 * scale && (b[1] - want[1]).abs() < 1e-7 * scale,
                "t = {t}, x = {x:?}: {b:?} {want:?}"
            );
        }
    }
    assert!(w.is_time_dependent());
}

#[test]
fn sources_superpose_and_switch_with_their_time_factors() {
    let w = mixed();
    let one = |k: usize| WallPotential {
        terms: w.terms.iter().filter(|t| t.source == k).cloned().collect(),
    };
    let (x, t) = ([0.2, 0.8], 1.1);
    let sum: f64 = (0..3).map(|k| one(k).value(x, t)).sum();
    assert!((w.value(x, t) - sum).abs() < 1e-15 * sum.abs().max(1.0));
    // The on-off magnet: on for cos(2π·0.25 t) >= 0, i.e. t in [0, 1] and [3, 5], off in (1, 3).
    let magnet = one(2);
    assert_eq!(magnet.value(x, 2.0), 0.0);
    let on = magnet.value(x, 0.5);
    assert!(on != 0.0 && (magnet.value(x, 3.5) - on).abs() < 1e-15);
    // The AC wire: s(t) = cos(2π·0.7 t + 0.2).
    let wire = one(1);
    let s = (2.0 * std::f64::consts::PI * 0.7 * t + 0.2).cos();
    let peak = wire.value(
        x,
        (2.0 * std::f64::consts::PI - 0.2) / (2.0 * std::f64::consts::PI * 0.7),
    );
    assert!((wire.value(x, t) - s * peak).abs() < 1e-12 * peak.abs());
}

#[test]
fn magnet_far_field_is_a_line_dipole() {
    // Moment per length m = M × area; a line dipole has A = (μ0/2π) (m × r)_z / r².
    let (mu0, m, corners) = (1.0, [0.3, 0.8], [[-0.05, -0.1], [0.05, 0.1]]);
    let kind = SourceKind::Magnet {
        corners,
        magnetization: m,
    };
    let w = WallPotential::from_field(&Field::single(kind), mu0);
    let area = 0.1 * 0.2;
    for x in [[40.0, 10.0], [-30.0, 25.0]] {
        let r2 = x[0] * x[0] + x[1] * x[1];
        let want = mu0 / (2.0 * std::f64::consts::PI) * area * (m[0] * x[1] - m[1] * x[0]) / r2;
        assert!((w.value(x, 0.0) - want).abs() < 1e-4 * want.abs(), "{x:?}");
    }
}
