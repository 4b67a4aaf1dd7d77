//! Field pictures of one output step: `field-B-step<k>.png` (|B| as a colour map) and, when
//! the flow was solved, `field-speed-step<k>.png` (|u| with streamlines). Both are drawn from
//! the nodal fields resampled at one point per pixel (see `resample`), with the particles'
//! outlines at that step and a colour bar with the minimum, middle and maximum values.
use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::canvas::{self, Chart, DrawResult, Layout};
use super::colormap::{format_value, ColorScale};
use super::read::{Mesh, StepFields, StepParticles};
use super::resample::{Grid, Sampler};
use super::sources;
use super::streamline::{self, Occupancy, Tracer};
use super::PlotError;
use crate::case::Case;

/// Seeds per direction of the streamline lattice.
const SEEDS: usize = 24;
/// Occupancy tiles across the view: streamlines end about this many per width apart.
const SPACING: f64 = 28.0;

/// One output step resampled on the pixel grid.
pub struct SampledStep {
    pub step: usize,
    pub t: f64,
    /// |B|.
    pub b: Grid,
    /// (u_x, u_y, |u|), when the flow was solved.
    pub velocity: Option<[Grid; 3]>,
}

/// The magnitude and components of a nodal vector field on the grid.
fn sample_vector(sampler: &Sampler, mesh: &Mesh, v: &[[f64; 2]]) -> [Grid; 3] {
    let component = |k: usize| {
        let values: Vec<f64> = v.iter().map(|p| p[k]).collect();
        sampler.sample(&mesh.cells, &values)
    };
    let (x, y) = (component(0), component(1));
    let magnitude = x.zip_with(&y, f64::hypot);
    [x, y, magnitude]
}

impl SampledStep {
    /// Resample the fields of `step` at time `t`.
    pub fn new(sampler: &Sampler, mesh: &Mesh, step: usize, t: f64, f: &StepFields) -> Self {
        let [_, _, b] = sample_vector(sampler, mesh, &f.b);
        let velocity = f.u.as_ref().map(|u| sample_vector(sampler, mesh, u));
        SampledStep {
            step,
            t,
            b,
            velocity,
        }
    }
}

/// What the field pictures share: the case, the layout and the particles at the step.
pub struct Scene<'a> {
    pub case: &'a Case,
    pub layout: &'a Layout,
    pub particles: Option<&'a StepParticles>,
}

impl Scene<'_> {
    /// Outline every particle in `color` (thin, no fill).
    pub fn draw_outlines(&self, chart: &mut Chart, color: RGBColor) -> DrawResult {
        for p in self.particles.iter().flat_map(|s| &s.particles) {
            if let Some(radius) = self.case.radius_of(p.id) {
                let rim = canvas::circle_points([p.x, p.y], radius, 72);
                chart.draw_series(std::iter::once(PathElement::new(
                    rim,
                    color.stroke_width(1),
                )))?;
            }
        }
        Ok(())
    }
}

/// Draw the field pictures of `s` into `dir`; returns the files written.
pub fn draw(dir: &Path, scene: &Scene, s: &SampledStep) -> Result<Vec<PathBuf>, PlotError> {
    let path = dir.join(format!("field-B-step{}.png", s.step));
    let title = format!("|B| at step {}, t = {}", s.step, format_value(s.t));
    draw_scalar(&path, scene, &title, "|B|", &s.b, |_| Ok(()))?;
    let mut written = vec![path];
    if let Some(v) = &s.velocity {
        let path = dir.join(format!("field-speed-step{}.png", s.step));
        let title = format!(
            "|u| and streamlines at step {}, t = {}",
            s.step,
            format_value(s.t)
        );
        draw_scalar(&path, scene, &title, "|u|", &v[2], |chart| {
            draw_streamlines(chart, scene.layout, v)
        })?;
        written.push(path);
    }
    Ok(written)
}

/// A colour map of `grid` with its colour bar, the domain, the particle outlines and `extra`.
fn draw_scalar(
    path: &Path,
    scene: &Scene,
    title: &str,
    label: &str,
    grid: &Grid,
    extra: impl FnOnce(&mut Chart) -> DrawResult,
) -> Result<(), PlotError> {
    let scale = ColorScale::of(grid.values.iter().copied());
    canvas::render(path, scene.layout, title, |chart, bar| {
        canvas::draw_raster(chart, grid, &scale)?;
        canvas::draw_domain(chart, &scene.case.domain)?;
        sources::draw(chart, scene.case, &scene.layout.view)?;
        scene.draw_outlines(chart, WHITE)?;
        extra(chart)?;
        if let Some(bar) = bar {
            canvas::draw_colorbar(bar, &scale, label)?;
        }
        Ok(())
    })
}

/// Streamlines of (u_x, u_y) from a lattice of seeds, traced by bilinear interpolation on the
/// grid in steps of one pixel, spaced by an occupancy grid of `SPACING` tiles across the view,
/// with an arrowhead half-way along each.
fn draw_streamlines(chart: &mut Chart, layout: &Layout, v: &[Grid; 3]) -> DrawResult {
    let [ux, uy, speed] = v;
    let max_speed = speed
        .values
        .iter()
        .copied()
        .filter(|s| s.is_finite())
        .fold(0.0, f64::max);
    let px = layout.unit_per_px();
    let tracer = Tracer {
        velocity: |p: [f64; 2]| Some([ux.bilinear(p)?, uy.bilinear(p)?]),
        step: px,
        max_steps: 4 * (layout.plot_px.0 + layout.plot_px.1) as usize,
        min_speed: 1e-9 * max_speed,
    };
    let view = layout.view;
    let tile = (view.x[1] - view.x[0]).max(view.y[1] - view.y[0]) / SPACING;
    let mut occupancy = Occupancy::new(view.x, view.y, tile);
    let color = RGBColor(235, 235, 235);
    for (id, seed) in streamline::seeds(view.x, view.y, SEEDS)
        .into_iter()
        .enumerate()
    {
        if !occupancy.is_free(seed) {
            continue;
        }
        let line = tracer.trace(seed, |p, s| occupancy.claim(p, id, s));
        if line.len() < 8 || (line.len() as f64) * px < 1.5 * tile {
            continue;
        }
        let path = PathElement::new(thinned(&line), color.stroke_width(1));
        chart.draw_series(std::iter::once(path))?;
        let m = line.len() / 2;
        let (a, b) = (line[m - 3], line[m + 3]);
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        if len > 0.0 {
            let scale = 10.0 * px / len;
            let tip = [a[0] + scale * (b[0] - a[0]), a[1] + scale * (b[1] - a[1])];
            arrowhead(chart, a, tip)?;
        }
    }
    Ok(())
}

/// Every third point of `line` and its last: segments of one pixel round to a dotted line.
fn thinned(line: &[[f64; 2]]) -> Vec<(f64, f64)> {
    let mut points: Vec<(f64, f64)> = line.iter().step_by(3).map(|p| (p[0], p[1])).collect();
    points.extend(line.last().map(|p| (p[0], p[1])));
    points
}

/// A small filled white triangle pointing from `from` to `tip`.
fn arrowhead(chart: &mut Chart, from: [f64; 2], tip: [f64; 2]) -> DrawResult {
    let d = [tip[0] - from[0], tip[1] - from[1]];
    let w = 0.4;
    let head = vec![
        (tip[0], tip[1]),
        (from[0] - w * d[1], from[1] + w * d[0]),
        (from[0] + w * d[1], from[1] - w * d[0]),
    ];
    chart.draw_series(std::iter::once(Polygon::new(head, WHITE.filled())))?;
    Ok(())
}
