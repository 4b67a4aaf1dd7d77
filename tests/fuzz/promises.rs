//! What a validated case promises, restated by brute force independently of
//! `src/case/validate.rs`, so that a validation hole fails the case-file properties.
use std::path::Path;

use magsim::case::{Case, Domain, LawKind, MeshKind, SourceKind};

/// Fail with `what` unless `cond`.
fn ensure(cond: bool, what: impl FnOnce() -> String) -> Result<(), String> {
    if cond {
        Ok(())
    } else {
        Err(what())
    }
}

fn finite(v: f64, key: &str) -> Result<(), String> {
    ensure(v.is_finite(), || format!("valid case with {key} = {v}"))
}

fn positive(v: f64, key: &str) -> Result<(), String> {
    ensure(v.is_finite() && v > 0.0, || {
        format!("valid case with {key} = {v}")
    })
}

/// The element counts of the mesh kind and domain kind, and only those.
fn mesh_promises(case: &Case) -> Result<(), String> {
    let m = &case.mesh;
    let o_grid = |n: Option<usize>| matches!(n, Some(n) if n >= 8 && n % 4 == 0);
    let ok = match (m.kind, &case.domain) {
        (MeshKind::Regular, Domain::Rectangle { .. }) => {
            m.n.is_none() && m.nx.is_some_and(|n| n >= 1) && m.ny.is_some_and(|n| n >= 1)
        }
        (MeshKind::Regular, Domain::Circle { .. }) | (MeshKind::Fitted, _) => {
            o_grid(m.n) && m.nx.is_none() && m.ny.is_none()
        }
    };
    ensure(ok, || format!("valid case with mesh {m:?}"))?;
    if m.kind == MeshKind::Regular {
        ensure((1..=16).contains(&m.cut_subdivisions), || {
            format!(
                "valid case with mesh.cut_subdivisions = {}",
                m.cut_subdivisions
            )
        })?;
    }
    // The mesh spacing the mesher divides the domain into: finite and not zero.
    positive(case.element_size(), "the element size")
}

/// Signed distance from `p` to the boundary, positive inside (restated from the docs).
fn inside_by(domain: &Domain, p: [f64; 2]) -> f64 {
    match *domain {
        Domain::Rectangle { x, y } => [p[0] - x[0], x[1] - p[0], p[1] - y[0], y[1] - p[1]]
            .into_iter()
            .fold(f64::INFINITY, f64::min),
        Domain::Circle { center, radius } => radius - (p[0] - center[0]).hypot(p[1] - center[1]),
    }
}

fn field_promises(case: &Case) -> Result<(), String> {
    let many = case.field.sources.len() > 1;
    for s in &case.field.sources {
        let t = s.time;
        finite(t.amplitude, "field amplitude")?;
        finite(t.phase, "field phase")?;
        ensure(t.frequency.is_finite() && t.frequency >= 0.0, || {
            format!("frequency {}", t.frequency)
        })?;
        source_promises(case, &s.kind, many)?;
    }
    Ok(())
}

fn source_promises(case: &Case, kind: &SourceKind, many: bool) -> Result<(), String> {
    match *kind {
        SourceKind::Uniform { b0 } => b0.iter().try_for_each(|&b| finite(b, "field.b0")),
        SourceKind::Rotating {
            b0,
            omega,
            mason: None,
        } => {
            finite(omega, "field.omega")?;
            ensure(b0.is_finite() && b0 >= 0.0, || format!("field.b0 = {b0}"))
        }
        SourceKind::Rotating {
            omega,
            mason: Some(ma),
            ..
        } => {
            ensure(!many, || "mason with several sources".into())?;
            positive(ma, "field.mason")?;
            let units = [omega, case.fluid.viscosity, case.fluid.permeability];
            ensure(units == [1.0; 3], || format!("mason run with {units:?}"))?;
            let mu0 = case.particles.first().map_or(2.0, |p| p.low_field_mu_r());
            let same = case.particles.iter().all(|p| p.low_field_mu_r() == mu0);
            ensure(mu0 > 1.0 && same, || "mason run with unequal mu_r".into())?;
            // |B0| = 1/sqrt(χ Ma): 0 once χ Ma overflows (as b0 = 0, allowed), never inf.
            let b = case.mason_field().unwrap_or(f64::NAN);
            ensure(b.is_finite() && b >= 0.0, || {
                format!("mason run with |B0| = {b}")
            })
        }
        SourceKind::Magnet {
            corners: [[x0, y0], [x1, y1]],
            magnetization,
        } => {
            let all = [x0, y0, x1, y1, magnetization[0], magnetization[1]];
            all.iter().try_for_each(|&v| finite(v, "magnet"))?;
            ensure(x0 < x1 && y0 < y1, || "magnet corners unordered".into())?;
            // No point of the block (sampled on its boundary and inside) lies in the domain.
            let n = 16;
            let inside = (0..=n)
                .flat_map(|i| (0..=n).map(move |j| (i, j)))
                .any(|(i, j)| {
                    let p = [
                        x0 + (x1 - x0) * i as f64 / n as f64,
                        y0 + (y1 - y0) * j as f64 / n as f64,
                    ];
                    inside_by(&case.domain, p) >= 0.0
                });
            ensure(!inside, || "magnet inside the domain".into())
        }
        SourceKind::Wire {
            position, current, ..
        } => {
            finite(current, "field.current")?;
            position
                .iter()
                .try_for_each(|&v| finite(v, "field.position"))?;
            let d = inside_by(&case.domain, position);
            ensure(d < 0.0, || format!("wire {d} inside the domain"))
        }
    }
}

fn particle_promises(case: &Case) -> Result<(), String> {
    let ps = &case.particles;
    for (i, p) in ps.iter().enumerate() {
        let key = |k: &str| format!("particles[{i}].{k}");
        p.center
            .iter()
            .chain(&p.force)
            .chain([&p.torque])
            .try_for_each(|&v| finite(v, &key("center/force/torque")))?;
        positive(p.radius, &key("radius"))?;
        match p.law {
            LawKind::Linear => positive(p.mu_r.unwrap_or(f64::NAN), &key("mu_r"))?,
            _ => {
                ensure(p.mu_r.is_none(), || {
                    format!("{} with mu_r and a law", key("mu_r"))
                })?;
                positive(p.chi0.unwrap_or(f64::NAN), &key("chi0"))?;
                positive(p.ms.unwrap_or(f64::NAN), &key("ms"))?;
            }
        }
        let gap = inside_by(&case.domain, p.center);
        ensure(gap >= p.radius * (1.0 - 1e-9), || {
            format!(
                "valid case with particle {i} (r = {}) {gap} from the wall",
                p.radius
            )
        })?;
        for (j, q) in ps[..i].iter().enumerate() {
            let d = (p.center[0] - q.center[0]).hypot(p.center[1] - q.center[1]);
            ensure(d >= (p.radius + q.radius) * (1.0 - 1e-9), || {
                format!("valid case with particles {j} and {i} overlapping: distance {d:e}")
            })?;
        }
    }
    if case.mesh.kind == MeshKind::Regular {
        if let Some(r) = ps.iter().map(|p| p.radius).reduce(f64::min) {
            let spans = 2.0 * r / case.element_size();
            ensure(spans >= 4.0 * (1.0 - 1e-6), || {
                format!("valid case with the smallest diameter spanning {spans} elements")
            })?;
        }
    }
    Ok(())
}

fn fitted_promises(case: &Case) -> Result<(), String> {
    let [p] = case.particles.as_slice() else {
        return Err(format!("fitted with {} particles", case.particles.len()));
    };
    let (center, half) = match case.domain {
        Domain::Rectangle { x, y } => {
            let (w, h) = (x[1] - x[0], y[1] - y[0]);
            ensure((w - h).abs() <= 1e-6 * w, || format!("fitted {w} x {h}"))?;
            ([0.5 * (x[0] + x[1]), 0.5 * (y[0] + y[1])], 0.5 * w)
        }
        Domain::Circle { center, radius } => (center, radius),
    };
    let off = (p.center[0] - center[0]).hypot(p.center[1] - center[1]);
    ensure(off <= 1e-6 * half && p.radius < 0.5 * half, || {
        format!("fitted particle {p:?} in a cavity at {center:?}, half-width {half}")
    })?;
    ensure(case.time.t_end == 0.0, || "fitted with t_end > 0".into())
}

/// What a validated case promises, restated independently of `validate.rs`.
pub fn promises(case: &Case) -> Result<(), String> {
    match case.domain {
        Domain::Rectangle { x, y } => {
            for (v, key) in [(x, "domain.x"), (y, "domain.y")] {
                finite(v[0], key)?;
                finite(v[1], key)?;
                ensure(v[0] < v[1], || format!("{key} = {v:?}"))?;
            }
        }
        Domain::Circle { center, radius } => {
            finite(center[0], "domain.center")?;
            finite(center[1], "domain.center")?;
            positive(radius, "domain.radius")?;
        }
    }
    mesh_promises(case)?;
    positive(case.fluid.viscosity, "fluid.viscosity")?;
    positive(case.fluid.permeability, "fluid.permeability")?;
    field_promises(case)?;
    positive(case.time.dt, "time.dt")?;
    let t_end = case.time.t_end;
    ensure(t_end.is_finite() && t_end >= 0.0, || {
        format!("t_end = {t_end}")
    })?;
    ensure(case.output.every >= 1, || "output.every = 0".into())?;
    ensure(!case.output.dir.trim().is_empty(), || {
        "blank output.dir".into()
    })?;
    particle_promises(case)?;
    positive(
        case.stokes.collocation_density,
        "stokes.collocation_density",
    )?;
    let points = case.stokes.collocation_points;
    ensure(points.is_none_or(|n| n >= 3), || {
        format!("{points:?} points")
    })?;
    let c = &case.contact;
    for (v, key) in [
        (c.range, "range"),
        (c.strength, "strength"),
        (c.chain_gap, "gap"),
    ] {
        v.map_or(Ok(()), |v| positive(v, key))?;
    }
    if case.mesh.kind == MeshKind::Fitted {
        fitted_promises(case)?;
    }
    // A valid case survives a serialise / re-read round trip unchanged (Mason runs too).
    let text = toml::to_string(case).map_err(|e| format!("cannot serialise: {e}"))?;
    match Case::from_str(&text, Path::new("round-trip.toml")) {
        Ok(back) if back == *case => Ok(()),
        other => Err(format!("round trip of\n{text}\ngave {other:?}")),
    }
}
