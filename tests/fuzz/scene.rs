//! Generated scenes: a proptest strategy for whole case files (domain, mesh, field,
//! particles and the optional sections) with random values at length scales from 1e-300 to
//! 1e300, built into a valid [`Doc`].
use crate::doc::{Doc, Section};
use crate::tokens::{num, pair, Ty};
use proptest::prelude::*;

#[derive(Debug, Clone)]
struct ParticleKnob {
    /// Position in the domain, as fractions.
    at: [f64; 2],
    /// Radius relative to the smaller domain size.
    size: f64,
    mu_r: f64,
    load: Option<([f64; 2], f64)>,
}

#[derive(Debug, Clone)]
enum FieldKnob {
    Uniform([f64; 2]),
    Rotating(f64, f64),
    Mason(f64, f64),
    Wire {
        distance: f64,
        angle: f64,
        current: f64,
        images: Option<bool>,
    },
    /// A square magnet whose centre is `distance` circumradii from the domain's centre, its
    /// half side small enough to stay outside the circumcircle.
    Magnet {
        distance: f64,
        angle: f64,
        m: [f64; 2],
    },
}

#[derive(Debug, Clone)]
pub struct Scene {
    scale: f64,
    offset: [f64; 2],
    circle: bool,
    size: [f64; 2],
    fitted: Option<usize>,
    chain: bool,
    particles: Vec<ParticleKnob>,
    fineness: f64,
    free_counts: [usize; 2],
    cut_subdivisions: Option<usize>,
    field: FieldKnob,
    fluid: Option<[f64; 2]>,
    time: Option<(Option<f64>, Option<f64>)>,
    output: Option<(usize, Option<usize>)>,
    solver: Option<(Option<usize>, Option<usize>)>,
    stokes: Option<(Option<bool>, Option<f64>, Option<usize>)>,
    contact: Option<ContactKnob>,
}

/// `[contact]`: disabled, range, strength, chain_gap (each optional).
type ContactKnob = (Option<bool>, Option<f64>, Option<f64>, Option<f64>);

const DIRS: [&str; 5] = [
    "out",
    "out/run 1",
    "r\u{e9}sultats",
    "./a/b/c",
    "\\\\server\\\\x",
];
const OPTIONS: [&str; 5] = [
    "",
    "-ksp_type cg -pc_type hypre",
    "-ksp_rtol -1e-3 -ksp_monitor",
    "  -  --x  ",
    "-fluid_pc_type fieldsplit\\t-ring_ksp_rtol 1e-12",
];

fn particle_knob() -> impl Strategy<Value = ParticleKnob> {
    let load = proptest::option::weighted(0.2, ([-5.0..5.0f64, -5.0..5.0f64], -5.0..5.0f64));
    (
        [0.0..1.0f64, 0.0..1.0f64],
        0.01..0.12f64,
        0.2..10.0f64,
        load,
    )
        .prop_map(|(at, size, mu_r, load)| ParticleKnob {
            at,
            size,
            mu_r,
            load,
        })
}

fn field_knob() -> impl Strategy<Value = FieldKnob> {
    prop_oneof![
        [-10.0..10.0f64, -10.0..10.0f64].prop_map(FieldKnob::Uniform),
        (0.0..50.0f64, -5.0..5.0f64).prop_map(|(b, w)| FieldKnob::Rotating(b, w)),
        (1e-4..1.0f64, 1.1..5.0f64).prop_map(|(ma, mu)| FieldKnob::Mason(ma, mu)),
        (
            1.05..3.0f64,
            0.0..6.3f64,
            -100.0..100.0f64,
            any::<Option<bool>>()
        )
            .prop_map(|(distance, angle, current, images)| FieldKnob::Wire {
                distance,
                angle,
                current,
                images,
            }),
        (
            1.1..3.0f64,
            0.0..6.3f64,
            [-100.0..100.0f64, -100.0..100.0f64]
        )
            .prop_map(|(distance, angle, m)| FieldKnob::Magnet { distance, angle, m }),
    ]
}

pub fn scene() -> impl Strategy<Value = Scene> {
    let scale = prop_oneof![
        8 => Just(1.0),
        1 => Just(1e-3),
        1 => Just(1e3),
        1 => Just(1e-200),
        1 => Just(1e200),
        1 => Just(1e-300),
        1 => Just(1e300),
    ];
    let geometry = (
        scale,
        [-5.0..5.0f64, -5.0..5.0f64],
        any::<bool>(),
        [0.5..4.0f64, 0.5..4.0f64],
        proptest::option::weighted(0.1, (2usize..=16).prop_map(|k| 4 * k)),
        proptest::bool::weighted(0.3),
        prop::collection::vec(particle_knob(), 0..=6),
        0.8..2.5f64,
        [1usize..300, 1usize..300],
        proptest::option::weighted(0.2, 0usize..20),
    );
    let physics = (
        field_knob(),
        proptest::option::of([0.1..10.0f64, 0.1..10.0f64]),
        proptest::option::of((
            proptest::option::of(1e-4..0.5f64),
            proptest::option::of(0.0..10.0f64),
        )),
        proptest::option::of((0..DIRS.len(), proptest::option::of(1usize..50))),
        proptest::option::of((
            proptest::option::of(0..OPTIONS.len()),
            proptest::option::of(0..OPTIONS.len()),
        )),
        proptest::option::weighted(
            0.3,
            (
                any::<Option<bool>>(),
                proptest::option::of(0.5..4.0f64),
                proptest::option::of(3usize..40),
            ),
        ),
        proptest::option::weighted(
            0.3,
            (
                any::<Option<bool>>(),
                proptest::option::of(1e-3..0.1f64),
                proptest::option::of(0.1..100.0f64),
                proptest::option::of(1e-3..0.2f64),
            ),
        ),
    );
    (geometry, physics).prop_map(|(g, p)| Scene {
        scale: g.0,
        offset: g.1,
        circle: g.2,
        size: g.3,
        fitted: g.4,
        chain: g.5,
        particles: g.6,
        fineness: g.7,
        free_counts: g.8,
        cut_subdivisions: g.9,
        field: p.0,
        fluid: p.1,
        time: p.2,
        output: p.3,
        solver: p.4,
        stokes: p.5,
        contact: p.6,
    })
}

/// Positions and radii (relative units, domain origin at 0) of the scene's particles.
fn place(s: &Scene, w: f64, h: f64) -> Vec<([f64; 2], f64)> {
    if let (Some(k), Some(_)) = (s.particles.first(), s.fitted) {
        let half = if s.circle { w } else { 0.5 * w };
        let c = if s.circle {
            [0.0, 0.0]
        } else {
            [0.5 * w, 0.5 * w]
        };
        return vec![(c, half * (0.02 + 3.0 * k.size))];
    }
    let min_dim = if s.circle { 2.0 * w } else { w.min(h) };
    if s.chain && !s.particles.is_empty() {
        // Touching particles along a horizontal line through the middle.
        let r = s.particles[0].size * min_dim;
        let n = s.particles.len() as f64;
        let (cx, cy) = if s.circle {
            (0.0, 0.0)
        } else {
            (0.5 * w, 0.5 * h)
        };
        return (0..s.particles.len())
            .map(|k| ([cx - (n - 1.0) * r + 2.0 * r * k as f64, cy], r))
            .collect();
    }
    s.particles
        .iter()
        .map(|k| {
            let r = k.size * min_dim;
            let c = if s.circle {
                let (rho, phi) = (k.at[0].sqrt() * (w - r), std::f64::consts::TAU * k.at[1]);
                [rho * phi.cos(), rho * phi.sin()]
            } else {
                [r + k.at[0] * (w - 2.0 * r), r + k.at[1] * (h - 2.0 * r)]
            };
            (c, r)
        })
        .collect()
}

/// `[mesh]`; a fitted mesh without particles is generated too (rejected at `mesh.kind`).
fn mesh_section(s: &Scene, w: f64, h: f64, radii: &[f64]) -> Section {
    let mut mesh = Section::new("mesh");
    if let Some(n) = s.fitted {
        let kind = Ty::Kind(&["regular", "fitted"]);
        return mesh.with("kind", "\"fitted\"".into(), kind, false).with(
            "n",
            n.to_string(),
            Ty::Count,
            true,
        );
    }
    let r_min = radii.iter().copied().reduce(f64::min);
    // The counts the resolution rule asks for (h <= r / 2), times the fineness.
    let need = |len: f64| r_min.map(|r| (s.fineness * 2.0 * len / r).ceil() as usize);
    if s.circle {
        let n = need(2.0 * w).unwrap_or(s.free_counts[0]).max(8).div_ceil(4) * 4;
        mesh = mesh.with("n", n.to_string(), Ty::Count, true);
    } else {
        let nx = need(w).unwrap_or(s.free_counts[0]);
        let ny = need(h).unwrap_or(s.free_counts[1]);
        mesh = mesh.with("nx", nx.to_string(), Ty::Count, true).with(
            "ny",
            ny.to_string(),
            Ty::Count,
            true,
        );
    }
    mesh.maybe(
        "cut_subdivisions",
        s.cut_subdivisions.map(|n| n.to_string()),
        Ty::Count,
    )
}

fn field_section(s: &Scene, center: [f64; 2], reach: f64) -> Section {
    let kind = Ty::Kind(&["uniform", "rotating", "wire", "magnet"]);
    let field = Section::new("field");
    let with_kind = |k: &str| field.clone().with("kind", format!("\"{k}\""), kind, true);
    match s.field {
        FieldKnob::Uniform(b0) => with_kind("uniform").with("b0", pair(b0), Ty::B0Vector, true),
        FieldKnob::Rotating(b0, omega) => with_kind("rotating")
            .with("b0", num(b0), Ty::B0Scalar, true)
            .with("omega", num(omega), Ty::Float, true),
        FieldKnob::Mason(ma, _) => with_kind("rotating").with("mason", num(ma), Ty::Float, false),
        FieldKnob::Wire {
            distance,
            angle,
            current,
            images,
        } => {
            let d = distance * reach;
            let at = [center[0] + d * angle.cos(), center[1] + d * angle.sin()];
            with_kind("wire")
                .with("position", pair(at), Ty::Pair, true)
                .with("current", num(current), Ty::Float, true)
                .maybe("images", images.map(|b| b.to_string()), Ty::Bool)
        }
        FieldKnob::Magnet { distance, angle, m } => {
            let d = distance * reach;
            let c = [center[0] + d * angle.cos(), center[1] + d * angle.sin()];
            let half = 0.3 * (distance - 1.0) * reach;
            let corners = format!(
                "[{}, {}]",
                pair([c[0] - half, c[1] - half]),
                pair([c[0] + half, c[1] + half])
            );
            with_kind("magnet")
                .with("corners", corners, Ty::Corners, true)
                .with("magnetization", pair(m), Ty::Pair, true)
        }
    }
}

/// The optional sections after the particles.
fn tail_sections(s: &Scene, fitted: bool) -> Vec<Section> {
    let mut out = Vec::new();
    if let Some((dt, t_end)) = s.time {
        let t_end = if fitted { t_end.map(|_| 0.0) } else { t_end };
        out.push(
            Section::new("time")
                .maybe("dt", dt.map(num), Ty::Float)
                .maybe("t_end", t_end.map(num), Ty::Float),
        );
    }
    if let Some((dir, every)) = s.output {
        out.push(
            Section::new("output")
                .with("dir", format!("\"{}\"", DIRS[dir]), Ty::Dir, false)
                .maybe("every", every.map(|n| n.to_string()), Ty::Count),
        );
    }
    if let Some((magnetic, stokes)) = s.solver {
        let opt = |i: Option<usize>| i.map(|i| format!("\"{}\"", OPTIONS[i]));
        out.push(
            Section::new("solver")
                .maybe("magnetic", opt(magnetic), Ty::Options)
                .maybe("stokes", opt(stokes), Ty::Options),
        );
    }
    if let Some((enabled, density, points)) = s.stokes {
        out.push(
            Section::new("stokes")
                .maybe("enabled", enabled.map(|b| b.to_string()), Ty::Bool)
                .maybe("collocation_density", density.map(num), Ty::Float)
                .maybe(
                    "collocation_points",
                    points.map(|n| n.to_string()),
                    Ty::Count,
                ),
        );
    }
    if let Some((disabled, range, strength, gap)) = s.contact {
        let length = |v: Option<f64>| v.map(|v| num(v * s.scale));
        out.push(
            Section::new("contact")
                .maybe("disabled", disabled.map(|b| b.to_string()), Ty::Bool)
                .maybe("range", length(range), Ty::Float)
                .maybe("strength", strength.map(num), Ty::Float)
                .maybe("chain_gap", length(gap), Ty::Float),
        );
    }
    out
}

/// The case file of a scene.
pub fn build(s: &Scene) -> Doc {
    let fitted = s.fitted.is_some();
    let (w, h) = if fitted && !s.circle {
        (s.size[0], s.size[0])
    } else {
        (s.size[0], s.size[1])
    };
    let l = s.scale;
    let o = [s.offset[0] * l, s.offset[1] * l];
    let kind = Ty::Kind(&["rectangle", "circle"]);
    let (domain, center, reach) = if s.circle {
        let d = Section::new("domain")
            .with("kind", "\"circle\"".into(), kind, true)
            .with("center", pair(o), Ty::Pair, true)
            .with("radius", num(w * l), Ty::Float, true);
        (d, o, w * l)
    } else {
        let d = Section::new("domain")
            .with("kind", "\"rectangle\"".into(), kind, true)
            .with("x", pair([o[0], o[0] + w * l]), Ty::Pair, true)
            .with("y", pair([o[1], o[1] + h * l]), Ty::Pair, true);
        let c = [o[0] + 0.5 * w * l, o[1] + 0.5 * h * l];
        (d, c, 0.5 * w.hypot(h) * l)
    };
    let placed = place(s, w, h);
    let radii: Vec<f64> = placed.iter().map(|p| p.1).collect();
    let mut sections = vec![domain, mesh_section(s, w, h, &radii)];
    let mason = matches!(s.field, FieldKnob::Mason(..));
    if let Some([eta, mu0]) = s.fluid {
        let (eta, mu0) = if mason { (1.0, 1.0) } else { (eta, mu0) };
        sections.push(
            Section::new("fluid")
                .with("viscosity", num(eta), Ty::Float, false)
                .with("permeability", num(mu0), Ty::Float, false),
        );
    }
    sections.push(field_section(s, center, reach));
    for (k, (c, r)) in s.particles.iter().zip(&placed) {
        let mu_r = match s.field {
            FieldKnob::Mason(_, mu) => mu,
            _ => k.mu_r,
        };
        let at = [o[0] + c[0] * l, o[1] + c[1] * l];
        let p = Section::new("particles")
            .with("center", pair(at), Ty::Pair, true)
            .with("radius", num(r * l), Ty::Float, true)
            .with("mu_r", num(mu_r), Ty::Float, true)
            .maybe("force", k.load.map(|(f, _)| pair(f)), Ty::Pair)
            .maybe("torque", k.load.map(|(_, t)| num(t)), Ty::Float);
        sections.push(p);
    }
    sections.extend(tail_sections(s, fitted));
    Doc { sections }
}
