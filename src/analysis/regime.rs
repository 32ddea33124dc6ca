//! Regime classification (`gear-model.md`, "Sections, regimes"): period-n when the forcing-section
//! points repeat with period n ≤ 64 within a relative tolerance of the DTE span; otherwise chaotic
//! when the largest Lyapunov exponent is clearly positive, else quasi-periodic.

use serde::{Serialize, Serializer};
use std::fmt;

/// Longest period looked for.
pub const MAX_PERIOD: usize = 64;
/// Relative tolerance of the repetition test (of the span of each coordinate).
pub const PERIOD_TOLERANCE: f64 = 1e-5;
/// λ1 per forcing period above which motion that is not periodic is called chaotic. A quasi-periodic
/// attractor has λ1 = 0 and finite-time estimates scatter around it by far less than this.
pub const CHAOS_THRESHOLD_PER_FORCING_PERIOD: f64 = 0.02;

/// The steady-state regime.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Regime {
    /// The forcing section repeats after n points.
    Periodic(u32),
    /// Not periodic, λ1 ≈ 0.
    QuasiPeriodic,
    /// Not periodic, λ1 clearly positive.
    Chaotic,
}

impl Regime {
    /// The period n of a periodic regime.
    pub fn period(&self) -> Option<u32> {
        match self {
            Regime::Periodic(n) => Some(*n),
            _ => None,
        }
    }

    /// True for quasi-periodic and chaotic motion.
    pub fn is_non_periodic(&self) -> bool {
        self.period().is_none()
    }
}

impl fmt::Display for Regime {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Regime::Periodic(n) => write!(f, "period-{n}"),
            Regime::QuasiPeriodic => f.write_str("quasi-periodic"),
            Regime::Chaotic => f.write_str("chaotic"),
        }
    }
}

impl Serialize for Regime {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// The smallest n ≤ `max_period` such that every point equals the one n later within
/// `PERIOD_TOLERANCE` of each coordinate's span (`span` = (span of P, span of P′) over the record).
/// Needs at least n + 1 points to test period n, and at least two points in all.
pub fn detect_period(points: &[(f64, f64)], span: (f64, f64), max_period: usize) -> Option<u32> {
    let scale = |s: f64, values: &mut dyn Iterator<Item = f64>| {
        let m = values.fold(0.0f64, |m, v| m.max(v.abs()));
        if s > 0.0 {
            s
        } else {
            m.max(1.0) * 1e-7
        }
    };
    let tol_p = PERIOD_TOLERANCE * scale(span.0, &mut points.iter().map(|p| p.0));
    let tol_v = PERIOD_TOLERANCE * scale(span.1, &mut points.iter().map(|p| p.1));
    (1..=max_period.min(points.len().saturating_sub(1)))
        .find(|&n| {
            points
                .iter()
                .zip(&points[n..])
                .all(|(a, b)| (a.0 - b.0).abs() <= tol_p && (a.1 - b.1).abs() <= tol_v)
        })
        .map(|n| n as u32)
}

/// Classifies from forcing-section points, the record's spans and λ1 per forcing period.
pub fn classify(
    forcing_points: &[(f64, f64)],
    span: (f64, f64),
    lyapunov_per_forcing_period: Option<f64>,
) -> Regime {
    if let Some(n) = detect_period(forcing_points, span, MAX_PERIOD) {
        return Regime::Periodic(n);
    }
    match lyapunov_per_forcing_period {
        Some(l) if l > CHAOS_THRESHOLD_PER_FORCING_PERIOD => Regime::Chaotic,
        _ => Regime::QuasiPeriodic,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn periods_are_found_and_names_are_the_spec_words() {
        let p1 = vec![(1.0, 2.0); 5];
        assert_eq!(detect_period(&p1, (1.0, 1.0), 64), Some(1));
        let p3: Vec<_> = (0..12)
            .map(|i| ((i % 3) as f64, 0.5 * (i % 3) as f64))
            .collect();
        assert_eq!(detect_period(&p3, (2.0, 1.0), 64), Some(3));
        assert_eq!(classify(&p3, (2.0, 1.0), None).to_string(), "period-3");
        let drift: Vec<_> = (0..12).map(|i| (i as f64 * 0.1, 0.0)).collect();
        assert_eq!(detect_period(&drift, (1.0, 1.0), 64), None);
        assert_eq!(classify(&drift, (1.0, 1.0), Some(0.5)), Regime::Chaotic);
        assert_eq!(
            classify(&drift, (1.0, 1.0), Some(0.001)).to_string(),
            "quasi-periodic"
        );
        assert_eq!(
            detect_period(&p1[..1], (1.0, 1.0), 64),
            None,
            "one point proves nothing"
        );
    }

    #[test]
    fn tolerance_is_relative_to_the_span() {
        let pts = vec![(1.0, 0.0), (1.0 + 5e-6, 0.0), (1.0, 0.0)];
        assert_eq!(detect_period(&pts, (1.0, 1.0), 64), Some(1));
        let pts = vec![(1.0, 0.0), (1.0 + 5e-5, 0.0), (1.0, 0.0)];
        assert_eq!(detect_period(&pts, (1.0, 1.0), 64), Some(2));
    }
}
