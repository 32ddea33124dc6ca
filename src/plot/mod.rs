//! Figures: line charts, scatter maps, spectra and 2x2 summaries.
//!
//! Every figure is written twice, as `STEM.png` and `STEM.svg`, by one drawing
//! routine generic over the plotters backend, so both files show the same
//! content. Input is plain data ([`ChartSpec`], [`Series`], [`Marker`],
//! [`Panel`]); this module knows nothing about gears.
//!
//! # Units and ticks
//! Pass values in base SI units and give each axis its base unit
//! (`"m"`, `"s"`, `"Hz"`). Tick labels are formatted per [`TickFormat`]: by
//! default magnitudes between 1e-2 and 1e4 print as plain decimals, anything
//! else gets one SI prefix per axis which moves into the unit, so a deflection
//! of 3.2e-5 m shows as ticks `0, 10, 20, 30` on an axis labelled
//! `Deflection [µm]`. Log axes label each decade with its own prefix (`1µ`,
//! `10µ`, ...). Use [`TickFormat::Plain`] for dB or ratios.
//!
//! # Degenerate data
//! NaN/inf points are skipped (and break lines); on log axes so are
//! non-positive y values. If nothing drawable remains the call returns
//! [`PlotError::NoData`] and writes no file. All-equal data gets a small
//! span around its value. Auto ranges add a 5 % margin in y (in decades on
//! log axes, which also reach at most 12 decades below the maximum); x is
//! tight for lines and padded 3 % for points. Data outside a given range is
//! clipped at the frame.
//!
//! # Example
//! ```no_run
//! use std::path::Path;
//! use geartwin::plot::{line_chart, ChartSpec, Series};
//!
//! let t: Vec<f64> = (0..1000).map(|i| i as f64 * 1e-4).collect();
//! let x: Vec<f64> = t.iter().map(|t| 3.2e-5 * (2.0 * std::f64::consts::PI * 50.0 * t).sin()).collect();
//! let spec = ChartSpec::new("Mesh deflection")
//!     .x_axis("Time", "s")
//!     .y_axis("Deflection", "m");
//! let files = line_chart(Path::new("out/deflection"), &spec, &[Series::from_xy("δ", &t, &x)])?;
//! println!("wrote {}", files.png.display());
//! # Ok::<(), geartwin::plot::PlotError>(())
//! ```

pub mod diagnosis;
pub mod drivetrain;
pub mod figures;

mod coord;
mod output;
mod prepare;
mod range;
mod render;
mod spec;
mod ticks;

use std::path::{Path, PathBuf};

pub use output::FigureFiles;
pub use spec::{AxisSpec, ChartSpec, Marker, Panel, Series, SeriesStyle, TickFormat, DEFAULT_SIZE};

use output::{Cell, Figure};
use prepare::{Input, Kind};

/// Everything that can go wrong while producing a figure.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Creating a folder or writing a file failed.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The folder or file concerned.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// plotters failed while drawing or encoding (e.g. font not found).
    #[error("drawing failed: {0}")]
    Drawing(String),
    /// No series had a single drawable (finite, and positive for log-y) point.
    #[error("no drawable data points")]
    NoData,
    /// A given axis range is non-finite, or has no positive part on a log axis.
    #[error("invalid axis range: {0}")]
    InvalidRange(String),
    /// Image width or height outside 100..=16384 pixels.
    #[error("invalid image size {0}x{1}")]
    InvalidSize(u32, u32),
}

/// Draws series as given (lines or points) and writes `STEM.png`/`STEM.svg`
/// at `spec.size`. A legend appears when there are two or more series.
pub fn line_chart(
    stem: &Path,
    spec: &ChartSpec,
    series: &[Series],
) -> Result<FigureFiles, PlotError> {
    single(stem, input(spec, series, &[], Kind::Line))
}

/// Draws every series as unconnected points; `Line` styles become single
/// pixels. Suited to Poincaré sections and bifurcation diagrams with 10^5+
/// points: points falling on an already painted pixel are skipped.
pub fn scatter_chart(
    stem: &Path,
    spec: &ChartSpec,
    series: &[Series],
) -> Result<FigureFiles, PlotError> {
    single(stem, input(spec, series, &[], Kind::Scatter))
}

/// Draws amplitude spectra with labelled dashed vertical lines at `markers`
/// (e.g. mesh harmonics and sidebands); markers outside the x range are
/// dropped and crowded labels are stacked. Set `spec.log_y` for dB-like views.
pub fn spectrum_chart(
    stem: &Path,
    spec: &ChartSpec,
    series: &[Series],
    markers: &[Marker],
) -> Result<FigureFiles, PlotError> {
    single(stem, input(spec, series, markers, Kind::Spectrum))
}

/// Puts several panels on one image of `size` pixels under a super-title
/// (empty for none): 2 panels side by side, 3-4 on a 2x2 grid, and so on
/// (`ceil(sqrt(n))` columns). Panels with markers draw them as in
/// [`spectrum_chart`]. A panel without data shows "no data"; only if all are
/// empty is [`PlotError::NoData`] returned.
pub fn grid_chart(
    stem: &Path,
    title: &str,
    size: (u32, u32),
    panels: &[Panel],
) -> Result<FigureFiles, PlotError> {
    output::check_size(size)?;
    if panels.is_empty() {
        return Err(PlotError::NoData);
    }
    let (rows, cols) = grid_shape(panels.len());
    let body_h = size
        .1
        .saturating_sub(output::grid_title_height(title, size));
    let cell_px = (size.0 / cols as u32, body_h / rows as u32);
    let cells = panels
        .iter()
        .map(|p| grid_cell(p, cell_px))
        .collect::<Result<Vec<_>, _>>()?;
    if cells.iter().all(|c| matches!(c, Cell::Empty { .. })) {
        return Err(PlotError::NoData);
    }
    let title = title.to_string();
    output::write_figure(
        stem,
        size,
        &Figure::Grid {
            title,
            rows,
            cols,
            cells,
        },
    )
}

fn input<'a>(
    spec: &'a ChartSpec,
    series: &'a [Series],
    markers: &'a [Marker],
    kind: Kind,
) -> Input<'a> {
    Input {
        spec,
        series,
        markers,
        kind,
    }
}

fn single(stem: &Path, input: Input<'_>) -> Result<FigureFiles, PlotError> {
    let size = input.spec.size;
    output::check_size(size)?;
    let prepared = prepare::prepare(input, size)?;
    output::write_figure(stem, size, &Figure::Single(Box::new(prepared)))
}

/// Rows and columns for `n` panels: as square as possible, wider than tall.
fn grid_shape(n: usize) -> (usize, usize) {
    let cols = (1..=n).find(|c| c * c >= n).unwrap_or(1);
    (n.div_ceil(cols), cols)
}

/// Prepares a grid cell; only "no data" is tolerated, other errors are bugs
/// of the caller and propagate.
fn grid_cell(p: &Panel, px: (u32, u32)) -> Result<Cell, PlotError> {
    let kind = if p.markers.is_empty() {
        Kind::Line
    } else {
        Kind::Spectrum
    };
    match prepare::prepare(input(&p.spec, &p.series, &p.markers, kind), px) {
        Ok(prepared) => Ok(Cell::Chart(Box::new(prepared))),
        Err(PlotError::NoData) => Ok(Cell::Empty {
            title: p.spec.title.clone(),
        }),
        Err(e) => Err(e),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A fresh folder under the system temp dir, unique per test and process,
    /// removed on drop unless `GEARTWIN_KEEP_PLOTS` is set (to look at them).
    struct TempDir(PathBuf);

    impl TempDir {
        fn join(&self, name: &str) -> PathBuf {
            self.0.join(name)
        }
    }

    impl Drop for TempDir {
        fn drop(&mut self) {
            if std::env::var_os("GEARTWIN_KEEP_PLOTS").is_none() {
                let _ = std::fs::remove_dir_all(&self.0);
            }
        }
    }

    fn temp_dir(name: &str) -> TempDir {
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let dir =
            std::env::temp_dir().join(format!("geartwin-plot-{}-{name}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create temp dir");
        TempDir(dir)
    }

    /// Checks the PNG signature and reads width/height from the IHDR chunk.
    fn png_size(path: &Path) -> (u32, u32) {
        let bytes = std::fs::read(path).expect("read png");
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
        assert_eq!(&bytes[12..16], b"IHDR", "first chunk is IHDR");
        let be = |at: usize| {
            u32::from_be_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
        };
        (be(16), be(20))
    }

    fn assert_svg_contains(path: &Path, needles: &[&str]) {
        let text = std::fs::read_to_string(path).expect("svg is UTF-8 text");
        assert!(text.contains("<svg"), "no <svg> tag");
        for n in needles {
            assert!(text.contains(n), "SVG lacks {n:?}");
        }
    }

    fn sine(amplitude: f64, f: f64, n: usize) -> Vec<(f64, f64)> {
        (0..n)
            .map(|i| {
                let t = i as f64 * 1e-4;
                (t, amplitude * (2.0 * std::f64::consts::PI * f * t).sin())
            })
            .collect()
    }

    #[test]
    fn line_chart_writes_png_and_svg() {
        let dir = temp_dir("line");
        let spec = ChartSpec::new("Mesh deflection")
            .x_axis("Time", "s")
            .y_axis("Deflection", "m");
        let series = [
            Series::line("pinion", sine(3.2e-5, 50.0, 2000)),
            Series::line("wheel", sine(1.5e-5, 120.0, 2000)),
        ];
        let files = line_chart(&dir.join("deflection"), &spec, &series).unwrap();
        assert_eq!(png_size(&files.png), (1200, 800));
        assert_svg_contains(
            &files.svg,
            &[
                "Time [s]",
                "Deflection [µm]",
                "pinion",
                "wheel",
                "Mesh deflection",
            ],
        );
    }

    #[test]
    fn scatter_chart_handles_1e5_points_quickly() {
        let dir = temp_dir("scatter");
        // Logistic-map bifurcation diagram: 400 parameters x 250 iterates.
        let mut points = Vec::with_capacity(100_000);
        for i in 0..400 {
            let r = 2.8 + 1.2 * i as f64 / 399.0;
            let mut x = 0.5;
            for k in 0..450 {
                x = r * x * (1.0 - x);
                if k >= 200 {
                    points.push((r, x));
                }
            }
        }
        assert_eq!(points.len(), 100_000);
        let spec = ChartSpec::new("Bifurcation")
            .x_axis("r", "")
            .y_axis("x", "")
            .size(1000, 1000);
        let start = std::time::Instant::now();
        let files = scatter_chart(&dir.join("bif"), &spec, &[Series::line("x", points)]).unwrap();
        assert!(
            start.elapsed().as_secs_f64() < 10.0,
            "too slow: {:?}",
            start.elapsed()
        );
        assert_eq!(png_size(&files.png), (1000, 1000));
        assert_svg_contains(&files.svg, &["Bifurcation"]);
    }

    fn spectrum() -> Vec<(f64, f64)> {
        // Peaks at 1x/2x GMF with sidebands, zeros and a negative glitch that
        // a log axis must skip.
        (0..=2000)
            .map(|i| {
                let f = i as f64;
                let peak = |c: f64, a: f64| a * (-((f - c) / 3.0).powi(2)).exp();
                let a = 1e-7
                    + peak(500.0, 3e-5)
                    + peak(1000.0, 1e-5)
                    + peak(475.0, 3e-6)
                    + peak(525.0, 3e-6);
                (
                    f,
                    if i % 400 == 7 {
                        0.0
                    } else if i == 13 {
                        -1.0
                    } else {
                        a
                    },
                )
            })
            .collect()
    }

    fn gear_markers() -> Vec<Marker> {
        vec![
            Marker::new(500.0, "GMF").color(3),
            Marker::new(1000.0, "2×GMF").color(3),
            Marker::new(475.0, "GMF−fr"),
            Marker::new(525.0, "GMF+fr"),
            Marker::new(5000.0, "outside"),
        ]
    }

    #[test]
    fn spectrum_chart_log_y_with_markers() {
        let dir = temp_dir("spectrum");
        let spec = ChartSpec::new("Housing acceleration spectrum")
            .x_axis("Frequency", "Hz")
            .y_axis("Amplitude", "m")
            .log_y(true);
        let files = spectrum_chart(
            &dir.join("spec"),
            &spec,
            &[Series::line("", spectrum())],
            &gear_markers(),
        )
        .unwrap();
        assert_eq!(png_size(&files.png), (1200, 800));
        assert_svg_contains(
            &files.svg,
            &["Frequency [Hz]", "Amplitude [m]", "2×GMF", "GMF+fr"],
        );
        let svg = std::fs::read_to_string(&files.svg).unwrap();
        assert!(!svg.contains("outside"), "out-of-range marker drawn");
    }

    #[test]
    fn spectrum_chart_linear_zoomed() {
        let dir = temp_dir("zoom");
        let spec = ChartSpec::new("Sidebands")
            .x_axis("Frequency", "Hz")
            .y_axis("Amplitude", "m")
            .x_range(450.0, 550.0)
            .size(800, 600);
        let files = spectrum_chart(
            &dir.join("zoom"),
            &spec,
            &[Series::line("a", spectrum())],
            &gear_markers(),
        )
        .unwrap();
        assert_eq!(png_size(&files.png), (800, 600));
    }

    #[test]
    fn grid_chart_two_by_two_with_empty_panel() {
        let dir = temp_dir("grid");
        let time = ChartSpec::new("Deflection")
            .x_axis("Time", "s")
            .y_axis("δ", "m");
        let spec = ChartSpec::new("Spectrum")
            .x_axis("Frequency", "Hz")
            .y_axis("A", "m")
            .log_y(true);
        let phase = ChartSpec::new("Poincaré")
            .x_axis("x", "m")
            .y_axis("v", "m/s");
        let panels = [
            Panel::new(time, vec![Series::line("δ", sine(3.2e-5, 50.0, 1000))]),
            Panel::new(spec, vec![Series::line("", spectrum())]).with_markers(gear_markers()),
            Panel::new(phase, vec![Series::points("", sine(1e-5, 7.0, 5000), 1)]),
            Panel::new(
                ChartSpec::new("Empty"),
                vec![Series::line("nan", vec![(f64::NAN, 1.0)])],
            ),
        ];
        let files = grid_chart(&dir.join("summary"), "Summary", (1600, 1200), &panels).unwrap();
        assert_eq!(png_size(&files.png), (1600, 1200));
        assert_svg_contains(
            &files.svg,
            &[
                "Summary",
                "Time [s]",
                "Frequency [Hz]",
                "v [µm/s]",
                "no data",
            ],
        );
    }

    #[test]
    fn nan_only_data_is_no_data_and_writes_nothing() {
        let dir = temp_dir("nan");
        let stem = dir.join("nan");
        let series = [Series::line(
            "a",
            vec![(f64::NAN, f64::NAN), (1.0, f64::INFINITY)],
        )];
        let spec = ChartSpec::new("t");
        assert!(matches!(
            line_chart(&stem, &spec, &series),
            Err(PlotError::NoData)
        ));
        assert!(matches!(
            scatter_chart(&stem, &spec, &series),
            Err(PlotError::NoData)
        ));
        assert!(matches!(
            spectrum_chart(&stem, &spec, &[], &[]),
            Err(PlotError::NoData)
        ));
        assert!(matches!(
            grid_chart(&stem, "", DEFAULT_SIZE, &[]),
            Err(PlotError::NoData)
        ));
        assert!(!dir.join("nan.png").exists());
    }

    #[test]
    fn log_y_with_non_positive_values() {
        let dir = temp_dir("logneg");
        let spec = ChartSpec::new("log")
            .x_axis("f", "Hz")
            .y_axis("A", "")
            .log_y(true);
        let mixed = [Series::line(
            "a",
            vec![
                (0.0, -1.0),
                (1.0, 0.0),
                (2.0, 1e-3),
                (3.0, 2e-3),
                (4.0, -5.0),
            ],
        )];
        assert!(line_chart(&dir.join("mixed"), &spec, &mixed).is_ok());
        let bad = [Series::line("a", vec![(0.0, -1.0), (1.0, 0.0)])];
        assert!(matches!(
            line_chart(&dir.join("bad"), &spec, &bad),
            Err(PlotError::NoData)
        ));
        let negative_range = spec.clone().y_range(-1.0, -0.5);
        assert!(matches!(
            line_chart(&dir.join("range"), &negative_range, &mixed),
            Err(PlotError::InvalidRange(_))
        ));
        // A zero lower bound is raised to the smallest positive value.
        assert!(line_chart(&dir.join("zero"), &spec.y_range(0.0, 1.0), &mixed).is_ok());
    }

    #[test]
    fn degenerate_inputs_do_not_panic() {
        let dir = temp_dir("degenerate");
        let spec = ChartSpec::new("flat")
            .x_axis("x", "m")
            .y_axis("y", "m")
            .size(400, 300);
        let cases: Vec<Vec<(f64, f64)>> = vec![
            vec![(1.0, 3.2e-5); 10],
            vec![(0.0, 0.0)],
            vec![(-1e300, -1e300), (1e300, 1e300)],
            vec![(f64::MAX, 1.0), (-f64::MAX, 2.0)],
            vec![(1e-300, 1e-300), (2e-300, 3e-300)],
        ];
        for (i, pts) in cases.into_iter().enumerate() {
            for log in [false, true] {
                let spec = spec.clone().log_y(log);
                let stem = dir.join(&format!("case{i}-{log}"));
                // Extreme spans may be refused, but never with a panic.
                match line_chart(&stem, &spec, &[Series::line("a", pts.clone())]) {
                    Ok(_) | Err(PlotError::InvalidRange(_)) | Err(PlotError::NoData) => {}
                    Err(e) => panic!("case {i}: unexpected {e}"),
                }
            }
        }
        let mut empty_and_full = vec![
            Series::line("empty", vec![]),
            Series::points("p", vec![(1.0, 2.0)], 3),
        ];
        empty_and_full.push(Series::line("one", vec![(1.5, 2.5)]));
        assert!(line_chart(&dir.join("mixed"), &spec, &empty_and_full).is_ok());
    }

    #[test]
    fn bad_size_and_unwritable_path() {
        let dir = temp_dir("errors");
        let series = [Series::line("a", vec![(0.0, 1.0), (1.0, 2.0)])];
        let tiny = ChartSpec::new("t").size(0, 0);
        assert!(matches!(
            line_chart(&dir.join("t"), &tiny, &series),
            Err(PlotError::InvalidSize(0, 0))
        ));
        // A regular file where a folder should be.
        let blocker = dir.join("file");
        std::fs::write(&blocker, b"x").unwrap();
        let err = line_chart(&blocker.join("fig"), &ChartSpec::new("t"), &series).unwrap_err();
        assert!(matches!(err, PlotError::Io { .. }), "{err}");
    }

    #[test]
    fn long_line_is_decimated() {
        let dir = temp_dir("long");
        let spec = ChartSpec::new("Long signal")
            .x_axis("Time", "s")
            .y_axis("Acceleration", "m/s²");
        let series = [Series::line("a", sine(1.0, 3.0, 1_000_000))];
        let files = line_chart(&dir.join("long"), &spec, &series).unwrap();
        let bytes = std::fs::metadata(&files.svg).unwrap().len();
        assert!(bytes < 1_000_000, "SVG is {bytes} bytes");
    }

    #[test]
    fn grid_shapes() {
        assert_eq!(grid_shape(1), (1, 1));
        assert_eq!(grid_shape(2), (1, 2));
        assert_eq!(grid_shape(3), (2, 2));
        assert_eq!(grid_shape(4), (2, 2));
        assert_eq!(grid_shape(5), (2, 3));
    }
}
