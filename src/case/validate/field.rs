//! `[field]`: every source finite and outside the domain where its potential is singular,
//! a time factor that is a number at every t, and the Mason-number run's one rotating source.
use super::{clearance, finite, finite_pair, issue, non_negative, positive, Check};
use crate::case::{Case, Domain, Source, SourceKind};

/// Each source in turn; the first problem found.
pub(super) fn check_field(case: &Case) -> Check {
    let many = case.field.sources.len() > 1;
    for (i, s) in case.field.sources.iter().enumerate() {
        let key = |name: &str| case.field.key(i, name);
        check_time(s, &key)?;
        match s.kind {
            SourceKind::Uniform { b0 } => finite_pair(b0, &key("b0"))?,
            SourceKind::Rotating {
                b0,
                omega,
                mason: None,
            } => {
                non_negative(b0, &key("b0"), "the field magnitude |B0|")?;
                finite(omega, &key("omega"))?;
            }
            SourceKind::Rotating {
                omega,
                mason: Some(ma),
                ..
            } => {
                if many {
                    return Err(issue(
                        key("mason"),
                        "`mason` sets |B0| of a run with one rotating source, and this field \
                         has several",
                        "give the rotating source `b0` instead of `mason`, or remove the \
                         other sources",
                    ));
                }
                check_mason(case, ma, omega, &key)?;
            }
            SourceKind::Wire {
                position, current, ..
            } => check_wire(case, position, current, &key)?,
            SourceKind::Magnet {
                corners,
                magnetization,
            } => check_magnet(&case.domain, corners, magnetization, &key)?,
        }
    }
    Ok(())
}

/// amplitude and phase finite, frequency finite and >= 0.
fn check_time(s: &Source, key: &dyn Fn(&str) -> String) -> Check {
    finite(s.time.amplitude, &key("amplitude"))?;
    finite(s.time.phase, &key("phase"))?;
    non_negative(s.time.frequency, &key("frequency"), "the frequency")
}

fn check_wire(
    case: &Case,
    position: [f64; 2],
    current: f64,
    key: &dyn Fn(&str) -> String,
) -> Check {
    let k = key("position");
    finite_pair(position, &k)?;
    finite(current, &key("current"))?;
    if clearance(&case.domain, position) < 0.0 {
        return Ok(());
    }
    Err(issue(
        &k,
        format!(
            "the wire at ({}, {}) lies inside or on the boundary of the domain, where its \
             potential A = -mu_0 I ln r / (2 pi) is singular",
            position[0], position[1]
        ),
        format!("move `{k}` outside the domain"),
    ))
}

/// Corners ordered, magnetisation finite, and the block apart from the domain (its surface
/// currents make A's gradient singular on its sides).
fn check_magnet(
    domain: &Domain,
    corners: [[f64; 2]; 2],
    magnetization: [f64; 2],
    key: &dyn Fn(&str) -> String,
) -> Check {
    let k = key("corners");
    finite_pair(corners[0], &k)?;
    finite_pair(corners[1], &k)?;
    finite_pair(magnetization, &key("magnetization"))?;
    let [[x0, y0], [x1, y1]] = corners;
    if !(x0 < x1 && y0 < y1) {
        return Err(issue(
            &k,
            format!("the corners [[{x0}, {y0}], [{x1}, {y1}]] do not span a rectangle"),
            format!("write `{k}` as [[x0, y0], [x1, y1]] with x0 < x1 and y0 < y1"),
        ));
    }
    // The closest point of the block to the domain, and whether the two overlap.
    let apart = match *domain {
        Domain::Rectangle { x, y } => x1 < x[0] || x0 > x[1] || y1 < y[0] || y0 > y[1],
        Domain::Circle { center, radius } => {
            let q = [center[0].clamp(x0, x1), center[1].clamp(y0, y1)];
            (q[0] - center[0]).hypot(q[1] - center[1]) > radius
        }
    };
    if apart {
        return Ok(());
    }
    Err(issue(
        &k,
        format!(
            "the magnet [[{x0}, {y0}], [{x1}, {y1}]] overlaps or touches the domain; the \
             field inside a magnet is not modelled"
        ),
        format!("move `{k}` so that the block lies wholly outside the domain"),
    ))
}

/// The nondimensional Mason-number run (eqs. 39–45) fixes η = μ0 = ω = 1 and needs one
/// susceptibility χ_p = μ_r - 1 > 0 shared by all particles.
fn check_mason(case: &Case, ma: f64, omega: f64, key: &dyn Fn(&str) -> String) -> Check {
    let mason = key("mason");
    positive(ma, &mason, "the Mason number")?;
    let nondim = format!("with `{mason}` the run is nondimensional (eqs. 39–44)");
    for (k, v) in [
        (key("omega"), omega),
        ("fluid.viscosity".to_string(), case.fluid.viscosity),
        ("fluid.permeability".to_string(), case.fluid.permeability),
    ] {
        if v != 1.0 {
            return Err(issue(
                &k,
                format!("{nondim}: it must be 1, found {v}"),
                format!("remove `{k}` (or set it to 1)"),
            ));
        }
    }
    let chi: Vec<f64> = case
        .particles
        .iter()
        .map(|p| p.low_field_mu_r() - 1.0)
        .collect();
    // Name the first particle with mu_r <= 1 (or not finite), else the first unlike particle 0.
    let bad = chi.iter().position(|&c| !(c.is_finite() && c > 0.0));
    if let Some(i) = bad.or_else(|| chi.iter().position(|&c| c != chi[0])) {
        return Err(issue(
            format!("particles[{i}].mu_r"),
            format!("{nondim}: all particles need the same mu_r > 1 (χ_p = mu_r - 1 sets |B0|)"),
            "give every particle the same mu_r > 1, or use `b0` instead of `mason`",
        ));
    }
    let b0 = case.mason_field().unwrap_or(0.0);
    let msg = format!("the Mason number {ma} is so small that |B0| = 1/sqrt(χ_p Ma) overflows");
    let fix =
        format!("set `{mason}` to a realistic value (cases/chain-ma*.toml use 0.0005 to 0.1)");
    if b0.is_finite() {
        return Ok(());
    }
    Err(issue(mason, msg, fix))
}
