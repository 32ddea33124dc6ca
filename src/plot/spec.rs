//! Plain-data descriptions of charts: what to draw, not how.
//!
//! Everything here is owned, `Clone` and free of plotters types so that
//! callers (analysis, diagnostics, CLI) never depend on the drawing crate.

/// Default image size in pixels (width, height) for a single chart.
pub const DEFAULT_SIZE: (u32, u32) = (1200, 800);

/// How tick labels of an axis are written.
///
/// Values are always passed in base SI units (metres, seconds, hertz, ...).
/// With [`TickFormat::Si`] a linear axis picks one engineering prefix for the
/// whole axis: if the axis has a unit the prefix moves into the axis label
/// (`"Deflection [µm]"` with ticks `0, 10, 20`), otherwise each tick carries
/// it (`"10µ"`). Log axes span decades, so each tick gets its own prefix.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TickFormat {
    /// Plain decimals for "human" magnitudes (1e-2 ≤ |v| < 1e4), SI otherwise.
    #[default]
    Auto,
    /// Always use SI prefixes (µ, m, k, M, ...).
    Si,
    /// Mantissa/exponent notation such as `3.2e-5`.
    Scientific,
    /// Plain decimals, never rescaled (use for dB, ratios, counts).
    Plain,
}

/// One axis: its quantity name, unit, optional fixed range and tick format.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AxisSpec {
    /// Quantity name, e.g. `"Time"`.
    pub label: String,
    /// Base SI unit without prefix, e.g. `"s"`; empty for dimensionless.
    pub unit: String,
    /// Fixed `(min, max)`; `None` means auto-range from the data.
    pub range: Option<(f64, f64)>,
    /// How to write tick labels.
    pub format: TickFormat,
}

/// Description of one chart (one panel): title, axes, scale and image size.
#[derive(Debug, Clone, PartialEq)]
pub struct ChartSpec {
    /// Caption drawn above the plot.
    pub title: String,
    /// Horizontal axis.
    pub x: AxisSpec,
    /// Vertical axis.
    pub y: AxisSpec,
    /// Logarithmic vertical axis; non-positive y values are skipped.
    pub log_y: bool,
    /// Image size in pixels; ignored for panels inside a grid figure.
    pub size: (u32, u32),
}

impl ChartSpec {
    /// Starts a spec with the given title, empty axes and [`DEFAULT_SIZE`].
    pub fn new(title: impl Into<String>) -> Self {
        Self {
            title: title.into(),
            x: AxisSpec::default(),
            y: AxisSpec::default(),
            log_y: false,
            size: DEFAULT_SIZE,
        }
    }

    /// Sets the x quantity name and base SI unit (e.g. `"Frequency", "Hz"`).
    pub fn x_axis(mut self, label: impl Into<String>, unit: impl Into<String>) -> Self {
        self.x.label = label.into();
        self.x.unit = unit.into();
        self
    }

    /// Sets the y quantity name and base SI unit (e.g. `"Deflection", "m"`).
    pub fn y_axis(mut self, label: impl Into<String>, unit: impl Into<String>) -> Self {
        self.y.label = label.into();
        self.y.unit = unit.into();
        self
    }

    /// Fixes the x range instead of auto-ranging.
    pub fn x_range(mut self, min: f64, max: f64) -> Self {
        self.x.range = Some((min, max));
        self
    }

    /// Fixes the y range instead of auto-ranging.
    pub fn y_range(mut self, min: f64, max: f64) -> Self {
        self.y.range = Some((min, max));
        self
    }

    /// Sets the tick format of the x axis.
    pub fn x_format(mut self, format: TickFormat) -> Self {
        self.x.format = format;
        self
    }

    /// Sets the tick format of the y axis.
    pub fn y_format(mut self, format: TickFormat) -> Self {
        self.y.format = format;
        self
    }

    /// Switches the y axis to a logarithmic scale.
    pub fn log_y(mut self, on: bool) -> Self {
        self.log_y = on;
        self
    }

    /// Sets the image size in pixels.
    pub fn size(mut self, width: u32, height: u32) -> Self {
        self.size = (width, height);
        self
    }
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeriesStyle {
    /// Connected polyline; non-finite points break the line.
    Line {
        /// Stroke width in pixels.
        width: u32,
    },
    /// Unconnected markers.
    Points {
        /// Circle radius in pixels; 0 draws single pixels (fastest, for 10^5+ points).
        size: u32,
    },
}

/// One data series: legend label, points, style and colour.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text; series with an empty label get no legend entry.
    pub label: String,
    /// `(x, y)` points in base SI units; NaN/inf points are skipped.
    pub points: Vec<(f64, f64)>,
    /// Line or points.
    pub style: SeriesStyle,
    /// Palette index; `None` uses the series position in the chart.
    pub color: Option<usize>,
}

impl Series {
    /// A line series of width 2.
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: SeriesStyle::Line { width: 2 },
            color: None,
        }
    }

    /// A point series with the given marker radius (0 = single pixels).
    pub fn points(label: impl Into<String>, points: Vec<(f64, f64)>, size: u32) -> Self {
        Self {
            label: label.into(),
            points,
            style: SeriesStyle::Points { size },
            color: None,
        }
    }

    /// A line series from separate x and y slices (extra values of the longer one are ignored).
    pub fn from_xy(label: impl Into<String>, xs: &[f64], ys: &[f64]) -> Self {
        Self::line(label, xs.iter().copied().zip(ys.iter().copied()).collect())
    }

    /// Picks a palette colour explicitly (wraps around the palette).
    pub fn color(mut self, index: usize) -> Self {
        self.color = Some(index);
        self
    }

    /// Replaces the drawing style.
    pub fn style(mut self, style: SeriesStyle) -> Self {
        self.style = style;
        self
    }
}

/// A labelled vertical line at a given x, e.g. a mesh harmonic or sideband.
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    /// Position on the x axis (base SI units).
    pub x: f64,
    /// Short text drawn near the top of the line, e.g. `"2×GMF"`.
    pub label: String,
    /// Palette index; `None` draws a neutral grey.
    pub color: Option<usize>,
}

impl Marker {
    /// A grey marker line at `x` with a label.
    pub fn new(x: f64, label: impl Into<String>) -> Self {
        Self {
            x,
            label: label.into(),
            color: None,
        }
    }

    /// Picks a palette colour for the line and its label.
    pub fn color(mut self, index: usize) -> Self {
        self.color = Some(index);
        self
    }
}

/// One chart of a multi-panel figure (see [`super::grid_chart`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Title, axes and scale of this panel (its `size` is ignored).
    pub spec: ChartSpec,
    /// Data series.
    pub series: Vec<Series>,
    /// Vertical marker lines (may be empty).
    pub markers: Vec<Marker>,
}

impl Panel {
    /// A panel without markers.
    pub fn new(spec: ChartSpec, series: Vec<Series>) -> Self {
        Self {
            spec,
            series,
            markers: Vec::new(),
        }
    }

    /// Adds vertical marker lines.
    pub fn with_markers(mut self, markers: Vec<Marker>) -> Self {
        self.markers = markers;
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builder_sets_fields() {
        let s = ChartSpec::new("T")
            .x_axis("Time", "s")
            .y_axis("Deflection", "m")
            .y_range(0.0, 1e-5)
            .log_y(true)
            .size(640, 480);
        assert_eq!(s.x.unit, "s");
        assert_eq!(s.y.range, Some((0.0, 1e-5)));
        assert!(s.log_y);
        assert_eq!(s.size, (640, 480));
    }

    #[test]
    fn from_xy_truncates_to_shorter() {
        let s = Series::from_xy("a", &[1.0, 2.0, 3.0], &[4.0, 5.0]);
        assert_eq!(s.points, vec![(1.0, 4.0), (2.0, 5.0)]);
    }
}
