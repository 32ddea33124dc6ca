//! Drawing of prepared panels, generic over the plotters backend so that the
//! PNG and the SVG of a figure come from the very same code path.

use std::collections::HashSet;

use plotters::chart::{ChartContext, SeriesLabelPosition};
use plotters::coord::cartesian::Cartesian2d;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::coord::Axis;
use super::prepare::{Geometry, Prepared, Shape};
use super::spec::Marker;
use super::ticks::AxisTicks;
use super::PlotError;

/// Font family resolved through fontconfig (DejaVu Sans on our machines).
const FONT: &str = "sans-serif";

/// Colour-blind friendly "Tableau 10" palette; indices wrap around.
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// A backend pixel position (plotters' `BackendCoord`, not re-exported).
type BackendCoord = (i32, i32);

/// Marker lines without an explicit colour.
const MARKER_GREY: RGBColor = RGBColor(90, 90, 90);

/// Palette colour for an index.
pub(crate) fn palette(index: usize) -> RGBColor {
    PALETTE[index % PALETTE.len()]
}

/// Converts any plotters drawing error into ours, keeping its message.
pub(crate) fn draw_err<E: std::error::Error + Send + Sync>(
    e: DrawingAreaErrorKind<E>,
) -> PlotError {
    PlotError::Drawing(e.to_string())
}

/// Font sizes and paddings scaled to the drawing area, so a 2x2 grid panel
/// still has legible text.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Fonts {
    pub title: f64,
    desc: f64,
    tick: f64,
    small: f64,
    margin: u32,
}

impl Fonts {
    /// Sizes for an area of `(w, h)` pixels; 1200x800 is the reference.
    pub fn for_area((w, h): (u32, u32)) -> Self {
        let s = (f64::from(w) / 1200.0)
            .min(f64::from(h) / 800.0)
            .sqrt()
            .clamp(0.6, 2.5);
        Self {
            title: 30.0 * s,
            desc: 22.0 * s,
            tick: 17.0 * s,
            small: 15.0 * s,
            margin: (16.0 * s) as u32,
        }
    }
}

/// Draws one panel (caption, axes, series, markers, legend) into `area`.
pub(crate) fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Prepared,
) -> Result<(), PlotError> {
    let fonts = Fonts::for_area(area.dim_in_pixel());
    let y_area = y_label_area(area, &p.y, &fonts)?;
    let mut builder = ChartBuilder::on(area);
    if !p.title.is_empty() {
        builder.caption(&p.title, (FONT, fonts.title));
    }
    builder
        .margin(fonts.margin)
        .margin_right(fonts.margin * 2)
        .x_label_area_size((fonts.tick + fonts.desc + 24.0) as u32)
        .y_label_area_size(y_area);
    let x = Axis::new(p.x_span, &p.x, false);
    let y = Axis::new(p.y_span, &p.y, p.log_y);
    let chart = builder.build_cartesian_2d(x, y).map_err(draw_err)?;
    draw_chart(chart, p, &fonts)
}

/// Draws a titled placeholder where a grid panel has nothing to show.
pub(crate) fn draw_placeholder<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    reason: &str,
) -> Result<(), PlotError> {
    let fonts = Fonts::for_area(area.dim_in_pixel());
    let (w, h) = area.dim_in_pixel();
    let style = text_style(fonts.title)
        .color(&BLACK)
        .pos(Pos::new(HPos::Center, VPos::Center));
    let center = ((w / 2) as i32, (h / 2) as i32);
    area.draw(&Text::new(
        title.to_string(),
        (center.0, center.1 - 30),
        style.clone(),
    ))
    .map_err(draw_err)?;
    let reason_style = style.color(&MARKER_GREY);
    area.draw(&Text::new(reason.to_string(), center, reason_style))
        .map_err(draw_err)
}

/// Width of the y label area: widest tick label plus the rotated description.
fn y_label_area<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    ticks: &AxisTicks,
    fonts: &Fonts,
) -> Result<u32, PlotError> {
    let font = text_style(fonts.tick);
    let mut widest = 0;
    for label in ticks.labels() {
        widest = widest.max(area.estimate_text_size(&label, &font).map_err(draw_err)?.0);
    }
    Ok(widest + (fonts.desc + 26.0) as u32)
}

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<Axis, Axis>>;

fn text_style(size: f64) -> TextStyle<'static> {
    TextStyle::from((FONT, size).into_font())
}

/// Everything after the coordinate system is built; generic over linear/log y.
fn draw_chart<'a, DB: DrawingBackend + 'a>(
    mut chart: Chart<'a, DB>,
    p: &Prepared,
    fonts: &Fonts,
) -> Result<(), PlotError> {
    draw_mesh(&mut chart, p, fonts)?;
    let legend = p.series.len() > 1 && p.series.iter().any(|s| !s.label.is_empty());
    for shape in &p.series {
        draw_shape(&mut chart, shape)?;
        if legend && !shape.label.is_empty() {
            register_legend(&mut chart, shape, p)?;
        }
    }
    draw_markers(&mut chart, &p.markers, p.y_span, fonts)?;
    if legend {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.5))
            .label_font((FONT, fonts.tick))
            .draw()
            .map_err(draw_err)?;
    }
    Ok(())
}

fn draw_mesh<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    p: &Prepared,
    fonts: &Fonts,
) -> Result<(), PlotError> {
    let x_fmt = |v: &f64| p.x.label(*v);
    let y_fmt = |v: &f64| p.y.label(*v);
    chart
        .configure_mesh()
        .x_desc(p.x.desc.as_str())
        .y_desc(p.y.desc.as_str())
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style((FONT, fonts.tick))
        .axis_desc_style((FONT, fonts.desc))
        .bold_line_style(BLACK.mix(0.18))
        .light_line_style(BLACK.mix(0.06))
        .axis_style(BLACK.mix(0.8))
        .draw()
        .map_err(draw_err)
}

fn draw_shape<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    shape: &Shape,
) -> Result<(), PlotError> {
    let color = palette(shape.color);
    match &shape.geometry {
        Geometry::Lines {
            width,
            pieces,
            dots,
        } => {
            let style = color.stroke_width(*width);
            for piece in pieces {
                let pixels: Vec<BackendCoord> =
                    piece.iter().map(|p| chart.backend_coord(p)).collect();
                let kept = decimate(&pixels).into_iter().map(|i| piece[i]);
                chart
                    .draw_series(LineSeries::new(kept, style))
                    .map_err(draw_err)?;
            }
            draw_points(chart, dots, (*width + 1).max(2), color)
        }
        Geometry::Points { size, points } => draw_points(chart, points, *size, color),
    }
}

/// Indices of the vertices worth drawing: each run of consecutive points in
/// the same pixel column keeps only its first, lowest, highest and last
/// point. The drawn line looks the same, but a 10^6-sample signal shrinks to
/// a few thousand vertices (fast, small SVG).
fn decimate(pixels: &[BackendCoord]) -> Vec<usize> {
    let mut keep = Vec::new();
    let mut start = 0;
    while start < pixels.len() {
        let column = pixels[start].0;
        let end = start + pixels[start..].iter().take_while(|p| p.0 == column).count();
        let run = start..end;
        let low = run.clone().max_by_key(|&i| pixels[i].1).unwrap_or(start);
        let high = run.clone().min_by_key(|&i| pixels[i].1).unwrap_or(start);
        let mut picks = [start, low, high, end - 1];
        picks.sort_unstable();
        keep.extend(picks);
        keep.dedup();
        start = end;
    }
    keep
}

/// Draws points, skipping those that land on an already painted pixel: this
/// is lossless and keeps 10^5-point Poincaré maps fast and their SVG small.
fn draw_points<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    points: &[(f64, f64)],
    size: u32,
    color: RGBColor,
) -> Result<(), PlotError> {
    let mut seen = HashSet::with_capacity(points.len().min(1 << 20));
    let unique: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|p| seen.insert(chart.backend_coord(p)))
        .collect();
    let result = if size == 0 {
        chart.draw_series(unique.into_iter().map(|p| Pixel::new(p, color)))
    } else {
        let style = color.filled();
        chart.draw_series(unique.into_iter().map(|p| Circle::new(p, size, style)))
    };
    result.map(|_| ()).map_err(draw_err)
}

/// Adds a legend entry through an invisible element, independent of whether
/// the series had anything visible to draw.
fn register_legend<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    shape: &Shape,
    p: &Prepared,
) -> Result<(), PlotError> {
    let color = palette(shape.color);
    let anchor = (p.x_span.0, p.y_span.0);
    let ann = chart
        .draw_series(std::iter::once(EmptyElement::at(anchor)))
        .map_err(draw_err)?;
    ann.label(shape.label.as_str());
    match shape.geometry {
        Geometry::Lines { width, .. } => {
            let style = color.stroke_width(width.max(2));
            ann.legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
        }
        Geometry::Points { size, .. } => {
            let r = size.clamp(3, 6);
            ann.legend(move |(x, y)| Circle::new((x + 12, y), r, color.filled()));
        }
    }
    Ok(())
}

/// Dashed vertical lines with labels stacked in rows so neighbours
/// (sidebands a few hertz apart) do not overwrite each other.
fn draw_markers<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    markers: &[Marker],
    (y0, y1): (f64, f64),
    fonts: &Fonts,
) -> Result<(), PlotError> {
    let font = text_style(fonts.small);
    let plot_right = chart.backend_coord(&(chart.x_range().end, y1)).0;
    let mut rows: Vec<i32> = Vec::new();
    for m in markers {
        let color = m.color.map_or(MARKER_GREY, palette);
        let line = vec![(m.x, y0), (m.x, y1)];
        chart
            .draw_series(DashedLineSeries::new(
                line,
                6,
                4,
                color.mix(0.8).stroke_width(1),
            ))
            .map_err(draw_err)?;
        if m.label.is_empty() {
            continue;
        }
        let (w, h) = chart
            .plotting_area()
            .estimate_text_size(&m.label, &font)
            .map_err(draw_err)?;
        let (w, h) = (w as i32, h as i32);
        let px = chart.backend_coord(&(m.x, y1)).0;
        // Labels go right of the line unless that would leave the plot.
        let dx = if px + 4 + w > plot_right { -(w + 4) } else { 4 };
        let row = pick_row(&mut rows, px + dx, w);
        let dy = 4 + row as i32 * (h + 4);
        let text = EmptyElement::at((m.x, y1))
            + Rectangle::new(
                [(dx - 2, dy - 1), (dx + w + 2, dy + h + 1)],
                WHITE.mix(0.8).filled(),
            )
            + Text::new(m.label.clone(), (dx, dy), font.clone().color(&color));
        chart.plotting_area().draw(&text).map_err(draw_err)?;
    }
    Ok(())
}

/// Greedy row assignment: first row whose last label ends left of `left`.
/// `rows[i]` holds the right edge of the last label in row `i`.
fn pick_row(rows: &mut Vec<i32>, left: i32, width: i32) -> usize {
    const MAX_ROWS: usize = 4;
    const GAP: i32 = 6;
    let row = rows
        .iter()
        .position(|&right| right + GAP <= left)
        .unwrap_or(rows.len().min(MAX_ROWS - 1));
    let right = left + width;
    match rows.get_mut(row) {
        Some(r) => *r = right.max(*r),
        None => rows.push(right),
    }
    row
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_stack_overlapping_labels() {
        let mut rows = Vec::new();
        assert_eq!(pick_row(&mut rows, 0, 50), 0);
        assert_eq!(pick_row(&mut rows, 20, 50), 1);
        assert_eq!(pick_row(&mut rows, 100, 50), 0);
        for _ in 0..10 {
            assert!(pick_row(&mut rows, 100, 50) <= 3);
        }
    }

    #[test]
    fn decimate_keeps_extremes_per_column() {
        let pixels = [(0, 5), (0, 1), (0, 9), (0, 4), (1, 3), (2, 2), (2, 2)];
        assert_eq!(decimate(&pixels), vec![0, 1, 2, 3, 4, 5, 6]);
        let many: Vec<BackendCoord> = (0..1000).map(|i| (i / 100, i % 7)).collect();
        let kept = decimate(&many);
        assert!(kept.len() <= 40, "{}", kept.len());
        assert_eq!(kept.first(), Some(&0));
        assert_eq!(kept.last(), Some(&999));
    }

    #[test]
    fn palette_wraps() {
        assert_eq!(palette(0), palette(10));
    }

    #[test]
    fn fonts_scale_with_area() {
        assert!(Fonts::for_area((600, 400)).title < Fonts::for_area((1200, 800)).title);
        assert!(Fonts::for_area((10, 10)).title > 10.0);
    }
}
