//! A plotters coordinate that maps like a linear or log axis but takes its
//! tick positions from us.
//!
//! plotters' own `WithKeyPoints` wrapper would do, but it drops the value
//! formatter of `f64` axes, which `configure_mesh` requires; one concrete
//! type for both scales also keeps the renderer free of generics over the
//! y coordinate.

use std::ops::Range;

use plotters::coord::combinators::{IntoLogRange, LogCoord};
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::coord::types::RangedCoordf64;

use super::range::Span;
use super::ticks::AxisTicks;

/// Linear or logarithmic mapping.
enum Scale {
    Linear(RangedCoordf64),
    Log(LogCoord<f64>),
}

/// An axis with fixed bold (labelled) and light (grid-only) ticks.
pub(crate) struct Axis {
    scale: Scale,
    bold: Vec<f64>,
    light: Vec<f64>,
}

impl Axis {
    /// Axis over `span` with the ticks of `ticks`; `log` needs `span.0 > 0`.
    pub fn new((lo, hi): Span, ticks: &AxisTicks, log: bool) -> Self {
        let scale = if log {
            Scale::Log((lo..hi).log_scale().into())
        } else {
            Scale::Linear((lo..hi).into())
        };
        Self {
            scale,
            bold: ticks.bold.clone(),
            light: ticks.light.clone(),
        }
    }
}

impl Ranged for Axis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        match &self.scale {
            Scale::Linear(s) => s.map(value, limit),
            Scale::Log(s) => s.map(value, limit),
        }
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.light.clone()
        } else {
            self.bold.clone()
        }
    }

    fn range(&self) -> Range<f64> {
        match &self.scale {
            Scale::Linear(s) => s.range(),
            Scale::Log(s) => s.range(),
        }
    }
}
