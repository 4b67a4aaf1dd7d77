//! `trajectories.png`: every particle's path over the whole run, start (open circle) and end
//! (filled circle, with the particle's outline at its radius) marked, over the domain outline;
//! with `events.csv`, a red cross where a particle was captured and a grey triangle where it
//! left.
use std::path::Path;

use plotters::prelude::*;

use super::canvas::{self, Chart, DrawResult, Layout};
use super::colormap::{format_value, particle_color};
use super::read::{ParticleEvent, ParticleTable};
use super::sources;
use super::PlotError;
use crate::case::Case;

/// Draw the trajectories of `table` over the domain of `case` into `path`.
pub fn draw(
    path: &Path,
    case: &Case,
    table: &ParticleTable,
    events: &[ParticleEvent],
) -> Result<(), PlotError> {
    let layout = Layout::holding(&case.domain, &sources::near_points(case), false);
    let n = table.tracks().len();
    let title = match (table.steps.first(), table.steps.last()) {
        (Some(a), Some(b)) => format!(
            "Trajectories of {n} particle{}, t = {} to {} (○ start, ● end{})",
            if n == 1 { "" } else { "s" },
            format_value(a.t),
            format_value(b.t),
            if events.is_empty() {
                ""
            } else {
                ", ✕ captured, ▷ left"
            }
        ),
        _ => "Trajectories: no particle rows in particles.csv".to_string(),
    };
    canvas::render(path, &layout, &title, |chart, _| {
        canvas::draw_domain(chart, &case.domain)?;
        sources::draw(chart, case, &layout.view)?;
        draw_tracks(chart, case, table)?;
        draw_events(chart, events)
    })
}

/// A red cross at each capture, a grey triangle at each exit.
fn draw_events(chart: &mut Chart, events: &[ParticleEvent]) -> DrawResult {
    for e in events {
        let at = (e.x, e.y);
        match e.event.as_str() {
            "captured" => {
                chart.draw_series(std::iter::once(Cross::new(at, 7, RED.stroke_width(3))))?
            }
            "left" => chart.draw_series(std::iter::once(TriangleMarker::new(
                at,
                7,
                RGBColor(110, 110, 110).filled(),
            )))?,
            _ => continue,
        };
    }
    Ok(())
}

fn draw_tracks(chart: &mut Chart, case: &Case, table: &ParticleTable) -> DrawResult {
    let last = table.steps.last();
    for (id, track) in table.tracks() {
        let color = particle_color(id);
        let points: Vec<(f64, f64)> = track.iter().map(|p| (p[0], p[1])).collect();
        chart.draw_series(std::iter::once(PathElement::new(
            points.clone(),
            color.stroke_width(2),
        )))?;
        let (Some(&start), Some(&end)) = (points.first(), points.last()) else {
            continue;
        };
        chart.draw_series([
            Circle::new(start, 5, color.stroke_width(2)),
            Circle::new(end, 4, color.filled()),
        ])?;
        let radius = case.radius_of(id);
        let at_end = last.and_then(|s| s.particles.iter().find(|p| p.id == id));
        if let (Some(r), Some(p)) = (radius, at_end) {
            let rim = canvas::circle_points([p.x, p.y], r, 72);
            chart.draw_series(std::iter::once(PathElement::new(rim, color.mix(0.6))))?;
        }
    }
    Ok(())
}
