//! The common frame of every picture: an 800 × 800 PNG with a title, equal-aspect x–y axes
//! over the domain and, for field pictures, a colour bar on the right; and the shapes drawn in
//! it (domain outline, particle discs, arrows, a raster of a resampled field).
use std::error::Error;
use std::f64::consts::TAU;
use std::path::Path;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::colormap::{format_value, ColorScale};
use super::resample::{Grid, GridSpec};
use super::PlotError;
use crate::case::Domain;

/// Picture size in pixels.
pub const SIZE: (u32, u32) = (800, 800);
/// The shortest plotting area (for very wide domains) [px].
const MIN_PLOT_H: u32 = 240;
const TITLE_H: u32 = 44;
const BAR_W: u32 = 120;
const MARGIN: u32 = 16;
const X_LABEL: u32 = 48;
const Y_LABEL: u32 = 72;

/// Result of a drawing step; plotters' errors are boxed and named by file at the end.
pub type DrawResult<T = ()> = Result<T, Box<dyn Error>>;
/// The x–y chart of a picture.
pub type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
/// A pixel-addressed part of a picture (the colour-bar strip).
pub type Area<'b> = DrawingArea<BitMapBackend<'b>, Shift>;

/// An axis-aligned box in domain units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewBox {
    pub x: [f64; 2],
    pub y: [f64; 2],
}

impl ViewBox {
    /// The domain's bounding box with a 3 % margin.
    pub fn of_domain(domain: &Domain) -> ViewBox {
        let (x, y) = match *domain {
            Domain::Rectangle { x, y } => (x, y),
            Domain::Circle {
                center: c,
                radius: r,
            } => ([c[0] - r, c[0] + r], [c[1] - r, c[1] + r]),
        };
        let pad = 0.03 * (x[1] - x[0]).max(y[1] - y[0]);
        ViewBox {
            x: [x[0] - pad, x[1] + pad],
            y: [y[0] - pad, y[1] + pad],
        }
    }

    /// The smallest box around `self`, with the same centre, whose aspect ratio is w : h.
    pub fn fit(self, w: u32, h: u32) -> ViewBox {
        let (cx, cy) = (0.5 * (self.x[0] + self.x[1]), 0.5 * (self.y[0] + self.y[1]));
        let (mut hw, mut hh) = (0.5 * (self.x[1] - self.x[0]), 0.5 * (self.y[1] - self.y[0]));
        let target = w as f64 / h as f64;
        if hw / hh < target {
            hw = hh * target;
        } else {
            hh = hw / target;
        }
        ViewBox {
            x: [cx - hw, cx + hw],
            y: [cy - hh, cy + hh],
        }
    }
}

/// Where the chart sits in the picture and which part of the plane it shows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layout {
    pub colorbar: bool,
    /// Picture size in pixels: 800 wide, and as tall as a wide domain needs (at most 800).
    pub size: (u32, u32),
    /// Plotting-area size in pixels.
    pub plot_px: (u32, u32),
    /// The plane shown, with equal scales on x and y.
    pub view: ViewBox,
}

impl Layout {
    /// The layout for a picture of `domain`, with or without a colour bar, that also holds
    /// `points` (the sources near it).
    pub fn holding(domain: &Domain, points: &[[f64; 2]], colorbar: bool) -> Layout {
        let bar = if colorbar { BAR_W } else { 0 };
        let w = SIZE.0 - bar - 2 * MARGIN - Y_LABEL;
        let frame = TITLE_H + 2 * MARGIN + X_LABEL;
        let mut view = ViewBox::of_domain(domain);
        let pad = 0.03 * (view.x[1] - view.x[0]).max(view.y[1] - view.y[0]);
        for p in points {
            view.x = [view.x[0].min(p[0] - pad), view.x[1].max(p[0] + pad)];
            view.y = [view.y[0].min(p[1] - pad), view.y[1].max(p[1] + pad)];
        }
        // A wide domain (a channel) gets a shorter picture instead of empty space.
        let aspect = (view.y[1] - view.y[0]) / (view.x[1] - view.x[0]);
        let h = ((w as f64 * aspect).round() as u32).clamp(MIN_PLOT_H, SIZE.1 - frame);
        Layout {
            colorbar,
            size: (SIZE.0, h + frame),
            plot_px: (w, h),
            view: view.fit(w, h),
        }
    }

    /// One grid point at the centre of every pixel of the plotting area.
    pub fn pixel_grid(&self) -> GridSpec {
        let (w, h) = self.plot_px;
        let dx = (self.view.x[1] - self.view.x[0]) / w as f64;
        let dy = (self.view.y[1] - self.view.y[0]) / h as f64;
        GridSpec {
            x0: self.view.x[0] + 0.5 * dx,
            y0: self.view.y[0] + 0.5 * dy,
            dx,
            dy,
            nx: w as usize,
            ny: h as usize,
        }
    }

    /// Domain units per pixel.
    pub fn unit_per_px(&self) -> f64 {
        (self.view.x[1] - self.view.x[0]) / self.plot_px.0 as f64
    }
}

/// Draw the picture `path`: title, axes, then `body` on the chart (and the colour-bar strip
/// when the layout has one), then write the PNG.
pub fn render(
    path: &Path,
    layout: &Layout,
    title: &str,
    body: impl FnOnce(&mut Chart, Option<&Area>) -> DrawResult,
) -> Result<(), PlotError> {
    let run = || -> DrawResult {
        let root = BitMapBackend::new(path, layout.size).into_drawing_area();
        root.fill(&WHITE)?;
        let (top, rest) = root.split_vertically(TITLE_H);
        let centred = ("sans-serif", 22).into_font().into_text_style(&top);
        let centred = centred.pos(Pos::new(HPos::Center, VPos::Center));
        top.draw_text(title, &centred, (SIZE.0 as i32 / 2, TITLE_H as i32 / 2 + 4))?;
        let (main, bar) = if layout.colorbar {
            let (m, b) = rest.split_horizontally(SIZE.0 - BAR_W);
            (m, Some(b))
        } else {
            (rest, None)
        };
        let v = layout.view;
        let mut chart = ChartBuilder::on(&main)
            .margin(MARGIN)
            .x_label_area_size(X_LABEL)
            .y_label_area_size(Y_LABEL)
            .build_cartesian_2d(v.x[0]..v.x[1], v.y[0]..v.y[1])?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x")
            .y_desc("y")
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 18))
            .x_labels(7)
            .y_labels(7)
            .draw()?;
        body(&mut chart, bar.as_ref())?;
        root.present()?;
        Ok(())
    };
    run().map_err(|e| PlotError::draw(path, e))
}

/// Paint every finite value of `grid` (a [`Layout::pixel_grid`]) as one pixel.
pub fn draw_raster(chart: &Chart, grid: &Grid, scale: &ColorScale) -> DrawResult {
    let area = chart.plotting_area().strip_coord_spec();
    let ny = grid.spec.ny as i32;
    for j in 0..grid.spec.ny {
        for i in 0..grid.spec.nx {
            let v = grid.at(i, j);
            if v.is_finite() {
                area.draw_pixel((i as i32, ny - 1 - j as i32), &scale.color(v))?;
            }
        }
    }
    Ok(())
}

/// A vertical colour bar for `scale` in the strip `bar`, labelled `label` on top and with
/// the minimum, middle and maximum values beside it.
pub fn draw_colorbar(bar: &Area, scale: &ColorScale, label: &str) -> DrawResult {
    let (top, bottom) = (
        MARGIN as i32 + 10,
        (bar.dim_in_pixel().1 - MARGIN - X_LABEL) as i32,
    );
    let (x0, x1) = (8, 34);
    for y in top..=bottom {
        let t = (bottom - y) as f64 / (bottom - top) as f64;
        let c = scale.color(scale.min + t * (scale.max - scale.min));
        bar.draw(&PathElement::new(vec![(x0, y), (x1, y)], c))?;
    }
    bar.draw(&Rectangle::new([(x0, top), (x1, bottom)], BLACK))?;
    let font = ("sans-serif", 14).into_font();
    let left = |v: VPos| {
        font.clone()
            .into_text_style(bar)
            .pos(Pos::new(HPos::Left, v))
    };
    let mid = 0.5 * (scale.min + scale.max);
    bar.draw_text(&format_value(scale.max), &left(VPos::Center), (x1 + 5, top))?;
    bar.draw_text(
        &format_value(mid),
        &left(VPos::Center),
        (x1 + 5, (top + bottom) / 2),
    )?;
    bar.draw_text(
        &format_value(scale.min),
        &left(VPos::Center),
        (x1 + 5, bottom),
    )?;
    let title = ("sans-serif", 16).into_font().into_text_style(bar);
    bar.draw_text(
        label,
        &title.pos(Pos::new(HPos::Left, VPos::Bottom)),
        (x0, top - 6),
    )?;
    Ok(())
}

/// `n` points on the circle (`center`, `radius`), closed (the first point repeated).
pub fn circle_points(center: [f64; 2], radius: f64, n: usize) -> Vec<(f64, f64)> {
    (0..=n)
        .map(|k| {
            let a = TAU * k as f64 / n as f64;
            (center[0] + radius * a.cos(), center[1] + radius * a.sin())
        })
        .collect()
}

/// The domain boundary as a closed black line.
pub fn draw_domain(chart: &mut Chart, domain: &Domain) -> DrawResult {
    let outline = match *domain {
        Domain::Rectangle { x, y } => {
            vec![
                (x[0], y[0]),
                (x[1], y[0]),
                (x[1], y[1]),
                (x[0], y[1]),
                (x[0], y[0]),
            ]
        }
        Domain::Circle { center, radius } => circle_points(center, radius, 360),
    };
    chart.draw_series(std::iter::once(PathElement::new(
        outline,
        BLACK.stroke_width(2),
    )))?;
    Ok(())
}

/// A particle disc: `fill`ed, outlined in `line`, with a radius at its rotation angle θ.
pub fn draw_particle(
    chart: &mut Chart,
    center: [f64; 2],
    radius: f64,
    theta: f64,
    fill: RGBAColor,
    line: RGBColor,
) -> DrawResult {
    let rim = circle_points(center, radius, 72);
    let spoke = vec![
        (center[0], center[1]),
        (
            center[0] + radius * theta.cos(),
            center[1] + radius * theta.sin(),
        ),
    ];
    chart.draw_series(std::iter::once(Polygon::new(rim.clone(), fill.filled())))?;
    chart.draw_series([
        PathElement::new(rim, line.stroke_width(2)),
        PathElement::new(spoke, line.stroke_width(1)),
    ])?;
    Ok(())
}

/// An arrow from `from` to `to` (domain units) with a filled head a quarter of its length.
pub fn draw_arrow(chart: &mut Chart, from: [f64; 2], to: [f64; 2], color: RGBColor) -> DrawResult {
    let d = [to[0] - from[0], to[1] - from[1]];
    let (back, side) = (0.25, 0.12);
    let base = [to[0] - back * d[0], to[1] - back * d[1]];
    let head = vec![
        (to[0], to[1]),
        (base[0] - side * d[1], base[1] + side * d[0]),
        (base[0] + side * d[1], base[1] - side * d[0]),
    ];
    let shaft = vec![(from[0], from[1]), (base[0], base[1])];
    chart.draw_series(std::iter::once(PathElement::new(
        shaft,
        color.stroke_width(3),
    )))?;
    chart.draw_series(std::iter::once(Polygon::new(head, color.filled())))?;
    Ok(())
}

/// Text at a point of the plane, left-aligned and vertically centred.
pub fn draw_label(chart: &mut Chart, at: [f64; 2], text: &str, color: RGBColor) -> DrawResult {
    let style = ("sans-serif", 16).into_font().color(&color);
    let style = style.pos(Pos::new(HPos::Left, VPos::Center));
    chart.draw_series(std::iter::once(Text::new(
        text.to_string(),
        (at[0], at[1]),
        style,
    )))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_view_keeps_the_aspect_of_the_plotting_area() {
        let d = Domain::Rectangle {
            x: [0.0, 4.0],
            y: [0.0, 1.0],
        };
        for colorbar in [false, true] {
            let l = Layout::holding(&d, &[], colorbar);
            let (w, h) = (l.view.x[1] - l.view.x[0], l.view.y[1] - l.view.y[0]);
            assert!((w / h - l.plot_px.0 as f64 / l.plot_px.1 as f64).abs() < 1e-12);
            assert!(l.view.x[0] < 0.0 && l.view.x[1] > 4.0 && l.view.y[0] < 0.0);
            let g = l.pixel_grid();
            assert!((g.dx - g.dy).abs() < 1e-12 * g.dx, "square pixels");
            assert_eq!((g.nx, g.ny), (l.plot_px.0 as usize, l.plot_px.1 as usize));
        }
    }

    #[test]
    fn circle_points_are_closed_and_on_the_circle() {
        let p = circle_points([1.0, 2.0], 0.5, 8);
        assert_eq!(p.len(), 9);
        assert!((p[0].0 - p[8].0).abs() < 1e-12 && (p[0].1 - p[8].1).abs() < 1e-12);
        assert!(p
            .iter()
            .all(|q| ((q.0 - 1.0).hypot(q.1 - 2.0) - 0.5).abs() < 1e-12));
    }
}
