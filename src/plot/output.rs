//! Writing a prepared figure to `STEM.png` and `STEM.svg`.

use std::ffi::OsString;
use std::fs;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::prepare::Prepared;
use super::render::{self, draw_err, Fonts};
use super::PlotError;

/// Smallest and largest accepted image side in pixels: below 100 nothing
/// legible fits, above 16384 the RGB buffer alone would exceed ~800 MB.
const SIDE_LIMITS: (u32, u32) = (100, 16384);

/// Paths of the two files written for one figure.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FigureFiles {
    /// Raster image, `STEM.png`.
    pub png: PathBuf,
    /// Vector image with selectable text, `STEM.svg`.
    pub svg: PathBuf,
}

/// What goes into one image.
#[derive(Debug, Clone)]
pub(crate) enum Figure {
    /// One chart filling the image.
    Single(Box<Prepared>),
    /// Charts on a `rows x cols` grid under an optional super-title.
    Grid {
        title: String,
        rows: usize,
        cols: usize,
        cells: Vec<Cell>,
    },
}

/// One grid cell.
#[derive(Debug, Clone)]
pub(crate) enum Cell {
    /// A normal chart.
    Chart(Box<Prepared>),
    /// A panel that had no drawable data: keeps its place in the grid.
    Empty { title: String },
}

/// Height reserved for a grid's super-title, also used to size its panels.
pub(crate) fn grid_title_height(title: &str, size: (u32, u32)) -> u32 {
    if title.is_empty() {
        0
    } else {
        (Fonts::for_area(size).title * 1.8) as u32
    }
}

/// Checks an image size before allocating anything.
pub(crate) fn check_size((w, h): (u32, u32)) -> Result<(), PlotError> {
    let ok = |v: u32| (SIDE_LIMITS.0..=SIDE_LIMITS.1).contains(&v);
    if ok(w) && ok(h) {
        Ok(())
    } else {
        Err(PlotError::InvalidSize(w, h))
    }
}

/// `stem` plus an extension, keeping dots already in the stem ("fig.v2").
fn with_ext(stem: &Path, ext: &str) -> PathBuf {
    let mut s = OsString::from(stem.as_os_str());
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> PlotError + '_ {
    move |source| PlotError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Renders `fig` twice, to `STEM.png` and `STEM.svg`, creating parent folders.
pub(crate) fn write_figure(
    stem: &Path,
    size: (u32, u32),
    fig: &Figure,
) -> Result<FigureFiles, PlotError> {
    check_size(size)?;
    let files = FigureFiles {
        png: with_ext(stem, "png"),
        svg: with_ext(stem, "svg"),
    };
    if let Some(dir) = files.png.parent().filter(|d| !d.as_os_str().is_empty()) {
        fs::create_dir_all(dir).map_err(io_err(dir))?;
    }
    // plotters reports a failed PNG save only as an opaque image error;
    // creating the file first gives callers a proper I/O error instead.
    fs::File::create(&files.png).map_err(io_err(&files.png))?;
    {
        let root = BitMapBackend::new(&files.png, size).into_drawing_area();
        draw_figure(&root, fig)?;
        root.present().map_err(draw_err)?;
    }
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        draw_figure(&root, fig)?;
        root.present().map_err(draw_err)?;
    }
    fs::write(&files.svg, svg).map_err(io_err(&files.svg))?;
    Ok(files)
}

/// The single drawing routine both backends go through.
fn draw_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &Figure,
) -> Result<(), PlotError> {
    root.fill(&WHITE).map_err(draw_err)?;
    match fig {
        Figure::Single(p) => render::draw_panel(root, p),
        Figure::Grid {
            title,
            rows,
            cols,
            cells,
        } => draw_grid(root, title, (*rows, *cols), cells),
    }
}

fn draw_grid<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    shape: (usize, usize),
    cells: &[Cell],
) -> Result<(), PlotError> {
    let (top, body) = root.split_vertically(grid_title_height(title, root.dim_in_pixel()));
    if !title.is_empty() {
        let fonts = Fonts::for_area(root.dim_in_pixel());
        let (w, h) = top.dim_in_pixel();
        let style = TextStyle::from(("sans-serif", fonts.title * 1.1).into_font())
            .pos(Pos::new(HPos::Center, VPos::Center));
        top.draw(&Text::new(
            title.to_string(),
            ((w / 2) as i32, (h / 2) as i32),
            style,
        ))
        .map_err(draw_err)?;
    }
    for (area, cell) in body.split_evenly(shape).iter().zip(cells) {
        match cell {
            Cell::Chart(p) => render::draw_panel(area, p)?,
            Cell::Empty { title } => render::draw_placeholder(area, title, "no data")?,
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extension_is_appended_not_replaced() {
        assert_eq!(
            with_ext(Path::new("out/fig.v2"), "png"),
            PathBuf::from("out/fig.v2.png")
        );
    }

    #[test]
    fn size_limits() {
        assert!(check_size((1200, 800)).is_ok());
        assert!(matches!(
            check_size((0, 800)),
            Err(PlotError::InvalidSize(0, 800))
        ));
        assert!(check_size((100_000, 800)).is_err());
    }
}
