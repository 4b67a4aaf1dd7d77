//! The field sources in the pictures: each wire as a circle marked with a dot (current out of
//! the plane, I > 0) or a cross (into it), each magnet as a grey block with an arrow along M.
//! Sources close to the domain widen the view so that they show; far ones (a wire many domain
//! sizes away) would shrink the domain to a speck, and are only named in the title.
use plotters::prelude::*;

use super::canvas::{self, Chart, DrawResult, ViewBox};
use crate::case::{Case, Domain, SourceKind};

/// Sources within this fraction of the domain's size from its bounding box are shown.
const NEAR: f64 = 0.25;

/// The points the view must hold to show the sources near the domain.
pub fn near_points(case: &Case) -> Vec<[f64; 2]> {
    let (x, y) = match case.domain {
        Domain::Rectangle { x, y } => (x, y),
        Domain::Circle {
            center: c,
            radius: r,
        } => ([c[0] - r, c[0] + r], [c[1] - r, c[1] + r]),
    };
    let reach = NEAR * (x[1] - x[0]).max(y[1] - y[0]);
    let near = |p: &[f64; 2]| {
        p[0] > x[0] - reach && p[0] < x[1] + reach && p[1] > y[0] - reach && p[1] < y[1] + reach
    };
    let mut points = Vec::new();
    for s in &case.field.sources {
        match s.kind {
            SourceKind::Wire { position, .. } => points.push(position),
            SourceKind::Magnet { corners, .. } => points.extend(corners),
            _ => {}
        }
    }
    points.retain(near);
    points
}

/// Draw the sources that lie in `view`.
pub fn draw(chart: &mut Chart, case: &Case, view: &ViewBox) -> DrawResult {
    let inside = |p: [f64; 2]| {
        p[0] >= view.x[0] && p[0] <= view.x[1] && p[1] >= view.y[0] && p[1] <= view.y[1]
    };
    for s in &case.field.sources {
        match s.kind {
            SourceKind::Wire {
                position, current, ..
            } if inside(position) => draw_wire(chart, position, current)?,
            SourceKind::Magnet {
                corners,
                magnetization,
            } if inside(corners[0]) && inside(corners[1]) => {
                draw_magnet(chart, corners, magnetization)?
            }
            _ => {}
        }
    }
    Ok(())
}

fn draw_wire(chart: &mut Chart, at: [f64; 2], current: f64) -> DrawResult {
    let p = (at[0], at[1]);
    chart.draw_series(std::iter::once(Circle::new(p, 9, WHITE.filled())))?;
    chart.draw_series(std::iter::once(Circle::new(p, 9, BLACK.stroke_width(2))))?;
    if current >= 0.0 {
        chart.draw_series(std::iter::once(Circle::new(p, 3, BLACK.filled())))?;
    } else {
        let mark = |dx: i32, dy: i32| {
            EmptyElement::at(p)
                + PathElement::new(vec![(-dx, -dy), (dx, dy)], BLACK.stroke_width(2))
        };
        chart.draw_series([mark(5, 5), mark(5, -5)])?;
    }
    Ok(())
}

fn draw_magnet(chart: &mut Chart, c: [[f64; 2]; 2], m: [f64; 2]) -> DrawResult {
    let grey = RGBColor(170, 170, 170);
    let (lo, hi) = ((c[0][0], c[0][1]), (c[1][0], c[1][1]));
    chart.draw_series(std::iter::once(Rectangle::new([lo, hi], grey.filled())))?;
    chart.draw_series(std::iter::once(Rectangle::new(
        [lo, hi],
        BLACK.stroke_width(2),
    )))?;
    let norm = m[0].hypot(m[1]);
    if norm > 0.0 {
        let centre = [0.5 * (c[0][0] + c[1][0]), 0.5 * (c[0][1] + c[1][1])];
        let half = 0.35 * (c[1][0] - c[0][0]).min(c[1][1] - c[0][1]);
        let d = [half * m[0] / norm, half * m[1] / norm];
        let from = [centre[0] - d[0], centre[1] - d[1]];
        canvas::draw_arrow(chart, from, [centre[0] + d[0], centre[1] + d[1]], BLACK)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn case(field: &str) -> Case {
        let text = format!(
            "[domain]\nkind = \"rectangle\"\nx = [0.0, 2.0]\ny = [0.0, 1.0]\n[mesh]\nnx = 8\nny = 4\n{field}"
        );
        Case::from_str(&text, Path::new("test.toml")).unwrap()
    }

    #[test]
    fn near_sources_widen_the_view_and_far_ones_do_not() {
        let near = case(
            "[[field.sources]]\nkind = \"wire\"\nposition = [1.0, -0.2]\ncurrent = 1.0\n\
             [[field.sources]]\nkind = \"wire\"\nposition = [9.0, 0.5]\ncurrent = 1.0\n\
             [[field.sources]]\nkind = \"magnet\"\ncorners = [[2.1, 0.2], [2.3, 0.8]]\n\
             magnetization = [1.0, 0.0]\n[[field.sources]]\nkind = \"uniform\"\nb0 = [0.0, 1.0]\n",
        );
        assert_eq!(
            near_points(&near),
            vec![[1.0, -0.2], [2.1, 0.2], [2.3, 0.8]]
        );
        let far = case("[field]\nkind = \"wire\"\nposition = [3.0, 0.5]\ncurrent = 1.0\n");
        assert!(near_points(&far).is_empty(), "0.5 domain sizes away");
    }
}
