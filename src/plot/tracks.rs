//! `trajectories.png`: every particle's path over the whole run, start (open circle) and end
//! (filled circle, with the particle's outline at its radius) marked, over the domain outline.
use std::path::Path;

use plotters::prelude::*;

use super::canvas::{self, Chart, DrawResult, Layout};
use super::colormap::{format_value, particle_color};
use super::read::ParticleTable;
use super::sources;
use super::PlotError;
use crate::case::Case;

/// Draw the trajectories of `table` over the domain of `case` into `path`.
pub fn draw(path: &Path, case: &Case, table: &ParticleTable) -> Result<(), PlotError> {
    let layout = Layout::holding(&case.domain, &sources::near_points(case), false);
    let title = match (table.steps.first(), table.steps.last()) {
        (Some(a), Some(b)) => format!(
            "Trajectories of {} particle{}, t = {} to {} (○ start, ● end)",
            case.particles.len(),
            if case.particles.len() == 1 { "" } else { "s" },
            format_value(a.t),
            format_value(b.t)
        ),
        _ => "Trajectories: no particle rows in particles.csv".to_string(),
    };
    canvas::render(path, &layout, &title, |chart, _| {
        canvas::draw_domain(chart, &case.domain)?;
        sources::draw(chart, case, &layout.view)?;
        draw_tracks(chart, case, table)
    })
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
        let radius = case.particles.get(id).map(|p| p.radius);
        let at_end = last.and_then(|s| s.particles.iter().find(|p| p.id == id));
        if let (Some(r), Some(p)) = (radius, at_end) {
            let rim = canvas::circle_points([p.x, p.y], r, 72);
            chart.draw_series(std::iter::once(PathElement::new(rim, color.mix(0.6))))?;
        }
    }
    Ok(())
}
