//! Axis ranges and clipping of data to them.
//!
//! plotters does not clip elements to the plotting area, so anything outside
//! a user-given range would be painted over the axes. We clip ourselves,
//! in the axis' own space (log10 for log axes) so that clipped line ends land
//! exactly on the frame.

use super::PlotError;

/// Auto log ranges reach at most this many decades below the maximum, so that
/// numerical zeros (1e-30 in an FFT) do not squash a spectrum.
pub(crate) const LOG_MAX_DECADES: f64 = 12.0;

/// A closed interval `[lo, hi]` with `lo < hi`.
pub(crate) type Span = (f64, f64);

/// Relative padding (below, above) added to an auto range.
pub(crate) type Margin = (f64, f64);

/// Whether a point can be shown at all (finite, and positive y on log axes).
pub(crate) fn drawable(p: (f64, f64), log_y: bool) -> bool {
    p.0.is_finite() && p.1.is_finite() && (!log_y || p.1 > 0.0)
}

/// Min and max of an iterator of values, `None` when empty.
pub(crate) fn extent(values: impl Iterator<Item = f64>) -> Option<Span> {
    values.fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// Resolves a linear axis range from the caller's choice or the data extent.
pub(crate) fn linear_span(
    given: Option<Span>,
    data: Span,
    margin: Margin,
    axis: &str,
) -> Result<Span, PlotError> {
    let (lo, hi) = match given {
        Some(g) => sorted(g, axis)?,
        None => pad(data, margin),
    };
    let span = if lo == hi { widen(lo) } else { (lo, hi) };
    finite(span, axis)
}

/// Resolves a log axis range; `data` must hold only positive values.
pub(crate) fn log_span(
    given: Option<Span>,
    data: Span,
    margin: Margin,
    axis: &str,
) -> Result<Span, PlotError> {
    let (lo, hi) = match given {
        Some(g) => positive(sorted(g, axis)?, data, axis)?,
        None => log_pad(
            (data.0.max(data.1 * 10f64.powf(-LOG_MAX_DECADES)), data.1),
            margin,
        ),
    };
    let span = if lo == hi {
        // One decade centred on the constant keeps 1-2-5 ticks visible.
        (lo / 10f64.sqrt(), hi * 10f64.sqrt())
    } else {
        (lo, hi)
    };
    finite(span, axis)
}

fn sorted((a, b): Span, axis: &str) -> Result<Span, PlotError> {
    if !(a.is_finite() && b.is_finite()) {
        return Err(PlotError::InvalidRange(format!(
            "{axis} range ({a}, {b}) is not finite"
        )));
    }
    Ok((a.min(b), a.max(b)))
}

/// Log axes cannot show zero: a non-positive lower bound is raised to the data.
fn positive((lo, hi): Span, data: Span, axis: &str) -> Result<Span, PlotError> {
    if hi <= 0.0 {
        return Err(PlotError::InvalidRange(format!(
            "log {axis} range ({lo}, {hi}) has no positive part"
        )));
    }
    if lo > 0.0 {
        return Ok((lo, hi));
    }
    let floor = if data.0 < hi { data.0 } else { hi * 1e-6 };
    Ok((floor.max(hi * 10f64.powf(-LOG_MAX_DECADES)), hi))
}

fn pad((lo, hi): Span, (below, above): Margin) -> Span {
    let d = hi - lo;
    (lo - d * below, hi + d * above)
}

/// Padding in decades, so it looks the same as linear padding on screen.
fn log_pad((lo, hi): Span, (below, above): Margin) -> Span {
    let ratio = hi / lo;
    (lo / ratio.powf(below), hi * ratio.powf(above))
}

/// Gives an all-equal data set a visible span around its value.
fn widen(v: f64) -> Span {
    let d = if v == 0.0 { 1.0 } else { v.abs() * 0.1 };
    (v - d, v + d)
}

fn finite(span: Span, axis: &str) -> Result<Span, PlotError> {
    if span.0.is_finite() && span.1.is_finite() && span.0 < span.1 {
        Ok(span)
    } else {
        Err(PlotError::InvalidRange(format!(
            "{axis} range {span:?} is not drawable"
        )))
    }
}

/// The visible rectangle, in axis space (log10(y) when `log_y`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Frame {
    x: Span,
    y: Span,
    log_y: bool,
}

impl Frame {
    /// Frame for data-space spans.
    pub fn new(x: Span, y: Span, log_y: bool) -> Self {
        let y = if log_y { (y.0.log10(), y.1.log10()) } else { y };
        Self { x, y, log_y }
    }

    fn to_axis(self, p: (f64, f64)) -> (f64, f64) {
        if self.log_y {
            (p.0, p.1.log10())
        } else {
            p
        }
    }

    fn to_data(self, p: (f64, f64)) -> (f64, f64) {
        if self.log_y {
            (p.0, 10f64.powf(p.1))
        } else {
            p
        }
    }

    /// Whether a data point is drawable and lies inside the frame.
    pub fn contains(&self, p: (f64, f64)) -> bool {
        if !drawable(p, self.log_y) {
            return false;
        }
        let (x, y) = self.to_axis(p);
        (self.x.0..=self.x.1).contains(&x) && (self.y.0..=self.y.1).contains(&y)
    }

    /// Splits a polyline into visible pieces: gaps at non-drawable points,
    /// segments cut at the frame edges.
    pub fn clip_polyline(&self, points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
        let mut out = Vec::new();
        let mut cur = Vec::new();
        let mut prev: Option<(f64, f64)> = None;
        for &p in points {
            let q = drawable(p, self.log_y).then(|| self.to_axis(p));
            match prev.zip(q).and_then(|(a, b)| self.clip_segment(a, b)) {
                Some(seg) => self.extend(&mut out, &mut cur, seg),
                None => flush(&mut out, &mut cur),
            }
            prev = q;
        }
        flush(&mut out, &mut cur);
        out
    }

    /// Appends a clipped segment, starting a new piece where it was cut.
    fn extend(&self, out: &mut Vec<Vec<(f64, f64)>>, cur: &mut Vec<(f64, f64)>, seg: Segment) {
        if seg.start_cut || cur.is_empty() {
            flush(out, cur);
            cur.push(self.to_data(seg.a));
        }
        cur.push(self.to_data(seg.b));
        if seg.end_cut {
            flush(out, cur);
        }
    }

    /// Liang–Barsky clipping of segment `a`-`b` (axis space) to the frame.
    fn clip_segment(&self, a: (f64, f64), b: (f64, f64)) -> Option<Segment> {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        let edges = [
            (-dx, a.0 - self.x.0),
            (dx, self.x.1 - a.0),
            (-dy, a.1 - self.y.0),
            (dy, self.y.1 - a.1),
        ];
        for (p, q) in edges {
            if p == 0.0 {
                if q < 0.0 {
                    return None;
                }
                continue;
            }
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
        // Also rejects NaN from overflowing coordinates.
        if t0.partial_cmp(&t1).is_none_or(|o| o.is_gt()) {
            return None;
        }
        Some(Segment {
            a: (a.0 + t0 * dx, a.1 + t0 * dy),
            b: (a.0 + t1 * dx, a.1 + t1 * dy),
            start_cut: t0 > 0.0,
            end_cut: t1 < 1.0,
        })
    }
}

/// A segment after clipping, with flags telling which ends were cut.
#[derive(Debug, Clone, Copy)]
struct Segment {
    a: (f64, f64),
    b: (f64, f64),
    start_cut: bool,
    end_cut: bool,
}

fn flush(out: &mut Vec<Vec<(f64, f64)>>, cur: &mut Vec<(f64, f64)>) {
    if cur.len() >= 2 {
        out.push(std::mem::take(cur));
    } else {
        cur.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_auto_and_degenerate() {
        assert_eq!(
            linear_span(None, (0.0, 10.0), (0.1, 0.1), "x").unwrap(),
            (-1.0, 11.0)
        );
        assert_eq!(
            linear_span(None, (0.0, 0.0), (0.1, 0.1), "x").unwrap(),
            (-1.0, 1.0)
        );
        let (lo, hi) = linear_span(None, (3.2e-5, 3.2e-5), (0.1, 0.1), "y").unwrap();
        assert!(lo < 3.2e-5 && hi > 3.2e-5);
        assert_eq!(
            linear_span(Some((5.0, 1.0)), (0.0, 0.0), (0.1, 0.1), "x").unwrap(),
            (1.0, 5.0)
        );
        assert!(linear_span(Some((f64::NAN, 1.0)), (0.0, 1.0), (0.0, 0.0), "x").is_err());
    }

    #[test]
    fn log_ranges() {
        let (lo, hi) = log_span(None, (1e-40, 1.0), (0.0, 0.0), "y").unwrap();
        assert!((lo - 1e-12).abs() < 1e-20 && hi == 1.0);
        let (lo, _) = log_span(Some((0.0, 10.0)), (0.5, 8.0), (0.0, 0.0), "y").unwrap();
        assert_eq!(lo, 0.5);
        assert!(log_span(Some((-2.0, -1.0)), (0.5, 8.0), (0.0, 0.0), "y").is_err());
        let (lo, hi) = log_span(None, (2.0, 2.0), (0.0, 0.0), "y").unwrap();
        assert!(lo < 2.0 && hi > 2.0);
    }

    #[test]
    fn clipping_cuts_at_frame_and_breaks_on_nan() {
        let f = Frame::new((0.0, 1.0), (0.0, 1.0), false);
        let pieces = f.clip_polyline(&[(-1.0, 0.5), (0.5, 0.5), (2.0, 0.5)]);
        assert_eq!(pieces, vec![vec![(0.0, 0.5), (0.5, 0.5), (1.0, 0.5)]]);
        let pieces = f.clip_polyline(&[
            (0.1, 0.1),
            (0.2, 0.2),
            (f64::NAN, 0.0),
            (0.3, 0.3),
            (0.4, 0.4),
        ]);
        assert_eq!(pieces.len(), 2);
        assert!(f.clip_polyline(&[(2.0, 2.0), (3.0, 3.0)]).is_empty());
    }

    #[test]
    fn log_clipping_skips_non_positive() {
        let f = Frame::new((0.0, 10.0), (1e-3, 1.0), true);
        let pieces = f.clip_polyline(&[(1.0, 0.1), (2.0, 0.0), (3.0, 0.1), (4.0, 0.01)]);
        assert_eq!(pieces.len(), 1);
        assert_eq!(pieces[0].len(), 2);
        assert!(f.contains((1.0, 0.5)) && !f.contains((1.0, 2.0)));
    }
}
