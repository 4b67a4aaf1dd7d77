//! Validation of a parsed [`Case`]: positive sizes, finite numbers, the mesh keys that fit
//! the domain kind, particles inside the domain and not overlapping (O(N) bin grid), and a
//! mesh fine enough for the smallest particle. The first problem found is returned.

use std::collections::HashMap;
use std::path::Path;

mod field;
mod flow;
mod injection;

use super::{Case, CaseError, Domain, LawKind, MeshKind, ParticleSpec};
use field::check_field;
use flow::check_flow;
use injection::check_injection;

/// Relative tolerance for "touching" (particle–particle and particle–wall contact).
const CONTACT_TOL: f64 = 1e-12;
/// Relative tolerance of the mesh-resolution criterion.
const RESOLUTION_TOL: f64 = 1e-9;
/// A particle diameter must span at least this many elements.
const MIN_ELEMENTS_PER_DIAMETER: f64 = 4.0;

/// A problem at a dotted key, before the file name is attached.
#[derive(Debug)]
struct Issue {
    key: String,
    message: String,
    fix: String,
}

type Check = Result<(), Issue>;

fn issue(key: impl Into<String>, message: impl Into<String>, fix: impl Into<String>) -> Issue {
    Issue {
        key: key.into(),
        message: message.into(),
        fix: fix.into(),
    }
}

/// Validate `case`; errors name `path`.
pub(super) fn validate(case: &Case, path: &Path) -> Result<(), CaseError> {
    check_all(case).map_err(|i| CaseError::new(path, i.key, i.message, i.fix))
}

fn check_all(case: &Case) -> Check {
    check_domain(&case.domain)?;
    check_mesh(case)?;
    // A domain size that over- or underflows f64 leaves no usable mesh spacing.
    let h = case.element_size();
    let msg = format!("the element size (domain size / element count) is {h}");
    let fix = "rescale the case's lengths, e.g. to 1e-6..1e6";
    require(h.is_normal(), "domain", msg, fix)?;
    positive(case.fluid.viscosity, "fluid.viscosity", "the viscosity")?;
    positive(
        case.fluid.permeability,
        "fluid.permeability",
        "the permeability",
    )?;
    check_field(case)?;
    check_flow(case)?;
    check_injection(case)?;
    positive(case.time.dt, "time.dt", "the time step")?;
    non_negative(case.time.t_end, "time.t_end", "the end time")?;
    check_output(case)?;
    for (i, p) in case.particles.iter().enumerate() {
        check_particle(i, p, &case.domain)?;
    }
    check_overlaps(&case.particles)?;
    check_resolution(case)?;
    check_stokes(case)?;
    check_fitted(case)
}

/// `[stokes]` and the particles' external loads.
fn check_stokes(case: &Case) -> Check {
    let s = &case.stokes;
    positive(
        s.collocation_density,
        "stokes.collocation_density",
        "the number of collocation points per element length",
    )?;
    finite(s.shift(), "stokes.ring_shift")?;
    let fix = "set `stokes.ring_shift` between -0.5 and 0.5 element lengths";
    let shift = format!(
        "the ring may move at most half an element, found {}",
        s.shift()
    );
    require(s.shift().abs() <= 0.5, "stokes.ring_shift", shift, fix)?;
    if let Some(n) = s.collocation_points {
        if n < 3 {
            return Err(issue(
                "stokes.collocation_points",
                format!("a rigid ring needs at least 3 points, found {n}"),
                "set `stokes.collocation_points` ≥ 3, or remove it to use the density",
            ));
        }
    }
    let c = &case.contact;
    for (key, v) in [
        ("contact.range", c.range),
        ("contact.strength", c.strength),
        ("contact.chain_gap", c.chain_gap),
    ] {
        if let Some(v) = v {
            positive(v, key, "this contact parameter")?;
        }
    }
    if let Some(g) = c.min_gap {
        non_negative(g, "contact.min_gap", "the smallest gap")?;
    }
    if let Some(g) = c.magnetic_range {
        non_negative(
            g,
            "contact.magnetic_range",
            "the near-contact magnetic range",
        )?;
    }
    for (i, p) in case.particles.iter().enumerate() {
        finite_pair(p.force, &format!("particles[{i}].force"))?;
        finite(p.torque, &format!("particles[{i}].torque"))?;
    }
    Ok(())
}

/// `Ok` if `ok`, else an issue at `key`.
fn require(ok: bool, key: &str, message: String, fix: &str) -> Check {
    ok.then_some(()).ok_or_else(|| issue(key, message, fix))
}

/// `v` must be a finite number.
fn finite(v: f64, key: &str) -> Check {
    let fix = format!("set `{key}` to a finite number (nan and inf are not allowed)");
    require(
        v.is_finite(),
        key,
        format!("{v} is not a finite number"),
        &fix,
    )
}

/// Both components of `p` must be finite.
fn finite_pair(p: [f64; 2], key: &str) -> Check {
    finite(p[0], key)?;
    finite(p[1], key)
}

/// `v` must be finite and > 0; `what` describes it in the message.
fn positive(v: f64, key: &str, what: &str) -> Check {
    finite(v, key)?;
    let fix = format!("set `{key}` to a positive value");
    require(v > 0.0, key, format!("{what} must be > 0, found {v}"), &fix)
}

/// `v` must be finite and >= 0.
fn non_negative(v: f64, key: &str, what: &str) -> Check {
    finite(v, key)?;
    let fix = format!("set `{key}` to zero or a positive value");
    require(
        v >= 0.0,
        key,
        format!("{what} must be >= 0, found {v}"),
        &fix,
    )
}

/// Finite coordinates, x0 < x1, y0 < y1, radius > 0.
fn check_domain(domain: &Domain) -> Check {
    match *domain {
        Domain::Rectangle { x, y } => {
            for (v, key) in [(x, "domain.x"), (y, "domain.y")] {
                finite_pair(v, key)?;
                if v[0] >= v[1] {
                    return Err(issue(
                        key,
                        format!(
                            "the interval [{}, {}] is empty: need lower < upper",
                            v[0], v[1]
                        ),
                        format!("set `{key}` = [lower, upper] with lower < upper"),
                    ));
                }
            }
            Ok(())
        }
        Domain::Circle { center, radius } => {
            finite_pair(center, "domain.center")?;
            positive(radius, "domain.radius", "the domain radius")
        }
    }
}

/// A mesh count that must be present and >= 1.
fn count(value: Option<usize>, key: &str, domain_kind: &str) -> Result<usize, Issue> {
    match value {
        None => Err(issue(
            key,
            format!("missing: a {domain_kind} domain needs `{key}`"),
            format!("add `{key}` = <number of elements> to [mesh]"),
        )),
        Some(0) => Err(issue(
            key,
            "the element count must be >= 1, found 0",
            format!("set `{key}` to at least 1"),
        )),
        Some(n) => Ok(n),
    }
}

/// A mesh key that this domain kind does not use.
fn unused_key(present: bool, key: &str, domain_kind: &str, uses: &str) -> Check {
    if !present {
        return Ok(());
    }
    Err(issue(
        key,
        format!("a {domain_kind} domain does not use `{key}`; it uses {uses}"),
        format!("remove `{key}` and set {uses}"),
    ))
}

/// The right count keys for the domain kind; the circle O-grid needs n = 4k >= 8.
fn check_mesh(case: &Case) -> Check {
    let mesh = &case.mesh;
    if mesh.kind == MeshKind::Fitted {
        return check_fitted_counts(case);
    }
    match case.domain {
        Domain::Rectangle { .. } => {
            unused_key(
                mesh.n.is_some(),
                "mesh.n",
                "rectangle",
                "`mesh.nx` and `mesh.ny`",
            )?;
            count(mesh.nx, "mesh.nx", "rectangle")?;
            count(mesh.ny, "mesh.ny", "rectangle")?;
        }
        Domain::Circle { .. } => {
            let uses = "`mesh.n` (elements across the diameter)";
            unused_key(mesh.nx.is_some(), "mesh.nx", "circle", uses)?;
            unused_key(mesh.ny.is_some(), "mesh.ny", "circle", uses)?;
            let n = count(mesh.n, "mesh.n", "circle")?;
            if n < 8 || n % 4 != 0 {
                return Err(issue(
                    "mesh.n",
                    format!(
                        "the circle O-grid needs n to be a multiple of 4 and at least 8, found {n}"
                    ),
                    format!("set `mesh.n` = {}", round_up_to_4(n.max(8))),
                ));
            }
        }
    }
    if !(1..=16).contains(&mesh.cut_subdivisions) {
        return Err(issue(
            "mesh.cut_subdivisions",
            format!("must be between 1 and 16, found {}", mesh.cut_subdivisions),
            "set `mesh.cut_subdivisions` = 4 (the default) or 1 (the paper's plain Gauss rule)"
                .to_string(),
        ));
    }
    Ok(())
}

/// Linear: `mu_r` > 0 and no saturation keys; saturating: chi0 > 0, ms > 0 and no `mu_r`.
fn check_law(p: &ParticleSpec, key: &dyn Fn(&str) -> String) -> Check {
    let (mu_r, chi0, ms) = (key("mu_r"), key("chi0"), key("ms"));
    if p.law == LawKind::Linear {
        let foreign = [(&chi0, p.chi0.is_some()), (&ms, p.ms.is_some())];
        if let Some((k, _)) = foreign.iter().find(|(_, set)| *set) {
            return Err(issue(
                *k,
                "chi0 and ms belong to a saturating law, and this particle is linear",
                format!("add `law = \"frohlich-kennelly\"` (or \"langevin\") or remove `{k}`"),
            ));
        }
        let Some(m) = p.mu_r else {
            return Err(issue(
                &mu_r,
                "missing field `mu_r`: a linear particle needs its relative permeability",
                format!("add `{mu_r} = 2.0` (paramagnetic particles have mu_r > 1)"),
            ));
        };
        finite(m, &mu_r)?;
        let fix = format!("set `{mu_r}` > 0 (paramagnetic particles have mu_r > 1)");
        let msg = format!("the relative permeability must be > 0, found {m}");
        return require(m > 0.0, &mu_r, msg, &fix);
    }
    if p.mu_r.is_some() {
        return Err(issue(
            &mu_r,
            "a saturating particle has no constant mu_r: its low-field value is 1 + chi0",
            format!("remove `{mu_r}` and give `{chi0}` and `{ms}`"),
        ));
    }
    for (k, v, what) in [
        (&chi0, p.chi0, "the initial susceptibility"),
        (&ms, p.ms, "the saturation magnetisation"),
    ] {
        let Some(v) = v else {
            return Err(issue(
                k,
                format!("missing field `{k}`: a saturating law needs {what}"),
                format!("add `{k}` > 0"),
            ));
        };
        positive(v, k, what)?;
    }
    Ok(())
}

/// Output every >= 1 and a non-empty directory.
fn check_output(case: &Case) -> Check {
    if case.output.every == 0 {
        return Err(issue(
            "output.every",
            "the output interval must be >= 1 step, found 0",
            "set `output.every` = 1 to write every step",
        ));
    }
    if case.output.dir.trim().is_empty() {
        return Err(issue(
            "output.dir",
            "the output directory is empty",
            "set `output.dir` to a directory such as \"out\"",
        ));
    }
    Ok(())
}

/// Signed distance from `p` to the domain boundary, positive inside (domain units).
fn clearance(domain: &Domain, p: [f64; 2]) -> f64 {
    match *domain {
        Domain::Rectangle { x, y } => (p[0] - x[0])
            .min(x[1] - p[0])
            .min(p[1] - y[0])
            .min(y[1] - p[1]),
        Domain::Circle { center, radius } => radius - (p[0] - center[0]).hypot(p[1] - center[1]),
    }
}

/// Finite centre, radius > 0, a valid magnetisation law, and the whole disk inside the domain.
fn check_particle(i: usize, p: &ParticleSpec, domain: &Domain) -> Check {
    let key = |k: &str| format!("particles[{i}].{k}");
    finite_pair(p.center, &key("center"))?;
    positive(p.radius, &key("radius"), "the particle radius")?;
    check_law(p, &key)?;
    let gap = clearance(domain, p.center);
    if gap >= p.radius * (1.0 - CONTACT_TOL) {
        return Ok(());
    }
    let center = key("center");
    Err(issue(
        &center,
        format!(
            "particle {i} at ({}, {}) with radius {} is not inside the domain: the distance \
             from its centre to the wall is {}",
            p.center[0],
            p.center[1],
            p.radius,
            num(gap)
        ),
        format!(
            "move `{center}` at least {} away from the boundary, or reduce its radius",
            p.radius
        ),
    ))
}

/// Whether particles `a` and `b` overlap; exactly touching disks do not.
fn overlaps(a: &ParticleSpec, b: &ParticleSpec) -> bool {
    let reach = (a.radius + b.radius) * (1.0 - CONTACT_TOL);
    // hypot, not squares: those underflow to 0 (or overflow) for lengths near 1e±160.
    (a.center[0] - b.center[0]).hypot(a.center[1] - b.center[1]) < reach
}

/// Bin of a point in a uniform grid of cell size `cell`.
fn bin(p: [f64; 2], cell: f64) -> (i64, i64) {
    // `as` saturates, so huge coordinates cannot overflow (they only share a bin).
    ((p[0] / cell).floor() as i64, (p[1] / cell).floor() as i64)
}

/// No two particles overlap. Uniform bins of size 2 max(r): overlapping particles lie in
/// neighbouring bins, so each particle is compared with the (few) particles of 9 bins, O(N)
/// for particles of similar size.
fn check_overlaps(particles: &[ParticleSpec]) -> Check {
    let max_r = particles.iter().map(|p| p.radius).fold(0.0, f64::max);
    if particles.len() < 2 || max_r <= 0.0 {
        return Ok(());
    }
    let cell = 2.0 * max_r;
    let mut bins: HashMap<(i64, i64), Vec<usize>> = HashMap::with_capacity(particles.len());
    for (i, p) in particles.iter().enumerate() {
        let (bx, by) = bin(p.center, cell);
        let neighbours = (-1..=1).flat_map(|dx| (-1..=1).map(move |dy| (dx, dy)));
        for (dx, dy) in neighbours {
            let cell_key = (bx.saturating_add(dx), by.saturating_add(dy));
            let others = bins.get(&cell_key).map_or(&[][..], |v| v.as_slice());
            if let Some(&j) = others.iter().find(|&&j| overlaps(&particles[j], p)) {
                return Err(overlap_issue(j, i, particles));
            }
        }
        bins.entry((bx, by)).or_default().push(i);
    }
    Ok(())
}

fn overlap_issue(j: usize, i: usize, particles: &[ParticleSpec]) -> Issue {
    let (a, b) = (&particles[j], &particles[i]);
    let d = (a.center[0] - b.center[0]).hypot(a.center[1] - b.center[1]);
    let key = format!("particles[{i}].center");
    issue(
        &key,
        format!(
            "particle {i} overlaps particle {j}: centre distance {} < sum of radii {}",
            num(d),
            num(a.radius + b.radius)
        ),
        format!("move `{key}` or reduce the radii so that the particles at most touch"),
    )
}

/// `v` rounded to 7 significant digits for messages (0.010000000000000009 → "0.01").
fn num(v: f64) -> String {
    format!("{v:.6e}")
        .parse::<f64>()
        .map_or_else(|_| v.to_string(), |r| r.to_string())
}

/// Smallest `n >= x` (up to a relative tolerance), at least 1; saturates for huge `x`.
fn count_at_least(x: f64) -> usize {
    ((x * (1.0 - RESOLUTION_TOL)).ceil() as usize).max(1)
}

fn round_up_to_4(n: usize) -> usize {
    n.div_ceil(4).saturating_mul(4)
}

/// The smallest particle's diameter must span at least 4 elements: 2 r / h >= 4.
fn check_resolution(case: &Case) -> Check {
    if case.mesh.kind == MeshKind::Fitted {
        return Ok(()); // mesh.n counts elements across the particle itself
    }
    let listed = case.particles.iter().enumerate();
    let mut sizes: Vec<(String, f64)> = listed
        .map(|(i, p)| (format!("particles[{i}]"), p.radius))
        .collect();
    sizes.extend(
        case.injection
            .iter()
            .map(|j| ("injection".into(), j.radius)),
    );
    let Some((who, radius)) = sizes.into_iter().min_by(|a, b| a.1.total_cmp(&b.1)) else {
        return Ok(());
    };
    let h = case.element_size();
    let spans = 2.0 * radius / h;
    if spans >= MIN_ELEMENTS_PER_DIAMETER * (1.0 - RESOLUTION_TOL) {
        return Ok(());
    }
    // Required element size: h <= 2 r / 4.
    let h_max = 2.0 * radius / MIN_ELEMENTS_PER_DIAMETER;
    let (key, fix) = match case.domain {
        Domain::Circle { radius, .. } => {
            let n = round_up_to_4(count_at_least(2.0 * radius / h_max).max(8));
            (
                "mesh.n".to_string(),
                format!("set mesh.n >= {n} (a multiple of 4)"),
            )
        }
        Domain::Rectangle { x, y } => rectangle_fix(case, x[1] - x[0], y[1] - y[0], h_max),
    };
    Err(issue(
        key,
        format!(
            "particle diameter {} ({who}) spans {spans:.2} elements of size {} \
             (need at least 4)",
            num(2.0 * radius),
            num(h)
        ),
        format!("{fix}, or use larger particles"),
    ))
}

/// Key and fix for a too-coarse rectangle mesh: the counts along the failing directions.
fn rectangle_fix(case: &Case, width: f64, height: f64, h_max: f64) -> (String, String) {
    let (nx, ny) = case.mesh_counts();
    let need = [
        ("mesh.nx", nx, count_at_least(width / h_max)),
        ("mesh.ny", ny, count_at_least(height / h_max)),
    ];
    let mut failing: Vec<_> = need.iter().filter(|(_, have, need)| have < need).collect();
    if failing.is_empty() {
        // Only reachable through rounding at the tolerance edge: ask for both.
        failing = need.iter().collect();
    }
    let key = failing.first().map_or("mesh.nx", |f| f.0).to_string();
    let parts: Vec<String> = failing
        .iter()
        .map(|(k, _, need)| format!("{k} >= {need}"))
        .collect();
    (key, format!("set {}", parts.join(" and ")))
}

/// A boundary-fitted reference mesh currently supports exactly one particle.
/// A fitted mesh counts `mesh.n` elements across the particle diameter (O-grid around it).
fn check_fitted_counts(case: &Case) -> Check {
    let mesh = &case.mesh;
    let uses = "`mesh.n` (elements across the particle diameter)";
    unused_key(mesh.nx.is_some(), "mesh.nx", "fitted mesh", uses)?;
    unused_key(mesh.ny.is_some(), "mesh.ny", "fitted mesh", uses)?;
    let n = count(mesh.n, "mesh.n", "fitted mesh")?;
    if n < 8 || n % 4 != 0 {
        return Err(issue(
            "mesh.n",
            format!("the fitted O-grid needs n to be a multiple of 4 and at least 8, found {n}"),
            format!("set `mesh.n` = {}", round_up_to_4(n.max(8))),
        ));
    }
    Ok(())
}

/// The boundary-fitted reference (§4.1): one particle at the centre of a square or circular
/// cavity, radius below half the cavity half-width, one solve at t = 0.
fn check_fitted(case: &Case) -> Check {
    if case.mesh.kind != MeshKind::Fitted {
        return Ok(());
    }
    let n = case.particles.len();
    let regular = "or set mesh.kind = \"regular\"";
    if n != 1 {
        return Err(issue(
            "mesh.kind",
            format!("fitted mesh needs exactly one particle, found {n}"),
            format!("give exactly one [[particles]] table, {regular}"),
        ));
    }
    let (center, half) = match case.domain {
        Domain::Rectangle { x, y } => {
            let (w, h) = (x[1] - x[0], y[1] - y[0]);
            if (w - h).abs() > 1e-9 * w {
                return Err(issue(
                    "domain",
                    format!("a fitted rectangle must be a square, found {w} × {h}"),
                    format!("make x and y the same length, {regular}"),
                ));
            }
            ([0.5 * (x[0] + x[1]), 0.5 * (y[0] + y[1])], 0.5 * w)
        }
        Domain::Circle { center, radius } => (center, radius),
    };
    let p = &case.particles[0];
    if (p.center[0] - center[0]).hypot(p.center[1] - center[1]) > 1e-9 * half {
        return Err(issue(
            "particles[0].center",
            format!("the fitted mesh is built around the cavity centre {center:?}"),
            format!(
                "set particles[0].center = [{}, {}], {regular}",
                center[0], center[1]
            ),
        ));
    }
    if p.radius >= 0.5 * half {
        return Err(issue(
            "particles[0].radius",
            format!("must be below half the cavity half-width ({})", 0.5 * half),
            format!("use a smaller particle, {regular}"),
        ));
    }
    if case.time.t_end != 0.0 {
        return Err(issue(
            "time.t_end",
            "the fitted mesh follows the particle's initial position: one solve only",
            format!("set time.t_end = 0, {regular}"),
        ));
    }
    Ok(())
}
#[cfg(test)]
#[path = "validate_tests.rs"]
mod tests;
