//! `particles-step<k>.png`: the particles at one step as discs of their radius (with a
//! spoke at the rotation angle θ), over |B| when `fields.h5` has that step, and an arrow for
//! the direction of the applied field: B0 for a uniform field, B0 (cos ωt, sin ωt) for a
//! rotating one, and for a wire the direction of its field at the particles' centroid.
use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::canvas::{self, Chart, DrawResult};
use super::colormap::{format_value, ColorScale};
use super::field::{SampledStep, Scene};
use super::sources;
use super::PlotError;
use crate::case::{Case, SourceKind};
use crate::magnetics::wall::WallPotential;

const ARROW: RGBColor = RGBColor(214, 39, 40);

/// The unit direction of the applied field at time `t` at `at`; `None` for a zero field.
pub fn applied_direction(case: &Case, t: f64, at: [f64; 2]) -> Option<[f64; 2]> {
    let b = WallPotential::from_case(case).flux_density(at, t);
    let norm = b[0].hypot(b[1]);
    (norm > 0.0 && norm.is_finite()).then(|| [b[0] / norm, b[1] / norm])
}

/// True if the applied field is the same everywhere (uniform and rotating sources only).
fn uniform_field(case: &Case) -> bool {
    case.field.sources.iter().all(|s| {
        matches!(
            s.kind,
            SourceKind::Uniform { .. } | SourceKind::Rotating { .. }
        )
    })
}

/// The centroid of the particles at the step, else the centre of the view.
fn centroid(scene: &Scene) -> [f64; 2] {
    let v = scene.layout.view;
    let ps: Vec<_> = scene.particles.iter().flat_map(|s| &s.particles).collect();
    if ps.is_empty() {
        return [0.5 * (v.x[0] + v.x[1]), 0.5 * (v.y[0] + v.y[1])];
    }
    let n = ps.len() as f64;
    [
        ps.iter().map(|p| p.x).sum::<f64>() / n,
        ps.iter().map(|p| p.y).sum::<f64>() / n,
    ]
}

/// Draw the particles of `scene` at `step`, time `t`, into `dir`, over `field` when given.
pub fn draw(
    dir: &Path,
    scene: &Scene,
    step: usize,
    t: f64,
    field: Option<&SampledStep>,
) -> Result<PathBuf, PlotError> {
    let path = dir.join(format!("particles-step{step}.png"));
    let mut title = format!("Particles at step {step}, t = {}", format_value(t));
    let wires: Vec<String> = scene
        .case
        .field
        .wires()
        .map(|p| format!("({}, {})", format_value(p[0]), format_value(p[1])))
        .collect();
    match wires.as_slice() {
        [] => {}
        [one] => title.push_str(&format!(", wire at {one}")),
        _ => title.push_str(&format!(", {} wires", wires.len())),
    }
    let scale = field.map(|f| ColorScale::of(f.b.values.iter().copied()));
    canvas::render(&path, scene.layout, &title, |chart, bar| {
        if let (Some(f), Some(scale)) = (field, &scale) {
            canvas::draw_raster(chart, &f.b, scale)?;
        }
        canvas::draw_domain(chart, &scene.case.domain)?;
        sources::draw(chart, scene.case, &scene.layout.view)?;
        draw_particles(chart, scene, field.is_some())?;
        draw_field_arrow(chart, scene, t)?;
        if let (Some(bar), Some(scale)) = (bar, &scale) {
            canvas::draw_colorbar(bar, scale, "|B|")?;
        }
        Ok(())
    })?;
    Ok(path)
}

/// Discs: translucent white with white rims over a colour map, light grey with black rims
/// on white. A particle with no radius in the case is a dot.
fn draw_particles(chart: &mut Chart, scene: &Scene, over_field: bool) -> DrawResult {
    let (fill, line) = if over_field {
        (WHITE.mix(0.25), WHITE)
    } else {
        (RGBColor(200, 200, 200).mix(1.0), BLACK)
    };
    for p in scene.particles.iter().flat_map(|s| &s.particles) {
        match scene.case.radius_of(p.id) {
            Some(radius) => canvas::draw_particle(chart, [p.x, p.y], radius, p.theta, fill, line)?,
            None => {
                chart.draw_series(std::iter::once(Circle::new((p.x, p.y), 3, line.filled())))?;
            }
        }
    }
    Ok(())
}

/// The applied-field arrow in the top-left corner of the view, labelled.
fn draw_field_arrow(chart: &mut Chart, scene: &Scene, t: f64) -> DrawResult {
    let Some(d) = applied_direction(scene.case, t, centroid(scene)) else {
        return Ok(());
    };
    let v = scene.layout.view;
    let size = (v.x[1] - v.x[0]).min(v.y[1] - v.y[0]);
    let half = 0.05 * size;
    let c = [v.x[0] + 0.08 * size, v.y[1] - 0.08 * size];
    let from = [c[0] - half * d[0], c[1] - half * d[1]];
    let to = [c[0] + half * d[0], c[1] + half * d[1]];
    canvas::draw_arrow(chart, from, to, ARROW)?;
    let label = if uniform_field(scene.case) {
        "applied B"
    } else {
        "applied B at the centroid"
    };
    canvas::draw_label(chart, [c[0] + 1.3 * half, c[1]], label, ARROW)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case(field: &str) -> Case {
        let text = format!(
            "[domain]\nkind = \"rectangle\"\nx = [-1.0, 1.0]\ny = [-1.0, 1.0]\n\
             [mesh]\nnx = 8\nny = 8\n[field]\n{field}\n"
        );
        Case::from_str(&text, Path::new("test.toml")).unwrap()
    }

    fn close(a: Option<[f64; 2]>, b: [f64; 2]) -> bool {
        a.is_some_and(|a| (a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12)
    }

    #[test]
    fn the_arrow_follows_the_applied_field() {
        let uniform = case("kind = \"uniform\"\nb0 = [0.0, 3.0]");
        assert!(close(
            applied_direction(&uniform, 5.0, [0.0; 2]),
            [0.0, 1.0]
        ));
        let rotating = case("kind = \"rotating\"\nb0 = 2.0\nomega = 0.5");
        let t = std::f64::consts::PI; // ωt = π/2
        assert!(close(applied_direction(&rotating, t, [0.0; 2]), [0.0, 1.0]));
        // positive current at (3, 0): B circles the wire counter-clockwise, so at the origin
        // (left of the wire) it points down
        let wire = case("kind = \"wire\"\nposition = [3.0, 0.0]\ncurrent = 1.0");
        assert!(close(applied_direction(&wire, 0.0, [0.0; 2]), [0.0, -1.0]));
        let zero = case("kind = \"uniform\"\nb0 = [0.0, 0.0]");
        assert_eq!(applied_direction(&zero, 0.0, [0.0; 2]), None);
    }
}
