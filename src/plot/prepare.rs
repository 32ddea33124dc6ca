//! Turns a chart description into drawable, validated data before any file is touched,
//! so that "no data" and bad ranges are reported without leaving half-written
//! images behind.

use super::range::{self, drawable, extent, Frame, Margin, Span};
use super::spec::{ChartSpec, Marker, Series, SeriesStyle};
use super::ticks::{self, AxisTicks};
use super::PlotError;

/// Which public entry point asked; decides margins and point handling.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    /// Series drawn as given.
    Line,
    /// Every series drawn as points (line styles become single pixels).
    Scatter,
    /// Like `Line`, plus marker lines.
    Spectrum,
}

/// Relative padding added to auto y ranges.
const Y_MARGIN: Margin = (0.05, 0.05);
/// Extra headroom for stacked marker labels, so they do not hide peaks.
const Y_MARGIN_MARKERS: Margin = (0.05, 0.18);
/// Points need room at the x edges; lines (time signals, spectra) look best tight.
const X_MARGIN_POINTS: Margin = (0.03, 0.03);

/// Everything the renderer needs for one panel.
#[derive(Debug, Clone)]
pub(crate) struct Prepared {
    pub title: String,
    pub x: AxisTicks,
    pub y: AxisTicks,
    pub x_span: Span,
    pub y_span: Span,
    pub log_y: bool,
    pub series: Vec<Shape>,
    pub markers: Vec<Marker>,
}

/// A series reduced to what is visible.
#[derive(Debug, Clone)]
pub(crate) struct Shape {
    pub label: String,
    pub color: usize,
    pub geometry: Geometry,
}

/// Visible geometry of a series.
#[derive(Debug, Clone)]
pub(crate) enum Geometry {
    /// Clipped polylines, plus isolated visible points (drawn as dots so a
    /// one-sample "line" does not vanish).
    Lines {
        width: u32,
        pieces: Vec<Vec<(f64, f64)>>,
        dots: Vec<(f64, f64)>,
    },
    /// Visible points.
    Points { size: u32, points: Vec<(f64, f64)> },
}

/// The parts of one chart, borrowed from the caller.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Input<'a> {
    pub spec: &'a ChartSpec,
    pub series: &'a [Series],
    pub markers: &'a [Marker],
    pub kind: Kind,
}

/// Validates and clips one chart for a drawing area of `px` pixels.
pub(crate) fn prepare(input: Input<'_>, px: (u32, u32)) -> Result<Prepared, PlotError> {
    let spec = input.spec;
    let series = restyle(input.series, input.kind);
    let x_margin = if series.iter().any(is_points) {
        X_MARGIN_POINTS
    } else {
        (0.0, 0.0)
    };
    let x_data =
        extent(visible(&series, spec.log_y, None).map(|p| p.0)).ok_or(PlotError::NoData)?;
    let x_span = range::linear_span(spec.x.range, x_data, x_margin, "x")?;
    let markers = markers(input.markers, x_span);
    let y_margin = if markers.iter().any(|m| !m.label.is_empty()) {
        Y_MARGIN_MARKERS
    } else {
        Y_MARGIN
    };
    let y_data = y_extent(&series, spec.log_y, x_span);
    let y_span = if spec.log_y {
        range::log_span(spec.y.range, y_data, y_margin, "y")?
    } else {
        range::linear_span(spec.y.range, y_data, y_margin, "y")?
    };
    let frame = Frame::new(x_span, y_span, spec.log_y);
    let (x_target, y_target) = tick_targets(px);
    let y = if spec.log_y {
        ticks::log_axis(&spec.y, y_span.0, y_span.1, y_target)
    } else {
        ticks::linear_axis(&spec.y, y_span.0, y_span.1, y_target)
    };
    Ok(Prepared {
        title: spec.title.clone(),
        x: ticks::linear_axis(&spec.x, x_span.0, x_span.1, x_target),
        y,
        x_span,
        y_span,
        log_y: spec.log_y,
        series: shapes(&series, &frame),
        markers,
    })
}

/// Roughly one x label per 110 px and one y label per 70 px.
fn tick_targets((w, h): (u32, u32)) -> (usize, usize) {
    (
        (w as usize / 110).clamp(3, 12),
        (h as usize / 70).clamp(3, 10),
    )
}

/// Applies the chart kind to series styles and fixes colour indices.
fn restyle(series: &[Series], kind: Kind) -> Vec<Series> {
    series
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let mut s = s.clone();
            s.color = Some(s.color.unwrap_or(i));
            if kind == Kind::Scatter && !is_points(&s) {
                s.style = SeriesStyle::Points { size: 0 };
            }
            s
        })
        .collect()
}

fn is_points(s: &Series) -> bool {
    matches!(s.style, SeriesStyle::Points { .. })
}

/// All drawable points, optionally only those within an x span.
fn visible<'a>(
    series: &'a [Series],
    log_y: bool,
    x_span: Option<Span>,
) -> impl Iterator<Item = (f64, f64)> + 'a {
    series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(move |&p| drawable(p, log_y))
        .filter(move |p| x_span.is_none_or(|(lo, hi)| (lo..=hi).contains(&p.0)))
}

/// y extent of the points inside the x span (a zoomed x axis should zoom y
/// too), falling back to all points when none are inside.
fn y_extent(series: &[Series], log_y: bool, x_span: Span) -> Span {
    extent(visible(series, log_y, Some(x_span)).map(|p| p.1))
        .or_else(|| extent(visible(series, log_y, None).map(|p| p.1)))
        .unwrap_or((1.0, 1.0))
}

fn shapes(series: &[Series], frame: &Frame) -> Vec<Shape> {
    series
        .iter()
        .map(|s| Shape {
            label: s.label.clone(),
            color: s.color.unwrap_or(0),
            geometry: geometry(s, frame),
        })
        .collect()
}

fn geometry(s: &Series, frame: &Frame) -> Geometry {
    let inside = |p: &(f64, f64)| frame.contains(*p);
    match s.style {
        SeriesStyle::Points { size } => Geometry::Points {
            size,
            points: s.points.iter().copied().filter(inside).collect(),
        },
        SeriesStyle::Line { width } => {
            let pieces = frame.clip_polyline(&s.points);
            let dots = if pieces.is_empty() {
                s.points.iter().copied().filter(inside).collect()
            } else {
                Vec::new()
            };
            Geometry::Lines {
                width,
                pieces,
                dots,
            }
        }
    }
}

/// Markers inside the x span, sorted by position for label placement.
fn markers(markers: &[Marker], (lo, hi): Span) -> Vec<Marker> {
    let mut m: Vec<Marker> = markers
        .iter()
        .filter(|m| m.x.is_finite() && (lo..=hi).contains(&m.x))
        .cloned()
        .collect();
    m.sort_by(|a, b| a.x.total_cmp(&b.x));
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::spec::Panel;

    fn panel(series: Vec<Series>) -> Panel {
        Panel::new(ChartSpec::new("t"), series)
    }

    fn run(p: &Panel, kind: Kind) -> Result<Prepared, PlotError> {
        let input = Input {
            spec: &p.spec,
            series: &p.series,
            markers: &p.markers,
            kind,
        };
        prepare(input, (800, 600))
    }

    #[test]
    fn nan_only_is_no_data() {
        let p = panel(vec![Series::line(
            "a",
            vec![(f64::NAN, 1.0), (1.0, f64::INFINITY)],
        )]);
        assert!(matches!(run(&p, Kind::Line), Err(PlotError::NoData)));
        assert!(matches!(
            run(&panel(vec![]), Kind::Line),
            Err(PlotError::NoData)
        ));
    }

    #[test]
    fn log_y_skips_non_positive() {
        let mut p = panel(vec![Series::line(
            "a",
            vec![(0.0, 0.0), (1.0, 1e-3), (2.0, -1.0), (3.0, 1.0)],
        )]);
        p.spec.log_y = true;
        let prep = run(&p, Kind::Line).unwrap();
        assert!(prep.y_span.0 > 0.0);
        p.series = vec![Series::line("a", vec![(0.0, 0.0), (1.0, -1.0)])];
        assert!(matches!(run(&p, Kind::Line), Err(PlotError::NoData)));
    }

    #[test]
    fn scatter_turns_lines_into_pixels_and_zoom_filters() {
        let mut p = panel(vec![Series::line(
            "a",
            (0..100).map(|i| (i as f64, i as f64)).collect(),
        )]);
        p.spec.x.range = Some((10.0, 20.0));
        let prep = run(&p, Kind::Scatter).unwrap();
        match &prep.series[0].geometry {
            Geometry::Points { size, points } => {
                assert_eq!(*size, 0);
                assert_eq!(points.len(), 11);
            }
            Geometry::Lines { .. } => panic!("expected points"),
        }
        // y follows the zoomed x window.
        assert!(prep.y_span.1 < 25.0);
    }

    #[test]
    fn markers_filtered_and_sorted() {
        let p = panel(vec![Series::line("a", vec![(0.0, 1.0), (10.0, 2.0)])]).with_markers(vec![
            Marker::new(5.0, "b"),
            Marker::new(1.0, "a"),
            Marker::new(50.0, "out"),
            Marker::new(f64::NAN, "nan"),
        ]);
        let prep = run(&p, Kind::Spectrum).unwrap();
        let labels: Vec<_> = prep.markers.iter().map(|m| m.label.as_str()).collect();
        assert_eq!(labels, ["a", "b"]);
    }
}
