//! Tick positions and tick-label formatting.
//!
//! We compute ticks ourselves (instead of using plotters' defaults) so that
//! the label formatter knows the tick step, which decides how many decimals
//! and which SI prefix to print, and so that log axes spanning less than one
//! decade still get labelled ticks.

use super::spec::{AxisSpec, TickFormat};

/// Upper bound on generated ticks; protects against absurd ranges.
const MAX_TICKS: usize = 2000;

/// SI prefixes from 1e-24 (index 0) to 1e24 in steps of 1e3.
const SI_PREFIXES: [&str; 17] = [
    "y", "z", "a", "f", "p", "n", "µ", "m", "", "k", "M", "G", "T", "P", "E", "Z", "Y",
];

/// Magnitudes that read well without any prefix or exponent.
const PLAIN_MIN: f64 = 1e-2;
/// See [`PLAIN_MIN`].
const PLAIN_MAX: f64 = 1e4;

/// Tick positions and labelling rules for one axis.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct AxisTicks {
    /// Labelled ticks (bold grid lines).
    pub bold: Vec<f64>,
    /// Unlabelled minor grid lines.
    pub light: Vec<f64>,
    /// Axis description including the (prefixed) unit.
    pub desc: String,
    labeler: Labeler,
}

/// How a tick value turns into text.
#[derive(Debug, Clone, PartialEq)]
enum Labeler {
    /// Divide by `scale`, print `decimals` digits, append `suffix`.
    Fixed {
        scale: f64,
        decimals: usize,
        suffix: String,
    },
    /// Mantissa/exponent with a fixed number of mantissa digits.
    Scientific { digits: usize },
    /// Each tick picks its own SI prefix (log axes).
    SiPerTick,
    /// Shortest plain decimal (log axes within human magnitudes).
    PlainShort,
    /// Shortest mantissa/exponent (log axes).
    SciShort,
}

impl AxisTicks {
    /// Formats one tick value for display.
    pub fn label(&self, v: f64) -> String {
        match &self.labeler {
            Labeler::Fixed {
                scale,
                decimals,
                suffix,
            } => format!("{}{}", fixed(v / scale, *decimals), suffix),
            Labeler::Scientific { digits } => scientific(v, *digits),
            Labeler::SiPerTick => si_compact(v),
            Labeler::PlainShort => trim_zeros(&format!("{v:.6}")),
            Labeler::SciShort => format!("{v:e}"),
        }
    }

    /// All labels of the bold ticks, e.g. to size the label area.
    pub fn labels(&self) -> Vec<String> {
        self.bold.iter().map(|&v| self.label(v)).collect()
    }
}

/// Builds ticks for a linear axis over `[lo, hi]` with about `target` labels.
pub(crate) fn linear_axis(axis: &AxisSpec, lo: f64, hi: f64, target: usize) -> AxisTicks {
    let (step, mantissa) = nice_step((hi - lo) / target.max(1) as f64);
    let bold = multiples(lo, hi, step);
    let light = multiples(lo, hi, step / if mantissa == 2.0 { 4.0 } else { 5.0 });
    let magnitude = lo.abs().max(hi.abs());
    let (labeler, prefix) = linear_labeler(axis, magnitude, step);
    AxisTicks {
        bold,
        light,
        desc: describe(axis, prefix),
        labeler,
    }
}

/// Builds ticks for a log axis over `[lo, hi]` (both > 0).
pub(crate) fn log_axis(axis: &AxisSpec, lo: f64, hi: f64, target: usize) -> AxisTicks {
    let Some(bold) = log_bold(lo, hi, target) else {
        // Less than a factor of ~2: decade-based ticks would be empty.
        return linear_axis(axis, lo, hi, target);
    };
    let light = log_light(lo, hi);
    let human = bold.iter().all(|v| (PLAIN_MIN..PLAIN_MAX).contains(v));
    let labeler = match axis.format {
        TickFormat::Scientific => Labeler::SciShort,
        TickFormat::Plain => Labeler::PlainShort,
        TickFormat::Auto if human => Labeler::PlainShort,
        TickFormat::Auto | TickFormat::Si => Labeler::SiPerTick,
    };
    AxisTicks {
        bold,
        light,
        desc: describe(axis, ""),
        labeler,
    }
}

/// Picks the labeler of a linear axis and the prefix that goes into its unit.
fn linear_labeler(axis: &AxisSpec, magnitude: f64, step: f64) -> (Labeler, &'static str) {
    let human = magnitude == 0.0 || (PLAIN_MIN..PLAIN_MAX).contains(&magnitude);
    match axis.format {
        TickFormat::Scientific => {
            let digits = (exponent10(magnitude) - exponent10(step)).clamp(0, 12) as usize;
            (Labeler::Scientific { digits }, "")
        }
        TickFormat::Plain => (plain_fixed(1.0, step, String::new()), ""),
        TickFormat::Auto if human => (plain_fixed(1.0, step, String::new()), ""),
        TickFormat::Auto | TickFormat::Si => si_fixed(axis, magnitude, step),
    }
}

/// One SI prefix for the whole axis; it goes into the unit when there is one.
fn si_fixed(axis: &AxisSpec, magnitude: f64, step: f64) -> (Labeler, &'static str) {
    let (scale, prefix) = si_prefix(magnitude);
    if axis.unit.is_empty() {
        (plain_fixed(scale, step, prefix.to_string()), "")
    } else {
        (plain_fixed(scale, step, String::new()), prefix)
    }
}

fn plain_fixed(scale: f64, step: f64, suffix: String) -> Labeler {
    Labeler::Fixed {
        scale,
        decimals: decimals_for(step / scale),
        suffix,
    }
}

/// `"Label [prefix unit]"`, or just the label for dimensionless axes.
fn describe(axis: &AxisSpec, prefix: &str) -> String {
    match (axis.label.is_empty(), axis.unit.is_empty()) {
        (_, true) => axis.label.clone(),
        (true, false) => format!("[{prefix}{}]", axis.unit),
        (false, false) => format!("{} [{prefix}{}]", axis.label, axis.unit),
    }
}

/// Rounds `raw` up to 1, 2, 2.5 or 5 times a power of ten; returns (step, mantissa).
fn nice_step(raw: f64) -> (f64, f64) {
    if !(raw.is_finite() && raw > 0.0) {
        return (1.0, 1.0);
    }
    let e = exponent10(raw);
    let mag = 10f64.powi(e);
    let r = raw / mag;
    match [1.0, 2.0, 2.5, 5.0]
        .into_iter()
        .find(|&m| r <= m * (1.0 + 1e-9))
    {
        Some(m) => (m * mag, m),
        // Rounding up to 10 is mantissa 1 of the next decade.
        None => (10f64.powi(e + 1), 1.0),
    }
}

/// All multiples of `step` inside `[lo, hi]`.
fn multiples(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let first = (lo / step).ceil();
    let last = (hi / step).floor();
    let n = last - first + 1.0;
    if !(n.is_finite() && n >= 1.0) {
        return vec![lo, hi];
    }
    let n = (n as usize).min(MAX_TICKS);
    (0..n)
        .map(|i| snap_zero((first + i as f64) * step, step))
        .collect()
}

/// Avoids ticks like 1.3e-17 where zero was meant.
fn snap_zero(v: f64, step: f64) -> f64 {
    if v.abs() < step * 1e-6 {
        0.0
    } else {
        v
    }
}

/// Decade ticks (thinned if too many); 1-2-5 or 1..9 multiples when fewer
/// than four decades would leave the axis nearly unlabelled.
fn log_bold(lo: f64, hi: f64, target: usize) -> Option<Vec<f64>> {
    let target = target.max(1);
    let decades = log_multiples(lo, hi, &[1.0]);
    if decades.len() >= 4 {
        let stride = decades.len().div_ceil(target);
        return Some(decades.into_iter().step_by(stride).collect());
    }
    let one_two_five = log_multiples(lo, hi, &[1.0, 2.0, 5.0]);
    if one_two_five.len() >= 3 && one_two_five.len() <= target + 2 {
        return Some(one_two_five);
    }
    if decades.len() >= 2 {
        return Some(decades);
    }
    Some(log_multiples(
        lo,
        hi,
        &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0],
    ))
    .filter(|t| t.len() >= 3)
}

/// Minor grid lines at 1..9 times each decade, unless the span is huge.
fn log_light(lo: f64, hi: f64) -> Vec<f64> {
    if (hi / lo).log10() > 10.0 {
        log_multiples(lo, hi, &[1.0])
    } else {
        log_multiples(lo, hi, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0])
    }
}

/// Values `m * 10^k` inside `[lo, hi]` for each mantissa `m`.
fn log_multiples(lo: f64, hi: f64, mantissas: &[f64]) -> Vec<f64> {
    let (k0, k1) = (exponent10(lo), exponent10(hi));
    let tol = 1e-9;
    let mut out = Vec::new();
    for k in k0..=k1 {
        let decade = 10f64.powi(k);
        for &m in mantissas {
            let v = m * decade;
            if v >= lo * (1.0 - tol) && v <= hi * (1.0 + tol) && out.len() < MAX_TICKS {
                out.push(v);
            }
        }
    }
    out
}

/// `floor(log10(|v|))`, with 0 for zero/non-finite input.
fn exponent10(v: f64) -> i32 {
    let v = v.abs();
    let e = v.log10().floor();
    if !e.is_finite() {
        return 0;
    }
    // log10 may be off by one ulp right at powers of ten; correct it.
    let e = e as i32;
    if 10f64.powi(e + 1) <= v {
        e + 1
    } else if 10f64.powi(e) > v {
        e - 1
    } else {
        e
    }
}

/// Fewest decimals that print every multiple of `step` exactly.
fn decimals_for(step: f64) -> usize {
    (0..=12)
        .find(|&d| {
            let s = step * 10f64.powi(d);
            (s - s.round()).abs() <= 1e-6 * s.abs().max(1.0)
        })
        .unwrap_or(12) as usize
}

/// Engineering scale and prefix for a magnitude, e.g. 3.2e-5 -> (1e-6, "µ").
fn si_prefix(magnitude: f64) -> (f64, &'static str) {
    let e3 = exponent10(magnitude).div_euclid(3).clamp(-8, 8);
    (10f64.powi(e3 * 3), SI_PREFIXES[(e3 + 8) as usize])
}

/// Fixed decimals without a stray minus sign on zero.
fn fixed(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

fn scientific(v: f64, digits: usize) -> String {
    if v == 0.0 {
        "0".to_string()
    } else {
        format!("{v:.digits$e}")
    }
}

/// Up to three significant digits with a per-value SI prefix: 2.5e-6 -> "2.5µ".
fn si_compact(v: f64) -> String {
    if v == 0.0 {
        return "0".to_string();
    }
    let (scale, prefix) = si_prefix(v);
    let m = v / scale;
    let decimals = (2 - exponent10(m)).clamp(0, 2) as usize;
    format!("{}{prefix}", trim_zeros(&format!("{m:.decimals$}")))
}

/// "2.500" -> "2.5", "3.000" -> "3".
fn trim_zeros(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axis(unit: &str, format: TickFormat) -> AxisSpec {
        AxisSpec {
            label: "Q".into(),
            unit: unit.into(),
            range: None,
            format,
        }
    }

    #[test]
    fn micrometre_axis_moves_prefix_into_unit() {
        let t = linear_axis(&axis("m", TickFormat::Auto), 0.0, 3.2e-5, 8);
        assert_eq!(t.desc, "Q [µm]");
        let labels = t.labels();
        assert_eq!(labels.first().map(String::as_str), Some("0"));
        assert!(labels.contains(&"30".to_string()), "{labels:?}");
    }

    #[test]
    fn unitless_si_axis_suffixes_ticks() {
        let t = linear_axis(&axis("", TickFormat::Si), 0.0, 3.2e-5, 8);
        assert_eq!(t.desc, "Q");
        assert!(t.labels().contains(&"30µ".to_string()), "{:?}", t.labels());
    }

    #[test]
    fn plain_axis_uses_step_decimals() {
        let t = linear_axis(&axis("s", TickFormat::Auto), 0.0, 1.0, 4);
        assert_eq!(t.labels(), vec!["0.00", "0.25", "0.50", "0.75", "1.00"]);
        // Fixed decimals only differ where the step needs them.
        let t = linear_axis(&axis("s", TickFormat::Auto), -1.0, 1.0, 10);
        assert!(t.labels().contains(&"-0.2".to_string()));
        assert!(t.labels().contains(&"0.0".to_string()));
    }

    #[test]
    fn scientific_axis() {
        let t = linear_axis(&axis("m", TickFormat::Scientific), 0.0, 3.2e-5, 4);
        assert_eq!(t.labels(), vec!["0", "1e-5", "2e-5", "3e-5"]);
    }

    #[test]
    fn log_axis_decades_and_short_spans() {
        let t = log_axis(&axis("m", TickFormat::Auto), 1e-9, 1e-3, 10);
        assert_eq!(t.bold.len(), 7);
        assert_eq!(t.label(1e-6), "1µ");
        let t = log_axis(&axis("", TickFormat::Auto), 2.0, 30.0, 10);
        assert!(t.bold.len() >= 3, "{:?}", t.bold);
        assert_eq!(t.label(20.0), "20");
        // Narrower than a factor of two falls back to linear ticks.
        let t = log_axis(&axis("", TickFormat::Auto), 1.01, 1.05, 5);
        assert!(t.bold.len() >= 2);
    }

    #[test]
    fn log_axis_thins_many_decades() {
        let t = log_axis(&axis("", TickFormat::Auto), 1e-100, 1e100, 10);
        assert!(t.bold.len() <= 11, "{}", t.bold.len());
    }

    #[test]
    fn helpers() {
        assert_eq!(si_compact(2.5e-6), "2.5µ");
        assert_eq!(si_compact(1500.0), "1.5k");
        assert_eq!(fixed(-0.0001, 2), "0.00");
        assert_eq!(decimals_for(0.25), 2);
        assert_eq!(nice_step(0.3), (0.5, 5.0));
        assert_eq!(multiples(0.0, 1.0, 0.5), vec![0.0, 0.5, 1.0]);
    }
}
